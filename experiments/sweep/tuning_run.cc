#include "experiments/sweep/tuning_run.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "experiments/io/atomic_file.h"
#include "experiments/io/csv.h"
#include "experiments/io/manifest.h"
#include "experiments/setup/setup.h"
#include "experiments/setup/setup.h"
#include "tuners/registry.h"
#include "lib/core/random.h"
#include "lib/model/uncertainty.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

std::string Join(const std::vector<std::string>& names, const std::string& prefix = "") {
  std::string out;
  for (const std::string& n : names) {
    if (!out.empty()) out.push_back(',');
    std::string cell = prefix;
    cell.append(n);
    out.append(CsvField(cell));
  }
  return out;
}

std::string Values(const GainVector& v) {
  std::vector<double> items(v.data(), v.data() + v.size());
  return fmt::format("{}", fmt::join(items, ","));
}

// Rows of experiments.csv, kept in memory and written once at the end.
class ExperimentLog final : public ExperimentObserver {
 public:
  ExperimentLog(std::string run_id, std::string tuner, const std::vector<std::string>& names)
      : run_id_(std::move(run_id)), tuner_(std::move(tuner)) {
    rows_ << "run_id,tuner,experiment," << Join(names)
          << ",injected,completed,J,J_tracking,J_effort,best_J\n";
  }
  void OnExperiment(const ExperimentRecord& r) override {
    rows_ << fmt::format("{},{},{},{},{},{},{},{},{},{}\n", run_id_, tuner_, r.index + 1,
                         Values(r.rho), r.injected ? 1 : 0, r.ok ? 1 : 0, r.J, r.parts.tracking,
                         r.parts.effort, r.best_J);
  }
  std::string str() const { return rows_.str(); }

 private:
  std::string run_id_, tuner_;
  std::ostringstream rows_;
};

// iterations.csv; grad_*: the tuner's gradient estimate at the previous iterate (empty when it
// has none).
std::string IterationsCsv(const std::string& run_id, const std::string& tuner,
                          const std::vector<std::string>& names, const TuneSummary& summary) {
  std::ostringstream out;
  out << "run_id,tuner,iteration,experiments," << Join(names) << ",J,J_tracking,J_effort,"
      << Join(names, "grad_") << "\n";
  for (const IterationInfo& it : summary.trace) {
    const std::string grad = it.gradient ? Values(*it.gradient)
                                         : std::string(names.size() - 1, ',');
    out << fmt::format("{},{},{},{},{},{},{},{},{}\n", run_id, tuner, it.iteration,
                       it.experiments, Values(it.rho), it.J, it.parts.tracking, it.parts.effort,
                       grad);
  }
  return out.str();
}

nlohmann::json ResultJson(const TuningRunResult& result, const TuneSummary& summary,
                          const std::vector<std::string>& names) {
  nlohmann::json best = nlohmann::json::object();
  for (std::size_t i = 0; i < names.size(); ++i) {
    best[names[i]] = result.best_rho.size() > static_cast<Eigen::Index>(i)
                         ? nlohmann::json(result.best_rho[static_cast<Eigen::Index>(i)])
                         : nlohmann::json(nullptr);
  }
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); };
  return {{"reason", result.reason},
          {"message", summary.message},
          {"experiments", result.experiments},
          {"iterations", summary.iterations},
          {"best_J", number(result.best_J)},
          {"best_gains", best},
          {"final_J", number(summary.trace.empty() ? NAN : summary.trace.back().J)}};
}

}  // namespace

std::string RunId(const Config& config) {
  const std::string text = CanonicalValues(config);
  return fmt::format("{:016x}", Fnv1a64(text));
}

