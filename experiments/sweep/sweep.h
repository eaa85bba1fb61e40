// Sweeps as configuration: a TOML study file names a base configuration and axes over any
// config key; every combination is one tuning run (sweep/tuning_run.h) with a stable id derived
// from its effective configuration.
//
//   name = "step_size"           # optional string (default: the file's stem); a folder name
//   base = "my_base.toml"        # optional, relative to the study file; default: built-in
//   repetitions = 3              # optional integer: noise.seed = tuner.seed = seed + r, r = 0 … R−1
//   seed = 0                     # optional integer in [0, 2^62]
//   [config]                     # optional overrides of the base, as in a config file
//   tuner.kind = "ift"
//   [[axes]]                     # cartesian product over [[axes]] entries (an array of tables)
//   key = "tuner.ift.step_p"
//   values = [0, 1, 2]
//   [[axes]]                     # a zipped axis: keys that vary together
//   keys = ["tuner.initial_gains", "tuner.max_iterations"]
//   values = [[[40.0, 0.1], 8], [[20.0, 0.5], 50]]
//
// Limits (checked before anything is expanded or run; ConfigError names the value and the limit):
// a study or base file is at most 1 MiB, and a study has at most kMaxStudyRuns runs
// (repetitions × the number of values of every axis), so `sweep --dry-run` of a 10^9-run study
// reports its size at once instead of building it.
//
// merge and rerun exit kExitDamagedRuns (experiments/commands/commands.h) when they find damaged
// or incomplete run folders.
#pragma once

#include <cstdint>
#include <cstdlib>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "experiments/config/config.h"

namespace tunebench {

inline constexpr std::uint64_t kMaxStudyRuns = 100000;
inline constexpr int kMaxShards = 1000000;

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
// the run, the key, the value and what was expected). Wrong types (`repetitions = "2"`,
// `name = 5`, `[axes]` as a table), unknown keys and studies of more than kMaxStudyRuns runs are
// ConfigErrors, the last before any run is built.
Study LoadStudy(const std::string& path);

// Shard K of N (0 ≤ K < N): the runs whose index ≡ K (mod N). The shards of one N partition
// the run list.
std::vector<const SweepRun*> ShardRuns(const Study& study, int shard, int num_shards);

struct Shard {
  int index = 0, count = 1;
};
// "K/N" with K and N decimal integers, 0 ≤ K < N ≤ kMaxShards, nothing else ("1/2x", "1.5/3",
// "" and " 1/2" are ConfigErrors naming the text).
Shard ParseShard(const std::string& text);
// Inside a Slurm job array (SLURM_ARRAY_TASK_ID and SLURM_ARRAY_TASK_COUNT set): shard
// (ID − MIN) / STEP of COUNT, from SLURM_ARRAY_TASK_MIN (default 0) and SLURM_ARRAY_TASK_STEP
// (default 1), so --array=0-3, --array=1-4 and --array=0-6:2 all give shards 0..3 of 4.
// std::nullopt outside an array job. Non-numeric values, only one of ID/COUNT set, or an array
// that is not a range (--array=1,3,8) are ConfigErrors naming the variables.
// `getenv` is injectable for tests.
std::optional<Shard> ShardFromSlurm(
    const std::function<const char*(const char*)>& getenv = [](const char* name) -> const char* {
      return std::getenv(name);
    });

struct SweepOptions {
  std::string out_dir;       // default: notebooks-data/results/sweeps/<name>
  int shard = 0, num_shards = 1;
  int threads = 0;           // 0: all cores
  bool progress = true;      // experiments/io/progress.h: a live line on a terminal, lines in logs
  bool wait = false;         // another sweep of the same shard holds the folder: wait, not fail
};

struct SweepReport {
  int selected = 0, skipped = 0, ran = 0, failed = 0;
  int redone = 0;  // of `ran`: runs whose folder was damaged (a file truncated, changed, missing)
};

// Runs the shard's runs that are not complete yet (resume: a run is complete when its manifest
// says so and every data file matches the size and checksum it records; damaged runs are run
// again), in parallel. Results do not depend on the thread count.
// Locks (flock, in `out_dir`/.locks/): the shard K/N, so a second sweep of the same shard into
// the same folder fails at once with OutputError naming the holder (or waits, options.wait), and
// each run while it runs, so overlapping shards never compute one run twice at the same time.
// Throws OutputError before any run when `out_dir` cannot be written.
SweepReport RunSweep(const Study& study, const SweepOptions& options);

// Damaged or incomplete run folders found by merge or rerun: what() lists each (run, file,
// problem). The commands exit kExitDamagedRuns.
class DamagedRunsError : public std::runtime_error {
 public:
  DamagedRunsError(const std::string& message, std::vector<std::string> problems)
      : std::runtime_error(message), problems_(std::move(problems)) {}
  const std::vector<std::string>& problems() const { return problems_; }

 private:
  std::vector<std::string> problems_;
};

struct MergeOptions {
  bool skip_damaged = false;  // merge the good runs anyway (damaged ones are still reported)
};
struct MergeReport {
  int merged = 0;
  std::vector<std::string> failed;   // "run <id>: <error>" of runs recorded as failed (not merged)
  std::vector<std::string> damaged;  // "run <id> (<folder>): <file>: <problem>"
};

// Combines the run folders under each of `dirs`/runs/ into `out_dir`/{runs,experiments,
// iterations}.csv (tidy, sorted by run id). Every run folder is checked first (manifest fields
// and types, each data file against its recorded size and checksum, CSV headers); when any is
// damaged, DamagedRunsError lists them all and nothing is written (unless skip_damaged). Runs
// recorded as failed are not merged and are listed in the report. ConfigError when a DIR has no
// runs/ folder or nothing complete is found.
MergeReport MergeRunFolders(const std::vector<std::string>& dirs, const std::string& out_dir,
                            const MergeOptions& options = {});
// The same; returns the number of runs merged.
int MergeRuns(const std::vector<std::string>& dirs, const std::string& out_dir);

// Reruns the run in run_dir from its config.toml into a temporary folder and compares the
// result files byte for byte. Returns true when identical; *report says what was compared.
// Throws DamagedRunsError when the stored run is damaged (its files do not match its manifest's
// checksums), since comparing against it would mean nothing.
bool RerunAndCompare(const std::string& run_dir, std::string* report);

}  // namespace tunebench
