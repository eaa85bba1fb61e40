// Holonomic servo constraints f(q, t) = 0 (docs/model.md#servo-constraints, paper eqs. 2–9).
//
//   A(q,t) q̇ = c(q,t),      A = ∂f/∂q,  c = −∂f/∂t          (first order; misprint 1 fixed)
//   A(q,t) q̈ = b(q,q̇,t),    b = ċ − Ȧ q̇                     (second order)
//
// The constraint-following errors are β1 = f (0th order) and β2 = A q̇ − c (1st order).
#pragma once

#include <optional>
#include <string>

#include "lib/core/types.h"

namespace tunebench {

// f, A, c, b at one (q, q̇, t); h = f.size().
struct ConstraintValues {
  ConstraintVector f;    // f(q,t)       (h)
  ConstraintJacobian A;  // ∂f/∂q        (h × n)
  ConstraintVector c;    // −∂f/∂t       (h)
  ConstraintVector b;    // ċ − Ȧ q̇      (h)

  ConstraintVector beta1() const { return f; }
  ConstraintVector beta2(const PositionVector& qdot) const { return A * qdot - c; }
};

class Constraint {
 public:
  virtual ~Constraint() = default;
  virtual std::string name() const = 0;
  virtual int num_constraints() const = 0;  // h
  virtual int num_positions() const = 0;    // n this constraint is written for
  // Fills every field of `out` (resized by the callee).
  virtual void Evaluate(double t, const PositionVector& q, const PositionVector& qdot,
                        ConstraintValues* out) const = 0;
  // The constraint's own period [s], or 0 when it is time-invariant.
  virtual double period() const { return 0.0; }

  // What the experiment's fused loop (lib/sim/fused_two_link.h) needs to write this constraint
  // out: the constant A (h × n) of f(q, t) = A q, declared only when Evaluate gives exactly
  // f = A q, this A, c = 0 and b = 0. The fused loop writes θ1 + θ2 = 0 (A = [1 1]) out. The
  // default, nothing, means "call Evaluate"; a constraint that wraps another and changes it must
  // not forward its form.
  virtual std::optional<ConstraintJacobian> linear_form() const { return std::nullopt; }
};

}  // namespace tunebench