namespace {

constexpr std::size_t kMaxManifestBytes = std::size_t{4} << 20;

bool IsStringArray(const nlohmann::json& v) {
  if (!v.is_array()) return false;
  for (const auto& item : v) {
    if (!item.is_string()) return false;
  }
  return true;
}
bool IsNumberOrNull(const nlohmann::json& v) { return v.is_null() || v.is_number(); }
bool IsCount(const nlohmann::json& v) {
  return v.is_number_unsigned() || (v.is_number_integer() && v.get<std::int64_t>() >= 0);
}

// The first problem of a complete run's manifest, or "".
std::string ManifestProblem(const nlohmann::json& m) {
  auto need = [&](const char* key, bool ok, const char* expected) -> std::string {
    if (!m.contains(key)) return fmt::format("manifest.json: field '{}' is missing", key);
    if (!ok) return fmt::format("manifest.json: field '{}' = {} is not {}", key, m[key].dump().substr(0, 60), expected);
    return "";
  };
  for (const std::string& p :
       {need("run_id", m.contains("run_id") && m["run_id"].is_string(), "a string"),
        need("tuner", m.contains("tuner") && m["tuner"].is_string(), "a string"),
        need("gain_names", m.contains("gain_names") && IsStringArray(m["gain_names"]), "an array of strings"),
        need("axes", m.contains("axes") && m["axes"].is_object(), "an object"),
        need("result", m.contains("result") && m["result"].is_object(), "an object"),
        need("files", m.contains("files") && m["files"].is_object(), "an object")}) {
    if (!p.empty()) return p;
  }
  for (const auto& [k, v] : m["axes"].items()) {
    if (!v.is_string()) return fmt::format("manifest.json: axes.{} = {} is not a string", k, v.dump().substr(0, 60));
  }
  const nlohmann::json& r = m["result"];
  auto field = [&](const char* key, bool ok, const char* expected) -> std::string {
    if (!r.contains(key)) return fmt::format("manifest.json: field 'result.{}' is missing", key);
    if (!ok) return fmt::format("manifest.json: field 'result.{}' = {} is not {}", key, r[key].dump().substr(0, 60), expected);
    return "";
  };
  for (const std::string& p :
       {field("reason", r.contains("reason") && r["reason"].is_string(), "a string"),
        field("experiments", r.contains("experiments") && IsCount(r["experiments"]), "an integer >= 0"),
        field("iterations", r.contains("iterations") && r["iterations"].is_number_integer(), "an integer"),
        field("best_J", r.contains("best_J") && IsNumberOrNull(r["best_J"]), "a number or null"),
        field("final_J", r.contains("final_J") && IsNumberOrNull(r["final_J"]), "a number or null"),
        field("best_gains", r.contains("best_gains") && r["best_gains"].is_object(), "an object")}) {
    if (!p.empty()) return p;
  }
  for (const auto& name : m["gain_names"]) {
    const std::string g = name.get<std::string>();
    const nlohmann::json& best = r["best_gains"];
    if (!best.contains(g)) return fmt::format("manifest.json: result.best_gains has no gain '{}'", g);
    if (!IsNumberOrNull(best[g])) {
      return fmt::format("manifest.json: result.best_gains.{} = {} is not a number or null", g, best[g].dump().substr(0, 60));
    }
  }
  if (r.contains("message") && !r["message"].is_string()) return "manifest.json: field 'result.message' is not a string";
  for (const std::string& file : kRunDataFiles) {
    const nlohmann::json& f = m["files"];
    if (!f.contains(file) || !f[file].is_object() || !f[file].contains("bytes") ||
        !IsCount(f[file]["bytes"]) || !f[file].contains("fnv1a64") ||
        !f[file]["fnv1a64"].is_string() || f[file]["fnv1a64"].get<std::string>().size() != 16) {
      return fmt::format("manifest.json: files.{} is missing or not {{\"bytes\": n, \"fnv1a64\": "
                         "\"16 hex digits\"}} (written by an older tunebench? sweep again to redo it)", file);
    }
  }
  return "";
}

nlohmann::json FileEntry(const std::string& content) {
  return {{"bytes", content.size()}, {"fnv1a64", Fnv1a64Hex(content)}};
}

}  // namespace

