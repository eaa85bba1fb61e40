// Ceres least squares on the residuals of docs/cost.md (docs/tuners.md):
//
//   min_ρ J(ρ) = ½ ‖e(ρ)‖²,   e = [ỹ_0 … ỹ_{N−1}, √λ w_0 … √λ w_{N−1}] / √N   (2·N·h residuals)
//
// with Ceres' trust-region Levenberg–Marquardt or Dogleg, bounded by the gain box. The residual
// function is a hand-written ceres::CostFunction (dynamic residual count, one 2-vector parameter
// block) that differences experiments itself, rather than ceres::DynamicNumericDiffCostFunction:
//   - probes must stay inside the box (Problem::Run throws outside it); Ceres' numeric diff would
//     probe ρ + h past the upper bound, ours steps backwards there;
//   - every experiment is counted and attributed (point evaluations vs Jacobian probes);
//   - the Jacobian at an accepted trial point reuses that point's experiment (Ceres evaluates
//     the candidate's cost first and asks for residuals + Jacobian at the same x afterwards), so
//     a Jacobian costs its 1 point experiment + 2 (forward) or + 4 (central) probes, with the 1
//     shared with the cost evaluation that accepted the step (reuse_point_evaluation).
// Each experiment is exactly one Problem::Run. A refused experiment (budget spent) or a failed
// one (non-finite residuals) makes Evaluate return false: Ceres then rejects the step and
// shrinks the trust region; after a refusal an IterationCallback ends the solve for good and the
// summary says kBudget.
#pragma once

#include <optional>
#include <string>

#include "tuners/tuner.h"

namespace tunebench {

class CeresTuner final : public Tuner {
 public:
  enum class Method { kLevenbergMarquardt, kDogleg };

  struct Options {
    Method method = Method::kLevenbergMarquardt;  // tuner.ceres.method
    // Difference step as a fraction of ρ: probe ρ_j (1 ± relative_step) (linear coordinates) or
    // log ρ_j ± relative_step (log_gains), in (0, 0.5]. Chosen by a gradient check on the
    // paper's scenario (PaperScenario(), RobustController, default SimulationOptions — noise
    // off, RK4 — λ = 0.4489; test CeresGradientCheck.ForwardStepOnThePaperScenario, run in the suite): error of the
    // forward-difference ∇J = Jᵀe against central differences at h = 1e-5 (which agree with
    // central 1e-4 and 1e-6 to ≤ 5e-6 per component). ‖·‖-relative error (worst component):
    //
    //   step   log ρ [40, 0.1]    log ρ [40, 1.2]    ρ [40, 0.1]        ρ [40, 1.2]
    //   1e-8   6.9e-05 (6.9e-05)  1.3e-06 (1.3e-06)  6.9e-05 (6.9e-05)  1.3e-06 (1.3e-06)
    //   1e-7   3.5e-07 (3.6e-06)  7.8e-07 (2.6e-06)  2.0e-07 (3.5e-06)  2.8e-07 (1.8e-06)
    //   1e-6   1.9e-06 (3.5e-05)  5.3e-07 (2.1e-05)  1.8e-06 (3.5e-05)  5.2e-07 (2.0e-05)
    //   1e-5   1.8e-05 (3.5e-04)  5.6e-06 (2.1e-04)  1.8e-05 (3.5e-04)  5.1e-06 (2.0e-04)
    //   1e-4   1.8e-04 (3.5e-03)  5.6e-05 (2.1e-03)  1.8e-04 (3.5e-03)  5.1e-05 (2.0e-03)
    //   1e-3   1.8e-03 (3.6e-02)  5.6e-04 (2.1e-02)  1.8e-03 (3.5e-02)  5.1e-04 (2.0e-02)
    //   1e-2   2.0e-02 (4.0e-01)  5.5e-03 (2.1e-01)  2.0e-02 (3.9e-01)  5.0e-03 (2.0e-01)
    //   1e-1   7.0e-02 (1.2e+00)  4.8e-02 (1.7e+00)  6.0e-02 (1.1e+00)  4.0e-02 (1.5e+00)
    //
    // 1e-7 is best (worst component ≤ 3.6e-6 at both points, both coordinates): the noise-free
    // simulation is smooth to ~1e-13 in J, so truncation (∝ h) dominates down to 1e-7 and
    // rounding only below. Ceres' own 1e-6 is 10× worse here, not "far below the noise". Central
    // differences are best at ~1e-6 (≤ 1.2e-7). With measurement noise on (NoiseOptions), every
    // experiment draws a new stream and the error grows like σ/h: re-run the check and raise it.
    double relative_step = 1e-7;
    bool central_differences = false;  // true: 1 + 4 experiments per Jacobian instead of 1 + 2
    // Optimise over θ = log ρ (bounds log of the box): the box spans decades (kD ∈ [0.01, 100])
    // and a relative step is then a fixed step in θ. false: over ρ with the box as bounds.
    bool log_gains = true;
    // Reuse the experiment of an accepted trial point as the base of its Jacobian (saves one
    // experiment per successful iteration; exact for deterministic runners). false: the base is
    // re-run, so every Jacobian costs exactly 1 + 2 (or 1 + 4) experiments of its own.
    bool reuse_point_evaluation = true;
    // Ceres convergence tests (Solver::Options of the same names):
    double function_tolerance = 1e-6;   // |ΔJ| / J < tol
    double gradient_tolerance = 1e-10;  // max_j |x_j − Π(x_j − g_j)| < tol (in the solver's x)
    double parameter_tolerance = 1e-8;  // |Δx| < (|x| + tol) · tol (in the solver's x)
    double initial_trust_region_radius = 1e4;  // Ceres' default
    int max_num_consecutive_invalid_steps = 5;  // failed trial experiments in a row before FAILURE
    int num_threads = 1;  // Ceres threads; 1 keeps runs reproducible (one residual block anyway)
    bool IsValid(std::string* error) const;

