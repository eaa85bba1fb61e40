// The component families of a scenario and a controller, each a registry (lib/core/registry.h):
// a config names a component by kind and sets its options in its table, and the builder
// (experiments/setup) asks these registries for the objects. Nothing else lists components.
//
//   family        config key             options table            factory context
//   system        scenario.system        [scenario.<table>]       —
//   constraint    scenario.constraint    [scenario.<table>]       the system
//   uncertainty   scenario.uncertainty.kind  [scenario.uncertainty.<table>]  the system
//   controller    controller.kind        [controller.<table>]     the system and the constraint
//
// Adding a component is its own files plus one registration line in components.cc (or a
// Register call before the registry is read: tests/components_test.cc registers a toy
// controller that way). A factory throws std::invalid_argument whose message starts with the
// option's key within its table ("amplitude = nan is invalid: expected ..."); the builder
// prefixes the table's section.
#pragma once

#include <memory>

#include "lib/control/controller.h"
#include "lib/core/registry.h"
#include "lib/model/constraint.h"
#include "lib/model/mechanical_system.h"
#include "lib/model/uncertainty.h"

namespace tunebench {

struct ControllerContext {
  std::shared_ptr<const MechanicalSystem> system;  // the nominal model the controller knows
  std::shared_ptr<const Constraint> constraint;    // the task (h = num_constraints())
};

using SystemRegistry = Registry<std::shared_ptr<const MechanicalSystem>>;
using ConstraintRegistry =
    Registry<std::shared_ptr<const Constraint>, std::shared_ptr<const MechanicalSystem>>;
using UncertaintyRegistry =
    Registry<std::shared_ptr<const UncertaintyModel>, std::shared_ptr<const MechanicalSystem>>;
using ControllerRegistry = Registry<std::shared_ptr<const Controller>, ControllerContext>;

// Each registry with the built-in components (registered on first use).
SystemRegistry& Systems();
ConstraintRegistry& Constraints();
UncertaintyRegistry& Uncertainties();
ControllerRegistry& Controllers();

}  // namespace tunebench
