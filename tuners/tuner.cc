#include "tuners/tuner.h"

#include <chrono>
#include <cmath>
#include <exception>

#include <fmt/format.h>

namespace tunebench {

std::string ToString(StopReason reason) {
  switch (reason) {
    case StopReason::kNotRun: return "not_run";
    case StopReason::kIterations: return "iterations";
    case StopReason::kBudget: return "budget";
    case StopReason::kStepTolerance: return "step_tolerance";
    case StopReason::kConverged: return "converged";
    case StopReason::kCallback: return "callback";
    case StopReason::kFailure: return "failure";
  }
  return "unknown";
}

bool TuneOptions::IsValid(std::string* error) const {
  if (max_iterations < kTunerDefault) {
    *error = fmt::format("max_iterations = {} is invalid: expected >= 0, or {} for the tuner's "
                         "default",
                         max_iterations, kTunerDefault);
    return false;
  }
  if (budget < 1) {
    *error = fmt::format("budget = {} is invalid: expected >= 1 experiment", budget);
    return false;
  }
  if (!(std::isfinite(step_tolerance) && step_tolerance >= 0)) {
    *error = fmt::format("step_tolerance = {} is invalid: expected a finite number >= 0",
                         step_tolerance);
    return false;
  }
  return true;
}

bool Tuner::ReportIteration(const TuneOptions& options, const IterationInfo& info,
                            TuneSummary* summary) {
  summary->trace.push_back(info);
  summary->iterations = info.iteration;
  bool stop = false;
  for (IterationCallback* callback : options.callbacks) {
    stop = (*callback)(info) == CallbackResult::kStop || stop;
  }
  return stop;
}

bool Tuner::StopIfAsked(const TuneOptions& options, const IterationInfo& info,
                        TuneSummary* summary, std::string_view unit, int index) {
  if (!ReportIteration(options, info, summary)) return false;
  summary->reason = StopReason::kCallback;
  summary->message = fmt::format("a callback stopped the run at {} {}", unit, index);
  return true;
}

bool Tuner::Accepts(const GainBox& /*box*/, std::string* /*error*/) const { return true; }

TuneSummary Tuner::Tune(Problem& problem, const GainVector& rho0, const TuneOptions& given) {
  TuneSummary summary;
  summary.tuner = name();
  summary.initial_rho = rho0;
  summary.final_rho = rho0;
  std::string error;
  if (!given.IsValid(&error)) throw std::invalid_argument(error);
  TuneOptions options = given;
  if (options.max_iterations < 0) options.max_iterations = default_max_iterations();
  if (!Accepts(problem.box(), &error)) {
    summary.reason = StopReason::kFailure;
    summary.message = name() + " cannot tune this gain space: " + error;
    return summary;
  }
  if (!problem.box().Contains(rho0)) {
    throw std::invalid_argument(fmt::format(
        "initial gains [{}] lie outside the gain box [{}] – [{}]",
        fmt::join(rho0.data(), rho0.data() + rho0.size(), ", "),
        fmt::join(problem.box().lower.data(), problem.box().lower.data() + rho0.size(), ", "),
        fmt::join(problem.box().upper.data(), problem.box().upper.data() + rho0.size(), ", ")));
  }
  problem.LimitBudget(problem.experiments_used() + options.budget);
  for (ExperimentObserver* o : options.observers) problem.AddObserver(o);

  const int used_before = problem.experiments_used();
  const auto start = std::chrono::steady_clock::now();
  try {
    DoTune(problem, rho0, options, &summary);
  } catch (const std::exception& e) {
    summary.reason = StopReason::kFailure;
    summary.message = std::string("tuner failed: ") + e.what();
  }
  summary.wall_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  summary.experiments = problem.experiments_used() - used_before;
  summary.best_rho = problem.best_rho();
  summary.best_J = problem.best_J();
  summary.recommended_rho = problem.recommendation().allFinite() ? problem.recommendation() : rho0;
  return summary;
}

}  // namespace tunebench