RunInspection InspectRun(const std::string& run_dir, const std::string& expected_run_id) {
  RunInspection out;
  const fs::path dir = run_dir;
  auto damaged = [&](std::string problem) {
    out.state = RunInspection::State::kDamaged;
    out.problem = std::move(problem);
    return out;
  };
  {
    std::error_code ec;
    if (fs::is_symlink(fs::symlink_status(dir, ec))) {
      return damaged(fmt::format("the run folder '{}' is a symbolic link, not a folder (planted? "
                                 "remove it)", run_dir));
    }
    if (!fs::exists(fs::symlink_status(dir / "manifest.json", ec))) {
      return damaged("manifest.json: missing (the run was interrupted, or is running)");
    }
  }
  std::string text;
  try {
    text = ReadRegularFile(dir / "manifest.json", kMaxManifestBytes, "run manifest");
  } catch (const DamagedFileError& e) {
    return damaged(std::string("manifest.json: ") + e.what());
  }
  nlohmann::json m = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (m.is_discarded()) return damaged("manifest.json: not valid JSON (truncated or damaged)");
  if (!m.is_object()) return damaged("manifest.json: not a JSON object");
  if (!m.contains("status") || !m["status"].is_string()) {
    return damaged("manifest.json: field 'status' is missing or not a string");
  }
  const std::string status = m["status"].get<std::string>();
  if (m.contains("run_id") && m["run_id"].is_string() && !expected_run_id.empty() &&
      m["run_id"].get<std::string>() != expected_run_id) {
    return damaged(fmt::format("manifest.json: run_id '{}' is not the folder's run id '{}'",
                               m["run_id"].get<std::string>(), expected_run_id));
  }
  if (status == "failed" && (m.contains("checksum") || m.contains("files"))) {
    return damaged("manifest.json: status 'failed' but it records the checksums of a complete run "
                   "(changed after it was written)");
  }
  if (status == "failed") {
    out.state = RunInspection::State::kFailed;
    out.problem = m.contains("error") && m["error"].is_string() ? m["error"].get<std::string>()
                                                                 : std::string("(no error recorded)");
    out.manifest = std::move(m);
    return out;
  }
  if (status != "complete") {
    return damaged(fmt::format("manifest.json: status '{}' is neither \"complete\" nor \"failed\"", status));
  }
  if (const std::string p = ManifestProblem(m); !p.empty()) return damaged(p);
  if (const std::string p = ManifestSealProblem(m); !p.empty()) return damaged("manifest.json: " + p);
  for (const std::string& file : kRunDataFiles) {
    std::string hex, why;
    std::uintmax_t bytes = 0;
    if (!Fnv1a64HexOfFile(dir / file, &hex, &bytes, &why)) return damaged(file + ": " + why);
    const auto& want = m["files"][file];
    if (bytes != want["bytes"].get<std::uintmax_t>()) {
      return damaged(fmt::format("{}: {} bytes, the manifest records {} (truncated or changed)",
                                 file, bytes, want["bytes"].get<std::uintmax_t>()));
    }
    if (hex != want["fnv1a64"].get<std::string>()) {
      return damaged(fmt::format("{}: checksum {} differs from the manifest's {} (changed or damaged)",
                                 file, hex, want["fnv1a64"].get<std::string>()));
    }
  }
  out.state = RunInspection::State::kComplete;
  out.manifest = std::move(m);
  return out;
}

bool IsCompleteRun(const std::string& run_dir) {
  return InspectRun(run_dir).state == RunInspection::State::kComplete;
}

