// `tunebench compare`: tuners × repetitions on one experiment budget, reported the way the
// optimiser-benchmarking community does (COCO/BBOB, IOHprofiler): cost in experiments,
// fixed-budget and fixed-target views, ERT with bootstrap intervals, ECDFs.
//
// RunCompareStudy computes (a CompareResult); WriteCompareResults turns it into files.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "experiments/studies/landscape.h"

namespace tunebench {

struct CompareOptions {
  std::string out_dir = "notebooks-data/results/compare";
  bool noise = false;   // measurement noise at compare.noise_fraction of RMS(y)
  int threads = 0;      // 0: all cores; results do not depend on it
  bool figures = true;
};

// One tuner run: best-so-far J after every experiment (length = budget, padded with the last
// value when the tuner stopped early), and how it ended.
struct CompareRun {
  std::string tuner;
  int repetition = 0;
  GainVector rho0;
  double J0 = 0;                 // J(ρ0), ground truth (not charged to the tuner)
  std::vector<double> best_so_far;
  int experiments = 0;
  std::string reason, message;
  double wall_seconds = 0, experiment_seconds = 0;
  GainVector best_rho;
  double best_J = 0;
};

// Per tuner: the fixed-budget, fixed-target and ECDF views and the time split.
struct TunerStatistics {
  std::string tuner;
  struct AtBudget { int budget; double median, q25, q75; };
  struct AtTarget { double target, success_rate, ert, ert_lo95, ert_hi95; };
  std::vector<AtBudget> fixed_budget;
  std::vector<AtTarget> fixed_target;
  std::vector<double> ecdf;  // fraction of (run, target) pairs hit within e experiments, e = 1…B
  double wall_seconds = 0, experiment_seconds = 0;
};

struct CompareResult {
  std::vector<std::string> tuners;
  std::vector<std::string> skipped;  // registered tuners that cannot tune this gain space, why
  std::vector<std::string> gain_names;
  int repetitions = 0, budget = 0, threads = 0;
  LambdaChoice lambda;
  double noise_sigma = 0;              // 0: noise-free
  std::optional<Landscape> landscape;  // the 2-gain ground-truth grid
  double J_star = 0;                   // the lower of the grid's and the best run's
  std::string truth_how;               // how J* was found, one sentence
  std::vector<CompareRun> runs;        // tuner-major, then repetition
  std::vector<TunerStatistics> statistics;
  double wall_seconds = 0;
  double Gap(const CompareRun& run, double J) const { return (J - J_star) / (run.J0 - J_star); }
};

// COCO's expected running time for one target: (Σ experiments of all runs until success, or
// their whole budget when unsuccessful) / number of successes; +∞ without success.
double ExpectedRunningTime(const std::vector<int>& hit_at, int budget);

// Runs the study (ConfigError before anything runs when a tuner name or dimension is wrong).
CompareResult RunCompareStudy(const Config& config, const CompareOptions& options);
// curves.csv, runs.csv, fixed_budget.csv, fixed_target.csv, ecdf.csv, landscape.csv,
// config.toml, SUMMARY.md, figures, manifest.json (last).
void WriteCompareResults(const CompareResult& result, const Config& config,
                         const CompareOptions& options);
int RunCompare(const Config& config, const CompareOptions& options);

}  // namespace tunebench
