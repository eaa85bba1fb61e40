#include "lib/components/components.h"

#include <stdexcept>
#include <string>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "lib/components/serial_arms.h"
#include "lib/control/arc_controller.h"
#include "lib/control/robust_controller.h"
#include "lib/model/two_link_constraints.h"
#include "lib/model/two_link_manipulator.h"

namespace tunebench {
namespace {

// Uncertainty models with one entry per physical parameter must match the system's count.
void RequireOnePerParameter(const char* key, std::size_t given, const MechanicalSystem& system) {
  if (static_cast<int>(given) == system.num_parameters()) return;
  throw std::invalid_argument(fmt::format("{} has {} entries: expected {}, one per parameter {} of "
                                          "system '{}'",
                                          key, given, system.num_parameters(),
                                          system.parameter_names(), system.name()));
}

}  // namespace

SystemRegistry& Systems() {
  static SystemRegistry* registry = [] {
    auto* r = new SystemRegistry("system");
    r->Add<TwoLinkManipulator::Options>(
        "two_link", "the paper's two-link arm with tip masses (paper Table 1; docs/model.md)",
        "two_link", [](const TwoLinkManipulator::Options& o) {
          return std::make_shared<const TwoLinkManipulator>(o);
        });
    r->Add<UrdfArmOptions>(
        "urdf", "a serial manipulator from URDF through Orocos KDL (docs/model.md)", "urdf",
        [](const UrdfArmOptions& o) { return std::make_shared<const KdlManipulator>(o.Resolve()); });
    return r;
  }();
  return *registry;
}

ConstraintRegistry& Constraints() {
  static ConstraintRegistry* registry = [] {
    auto* r = new ConstraintRegistry("constraint");
    r->Add<NoOptions>("link2_horizontal", "θ1 + θ2 = 0: link 2 stays horizontal (the paper's task)",
                      "link2_horizontal",
                      [](const NoOptions&, const std::shared_ptr<const MechanicalSystem>&) {
                        return std::make_shared<const LinkTwoHorizontalConstraint>();
                      });
    r->Add<SwingingLinkConstraint::Options>(
        "swinging_link", "θ1 − amplitude·sin(frequency·t) = 0 and θ1 + θ2 = 0 (h = 2)",
        "swinging_link",
        [](const SwingingLinkConstraint::Options& o, const std::shared_ptr<const MechanicalSystem>&) {
          return std::make_shared<const SwingingLinkConstraint>(o);
        });
    r->Add<JointTrajectoryTaskOptions>(
        "joint_trajectory", "joints follow sinusoids q_j = offset_j + amplitude_j sin(ω_j t + φ_j)",
        "joint_trajectory",
        [](const JointTrajectoryTaskOptions& o, const std::shared_ptr<const MechanicalSystem>& system) {
          return std::make_shared<const JointTrajectoryConstraint>(o.Resolve(system->position_names()));
        });
    r->Add<TaskPathOptions>(
        "task_path", "the end effector follows an ellipse in task space (Udwadia–Kalaba with the task Jacobian)",
        "task_path",
        [](const TaskPathOptions& o, const std::shared_ptr<const MechanicalSystem>& system) {
          auto arm = std::dynamic_pointer_cast<const KdlManipulator>(system);
          if (arm == nullptr) {
            throw std::invalid_argument(fmt::format(
                "coordinates: a task-space path needs a system with kinematics (scenario.system = "
                "\"urdf\"), not '{}'", system->name()));
          }
          return std::make_shared<const TaskSpacePathConstraint>(o.Resolve(std::move(arm)));
        });
    return r;
  }();
  return *registry;
}

UncertaintyRegistry& Uncertainties() {
  static UncertaintyRegistry* registry = [] {
    using System = std::shared_ptr<const MechanicalSystem>;
    auto* r = new UncertaintyRegistry("uncertainty");
    r->Add<NoOptions>("paper", "the paper's masses: Δm1 = 0.1 sin(t/2), Δm2 = 0.05 cos(t/2)", "paper",
                      [](const NoOptions&, const System& system)
                          -> std::shared_ptr<const UncertaintyModel> {
                        RequireOnePerParameter("the paper's uncertainty", 2, *system);
                        return SinusoidalUncertainty::Paper();
                      });
    r->Add<NoOptions>("none", "p = p̄: the nominal plant", "none",
                      [](const NoOptions&, const System&) -> std::shared_ptr<const UncertaintyModel> {
                        return std::make_shared<const NoUncertainty>();
                      });
    r->Add<SinusoidalUncertainty::Options>(
        "sinusoid", "Δp_i = a_i sin(ω_i t) + b_i cos(ω_i t)", "sinusoid",
        [](const SinusoidalUncertainty::Options& o, const System& system)
            -> std::shared_ptr<const UncertaintyModel> {
          RequireOnePerParameter("frequency", o.frequency.size(), *system);
          return std::make_shared<const SinusoidalUncertainty>(o.terms());
        });
    r->Add<ConstantOffsetUncertainty::Options>(
        "constant", "p = p̄ + Δ, a constant Δ", "constant",
        [](const ConstantOffsetUncertainty::Options& o, const System& system)
            -> std::shared_ptr<const UncertaintyModel> {
          RequireOnePerParameter("offsets", o.offsets.size(), *system);
          return std::make_shared<const ConstantOffsetUncertainty>(o.offsets);
        });
    r->Add<RandomOffsetOptions>(
        "random", "p = p̄ + Δ, Δ_i drawn once uniformly in [−bounds_i, bounds_i] from seed",
        "random",
        [](const RandomOffsetOptions& o, const System& system)
            -> std::shared_ptr<const UncertaintyModel> {
          RequireOnePerParameter("bounds", o.bounds.size(), *system);
          return MakeRandomOffsetUncertainty(o.bounds, o.seed);
        });
    return r;
  }();
  return *registry;
}

ControllerRegistry& Controllers() {
  static ControllerRegistry* registry = [] {
    auto* r = new ControllerRegistry("controller");
    r->Add<RobustController::Options>(
        "robust", "the paper's robust controller τ = μ1 + K w, gains kp, kd (docs/controller.md)",
        "robust", [](const RobustController::Options& o, const ControllerContext& c) {
          return std::make_shared<const RobustController>(c.system, o, c.constraint->num_constraints());
        });
    r->Add<NoOptions>("nominal", "the Udwadia–Kalaba controller alone, τ = μ1 (no gains)",
                      "nominal", [](const NoOptions&, const ControllerContext& c) {
                        return std::make_shared<const NominalController>(c.system);
                      });
    r->Add<ArcController::Options>(
        "arc", "Chen's adaptive robust controller, gains kappa, k1, k2, epsilon (docs/arc.md)",
        "arc", [](const ArcController::Options& o, const ControllerContext& c) {
          return std::make_shared<const ArcController>(c.system, c.constraint->num_constraints(), o);
        });
    return r;
  }();
  return *registry;
}

}  // namespace tunebench
