// The paper's robust constraint-following controller (docs/controller.md, paper eqs. 15–17):
//
//   τ = μ1 + μ2,   μ1 = K (b − A M̄⁻¹ Q̄),   μ2 = K w,   w = kP (r − β1) + kD (ṙ − β2)
//
// with ρ = [kP, kD] > 0 and r the reference channel of the transformed loop (zero in normal
// operation; the injected signal of IFT's gradient experiment). With per-constraint gains each
// constraint j has its own pair: w_j = kP_j (r_j − β1_j) + kD_j (ṙ_j − β2_j), and
// ρ = [kp_1, kd_1, …, kp_h, kd_h].
#pragma once

#include <memory>

#include "lib/control/controller.h"
#include "lib/control/udwadia_kalaba.h"

namespace tunebench {

class RobustController final : public Controller {
 public:
  enum class Layout {
    kShared,         // ρ = [kp, kd] for every constraint (the paper's)
    kPerConstraint,  // ρ = [kp_1, kd_1, …, kp_h, kd_h]
  };
  // The gains a tuner sees: their layout, configured values and default boxes.
  struct Gains {
    Layout layout = Layout::kShared;
    int num_constraints = 1;                    // h (used by kPerConstraint)
    double kp = 40.0, kd = 0.1;                 // configured values (every constraint's)
    double kp_lower = 1.0, kp_upper = 1000.0;   // default box (docs/ift.md)
    double kd_lower = 0.01, kd_upper = 100.0;
    double kp_start_lower = 20.0, kp_start_upper = 80.0;  // random starts around the paper's ρ0
    double kd_start_lower = 0.05, kd_start_upper = 0.2;
  };

  // What a config sets ([controller.robust]): the layout and the configured gain values.
  struct Options {
    Layout layout = Layout::kShared;
    double kp = 40.0;  // every constraint's kp_j when not tuned [1/s²]
    double kd = 0.1;   // every constraint's kd_j [1/s]
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("kp", &kp, "kP > 0, every constraint's kp_j [1/s²]");
      v.Field("kd", &kd, "kD > 0, every constraint's kd_j [1/s]");
      v.Choice("layout", &layout,
               {{"shared", Layout::kShared}, {"per_constraint", Layout::kPerConstraint}},
               "\"shared\" (ρ = [kp, kd], the paper's) or \"per_constraint\" (ρ = [kp_1, kd_1, "
               "…, kp_h, kd_h])");
    }
    bool IsValid(std::string* error) const;  // finite kp, kd > 0
  };

  // The configured controller for h constraints (throws std::invalid_argument when invalid).
  RobustController(std::shared_ptr<const MechanicalSystem> system, const Options& options,
                   int num_constraints);
  explicit RobustController(std::shared_ptr<const MechanicalSystem> system,
                            const UdwadiaKalaba::Options& options = {})
      : RobustController(std::move(system), Gains{}, options) {}
  // Throws std::invalid_argument when num_constraints < 1 for kPerConstraint.
  RobustController(std::shared_ptr<const MechanicalSystem> system, const Gains& gains,
                   const UdwadiaKalaba::Options& options = {});

  std::string name() const override { return "robust"; }
  std::vector<GainSpec> gain_specs() const override;
  int num_gains() const override {
    return gains_.layout == Layout::kShared ? 2 : 2 * gains_.num_constraints;
  }
  bool Compute(const ControllerInput& input, ControllerOutput* output,
               std::string* error) const override;
  // kRobust over uk()'s model: the experiment's fused loop writes this law out.
  std::optional<ControlLawDescription> law_description() const override;
  const Gains& gains() const { return gains_; }
  const UdwadiaKalaba& uk() const { return uk_; }  // the nominal model and its options

 private:
  UdwadiaKalaba uk_;
  Gains gains_;
};

std::string ToString(RobustController::Layout layout);  // "shared" | "per_constraint"

// The Udwadia–Kalaba controller alone, τ = μ1 (the paper's "nominal" baseline; w = 0).
class NominalController final : public Controller {
 public:
  explicit NominalController(std::shared_ptr<const MechanicalSystem> system,
                             const UdwadiaKalaba::Options& options = {})
      : uk_(std::move(system), options) {}

  std::string name() const override { return "nominal"; }
  std::vector<GainSpec> gain_specs() const override { return {}; }
  int num_gains() const override { return 0; }
  bool Compute(const ControllerInput& input, ControllerOutput* output,
               std::string* error) const override;
  // kNominal over uk()'s model: the experiment's fused loop writes this law out.
  std::optional<ControlLawDescription> law_description() const override;
  const UdwadiaKalaba& uk() const { return uk_; }

 private:
  UdwadiaKalaba uk_;
};

}  // namespace tunebench
