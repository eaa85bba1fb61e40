// Iterative feedback tuning with a Gauss–Newton step (docs/ift.md, paper §4):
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
    kAuto,    // run it exactly when the Problem is noisy (docs/ift.md)
    kAlways,
    kNever,   // the 2-experiment shortcut, biased under noise (for ablation)
  };
  struct Options {
    // 10^-0.5: the best of `tunebench reproduce --calibrate`'s scan against the paper's reported
    // iteration-8 point (see the reproduction REPORT.md).
    double step_a = 0.31622776601683794;  // a of γ_k = a / k^p, > 0
    int step_p = 2;                 // p ∈ {0, 1, 2}; 2 is the paper's
    bool gauss_newton = true;       // R from (44); false: plain gradient (R = I)
    double regularization = 0.0;    // δ >= 0: solve with R + δ I
    double injection_scale = 1.0;   // s > 0: r² = −s·y¹, estimate divided by s
    IftGradientVariant gradient = IftGradientVariant::kCorrected;
    ThirdExperiment third_experiment = ThirdExperiment::kAuto;
    bool IsValid(std::string* error) const;

    // Every option once (key, field, documentation): config reading, writing, validation
    // messages and `--print-config` all walk this list.
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("step_a", &step_a, "a > 0 of the step γ_k = a / k^p");
      v.Field("step_p", &step_p, "p ∈ {0, 1, 2}; 2 is the paper's");
      v.Field("gauss_newton", &gauss_newton, "true: R from (44); false: R = I");
      v.Field("regularization", &regularization, "δ >= 0: use R + δI");
      v.Field("injection_scale", &injection_scale,
              "s > 0: experiment 2 injects r = −s·y¹ (1 is the paper's)");
      v.Choice("gradient", &gradient,
               {{"corrected", IftGradientVariant::kCorrected}, {"paper", IftGradientVariant::kPaper}},
               "\"corrected\" (docs/ift.md) or \"paper\" (the printed (40)–(41), for ablation)");
      v.Choice("third_experiment", &third_experiment,
               {{"auto", ThirdExperiment::kAuto},
                {"always", ThirdExperiment::kAlways},
                {"never", ThirdExperiment::kNever}},
               "\"auto\" (exactly when noisy), \"always\" or \"never\" (biased under noise)");
    }
  };

  explicit IftTuner(const Options& options);  // throws std::invalid_argument
  std::string name() const override { return "ift"; }
  // The robust controller's scalar pair [kp, kd]: the estimator's filters are its PD's.
  bool Accepts(const GainBox& box, std::string* error) const override;
  int default_max_iterations() const override { return 8; }  // the paper's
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
