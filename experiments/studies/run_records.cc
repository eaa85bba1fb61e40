#include "experiments/studies/run_records.h"

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>
#include <tuple>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include "experiments/io/atomic_file.h"
#include "experiments/io/gzip.h"
#include "experiments/io/manifest.h"
#include "experiments/suite/reference.h"
#include "tuners/registry.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

// The record's header and run, checked against the study's instance `inst`.
struct Record {
  std::string tuner;
  std::size_t instance = 0;
  int repetition = 0;
  nlohmann::json run;
};

std::string Short(const nlohmann::json& x) {
  std::string s = x.dump();
  return s.size() > 80 ? s.substr(0, 77) + "..." : s;
}

// The study's instance a record names, or an error saying how to include it.
std::size_t FindInstance(const CompareResult& result, const std::string& problem, int instance) {
  for (std::size_t k = 0; k < result.instances.size(); ++k) {
    if (result.instances[k].problem == problem && result.instances[k].instance == instance) return k;
  }
  throw std::runtime_error(fmt::format("it is a run on {} instance {}, which this study does not hold (select it "
                                       "with --problems {} --instances {})",
                                       problem, instance, problem, instance));
}

bool HoldsInstance(const CompareResult& result, const nlohmann::json& problem, const nlohmann::json& instance) {
  for (const CompareInstance& inst : result.instances) {
    if (problem == inst.problem && instance == inst.instance) return true;
  }
  return false;
}

Record ParseRecord(const nlohmann::json& j, const CompareResult& result) {
  if (!j.is_object()) throw std::runtime_error("a record is not a JSON object");
  if (j.value("format", "") != "tunebench-run-record") throw std::runtime_error("'format' is not \"tunebench-run-record\"");
  if (j.at("format_version") != kRunRecordFormatVersion) {
    throw std::runtime_error(fmt::format("format_version = {}: this build reads version {}", Short(j.at("format_version")),
                                         kRunRecordFormatVersion));
  }
  Record r;
  if (!j.at("tuner").is_string()) throw std::runtime_error("'tuner' is not a string");
  r.tuner = j.at("tuner").get<std::string>();
  std::string error;
  if (!IsValidRunTunerName(r.tuner, &error)) throw std::runtime_error(error);
  if (!j.at("problem").is_string() || !j.at("instance").is_number_integer()) {
    throw std::runtime_error("'problem' or 'instance' is not a name and a number");
  }
  r.instance = FindInstance(result, j.at("problem").get<std::string>(), j.at("instance").get<int>());
  const CompareInstance& inst = result.instances[r.instance];
  if (!j.at("repetition").is_number_integer() || j.at("repetition").get<long long>() < 0 ||
      j.at("repetition").get<long long>() >= kMaxCompareRepetitions) {
    throw std::runtime_error(fmt::format("'repetition' = {}: expected an integer in [0, {})", Short(j.at("repetition")),
                                         kMaxCompareRepetitions));
  }
  r.repetition = j.at("repetition").get<int>();
  if (j.at("budget") != inst.budget()) {
    throw std::runtime_error(fmt::format("it was made with a budget of {} experiments; this study's is {} (use "
                                         "--budget or the suite's budget per gain)",
                                         Short(j.at("budget")), inst.budget()));
  }
  if (j.at("dimension") != inst.dimension) throw std::runtime_error("its dimension is not the instance's");
  if (!j.at("noise_sigma").is_number() || j.at("noise_sigma").get<double>() != inst.noise_sigma) {
    throw std::runtime_error(fmt::format("its noise σ = {} is not the instance's {}", Short(j.at("noise_sigma")),
                                         inst.noise_sigma));
  }
  const std::string key = InstanceKey(inst.setup->config);
  if (j.at("instance_key") != key) {
    throw std::runtime_error(fmt::format("its instance key {} is not this build's {} (the suite changed since it was "
                                         "made)",
                                         Short(j.at("instance_key")), key));
  }
  // reference_version is informational: grades come from this build's reference of the same
  // instance (the key), never from the record.
  r.run = j.at("run");
  if (!r.run.is_object() || r.run.value("tuner", "") != r.tuner || r.run.value("repetition", -1) != r.repetition) {
    throw std::runtime_error("its 'run' does not carry the header's tuner and repetition");
  }
  return r;
}

