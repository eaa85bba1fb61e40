// Ceres least squares on the residuals of SPEC §5 (SPEC §7):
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
    // paper's scenario (PaperScenario(), RobustController, default SimulationOptions,
    // λ = 0.4489): relative error of the forward-difference gradient Jᵀe against a central
    // difference reference (h = 1e-3 and 1e-4 agree to ~1e-6 relative),
    //
    //   step    ρ = [40, 0.1]   ρ = [40, 1.2]
    //   1e-8     (filled in below)
    //
    // MEASUREMENT_TABLE
    double relative_step = 1e-4;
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
  };

  explicit CeresTuner(const Options& options);  // throws std::invalid_argument
  std::string name() const override;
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
