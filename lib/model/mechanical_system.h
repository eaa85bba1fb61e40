// A mechanical system  M(q, t) q̈ = Q(q, q̇, t) + B τ   (docs/model.md, paper eq. 1).
//
// A system is a const description. Its physical parameters p (masses, ...) are an argument, so
// the same object gives the *true* dynamics (p from an UncertaintyModel, what the simulation
// integrates) and the *nominal* dynamics (p = nominal_parameters(), what a controller knows).
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "lib/core/types.h"

namespace tunebench {

// A planar arm of two rotational joints with a point mass at the tip of each link, angles from
// the horizontal, q = [θ1, θ2], p = [m1, m2], B = I (docs/model.md#two-link-manipulator): all its
// M and Q depend on besides q, q̇ and p.
struct PlanarTwoLinkArm {
  double l1 = 0.0, l2 = 0.0;                  // link lengths [m]
  double g = 0.0;                             // gravitational acceleration [m/s²]
  double m1_nominal = 0.0, m2_nominal = 0.0;  // nominal_parameters() [kg]
};

class MechanicalSystem {
 public:
  virtual ~MechanicalSystem() = default;

  virtual std::string name() const = 0;
  virtual int num_positions() const = 0;   // n
  virtual int num_inputs() const = 0;      // m
  virtual int num_parameters() const = 0;  // size of p
  virtual ParameterVector nominal_parameters() const = 0;
  virtual std::vector<std::string> parameter_names() const = 0;
  // Whether p can be the true plant's: "" if so, else why not, naming the parameter. By default
  // every parameter is a mass (every system here: link masses, a payload): positive where the
  // nominal one is, non-negative where the nominal one is 0 (an empty payload). The scenario
  // checks the uncertainty's p(t) over the period with it, so `offsets = [-5, 0]` (a mass of
  // −4 kg) is refused before any experiment runs.
  virtual std::string ParameterProblem(const ParameterVector& p) const;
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

  // What the experiment's fused loop (lib/sim/fused_two_link.h) needs to write this system out:
  // the arm, declared only when Dynamics and Actuation are, bit for bit, TwoLinkManipulator's for
  // these values. The default, nothing, keeps a system on the general loop; a system that wraps
  // another and changes its dynamics must not forward its arm.
  virtual std::optional<PlanarTwoLinkArm> planar_two_link_arm() const { return std::nullopt; }
};

}  // namespace tunebench
