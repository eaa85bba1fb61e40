// The paper's robust constraint-following controller (SPEC §3, paper eqs. 15–17):
//
//   τ = μ1 + μ2,   μ1 = K (b − A M̄⁻¹ Q̄),   μ2 = K w,   w = kP (r − β1) + kD (ṙ − β2)
//
// with ρ = [kP, kD] > 0 and r the reference channel of the transformed loop (zero in normal
// operation; the injected signal of IFT's gradient experiment).
#pragma once

#include <memory>

#include "lib/control/controller.h"
#include "lib/control/udwadia_kalaba.h"

namespace tunebench {

class RobustController final : public Controller {
 public:
  explicit RobustController(std::shared_ptr<const MechanicalSystem> system,
                            const UdwadiaKalaba::Options& options = {})
      : uk_(std::move(system), options) {}

  std::string name() const override { return "robust"; }
  std::vector<std::string> gain_names() const override { return {"kp", "kd"}; }
  bool Compute(const ControllerInput& input, ControllerOutput* output,
               std::string* error) const override;

 private:
  UdwadiaKalaba uk_;
};

// The Udwadia–Kalaba controller alone, τ = μ1 (the paper's "nominal" baseline; w = 0).
class NominalController final : public Controller {
 public:
  explicit NominalController(std::shared_ptr<const MechanicalSystem> system,
                             const UdwadiaKalaba::Options& options = {})
      : uk_(std::move(system), options) {}

  std::string name() const override { return "nominal"; }
  std::vector<std::string> gain_names() const override { return {}; }
  bool Compute(const ControllerInput& input, ControllerOutput* output,
               std::string* error) const override;

 private:
  UdwadiaKalaba uk_;
};

}  // namespace tunebench
