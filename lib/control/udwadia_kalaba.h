// The Udwadia–Kalaba nominal force and the gain that maps a constraint-space command to torques.
//
//   K  = B⁺ M̄^{1/2} (A M̄^{-1/2})⁺ = B⁺ Aᵀ (A M̄⁻¹ Aᵀ)⁻¹        (m × h; docs/controller.md, misprint 2 fixed)
//   μ1 = K (b − A M̄⁻¹ Q̄)                                       (paper eq. 16, corrected)
//
// The identity M̄^{1/2}(A M̄^{-1/2})⁺ = Aᵀ(A M̄⁻¹Aᵀ)⁺ avoids a matrix square root: one Cholesky
// factor of M̄ and the small h × h matrix G = A M̄⁻¹ Aᵀ. With Assumption 2 (A M̄⁻¹ B B⁺ = A M̄⁻¹)
// this gives A M̄⁻¹ B K = I, which is what makes the constraint error a PD-controlled double
// integrator on the nominal plant.
#pragma once

#include <memory>
#include <string>

#include "lib/core/types.h"
#include "lib/model/constraint.h"
#include "lib/model/mechanical_system.h"

namespace tunebench {

struct UdwadiaKalabaTerms {
  MassMatrix M;          // M̄ (n × n), nominal
  PositionVector Q;      // Q̄ (n), nominal
  ControlGainMatrix K;   // K (m × h)
  InputVector mu1;       // μ1 (m)
};

class UdwadiaKalaba {
 public:
  struct Options {
    // A M̄^{-1/2} is rank deficient when σ_min/σ_max of it falls below this.
    double rank_tolerance = 1e-8;
    // Assumption 2 holds when ‖A M̄⁻¹ (I − B B⁺)‖ ≤ tol · ‖A M̄⁻¹‖ (Frobenius norms).
    double assumption2_tolerance = 1e-9;
    bool IsValid(std::string* error) const;
  };

  explicit UdwadiaKalaba(std::shared_ptr<const MechanicalSystem> system)
      : UdwadiaKalaba(std::move(system), Options{}) {}
  UdwadiaKalaba(std::shared_ptr<const MechanicalSystem> system, const Options& options);

  // Nominal terms at (t, q, q̇) for the constraint values `cv` at the same point. Returns false
  // and sets *error (naming time and state) on a rank loss of A M̄^{-1/2}, a non-positive-definite
  // M̄, or a violation of Assumption 2. Allocation-free unless it fails.
  bool Compute(double t, const PositionVector& q, const PositionVector& qdot,
               const ConstraintValues& cv, UdwadiaKalabaTerms* out, std::string* error) const;

  const MechanicalSystem& system() const { return *system_; }
  const Options& options() const { return options_; }

 private:
  // Compute() for h = 1 and B = I after M̄, Q̄ are filled: the same law with scalar loops.
  bool ComputeOneConstraint(double t, const PositionVector& q, const PositionVector& qdot,
                            const ConstraintValues& cv, UdwadiaKalabaTerms* out,
                            std::string* error) const;

  std::shared_ptr<const MechanicalSystem> system_;
  Options options_;
  ParameterVector nominal_;
  // For a constant B: B⁺ and whether I − B B⁺ vanishes (then Assumption 2 holds everywhere).
  bool constant_actuation_ = false;
  bool assumption2_trivial_ = false;
  bool actuation_is_identity_ = false;  // B = I exactly: K = Aᵀ G⁻¹ (skips a product)
  BoundedMatrix<kMaxInputs, kMaxPositions> B_pinv_;
  MassMatrix B_complement_;  // I − B B⁺
};

}  // namespace tunebench
