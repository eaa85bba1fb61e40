// The Tuner interface: one entry point, problem + ρ0 + options + observers → summary.
//
// Modelled on Ceres: options in, a Summary out (never written back into options); a callback
// sees each iteration and may stop the run. Tuners are made by name from a registry
// (experiments/tuner_registry.h), so configs and the CLI choose them and new tuners plug in
// without touching callers.
#pragma once

#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "tuners/problem.h"

namespace tunebench {

enum class StopReason {
  kNotRun,         // Tune() was not called
  kIterations,     // reached max_iterations
  kBudget,         // the Problem refused an experiment
  kStepTolerance,  // the step fell below step_tolerance
  kConverged,      // a tuner-specific convergence test passed (see the message)
  kCallback,       // an IterationCallback asked to stop
  kFailure,        // the tuner could not go on (diverged experiment, library error, ...)
};
std::string ToString(StopReason reason);

// What a per-iteration callback sees (and what the summary's trace keeps).
struct IterationInfo {
  int iteration = 0;    // 0 = the initial point; i = after the i-th update
  int experiments = 0;  // experiments used so far
  GainVector rho;       // ρ_i
  double J = 0.0;       // J(ρ_i) when measured, NaN when the tuner has not measured it
  CostParts parts;      // J's tracking and effort parts at ρ_i (NaN when not measured)
  GainVector step;      // ρ_{i} − ρ_{i−1} (empty at i = 0)
  std::optional<GainVector> gradient;  // the tuner's gradient estimate at ρ_{i−1}, if it has one
};

enum class CallbackResult { kContinue, kStop };

class IterationCallback {
 public:
  virtual ~IterationCallback() = default;
  virtual CallbackResult operator()(const IterationInfo& info) = 0;
};

struct TuneOptions {
  static constexpr int kTunerDefault = -1;
  int max_iterations = kTunerDefault;  // < 0: the tuner's own default_max_iterations()
  int budget = 1000;                // experiments; the Problem's own budget is a second cap
  double step_tolerance = 0.0;      // stop when ‖Δρ‖ ≤ tol · (‖ρ‖ + tol); 0 disables
  std::uint64_t seed = 0;           // for stochastic tuners
  std::vector<IterationCallback*> callbacks;     // not owned
  std::vector<ExperimentObserver*> observers;    // not owned; added to the Problem
  bool IsValid(std::string* error) const;
};

struct TuneSummary {
  std::string tuner;
  GainVector initial_rho;
  GainVector best_rho;      // best ρ among measured (un-injected) experiments
  double best_J = 0.0;
  GainVector final_rho;     // where the tuner's iterate ended (may be unmeasured)
  GainVector recommended_rho;  // what it hands over: Problem::recommendation() at the end (ρ0
                               // when it measured nothing)
  int experiments = 0;
  int iterations = 0;
  StopReason reason = StopReason::kNotRun;
  std::string message = "Tune() was not called.";
  double wall_seconds = 0.0;
  std::vector<IterationInfo> trace;
};

class Tuner {
 public:
  virtual ~Tuner() = default;
  virtual std::string name() const = 0;

  // Whether this tuner can work on a gain space (its dimension, names, scales). False sets
  // *error to a sentence naming what it needs; Tune() then fails without running anything.
  virtual bool Accepts(const GainBox& box, std::string* error) const;
  // The iteration limit when TuneOptions::max_iterations < 0. Budget-driven tuners (the
  // default) stop on the budget alone.
  virtual int default_max_iterations() const { return std::numeric_limits<int>::max(); }

  // Validates, times, wires observers, runs DoTune, and turns any exception into kFailure with
  // its message. The summary's experiment count is the Problem's.
  TuneSummary Tune(Problem& problem, const GainVector& rho0, const TuneOptions& options);

 protected:
  // Called with a valid ρ0 inside the box. Fills reason, message, final_rho, iterations and
  // trace; best_* and experiments are filled by Tune().
  virtual void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
                      TuneSummary* summary) = 0;

  // Reports an iteration to the summary and the callbacks; true when a callback asked to stop.
  static bool ReportIteration(const TuneOptions& options, const IterationInfo& info,
                              TuneSummary* summary);
  // ReportIteration, and when a callback asked to stop, also the summary's reason (kCallback)
  // and message, "a callback stopped the run at <unit> <index>" (say, "sample 12"): every tuner
  // words this stop the same way. True when the run must stop.
  static bool StopIfAsked(const TuneOptions& options, const IterationInfo& info,
                          TuneSummary* summary, std::string_view unit, int index);
};

}  // namespace tunebench
