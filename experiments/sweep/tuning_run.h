// One tuning run from a configuration, into its own folder: the unit of a sweep.
//
//   RUN_DIR/config.toml       the effective configuration (reads back to the same run)
//   RUN_DIR/experiments.csv   one row per experiment (tidy, long format)
//   RUN_DIR/iterations.csv    one row per tuner iteration
//   RUN_DIR/manifest.json     build, versions, seeds, host, times, exit status, and the size and
//                             FNV-1a checksum of each data file ("files") — written last
//
// Every file is written atomically, and the manifest last (an old manifest is removed first), so
// a run folder whose manifest has status "complete" and whose data files match the sizes and
// checksums it records is a finished run (what resume, merge and rerun look for).
#pragma once

#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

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
  std::vector<std::string> near_bounds;  // GainBox::NearBounds of best_rho: "kp at its upper bound 1000"
};

// Runs config.tuner.kind on the set-up of `config` (experiments/setup) from its ρ0 within
// tuner.budget and tuner.max_iterations, and writes the run folder. A tuner failure is a result (its reason is
// "failure"), not an exception; bad configuration throws ConfigError before anything is written.
// `axes` (key → value text) goes into the manifest, so merged results can be grouped by it.
// `batch_threads` is the tuner's batch workers (Problem::set_batch_threads; 0 = every core): 1 in
// a sweep, which runs whole runs in parallel; the run's results do not depend on it.
// `output_root`, when not empty, is the folder the user named, above run_dir (a sweep's --out):
// a symbolic link at any component below it (runs/, runs/<id>, a file) is refused with an
// OutputError naming it, so a planted link never takes a run's files outside the folder.
// The manifest is sealed (SealManifest): its result and identity fields are checksummed too.
TuningRunResult RunTuning(const Config& config, const std::string& run_dir,
                          const std::string& command = "tune",
                          const std::vector<std::pair<std::string, std::string>>& axes = {},
                          int batch_threads = 1, const std::string& output_root = "");

// The data files of a run folder whose checksums the manifest records.
inline const std::vector<std::string> kRunDataFiles = {"config.toml", "experiments.csv",
                                                       "iterations.csv"};

// What a run folder holds, as resume, merge and rerun see it.
struct RunInspection {
  enum class State { kComplete, kFailed, kDamaged };
  State state = State::kDamaged;
  // kDamaged: the file and what is wrong with it ("experiments.csv: 120 bytes, the manifest
  // records 4711 (truncated or changed)"); kFailed: the error the run recorded.
  std::string problem;
  nlohmann::json manifest;  // kComplete: validated (every field merge reads has its type)
};

// Checks run_dir: manifest.json is a regular file of valid JSON with status "complete" (or
// "failed", as a sweep records a run that could not start) and every field of the right type
// (run_id, tuner, gain_names, axes, result{reason, experiments, iterations, best_J, final_J,
// best_gains}, files), its "checksum" matches those fields (experiments/io/manifest.h: a forged
// result.best_J is a damaged run); the folder is not a symbolic link; and each data file is a regular file of the size and checksum recorded.
// A folder with no manifest (interrupted, or still running) is kDamaged. expected_run_id: the
// run id the folder must hold (its name in a sweep), or empty.
RunInspection InspectRun(const std::string& run_dir, const std::string& expected_run_id = "");

// True when InspectRun finds a complete, undamaged run.
bool IsCompleteRun(const std::string& run_dir);

}  // namespace tunebench