// The record files below a folder: `*.run.json` and `*.runs.jsonl`, regular files only (a
// symlink is not followed), sorted so that the order of reading is fixed.
std::vector<fs::path> RecordFiles(const fs::path& dir, const std::string& source) {
  std::error_code ec;
  const fs::file_status st = fs::symlink_status(dir, ec);
  if (ec || !fs::is_directory(st)) {
    throw ConfigError(fmt::format("{}: '{}' is not a folder", source, dir.string()));
  }
  std::vector<fs::path> files;
  fs::recursive_directory_iterator it(dir, fs::directory_options::none, ec), end;
  std::size_t looked = 0;
  for (; !ec && it != end; it.increment(ec)) {
    if (++looked > kMaxRecordFiles) {
      throw ConfigError(fmt::format("{}: '{}' holds more than {} files", source, dir.string(), kMaxRecordFiles));
    }
    if (it.depth() >= kMaxRecordDepth) it.disable_recursion_pending();
    const std::string name = it->path().filename().string();
    const bool record = name.size() > 9 && (name.ends_with(".run.json") || name.ends_with(".runs.jsonl") ||
                                            name.ends_with(".runs.jsonl.gz"));
    if (record && it->is_regular_file(ec) && !it->is_symlink(ec)) files.push_back(it->path());
  }
  if (ec) throw ConfigError(fmt::format("{}: cannot list '{}': {}", source, dir.string(), ec.message()));
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace

bool IsValidRunTunerName(const std::string& name, std::string* error) {
  const bool ok = !name.empty() && name.size() <= kMaxRunNameLength && std::isalnum(static_cast<unsigned char>(name[0])) &&
                  name.find_first_not_of("abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789._+-") ==
                      std::string::npos;
  if (!ok && error != nullptr) {
    *error = fmt::format("tuner name \"{}\" is invalid: expected 1–{} letters, digits or . _ + -, starting with a "
                         "letter or digit",
                         name.substr(0, 80), kMaxRunNameLength);
  }
  return ok;
}

std::uintmax_t MaxRunJsonBytes(int budget, int dimension) {
  // Per experiment: a row (gains at ≤ 26 characters each, two J, two flags) and two curve
  // entries; per run: the header, the start and the gains, a message of ≤ 2000 characters.
  const std::uintmax_t per_experiment = 30u * static_cast<std::uintmax_t>(dimension) + 160u;
  return 8192u + 30u * static_cast<std::uintmax_t>(dimension) * 4u +
         per_experiment * static_cast<std::uintmax_t>(std::max(budget, 0));
}

std::string RunRecordLine(const CompareRun& run, const CompareInstance& inst, bool with_rows) {
  nlohmann::json j = {{"format", "tunebench-run-record"},
                      {"format_version", kRunRecordFormatVersion},
                      {"tuner", run.tuner},
                      {"problem", inst.problem},
                      {"instance", inst.instance},
                      {"repetition", run.repetition},
                      {"budget", inst.budget()},
                      {"dimension", inst.dimension},
                      {"noise_sigma", inst.noise_sigma},
                      {"instance_key", InstanceKey(inst.setup->config)},
                      {"reference_version", ShippedReferenceVersion()},
                      {"tunebench", BuildInfo().value("tunebench_version", "")},
                      {"run", RunToJson(run, inst, with_rows)}};
  return j.dump() + "\n";
}

void WriteRunArchive(const CompareResult& result, const std::string& dir) {
  for (const std::string& tuner : result.tuners) {
    std::string text;
    for (const CompareRun& run : result.runs) {
      if (run.tuner != tuner || run.external) continue;
      CompareRun compact = run;
      compact.rows.clear();  // the curves and end points only: what grading reads
      text += RunRecordLine(compact, result.instances[run.instance], false);
    }
    if (!text.empty()) WriteFileBelow(dir, tuner + ".runs.jsonl.gz", Gzip(text));
  }
}

std::string RunArchiveFolder() { return (fs::path(TUNEBENCH_SOURCE_DIR) / "archive").string(); }

std::string RunRecordFileName(const CompareInstance& inst, int repetition) {
  return fmt::format("{}-i{}-r{}.run.json", inst.problem, inst.instance, repetition);
}

void VerifyRuns(const std::vector<const CompareRun*>& runs, const CompareResult& result, const std::string& what) {
  std::vector<std::string> errors(runs.size());
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<std::size_t>(std::max(1, result.threads)));
  tbb::parallel_for(std::size_t{0}, runs.size(), [&](std::size_t i) {
    try {
      VerifyRunAgainstSimulation(*runs[i], result.instances[runs[i]->instance]);
    } catch (const std::exception& e) {
      errors[i] = e.what();
    }
  });
  for (std::size_t i = 0; i < runs.size(); ++i) {
    if (errors[i].empty()) continue;
    const CompareInstance& inst = result.instances[runs[i]->instance];
    throw DamagedFileError(fmt::format("{}: the run of {} on {} instance {}, repetition {}: {}", what, runs[i]->tuner,
                                  inst.problem, inst.instance, runs[i]->repetition, errors[i]));
  }
}