    // Every configurable option once (the method comes from the tuner's registry name).
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("relative_step", &relative_step,
              "difference step as a fraction of ρ, (0, 0.5] (1e-7: the measured best forward step)");
      v.Field("central_differences", &central_differences,
              "1 + 4 experiments per Jacobian instead of 1 + 2 (use relative_step ≈ 1e-6)");
      v.Field("log_gains", &log_gains, "solve in log ρ (log-scale gains)");
      v.Field("reuse_point_evaluation", &reuse_point_evaluation,
              "an accepted trial point's experiment is its Jacobian's base (exact when noise-free)");
      v.Field("function_tolerance", &function_tolerance, "Ceres |ΔJ|/J tolerance >= 0");
      v.Field("gradient_tolerance", &gradient_tolerance, "Ceres gradient tolerance >= 0");
      v.Field("parameter_tolerance", &parameter_tolerance, "Ceres step tolerance >= 0");
      v.Field("initial_trust_region_radius", &initial_trust_region_radius, "> 0");
      v.Field("max_num_consecutive_invalid_steps", &max_num_consecutive_invalid_steps,
              "failed trial experiments in a row before Ceres gives up, >= 0");
    }
  };

  explicit CeresTuner(const Options& options);  // throws std::invalid_argument
  std::string name() const override;
  int default_max_iterations() const override { return 1000; }  // the budget binds first
  const Options& options() const { return options_; }

  // Where the experiments of the last Tune() went (point_experiments + probe_experiments ==
  // summary.experiments).
  struct EvaluationCounts {
    int point_experiments = 0;  // residuals at a point Ceres asked for (trial points, ρ0, bases)
    int probe_experiments = 0;  // difference probes: 2 (forward) or 4 (central) per Jacobian
    int jacobians = 0;          // Jacobians completed
    int reused_points = 0;      // Jacobian bases taken from an earlier point experiment
  };
  const EvaluationCounts& last_counts() const { return counts_; }

  // ∇J(ρ) = Jᵀe from one Jacobian of this tuner's residual function at ρ (same coordinates,
  // step and stencil as Tune()); 1 + 2 or 1 + 4 experiments. nullopt when the budget refused
  // one or a run failed. For the gradient check of relative_step.
  std::optional<GainVector> MeasureGradient(Problem& problem, const GainVector& rho) const;

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
              TuneSummary* summary) override;

 private:
  Options options_;
  EvaluationCounts counts_;
};

std::string ToString(CeresTuner::Method method);  // "levenberg_marquardt" | "dogleg"
// Parses ToString's names; false (and *error naming tuner.ceres.method) otherwise.
bool ParseCeresMethod(const std::string& text, CeresTuner::Method* method, std::string* error);

}  // namespace tunebench
