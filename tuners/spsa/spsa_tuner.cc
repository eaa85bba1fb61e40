#include "tuners/spsa/spsa_tuner.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "lib/core/random.h"

namespace tunebench {
namespace {

// Stream of StreamSeed(seed, ·) for the perturbations; other tuners use other streams, so the
// same seed does not give two tuners correlated draws.
constexpr std::uint64_t kPerturbationStream = 0x5350'5341;  // "SPSA"
constexpr double kPenaltyFactor = 10.0;
constexpr double kPenaltyBeforeFiniteJ = 1e10;  // as in NloptTuner

}  // namespace

bool SpsaTuner::Options::IsValid(std::string* error) const {
  auto bad = [error](const char* key, double value, const char* expected) {
    *error = fmt::format("tuner.spsa.{} = {} is invalid: expected {}", key, value, expected);
    return false;
  };
  if (!std::isfinite(a)) return bad("a", a, "a finite number (<= 0 chooses it)");
  if (!(std::isfinite(first_step) && first_step > 0)) {
    return bad("first_step", first_step, "a finite number > 0");
  }
  if (!(std::isfinite(c) && c > 0)) return bad("c", c, "a finite number > 0");
  if (!std::isfinite(A)) return bad("A", A, "a finite number (< 0 chooses it)");
  if (!(alpha > 0 && alpha <= 1)) return bad("alpha", alpha, "a number in (0, 1]");
  if (!(gamma >= 0 && gamma < 1)) return bad("gamma", gamma, "a number in [0, 1)");
  if (!(std::isfinite(max_log_step) && max_log_step > 0)) {
    return bad("max_log_step", max_log_step, "a finite number > 0");
  }
  return true;
}

SpsaTuner::SpsaTuner(const Options& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
}

// One run's state: the search space θ (log ρ for log-scale gains, else ρ), the gain sequences'
// constants, the perturbation draws, and what the gradient sees of a failed experiment.
struct SpsaTuner::Run {
  Run(Problem& problem, const TuneOptions& options, TuneSummary* summary)
      : problem(problem),
        options(options),
        summary(summary),
        lo(problem.box().SearchLower(true)),
        hi(problem.box().SearchUpper(true)),
        rng(StreamSeed(options.seed, kPerturbationStream)) {}

  GainVector Project(const GainVector& point) const { return point.cwiseMax(lo).cwiseMin(hi); }
  // exp(log ub) may round just above ub.
  GainVector ToRho(const GainVector& point) const { return problem.box().FromSearch(point, true); }

  // J as the gradient sees it: a failed experiment (J = +∞) counts as 10 × the worst finite J
  // seen, so the step leads away from it.
  double ForGradient(double J) {
    if (std::isfinite(J)) {
      worst_finite_J = std::max(worst_finite_J, J);
      return J;
    }
    return std::isfinite(worst_finite_J) ? kPenaltyFactor * std::max(worst_finite_J, 0.0)
                                         : kPenaltyBeforeFiniteJ;
  }

  // Ends the run on the Problem's refusal; false, so that a step can `return BudgetSpent(k)`.
  bool BudgetSpent(int iteration) {
    summary->reason = StopReason::kBudget;
    summary->message = fmt::format("the budget of {} experiments is spent in iteration {}",
                                   problem.budget(), iteration);
    return false;
  }

