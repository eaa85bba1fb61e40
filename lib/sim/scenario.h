// A scenario: the plant (system + true-parameter model), the task (constraint), the initial
// state and the period of one experiment. Everything a controller is tested on, nothing about
// the controller.
#pragma once

#include <memory>
#include <string>

#include "lib/core/types.h"
#include "lib/model/constraint.h"
#include "lib/model/mechanical_system.h"
#include "lib/model/uncertainty.h"

namespace tunebench {

struct Scenario {
  std::string name;
  std::shared_ptr<const MechanicalSystem> system;
  std::shared_ptr<const Constraint> constraint;
  std::shared_ptr<const UncertaintyModel> uncertainty;  // true parameters
  PositionVector q0;     // initial positions (n)
  PositionVector qdot0;  // initial velocities (n)
  double period = 0.0;   // Tp [s]: one experiment covers [0, Tp)

  // Checks presence, sizes, finiteness, the period and that A has full row rank and M̄ is
  // positive definite at the initial state. The message names the field and what was expected.
  bool IsValid(std::string* error) const;
};

// The paper's scenario (docs/simulation.md): two-link manipulator, θ1 + θ2 = 0, the paper's mass
// sinusoids, q(0) = [0.15, −0.2], q̇(0) = 0, Tp = 4π.
Scenario PaperScenario();

}  // namespace tunebench
