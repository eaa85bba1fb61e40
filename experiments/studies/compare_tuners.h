// `tunebench compare`: tuners × problem instances × repetitions on one experiment budget, graded
// the way COCO/BBOB and IOHprofiler grade optimisers (experiments/studies/coco.h).
//
// What a run is graded on is what a user would get: the noise-free J of the points the tuner
// evaluated (computed beside every noisy experiment, not charged to the tuner and not visible to
// it) and of its recommendation (the point it would hand over: the best it measured). J* per
// instance is the cached ground truth (experiments/suite/truth.h), lowered to the best noise-free
// J of any run if that is lower. Beside speed, every run reports what a real plant would suffer
// while being tuned: diverged experiments, the worst constraint error and the peak torque over
// every experiment it ran.
//
// Two modes: a suite (--suite NAME, or --problems with --instances) of named problems; or, with
// neither, the single problem of the configuration (its scenario, controller and gains),
// instance 1, optionally with --noise.
//
// RunCompareStudy computes (a CompareResult); WriteCompareResults turns it into files.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "experiments/studies/coco.h"
#include "experiments/suite/truth.h"

namespace tunebench {

struct CompareOptions {
  std::string out_dir = "notebooks-data/results/compare";
  std::string truth_dir = "notebooks-data/results/truth";  // the ground-truth cache
  bool refresh_truth = false;
  bool noise = false;   // single-config mode: noise of compare.noise_fraction × RMS(y) at ρ0
  std::string suite;    // a named suite, or
  std::vector<std::string> problems;  // named problems, with
  std::vector<int> instances;         // their instances ([] = 1)
  int threads = 0;      // 0: all cores; results do not depend on it
  bool figures = true;
  // A cluster: shard K of N runs the runs with index ≡ K (mod N) and writes them raw
  // (shard_runs.json); --merge with the shards' folders grades them all, bit for bit as one run.
  int shard = 0, num_shards = 1;
  std::vector<std::string> merge_dirs;
};

// One (problem, instance) of the study, with its set-up and ground truth.
struct CompareInstance {
  std::string problem, base;
  int instance = 1;
  int dimension = 0;
  double noise_sigma = 0;
  std::shared_ptr<const StudySetup> setup;
  GroundTruth truth;
  double J_star = 0;  // min(truth, best noise-free J of any run)
};

// One tuner run on one instance.
struct CompareRun {
  std::size_t instance = 0;  // index into CompareResult::instances
  std::string tuner;
  int repetition = 0;
  GainVector rho0;
  double J0 = 0;                        // noise-free J(ρ0), not charged to the tuner
  std::vector<double> best_clean;       // best noise-free J of evaluated points, per experiment
  std::vector<double> recommended_clean;  // noise-free J of the recommendation, per experiment
  GainVector recommended;               // the final recommendation (best measured point)
  int experiments = 0;
  std::string reason, message;
  double wall_seconds = 0, experiment_seconds = 0;
  int diverged = 0;                     // experiments that did not complete
  double peak_error = 0, peak_torque = 0;  // over every experiment, noise-free
};

struct TunerStatistics {
  std::string problem, tuner;
  struct AtBudget { int budget; double median, q25, q75, rec_median; };
  struct AtTarget { double target, success_rate, ert, ert_lo95, ert_hi95; };
  std::vector<AtBudget> fixed_budget;
  std::vector<AtTarget> fixed_target;
  std::vector<double> ecdf;  // COCO's runtime ECDF over the 41 targets
  double wall_seconds = 0, experiment_seconds = 0;
  double mean_diverged = 0, worst_peak_error = 0, worst_peak_torque = 0;
};

struct RankEntry {
  std::string tuner;
  double area = 0;  // area under the ECDF pooled over every problem (log experiments)
  double rank = 0, rank_lo = 0, rank_hi = 0;  // bootstrap 95 % over problem instances
};

struct CompareResult {
  std::vector<std::string> tuners;
  std::vector<std::string> skipped;   // "tuner on problem: why"
  std::vector<CompareInstance> instances;
  std::vector<std::string> problems;  // distinct, in order
  int repetitions = 0, budget = 0, threads = 0;
  std::vector<double> targets;        // COCO’s fifths of a decade, 41
  std::vector<CompareRun> runs;
  std::vector<std::size_t> shard_jobs;                        // the runs this process ran
  std::vector<TunerStatistics> statistics;                    // per (problem, tuner)
  std::vector<std::pair<std::string, TunerStatistics>> pooled;  // per ("dim N" | "all", tuner)
  std::vector<RankEntry> ranking;
  std::vector<std::string> notes;
  double wall_seconds = 0;
  double Gap(const CompareRun& run, double J) const;
};

// compare.budgets below compare.budget, then the budget itself: the fixed-budget view's columns.
std::vector<int> Budgets(const Config& config);

// Runs the study; ConfigError before anything runs for bad names, dimensions, empty suites.
CompareResult RunCompareStudy(const Config& config, const CompareOptions& options);
void WriteCompareResults(const CompareResult& result, const Config& config,
                         const CompareOptions& options);
int RunCompare(const Config& config, const CompareOptions& options);

}  // namespace tunebench
