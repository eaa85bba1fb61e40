#include "tuners/nlopt/nlopt_tuner.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <nlopt.hpp>

namespace tunebench {
namespace {

struct AlgorithmEntry {
  const char* name;
  nlopt::algorithm algorithm;
  bool stochastic;  // draws from NLopt's global RNG
};

constexpr std::array<AlgorithmEntry, 6> kAlgorithms = {{
    {"LN_BOBYQA", nlopt::LN_BOBYQA, false},
    {"LN_COBYLA", nlopt::LN_COBYLA, false},
    {"LN_NELDERMEAD", nlopt::LN_NELDERMEAD, false},
    {"LN_SBPLX", nlopt::LN_SBPLX, false},
    {"GN_DIRECT_L", nlopt::GN_DIRECT_L, false},
    {"GN_CRS2_LM", nlopt::GN_CRS2_LM, true},
}};

std::string Upper(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  return s;
}
std::string Lower(std::string s) {
  for (char& ch : s) ch = static_cast<char>(std::tolower(static_cast<unsigned char>(ch)));
  return s;
}

const AlgorithmEntry* FindAlgorithm(const std::string& name) {
  const std::string upper = Upper(name);
  for (const AlgorithmEntry& e : kAlgorithms) {
    if (upper == e.name) return &e;
  }
  return nullptr;
}

// NLopt's RNG is one per process (at best per thread, depending on how it was built); holding
// this for the whole of a stochastic run keeps srand(seed) → optimise reproducible.
std::mutex& StochasticMutex() {
  static std::mutex mutex;
  return mutex;
}

// Before any finite J is seen there is nothing to scale a penalty by; 1e10 is far above any J of
// docs/cost.md for gains in the default box.
constexpr double kPenaltyBeforeFiniteJ = 1e10;
constexpr double kPenaltyFactor = 10.0;

// The objective's state: the one place where an NLopt evaluation becomes a counted experiment.
struct Evaluator {
  enum class Stop { kNone, kBudget, kCallback, kError };

  Problem* problem = nullptr;
  nlopt::opt* opt = nullptr;
  // Tuner::StopIfAsked bound to this run (it is protected, so DoTune binds it): true when a
  // callback stopped the run, with the summary's reason and message set.
  std::function<bool(const IterationInfo&)> report;
  bool log_gains = true;

  Trace trace;
  GainVector last_rho;
  int evaluations = 0;
  double worst_finite_J = -std::numeric_limits<double>::infinity();
  Stop stop = Stop::kNone;
  std::string error;  // what() of an exception caught inside the objective
  // Under noise ρ0 is measured before NLopt starts (its trace sets the tolerances); the first
  // request for exactly that point is answered from it instead of a second experiment.
  std::optional<std::vector<double>> cached_x;
  double cached_value = 0.0;

  // ρ for an NLopt point; projected because exp(log ub) may round just above ub.
  GainVector ToRho(const double* x) const {
    GainVector rho(problem->box().size());
    for (int i = 0; i < rho.size(); ++i) {
      rho[i] = log_gains && problem->box().is_log(i) ? std::exp(x[i]) : x[i];
    }
    return problem->box().Project(rho);
  }

  // What NLopt gets for a failed experiment: worse than every point measured so far.
  double Penalty() const {
    return std::isfinite(worst_finite_J) ? kPenaltyFactor * std::max(worst_finite_J, 0.0) +
                                               std::numeric_limits<double>::min()
                                         : kPenaltyBeforeFiniteJ;
  }

