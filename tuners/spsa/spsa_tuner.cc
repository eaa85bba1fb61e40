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

void SpsaTuner::DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
                       TuneSummary* summary) {
  const GainBox& box = problem.box();
  const int n = box.size();
  const GainVector lo = box.SearchLower(true);  // log ρ for log-scale gains, else ρ
  const GainVector hi = box.SearchUpper(true);
  auto project = [&](const GainVector& theta) -> GainVector {
    return theta.cwiseMax(lo).cwiseMin(hi);
  };
  // exp(log ub) may round just above ub.
  auto to_rho = [&](const GainVector& theta) -> GainVector { return box.FromSearch(theta, true); };

  const int per_iteration = options_.measure_J ? 3 : 2;
  const double expected_iterations =
      static_cast<double>(std::min(options.budget, problem.experiments_left())) / per_iteration;
  const double A = options_.A >= 0 ? options_.A : 0.1 * expected_iterations;
  double a = options_.a;

  Random rng(StreamSeed(options.seed, kPerturbationStream));
  double worst_finite_J = -std::numeric_limits<double>::infinity();
  auto for_gradient = [&](double J) {
    if (std::isfinite(J)) {
      worst_finite_J = std::max(worst_finite_J, J);
      return J;
    }
    return std::isfinite(worst_finite_J) ? kPenaltyFactor * std::max(worst_finite_J, 0.0)
                                         : kPenaltyBeforeFiniteJ;
  };

  auto budget_spent = [&](int k) {
    summary->reason = StopReason::kBudget;
    summary->message =
        fmt::format("the budget of {} experiments is spent in iteration {}", problem.budget(), k);
  };

  Trace trace;
  GainVector theta = project(box.ToSearch(rho0, true));
  summary->final_rho = to_rho(theta);

  // Iteration 0: the initial point.
  problem.Recommend(summary->final_rho);  // SPSA hands over its iterate
  {
    IterationInfo info;
    info.iteration = 0;
    info.rho = summary->final_rho;
    info.J = std::numeric_limits<double>::quiet_NaN();
    info.parts = {info.J, info.J};
    if (options_.measure_J) {
      if (!problem.Run(info.rho, &trace)) return budget_spent(0);
      info.J = problem.Cost(trace);
      info.parts = problem.Parts(trace);
      for_gradient(info.J);
    }
    info.experiments = problem.experiments_used();
    if (ReportIteration(options, info, summary)) {
      summary->reason = StopReason::kCallback;
      summary->message = "a callback stopped the run at iteration 0";
      return;
    }
  }

  // Noise (Spall's guideline, c about the noise level): the difference J+ − J− over 2c carries
  // noise ≈ σ_J/(√2 c) and bias ∝ c², balanced at c ≈ (σ_J/J)^(1/3); c is raised to that once
  // the first pair has measured the noise level (docs/tuners.md, "Noise").
  double c = options_.c;
  for (int k = 0;; ++k) {
    const double ck = c / std::pow(k + 1.0, options_.gamma);
    GainVector delta(n);
    for (int i = 0; i < n; ++i) delta[i] = (rng.NextU64() >> 63) != 0 ? 1.0 : -1.0;
    const GainVector plus = project(theta + ck * delta);
    const GainVector minus = project(theta - ck * delta);

    if (!problem.Run(to_rho(plus), &trace)) return budget_spent(k + 1);
    const double J_plus = for_gradient(problem.Cost(trace));
    if (!problem.Run(to_rho(minus), &trace)) return budget_spent(k + 1);
    const double J_minus = for_gradient(problem.Cost(trace));
    if (k == 0 && problem.noisy()) c = std::max(c, std::cbrt(problem.RelativeCostNoise(trace)));

    GainVector g(n);  // ĝ in log coordinates
    for (int i = 0; i < n; ++i) {
      const double d = plus[i] - minus[i];
      // d = 0 only if the box is narrower than rounding; no information on that coordinate.
      g[i] = d != 0.0 ? (J_plus - J_minus) / d : 0.0;
    }
    if (k == 0 && a <= 0) {
      // Spall's rule with one gradient estimate: the first step is about first_step per
      // coordinate. A zero or non-finite estimate says nothing of scale: assume |ĝ| = 1.
      const double mean_abs = g.cwiseAbs().mean();
      const double scale = std::isfinite(mean_abs) && mean_abs > 0 ? mean_abs : 1.0;
      a = options_.first_step * std::pow(1.0 + A, options_.alpha) / scale;
    }
    const double ak = a / std::pow(k + 1.0 + A, options_.alpha);
    GainVector step = -ak * g;
    for (int i = 0; i < n; ++i) {
      if (!std::isfinite(step[i])) step[i] = 0.0;
      step[i] = std::clamp(step[i], -options_.max_log_step, options_.max_log_step);
    }
    const GainVector rho_before = to_rho(theta);
    theta = project(theta + step);
    const GainVector rho = to_rho(theta);
    summary->final_rho = rho;
    problem.Recommend(rho);

    IterationInfo info;
    info.iteration = k + 1;
    info.rho = rho;
    info.step = rho - rho_before;
    // dJ/dρ_i = dJ/dθ_i / ρ_i, so the reported gradient is in the gains' own units.
    info.gradient = GainVector(g.cwiseQuotient(rho_before));
    info.J = std::numeric_limits<double>::quiet_NaN();
    info.parts = {info.J, info.J};
    if (options_.measure_J) {
      if (!problem.Run(rho, &trace)) return budget_spent(k + 1);
      info.J = problem.Cost(trace);
      info.parts = problem.Parts(trace);
      for_gradient(info.J);
    }
    info.experiments = problem.experiments_used();
    if (ReportIteration(options, info, summary)) {
      summary->reason = StopReason::kCallback;
      summary->message = fmt::format("a callback stopped the run at iteration {}", k + 1);
      return;
    }
  }
}

}  // namespace tunebench
