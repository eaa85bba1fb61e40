// A mechanical system  M(q, t) q̈ = Q(q, q̇, t) + B τ   (docs/model.md, paper eq. 1).
//
// A system is a const description. Its physical parameters p (masses, ...) are an argument, so
// the same object gives the *true* dynamics (p from an UncertaintyModel, what the simulation
// integrates) and the *nominal* dynamics (p = nominal_parameters(), what a controller knows).
#pragma once

#include <string>
#include <vector>

#include "lib/core/types.h"

namespace tunebench {

class MechanicalSystem {
 public:
  virtual ~MechanicalSystem() = default;

  virtual std::string name() const = 0;
  virtual int num_positions() const = 0;   // n
  virtual int num_inputs() const = 0;      // m
  virtual int num_parameters() const = 0;  // size of p
  virtual ParameterVector nominal_parameters() const = 0;
  virtual std::vector<std::string> parameter_names() const = 0;
  // Column names of q in traces and CSV files ("theta1", ...).
  virtual std::vector<std::string> position_names() const = 0;

  // M (n × n, symmetric positive definite) and Q (n) at time t [s], positions q (n),
  // velocities q̇ (n) and parameters p. Outputs are resized by the callee.
  virtual void Dynamics(double t, const PositionVector& q, const PositionVector& qdot,
                        const ParameterVector& p, MassMatrix* M, PositionVector* Q) const = 0;

  // B (n × m) at time t and positions q.
  virtual void Actuation(double t, const PositionVector& q, InputMatrix* B) const = 0;
  // True when B depends on neither q nor t (lets callers factor B⁺ once).
  virtual bool actuation_is_constant() const { return false; }
};

}  // namespace tunebench