void AddRecordedRuns(const std::vector<std::string>& dirs, const std::string& source, std::uint64_t compare_seed,
                     std::vector<std::vector<RunStart>> starts, CompareResult* result, bool other_instances_skipped) {
  const std::set<std::string> native(result->tuners.begin(), result->tuners.end());
  std::map<std::string, std::string> seen;  // "tuner|instance|repetition" → file
  std::vector<CompareRun> runs;
  std::vector<std::string> names;
  std::uintmax_t record_limit = 0;  // the largest record a run of this study can make
  for (const CompareInstance& inst : result->instances) {
    record_limit = std::max(record_limit, MaxRunJsonBytes(inst.budget(), inst.dimension));
  }
  for (const std::string& dir : dirs) {
    for (const fs::path& file : RecordFiles(dir, source)) {
      try {
        std::uintmax_t limit = record_limit;
        const std::string name = file.filename().string();
        const bool gz = name.ends_with(".gz");
        const bool lines = gz || name.ends_with(".runs.jsonl");
        if (lines) limit *= static_cast<std::uintmax_t>(result->instances.size()) * kMaxCompareRepetitions;
        const std::string text = gz ? Gunzip(ReadRegularFile(file, static_cast<std::size_t>(limit), "run archive"),
                                             static_cast<std::size_t>(limit))
                                    : ReadRegularFile(file, static_cast<std::size_t>(limit), "run record");
        std::vector<CompareRun> mine_runs;  // this file's, verified before they join the study
        std::istringstream in(text);
        std::string line;
        int number = 0;
        while (lines ? static_cast<bool>(std::getline(in, line)) : number == 0) {
          ++number;
          if (!lines) line = text;
          if (lines && line.empty()) continue;
          const std::string where = lines ? fmt::format("line {}: ", number) : "";
          try {
            const nlohmann::json j = nlohmann::json::parse(line);
            if (other_instances_skipped && j.is_object() && j.contains("problem") && j.contains("instance") &&
                !HoldsInstance(*result, j.at("problem"), j.at("instance"))) {
              continue;  // the archive's other instances
            }
            const Record r = ParseRecord(j, *result);
            if (native.count(r.tuner)) {
              throw std::runtime_error(fmt::format("its tuner '{}' is also run natively in this study", r.tuner));
            }
            const std::string id = fmt::format("{}|{}|{}", r.tuner, r.instance, r.repetition);
            if (!seen.emplace(id, file.string()).second) {
              throw std::runtime_error(fmt::format("{} on this instance, repetition {}, is also in '{}'", r.tuner,
                                                   r.repetition, seen[id]));
            }
            std::vector<RunStart>& mine = starts[r.instance];
            while (static_cast<int>(mine.size()) <= r.repetition) {
              mine.push_back(DrawRunStart(result->instances[r.instance], static_cast<int>(mine.size()), compare_seed));
            }
            CompareRun run = RunFromJson(r.run, result->instances[r.instance], r.instance,
                                         mine[static_cast<std::size_t>(r.repetition)]);
            run.external = true;
            if (std::find(names.begin(), names.end(), run.tuner) == names.end()) names.push_back(run.tuner);
            mine_runs.push_back(std::move(run));
          } catch (const std::exception& e) {
            throw std::runtime_error(where + e.what());
          }
        }
        std::vector<const CompareRun*> graded;
        for (const CompareRun& run : mine_runs) graded.push_back(&run);
        VerifyRuns(graded, *result, "its graded points");
        for (CompareRun& run : mine_runs) runs.push_back(std::move(run));
      } catch (const std::exception& e) {
        // A record that cannot be graded is a damaged (or foreign) file: exit 3, named.
        throw DamagedFileError(fmt::format("{}: cannot use '{}': {}", source, file.string(), e.what()));
      }
    }
  }
  if (runs.empty() && !other_instances_skipped) {
    throw ConfigError(fmt::format("{}: no run record (*.run.json, *.runs.jsonl) below {}", source, fmt::join(dirs, ", ")));
  }
  // A fixed order whatever the files' layout: instance, tuner, repetition.
  std::sort(runs.begin(), runs.end(), [](const CompareRun& a, const CompareRun& b) {
    return std::tie(a.instance, a.tuner, a.repetition) < std::tie(b.instance, b.tuner, b.repetition);
  });
  std::sort(names.begin(), names.end());
  for (const std::string& name : names) result->tuners.push_back(name);
  for (CompareRun& run : runs) result->runs.push_back(std::move(run));
}

}  // namespace tunebench