TuningRunResult RunTuning(const Config& config, const std::string& run_dir, const std::string& command,
                          const std::vector<std::pair<std::string, std::string>>& axes,
                          int batch_threads, const std::string& output_root) {
  // Files go to root / below: every component below the root is checked not to be a link.
  const fs::path root = output_root.empty() ? fs::path(run_dir) : fs::path(output_root);
  const fs::path below = output_root.empty() ? fs::path() : fs::path(run_dir).lexically_relative(root);
  if (!output_root.empty() && (below.empty() || *below.begin() == "..")) {
    throw std::invalid_argument(fmt::format("RunTuning: '{}' is not below '{}'", run_dir, output_root));
  }
  if (!output_root.empty()) CheckNoLinksBelow(root, below);
  auto write = [&](const std::string& name, const std::string& text) {
    WriteFileBelow(root, below / name, text);
  };
  const StudySetup setup = BuildSetup(config);
  TuningRunResult result;
  result.run_id = RunId(config);
  result.tuner = config.tuner.kind;
  result.gain_names = setup.gains.names;
  auto tuner = MakeTunerFor(config.tuner.kind, config, setup.gains.box);
  nlohmann::json manifest = NewManifest(command);
  manifest["started"] = UtcNow();  // this run's start (a sweep runs many in one process)
  manifest["run_id"] = result.run_id;
  manifest["axes"] = nlohmann::json::object();
  for (const auto& [k, v] : axes) manifest["axes"][k] = v;
  manifest["seeds"] = {{"noise.seed", config.noise.seed},
                       {"tuner.seed", config.tuner.seed},
                       {"scenario.uncertainty.seed", config.scenario.uncertainty.options.Table<RandomOffsetOptions>("random").seed}};

  Problem problem = setup.MakeProblem(config.tuner.budget);
  problem.set_batch_threads(batch_threads);
  ExperimentLog log(result.run_id, tuner->name(), setup.gains.names);
  TuneOptions options;
  options.max_iterations = config.tuner.max_iterations;
  options.budget = config.tuner.budget;
  options.step_tolerance = config.tuner.step_tolerance;
  options.seed = config.tuner.seed;
  options.observers = {&log};
  TuneSummary summary;
  try {
    summary = tuner->Tune(problem, setup.gains.initial, options);
  } catch (const std::exception& e) {  // invalid ρ0 or options: the run ends, the sweep goes on
    summary.reason = StopReason::kFailure;
    summary.message = e.what();
  }
  result.reason = ToString(summary.reason);
  result.message = summary.message;
  result.experiments = problem.experiments_used();
  result.best_J = problem.best_J();
  result.best_rho = problem.best_rho();
  result.near_bounds = setup.gains.box.NearBounds(result.best_rho);

  const fs::path dir = run_dir;
  // A stale manifest must not vouch for the new files while they are being replaced.
  {
    std::error_code ec;
    if (fs::is_regular_file(fs::symlink_status(dir / "manifest.json", ec))) fs::remove(dir / "manifest.json", ec);
  }
  const std::string config_text = ToToml(config);
  const std::string experiments_text = log.str();
  const std::string iterations_text =
      IterationsCsv(result.run_id, tuner->name(), setup.gains.names, summary);
  write("config.toml", config_text);
  write("experiments.csv", experiments_text);
  write("iterations.csv", iterations_text);
  manifest["files"] = {{"config.toml", FileEntry(config_text)},
                       {"experiments.csv", FileEntry(experiments_text)},
                       {"iterations.csv", FileEntry(iterations_text)}};
  manifest["tuner"] = tuner->name();
  manifest["controller"] = setup.controller->name();
  manifest["gain_names"] = setup.gains.names;
  manifest["lambda"] = setup.lambda.value;
  manifest["lambda_how"] = setup.lambda.how;
  manifest["result"] = ResultJson(result, summary, setup.gains.names);
  manifest["status"] = "complete";
  manifest["finished"] = UtcNow();
  SealManifest(&manifest);
  write("manifest.json", manifest.dump(2) + "\n");
  return result;
}

}  // namespace tunebench
