// The fused loop: digital RK4 on a planar two-link arm (docs/simulation.md#the-fused-loop).
// Internal to lib/sim: an Experiment asks MakeFusedTwoLinkLoop once, when it is built, and runs
// the loop it gets instead of the general one. Both give the same bits; this one is faster.
#pragma once

#include <memory>

#include "lib/control/controller.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "lib/sim/trace.h"

namespace tunebench {

class TrueParameterTable;

class FusedTwoLinkLoop {
 public:
  virtual ~FusedTwoLinkLoop() = default;
  // One experiment of `experiment`, the Experiment this loop was made for, into *trace. The
  // caller has checked the gains and the reference.
  virtual void Run(const Experiment& experiment, const ExperimentInput& input,
                   Trace* trace) const = 0;
};

// The fused loop for these components, or null when the general loop must run: the fused loop
// is switched off, the run is not digital RK4, or the system does not declare a planar two-link
// arm (MechanicalSystem::planar_two_link_arm). The loop writes the law out too when the
// constraint declares θ1 + θ2 = 0 (Constraint::linear_form) and the controller a robust,
// nominal or ARC law over a two-link model (Controller::law_description); any other task or
// controller runs through Evaluate and Compute inside the loop. `parameter_table` holds the
// true parameters at RK4's stage times.
std::shared_ptr<const FusedTwoLinkLoop> MakeFusedTwoLinkLoop(
    const Scenario& scenario, const Controller& controller, const SimulationOptions& options,
    std::shared_ptr<const TrueParameterTable> parameter_table);

}  // namespace tunebench
