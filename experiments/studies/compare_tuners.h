// `tunebench compare`: tuners × repetitions on one experiment budget, reported the way the
// optimiser-benchmarking community does (COCO/BBOB, IOHprofiler): cost in experiments,
// fixed-budget and fixed-target views, ERT with bootstrap intervals, ECDFs.
#pragma once

#include <string>
#include <vector>

#include "experiments/config/config.h"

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

// COCO's expected running time for one target: (Σ experiments of all runs until success, or
// their whole budget when unsuccessful) / number of successes; +∞ without success.
double ExpectedRunningTime(const std::vector<int>& hit_at, int budget);

int RunCompare(const Config& config, const CompareOptions& options);

}  // namespace tunebench
