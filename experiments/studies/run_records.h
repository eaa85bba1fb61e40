// Run records: one tuner run on one suite instance as a file, so that runs made elsewhere — an
// outside tuner through the Python module or `tunebench evaluate`, or the shipped archive of the
// native tuners' runs — are graded by `compare` exactly like the runs it makes itself.
//
// A record is `<problem>-i<instance>-r<repetition>.run.json` in a folder (any depth below the
// folder given, at most kMaxRecordDepth), holding
//   {"format": "tunebench-run-record", "format_version": 1, "tuner", "problem", "instance",
//    "repetition", "budget", "dimension", "noise_sigma", "instance_key", "reference_version",
//    "tunebench", "created", "run": {...RunToJson...}}
// or an archive file `*.runs.jsonl` (or `.runs.jsonl.gz`) with one such record per line. Reading refuses, naming the
// file: another suite instance (its key), budget, noise level or reference version; a start
// that is not this study's; values that do not fit (RunFromJson); and graded points that do not
// re-simulate to the recorded bits.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "experiments/studies/compare_tuners.h"
#include "experiments/studies/graded_run.h"

namespace tunebench {

inline constexpr int kRunRecordFormatVersion = 1;
inline constexpr int kMaxRecordDepth = 4;              // folders below an --external folder
inline constexpr std::size_t kMaxRecordFiles = 200000;  // files looked at below them
inline constexpr std::size_t kMaxRunNameLength = 64;

// A tuner name a record may carry: 1–64 of [A-Za-z0-9._+-], starting with a letter or digit.
bool IsValidRunTunerName(const std::string& name, std::string* error);

// The largest JSON a run of `budget` experiments on `dimension` gains can take (the size limit
// checked before a record or shard is parsed).
std::uintmax_t MaxRunJsonBytes(int budget, int dimension);

// The record of a run (its header from the instance) as one JSON line; without its rows, the
// compact form of the archive. Deterministic: equal runs give equal bytes.
std::string RunRecordLine(const CompareRun& run, const CompareInstance& inst, bool with_rows = true);
// `dir/<tuner>.runs.jsonl.gz` for every native tuner of the study: its runs' records without
// rows (an archive that `compare --external DIR` grades again without rerunning the tuners).
void WriteRunArchive(const CompareResult& result, const std::string& dir);
// The shipped archive: `archive/` of the source tree this binary was built from (data, never
// code; not the working folder).
std::string RunArchiveFolder();
// The file name of a run's record.
std::string RunRecordFileName(const CompareInstance& inst, int repetition);

// Re-simulates the graded points of every run marked (VerifyRunAgainstSimulation), on the
// study's threads; DamagedFileError naming `what`, the run and the difference.
void VerifyRuns(const std::vector<const CompareRun*>& runs, const CompareResult& result, const std::string& what);

// Adds the runs of every record below `dirs` to the study (their tuners after the native ones),
// each verified; `starts` holds the study's starts per instance (repetitions beyond them are
// drawn). `source` names the flag in messages ("compare --external", "the archive"). A record
// that cannot be graded throws DamagedFileError naming the file (exit 3); no record at all,
// ConfigError.
// With `other_instances_skipped` (an archive, which holds a whole suite), records of instances
// the study does not hold are passed over instead of refused.
void AddRecordedRuns(const std::vector<std::string>& dirs, const std::string& source,
                     std::uint64_t compare_seed, std::vector<std::vector<RunStart>> starts,
                     CompareResult* result, bool other_instances_skipped = false);

}  // namespace tunebench