  double Evaluate(const double* x) {
    // NLopt may still ask once after a force_stop; never run (or count) another experiment.
    if (stop != Stop::kNone) return Penalty();
    if (cached_x && std::equal(cached_x->begin(), cached_x->end(), x)) {
      cached_x.reset();
      return cached_value;
    }
    try {
      const GainVector rho = ToRho(x);
      if (!problem->Run(rho, &trace)) {
        stop = Stop::kBudget;
        opt->force_stop();
        return Penalty();
      }
      ++evaluations;
      const double J = problem->Cost(trace);
      IterationInfo info;
      info.iteration = evaluations;
      info.experiments = problem->experiments_used();
      info.rho = rho;
      info.J = J;
      info.parts = problem->Parts(trace);
      if (evaluations > 1) info.step = rho - last_rho;
      last_rho = rho;
      double value;
      if (std::isfinite(J)) {
        worst_finite_J = std::max(worst_finite_J, J);
        value = J;
      } else {
        value = Penalty();
      }
      if (report(info)) {
        stop = Stop::kCallback;
        opt->force_stop();
      }
      return value;
    } catch (const std::exception& e) {
      // Thrown through NLopt's C code this would come out as a bare "nlopt failure".
      stop = Stop::kError;
      error = e.what();
      opt->force_stop();
      return Penalty();
    }
  }
};

double Objective(unsigned /*n*/, const double* x, double* /*grad: derivative-free*/,
                 void* data) {
  return static_cast<Evaluator*>(data)->Evaluate(x);
}

// NLopt's coordinates (log ρ for log-scale gains when log_gains, else ρ): the bounds, the start
// and the initial step per coordinate.
struct SearchStart {
  std::vector<double> lb, ub, x, step;
};

SearchStart StartOf(const GainBox& box, const GainVector& rho0,
                    const NloptTuner::Options& options) {
  const int n = box.size();
  const bool log = options.log_gains;
  std::vector<double> lb(n), ub(n), x(n), step(n);
  for (int i = 0; i < n; ++i) {
    const bool log_i = log && box.is_log(i);  // linear-scale gains are searched as they are
    lb[i] = log_i ? std::log(box.lower[i]) : box.lower[i];
    ub[i] = log_i ? std::log(box.upper[i]) : box.upper[i];
    x[i] = std::clamp(log_i ? std::log(rho0[i]) : rho0[i], lb[i], ub[i]);
    step[i] = options.initial_step * (ub[i] - lb[i]);
  }
  return {std::move(lb), std::move(ub), std::move(x), std::move(step)};
}

// Under measurement noise ρ0 is measured before NLopt starts: its trace gives J's relative
// noise (*cost_noise, Problem::RelativeCostNoise), and NLopt's first request for x0 is answered
// from it. False, with the summary filled, when that measurement stopped the run.
bool MeasureNoiseAtStart(Evaluator& evaluator, const std::vector<double>& x0,
                         const GainVector& rho0, double* cost_noise, TuneSummary* summary) {
  const double value = evaluator.Evaluate(x0.data());
  if (evaluator.stop != Evaluator::Stop::kNone) {
    summary->reason = evaluator.stop == Evaluator::Stop::kBudget ? StopReason::kBudget
                      : evaluator.stop == Evaluator::Stop::kCallback ? StopReason::kCallback
                                                                      : StopReason::kFailure;
    summary->message =
        fmt::format("stopped at the noise-level measurement of ρ0: {}",
                    evaluator.error.empty() ? ToString(summary->reason) : evaluator.error);
    summary->final_rho = rho0;
    return false;
  }
  evaluator.cached_x = x0;
  evaluator.cached_value = value;
  *cost_noise = evaluator.problem->RelativeCostNoise(evaluator.trace);
  return true;
}

// How a run ended: from opt.optimize() (result, when it returned), or what it threw.
struct Outcome {
  StopReason reason = StopReason::kFailure;
  std::string message;
  nlopt::result result = nlopt::FAILURE;
  bool returned = false;
};

Outcome Optimize(nlopt::opt& opt, std::vector<double>& x, const AlgorithmEntry& algo,
                 std::uint64_t seed) {
  std::unique_lock<std::mutex> lock(StochasticMutex(), std::defer_lock);
  if (algo.stochastic) {
    lock.lock();
    nlopt::srand(static_cast<unsigned long>(seed));
  }
  Outcome outcome;
  try {
    double f = 0.0;
    outcome.result = opt.optimize(x, f);
    outcome.returned = true;
  } catch (const nlopt::roundoff_limited&) {
    // Benign on smooth ends: the algorithm cannot make progress at machine precision.
    outcome.reason = StopReason::kConverged;
    outcome.message = "NLopt stopped roundoff-limited (no further progress at machine "
                      "precision); the best point is kept";
  } catch (const nlopt::forced_stop&) {
    // Explained from evaluator.stop (ExplainStop).
  } catch (const std::exception& e) {
    outcome.reason = StopReason::kFailure;
    outcome.message = fmt::format("NLopt {} failed: {}", algo.name, e.what());
  }
  return outcome;
}

// The reason and message of a result NLopt returned (no stop of ours).
void ExplainResult(nlopt::result result, double ftol_rel, const NloptTuner::Options& options,
                   int budget, Outcome* outcome) {
  StopReason& reason = outcome->reason;
  std::string& message = outcome->message;
  switch (result) {
    case nlopt::SUCCESS:
      reason = StopReason::kConverged;
      message = "NLopt reported success";
      break;
    case nlopt::STOPVAL_REACHED:
      reason = StopReason::kConverged;
      message = "NLopt reached the stop value";
      break;
    case nlopt::FTOL_REACHED:
      reason = StopReason::kConverged;
      message = fmt::format("NLopt: relative change of J below ftol_rel = {:.3g}", ftol_rel);
      break;
    case nlopt::XTOL_REACHED:
      reason = StopReason::kStepTolerance;
      message = fmt::format("NLopt: relative step below xtol_rel = {} ({} coordinates)",
                            options.xtol_rel, options.log_gains ? "log-gain" : "gain");
      break;
    case nlopt::MAXEVAL_REACHED:
      reason = StopReason::kBudget;
      message = fmt::format("NLopt reached maxeval = budget = {}", budget);
      break;
    case nlopt::MAXTIME_REACHED:
      reason = StopReason::kBudget;
      message = "NLopt reached its time limit";
      break;
    default:
      reason = StopReason::kFailure;
      message = fmt::format("NLopt returned result code {}", static_cast<int>(result));
      break;
  }
}

// Our own stops first: NLopt knows them only as "forced stop". `callback_message` is what
// StopIfAsked wrote when a callback stopped the run.
void ExplainStop(const Evaluator& evaluator, const AlgorithmEntry& algo, double ftol_rel,
                 const NloptTuner::Options& options, int budget,
                 const std::string& callback_message, Outcome* outcome) {
  using Stop = Evaluator::Stop;
  switch (evaluator.stop) {
    case Stop::kBudget:
      outcome->reason = StopReason::kBudget;
      outcome->message =
          fmt::format("the budget of {} experiments is spent", evaluator.problem->budget());
      break;
    case Stop::kCallback:
      outcome->reason = StopReason::kCallback;
      outcome->message = callback_message;
      break;
    case Stop::kError:
      outcome->reason = StopReason::kFailure;
      outcome->message = fmt::format("NLopt {}: the objective failed at evaluation {}: {}",
                                     algo.name, evaluator.evaluations + 1, evaluator.error);
      break;
    case Stop::kNone:
      if (outcome->returned) {
        ExplainResult(outcome->result, ftol_rel, options, budget, outcome);
      } else if (outcome->message.empty()) {
        outcome->reason = StopReason::kFailure;
        outcome->message =
            fmt::format("NLopt {} was forced to stop for no reason of ours", algo.name);
      }
      break;
  }
}

}  // namespace

bool NloptTuner::Options::IsValid(std::string* error) const {
  if (FindAlgorithm(algorithm) == nullptr) {
    std::vector<std::string> names;
    for (const AlgorithmEntry& e : kAlgorithms) names.emplace_back(e.name);
    *error = fmt::format("tuner.nlopt.algorithm = \"{}\" is invalid: expected one of {}",
                         algorithm, fmt::join(names, ", "));
    return false;
  }
  if (!(std::isfinite(initial_step) && initial_step > 0 && initial_step <= 1)) {
    *error = fmt::format("tuner.nlopt.initial_step = {} is invalid: expected a number in (0, 1]",
                         initial_step);
    return false;
  }
  if (!(std::isfinite(xtol_rel) && xtol_rel >= 0)) {
    *error = fmt::format("tuner.nlopt.xtol_rel = {} is invalid: expected a finite number >= 0",
                         xtol_rel);
    return false;
  }
  if (!(std::isfinite(ftol_rel) && ftol_rel >= 0)) {
    *error = fmt::format("tuner.nlopt.ftol_rel = {} is invalid: expected a finite number >= 0",
                         ftol_rel);
    return false;
  }
  return true;
}

NloptTuner::NloptTuner(const Options& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
  options_.algorithm = Upper(options_.algorithm);
}

std::string NloptTuner::name() const { return "nlopt-" + Lower(options_.algorithm); }

void NloptTuner::DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
                        TuneSummary* summary) {
  const AlgorithmEntry& algo = *FindAlgorithm(options_.algorithm);
  SearchStart start = StartOf(problem.box(), rho0, options_);

  nlopt::opt opt(algo.algorithm, static_cast<unsigned>(start.x.size()));
  Evaluator evaluator;
  evaluator.problem = &problem;
  evaluator.report = [&](const IterationInfo& info) {
    return StopIfAsked(options, info, summary, "evaluation", info.iteration);
  };
  evaluator.opt = &opt;
  evaluator.log_gains = options_.log_gains;

  opt.set_lower_bounds(start.lb);
  opt.set_upper_bounds(start.ub);
  opt.set_min_objective(Objective, &evaluator);
  opt.set_initial_step(start.step);
  // Under measurement noise, changes of J below its noise say nothing: ftol_rel is raised to
  // twice the measured J's relative noise at ρ0 (Problem::RelativeCostNoise; docs/tuners.md).
  double ftol_rel = options_.ftol_rel, cost_noise = 0.0;
  if (problem.noisy()) {
    if (!MeasureNoiseAtStart(evaluator, start.x, rho0, &cost_noise, summary)) return;
    ftol_rel = std::max(ftol_rel, 2 * cost_noise);
  }
  opt.set_xtol_rel(options_.xtol_rel);
  opt.set_ftol_rel(ftol_rel);
  opt.set_maxeval(options.budget);  // a second cap; the Problem's refusal is the first

  Outcome outcome = Optimize(opt, start.x, algo, options.seed);
  ExplainStop(evaluator, algo, ftol_rel, options_, options.budget, summary->message, &outcome);
  if (problem.noisy() &&
      (outcome.reason == StopReason::kConverged || outcome.reason == StopReason::kStepTolerance)) {
    outcome.message += fmt::format("; under measurement noise (σ_J/J ≈ {:.2g} at ρ0) this stop "
                                   "compares noisy values, so it may be the noise's, not an "
                                   "optimum's",
                                   cost_noise);
  }
  summary->reason = outcome.reason;
  summary->message = outcome.message;
  // The Problem's best, not NLopt's x: COBYLA (and a forced stop) return the last point.
  summary->final_rho = problem.best_rho().allFinite() ? problem.best_rho()
                                                      : evaluator.ToRho(start.x.data());
}

}  // namespace tunebench
