// One tuner run on one problem instance, graded the way `compare` grades every run — whoever
// drives it: a native tuner (compare's jobs), or an outside one through the Python module or the
// `tunebench evaluate` protocol (experiments/external/session.h). One piece of code for both, so
// an outside run and a native one meet the same starts, the same noise streams and the same
// grading, bit for bit.
//
// A run record is the run in JSON: what compare's shards write and what outside tuners hand in.
// Reading one verifies every value against the study (sizes, ranges, monotone curves, the start's
// bits) and re-simulates the graded points, so a forged or damaged record is refused, never
// graded.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "experiments/studies/compare_tuners.h"

namespace tunebench {

// Where a run starts: ρ0 of repetition r (every tuner of a study gets the same), its noise-free J
// and the instance's seed (its starts and noise streams; a noise variant has its own).
struct RunStart {
  int repetition = 0;
  GainVector rho0;
  double J0 = 0;
  std::uint64_t instance_seed = 0;
};

// The instance's seed: a pure function of (problem, instance); 0 for the config's own problem.
std::uint64_t InstanceSeed(const CompareInstance& inst);
// ρ0 of repetition r, drawn in the instance's start box from compare.seed (config.compare.seed of
// the study), and J(ρ0) noise-free.
RunStart DrawRunStart(const CompareInstance& inst, int repetition, std::uint64_t compare_seed);
// The seed a native tuner gets for the run from `start` (TuneOptions::seed).
std::uint64_t TunerSeed(const CompareInstance& inst, const RunStart& start);

// A run in progress. The problem counts the experiments, the grading beside them is uncharged:
// the noise-free J of each experiment and of each recommendation, what the plant suffered, and
// every experiment's row (ExperimentRow).
class GradedRun {
 public:
  GradedRun(const CompareInstance& inst, std::size_t instance_index, std::string tuner,
            const RunStart& start);
  ~GradedRun();
  GradedRun(const GradedRun&) = delete;
  GradedRun& operator=(const GradedRun&) = delete;

  // The door the tuner uses (its observers include the grading).
  Problem& problem();
  // The seed a native tuner gets for this run (TuneOptions::seed).
  std::uint64_t tuner_seed() const;
  // The measured J of experiment `index` (from 0), as the problem's observers saw it.
  double measured_J(int index) const;
  // Ends the run: the CompareRun with its curves, recommendation and rows. Call once.
  CompareRun Finish(std::string reason, std::string message, double wall_seconds);

 private:
  struct State;
  std::unique_ptr<State> state_;
};

// The JSON of a run (compare's shard files, outside run records): every field of CompareRun,
// +∞ written as null.
nlohmann::json RunToJson(const CompareRun& run, const CompareInstance& inst, bool with_rows = true);
// The run of `j`, checked against the study: the instance's budget and dimension, the start's
// bits, every count and curve (sizes, finite non-negative values, best-so-far non-increasing,
// rows, when present, consistent with the curves). Throws std::runtime_error naming the field and value.
CompareRun RunFromJson(const nlohmann::json& j, const CompareInstance& inst, std::size_t instance_index,
                       const RunStart& start);
// Re-simulates what a run's grade rests on — the noise-free J of its final recommendation and of
// its best point — and throws std::runtime_error when the record's bits differ (a forged or
// stale record). Two experiments.
void VerifyRunAgainstSimulation(const CompareRun& run, const CompareInstance& inst);

}  // namespace tunebench
