// Iterative feedback tuning with a Gauss–Newton step (SPEC §6, paper §4):
//
//   ρ_{i+1} = Π( ρ_i − γ_{i+1} R⁻¹ est ∇J ),   γ_k = a / k^p
//
// Each iteration runs experiment 1 (r = 0: J(ρ_i) and y¹), experiment 2 (r = −s·y¹) and, when
// the data are noisy, experiment 3 (a repeat of 1 with independent noise; never experiment 1
// reused). After the last update one more experiment measures J at the final ρ.
#pragma once

#include <string>

#include "tuners/ift/ift_gradient.h"
#include "tuners/tuner.h"

namespace tunebench {

class IftTuner final : public Tuner {
 public:
  enum class ThirdExperiment {
    kAuto,    // run it exactly when the Problem is noisy (SPEC §6)
    kAlways,
    kNever,   // the 2-experiment shortcut, biased under noise (for ablation)
  };
  struct Options {
    double step_a = 1.0;  // a of γ_k = a / k^p, > 0
    int step_p = 2;       // p ∈ {0, 1, 2}; 2 is the paper's
    bool gauss_newton = true;       // R from (44); false: plain gradient (R = I)
    double regularization = 0.0;    // δ >= 0: solve with R + δ I
    double injection_scale = 1.0;   // s > 0: r² = −s·y¹, estimate divided by s
    IftGradientVariant gradient = IftGradientVariant::kCorrected;
    ThirdExperiment third_experiment = ThirdExperiment::kAuto;
    bool IsValid(std::string* error) const;
  };

  explicit IftTuner(const Options& options);  // throws std::invalid_argument
  std::string name() const override { return "ift"; }
  const Options& options() const { return options_; }

  // γ_k for k = 1, 2, …
  double StepSize(int k) const;

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
              TuneSummary* summary) override;

 private:
  Options options_;
};

std::string ToString(IftTuner::ThirdExperiment mode);

}  // namespace tunebench
