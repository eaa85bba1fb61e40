// Iterative feedback tuning with a Gauss–Newton step (docs/ift.md, paper §4):
//
//   ρ_{i+1} = Π( ρ_i − γ_{i+1} R⁻¹ est ∇J ),   γ_k = a / k^p
//
// Each iteration runs experiment 1 (r = 0: J(ρ_i) and y¹), experiment 2 (r = −s·y¹) and, when
// the data are noisy, experiment 3 (a repeat of 1 with independent noise; never experiment 1
// reused). After the last update one more experiment measures J at the final ρ.
//
// With damping = levenberg_marquardt (registered as "ift-lm") the direction is
// (R + μ diag R)⁻¹ est ∇J and each new point is accepted only when its measured J is below the
// accepted point's; otherwise the step is retried from the accepted point with μ × 10 (one
// experiment per trial, the gradient is not re-estimated), and μ ÷ 10 (not below μ0) after an
// acceptance — the
// safeguarded Gauss–Newton of the IFT literature (Hjalmarsson, Gevers, Gunnarsson and Lequin,
// IEEE Control Systems 18(4), 1998, §"Design choices": step size reduced until J decreases).
// The recommendation (Problem::Recommend) is the iterate, or the accepted point under damping.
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
  enum class Damping { kNone, kLevenbergMarquardt };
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
    Damping damping = Damping::kNone;
    double lm_mu = 1e-2;            // μ0 > 0 of the damping (relative to diag R), also its floor
    int max_backtracks = 6;         // damped retries without a decrease before stopping, >= 1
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
      v.Choice("damping", &damping,
               {{"none", Damping::kNone}, {"levenberg_marquardt", Damping::kLevenbergMarquardt}},
               "\"none\" (the paper's step) or \"levenberg_marquardt\": (R + μ diag R)⁻¹ with "
               "backtracking on the measured J");
      v.Field("lm_mu", &lm_mu, "initial damping μ0 > 0 (levenberg_marquardt)");
      v.Field("max_backtracks", &max_backtracks,
              "retries without a decrease before stopping, >= 1 (levenberg_marquardt)");
    }
  };

  // `name` is the registry's: "ift" (the paper's schedule), "ift-p1", "ift-lm".
  explicit IftTuner(const Options& options, std::string name = "ift");  // throws std::invalid_argument
  std::string name() const override { return name_; }
  // The robust controller's scalar pair [kp, kd]: the estimator's filters are its PD's.
  bool Accepts(const GainBox& box, std::string* error) const override;
  int default_max_iterations() const override { return 8; }  // the paper's
  const Options& options() const { return options_; }

  // γ_k for k = 1, 2, …
  double StepSize(int k) const;

  // The registered variants' options from a base (e.g. the config's [tuner.ift]): "ift-p1" is
  // the step-size study's best schedule (p = 1, a = 10: it reaches J* from every start,
  // notebooks-data/ablations.md); "ift-lm" is damping = levenberg_marquardt with the full step
  // (p = 0, a = 1).
  static Options P1Variant(Options base);
  static Options LmVariant(Options base);

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
              TuneSummary* summary) override;

 private:
  // Experiments 2 (and 3 when noisy) at ρ after experiment 1; false with the summary's reason
  // set when refused or failed.
  bool EstimateAt(Problem& problem, const GainVector& rho, const Trace& e1, int iteration,
                  IftGradientEstimate* est, TuneSummary* summary) const;
  // ρ − γ (R + μ diag R + δ I)⁻¹ g projected onto the box; false (summary set) when singular.
  bool Step(const Problem& problem, const GainVector& rho, const IftGradientEstimate& est,
            double gamma, double mu, int iteration, GainVector* next, TuneSummary* summary) const;

  // DoTune's steps; each returns whether the run goes on, or (Finished) ends, with the summary
  // filled when it ends.
  struct Run;  // one run's state (ift_tuner.cc)
  // Experiment 1 at ρ_i, reported as iteration i.
  bool MeasureIterate(Problem& problem, const TuneOptions& options, int i, Run* run,
                      TuneSummary* summary) const;
  // The stop tests after experiment 1: its failure, the step tolerance, too many damped
  // retries, max_iterations. True when the run ends.
  bool Finished(const Problem& problem, const TuneOptions& options, int i, bool rejected,
                Run* run, TuneSummary* summary) const;
  // Accepts ρ_i (estimating the gradient there) or, when damping rejected it, raises μ; then
  // steps to ρ_{i+1}.
  bool Advance(Problem& problem, const TuneOptions& options, int i, bool rejected, Run* run,
               TuneSummary* summary) const;

  Options options_;
  std::string name_;
};

std::string ToString(IftTuner::ThirdExperiment mode);

}  // namespace tunebench
