// One tuning run from a configuration, into its own folder: the unit of a sweep.
//
//   RUN_DIR/config.toml       the effective configuration (reads back to the same run)
//   RUN_DIR/experiments.csv   one row per experiment (tidy, long format)
//   RUN_DIR/iterations.csv    one row per tuner iteration
//   RUN_DIR/manifest.json     build, versions, seeds, host, times, exit status — written last
//
// Every file is written atomically, and the manifest last, so a run folder with a manifest of
// status "complete" is a finished run (what resume looks for).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "experiments/config/config.h"

namespace tunebench {

// The run id: 16 hex digits of a 64-bit FNV-1a hash of the effective configuration's values in
// canonical form (CanonicalValues: no documentation, no key order), so rewording a comment or
// reordering a file keeps ids, and changing any value changes them.
std::string RunId(const Config& config);

struct TuningRunResult {
  std::string run_id;
  std::string tuner;
  std::string reason, message;
  std::vector<std::string> gain_names;
  int experiments = 0;
  double best_J = 0;
  GainVector best_rho;
};

// Runs config.tuner.kind on the set-up of `config` (experiments/setup) from its ρ0 within
// tuner.budget and tuner.max_iterations, and writes the run folder. A tuner failure is a result (its reason is
// "failure"), not an exception; bad configuration throws ConfigError before anything is written.
// `axes` (key → value text) goes into the manifest, so merged results can be grouped by it.
TuningRunResult RunTuning(const Config& config, const std::string& run_dir,
                          const std::string& command = "tune",
                          const std::vector<std::pair<std::string, std::string>>& axes = {});

// True when run_dir holds a complete run (manifest with status "complete").
bool IsCompleteRun(const std::string& run_dir);

}  // namespace tunebench
