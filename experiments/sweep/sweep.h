// Sweeps as configuration: a TOML study file names a base configuration and axes over any
// config key; every combination is one tuning run (sweep/tuning_run.h) with a stable id derived
// from its effective configuration.
//
//   name = "step_size"
//   base = "my_base.toml"        # optional, relative to the study file; default: built-in
//   repetitions = 3              # optional: noise.seed = tuner.seed = seed + r, r = 0 … R−1
//   seed = 0
//   [config]                     # optional overrides of the base, as in a config file
//   tuner.kind = "ift"
//   [[axes]]                     # cartesian product over [[axes]] entries
//   key = "tuner.ift.step_p"
//   values = [0, 1, 2]
//   [[axes]]                     # a zipped axis: keys that vary together
//   keys = ["tuner.initial_gains", "tuner.max_iterations"]
//   values = [[[40.0, 0.1], 8], [[20.0, 0.5], 50]]
#pragma once

#include <string>
#include <vector>

#include "experiments/config/config.h"

namespace tunebench {

struct SweepRun {
  int index = 0;                   // position in the expanded list (the shard key)
  std::string run_id;
  Config config;
  std::vector<std::pair<std::string, std::string>> axes;  // key → value as TOML text
};

struct Study {
  std::string name;
  std::string source;  // the study file
  std::vector<SweepRun> runs;
};

// Parses and expands a study file; every run's configuration is validated (ConfigError names
// the run, the key, the value and what was expected).
Study LoadStudy(const std::string& path);

// Shard K of N (0 ≤ K < N): the runs whose index ≡ K (mod N). The shards of one N partition
// the run list.
std::vector<const SweepRun*> ShardRuns(const Study& study, int shard, int num_shards);

struct SweepOptions {
  std::string out_dir;       // default: notebooks-data/results/sweeps/<name>
  int shard = 0, num_shards = 1;
  int threads = 0;           // 0: all cores
  bool progress = true;      // shown only on a terminal
};

struct SweepReport {
  int selected = 0, skipped = 0, ran = 0, failed = 0;
};

// Runs the shard's runs that are not complete yet (resume), in parallel. Results do not depend
// on the thread count.
SweepReport RunSweep(const Study& study, const SweepOptions& options);

// Combines the run folders under each of `dirs`/runs/ into `out_dir`/{runs,experiments,
// iterations}.csv (tidy, sorted by run id). Returns the number of runs merged.
int MergeRuns(const std::vector<std::string>& dirs, const std::string& out_dir);

// Reruns the run in run_dir from its config.toml into a temporary folder and compares the
// result files byte for byte. Returns true when identical; *report says what was compared.
bool RerunAndCompare(const std::string& run_dir, std::string* report);

}  // namespace tunebench