  Problem& problem;
  const TuneOptions& options;
  TuneSummary* summary;
  const GainVector lo, hi;  // the box in θ
  Random rng;
  double A = 0.0, a = 0.0, c = 0.0;  // of a_k = a/(k+1+A)^α and c_k = c/(k+1)^γ
  double worst_finite_J = -std::numeric_limits<double>::infinity();
  Trace trace;
  GainVector theta;  // θ_k
};

void SpsaTuner::DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
                       TuneSummary* summary) {
  Run run(problem, options, summary);
  const int per_iteration = options_.measure_J ? 3 : 2;
  const double expected_iterations =
      static_cast<double>(std::min(options.budget, problem.experiments_left())) / per_iteration;
  run.A = options_.A >= 0 ? options_.A : 0.1 * expected_iterations;
  run.a = options_.a;
  // Noise (Spall's guideline, c about the noise level): the difference J+ − J− over 2c carries
  // noise ≈ σ_J/(√2 c) and bias ∝ c², balanced at c ≈ (σ_J/J)^(1/3); c is raised to that once
  // the first pair has measured the noise level (docs/tuners.md, "Noise").
  run.c = options_.c;

  run.theta = run.Project(problem.box().ToSearch(rho0, true));
  summary->final_rho = run.ToRho(run.theta);
  problem.Recommend(summary->final_rho);  // SPSA hands over its iterate
  IterationInfo initial;
  initial.iteration = 0;
  initial.rho = summary->final_rho;
  if (!ReportIterate(run, initial)) return;

  for (int k = 0;; ++k) {
    GainVector g;  // ĝ in θ
    if (!EstimateGradient(run, k, &g)) return;
    const GainVector step = Step(run, k, g);
    const GainVector rho_before = run.ToRho(run.theta);
    run.theta = run.Project(run.theta + step);
    const GainVector rho = run.ToRho(run.theta);
    summary->final_rho = rho;
    problem.Recommend(rho);

    IterationInfo info;
    info.iteration = k + 1;
    info.rho = rho;
    info.step = rho - rho_before;
    // dJ/dρ_i = dJ/dθ_i / ρ_i, so the reported gradient is in the gains' own units.
    info.gradient = GainVector(g.cwiseQuotient(rho_before));
    if (!ReportIterate(run, info)) return;
  }
}

bool SpsaTuner::ReportIterate(Run& run, IterationInfo info) const {
  info.J = std::numeric_limits<double>::quiet_NaN();
  info.parts = {info.J, info.J};
  if (options_.measure_J) {
    if (!run.problem.Run(info.rho, &run.trace)) return run.BudgetSpent(info.iteration);
    info.J = run.problem.Cost(run.trace);
    info.parts = run.problem.Parts(run.trace);
    run.ForGradient(info.J);
  }
  info.experiments = run.problem.experiments_used();
  return !StopIfAsked(run.options, info, run.summary, "iteration", info.iteration);
}

bool SpsaTuner::EstimateGradient(Run& run, int k, GainVector* g) const {
  const int n = static_cast<int>(run.theta.size());
  const double ck = run.c / std::pow(k + 1.0, options_.gamma);
  GainVector delta(n);
  for (int i = 0; i < n; ++i) delta[i] = (run.rng.NextU64() >> 63) != 0 ? 1.0 : -1.0;
  const GainVector plus = run.Project(run.theta + ck * delta);
  const GainVector minus = run.Project(run.theta - ck * delta);

  Problem& problem = run.problem;
  if (!problem.Run(run.ToRho(plus), &run.trace)) return run.BudgetSpent(k + 1);
  const double J_plus = run.ForGradient(problem.Cost(run.trace));
  if (!problem.Run(run.ToRho(minus), &run.trace)) return run.BudgetSpent(k + 1);
  const double J_minus = run.ForGradient(problem.Cost(run.trace));
  if (k == 0 && problem.noisy()) {
    run.c = std::max(run.c, std::cbrt(problem.RelativeCostNoise(run.trace)));
  }

  g->resize(n);
  for (int i = 0; i < n; ++i) {
    const double d = plus[i] - minus[i];
    // d = 0 only if the box is narrower than rounding; no information on that coordinate.
    (*g)[i] = d != 0.0 ? (J_plus - J_minus) / d : 0.0;
  }
  return true;
}

GainVector SpsaTuner::Step(Run& run, int k, const GainVector& g) const {
  if (k == 0 && run.a <= 0) {
    // Spall's rule with one gradient estimate: the first step is about first_step per
    // coordinate. A zero or non-finite estimate says nothing of scale: assume |ĝ| = 1.
    const double mean_abs = g.cwiseAbs().mean();
    const double scale = std::isfinite(mean_abs) && mean_abs > 0 ? mean_abs : 1.0;
    run.a = options_.first_step * std::pow(1.0 + run.A, options_.alpha) / scale;
  }
  const double ak = run.a / std::pow(k + 1.0 + run.A, options_.alpha);
  GainVector step = -ak * g;
  for (int i = 0; i < step.size(); ++i) {
    if (!std::isfinite(step[i])) step[i] = 0.0;
    step[i] = std::clamp(step[i], -options_.max_log_step, options_.max_log_step);
  }
  return step;
}

}  // namespace tunebench
