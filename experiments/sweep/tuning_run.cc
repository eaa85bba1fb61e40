#include "experiments/sweep/tuning_run.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "experiments/io/atomic_file.h"
#include "experiments/io/manifest.h"
#include "experiments/setup/setup.h"
#include "experiments/tuner_registry.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

std::string Join(const std::vector<std::string>& names, const std::string& prefix = "") {
  std::string out;
  for (const std::string& n : names) out += (out.empty() ? "" : ",") + prefix + n;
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
  std::uint64_t h = 0xcbf29ce484222325ULL;
  for (unsigned char c : text) {
    h ^= c;
    h *= 0x100000001b3ULL;
  }
  return fmt::format("{:016x}", h);
}

bool IsCompleteRun(const std::string& run_dir) {
  std::ifstream in(fs::path(run_dir) / "manifest.json");
  if (!in) return false;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    return j.value("status", "") == "complete";
  } catch (const std::exception&) {
    return false;
  }
}

TuningRunResult RunTuning(const Config& config, const std::string& run_dir, const std::string& command,
                          const std::vector<std::pair<std::string, std::string>>& axes) {
  const StudySetup setup = BuildSetup(config);
  TuningRunResult result;
  result.run_id = RunId(config);
  result.tuner = config.tuner.kind;
  result.gain_names = setup.gains.names;
  auto tuner = TunerRegistry::Global().CreateFor(config.tuner.kind, config, setup.gains.box);
  nlohmann::json manifest = NewManifest(command);
  manifest["started"] = UtcNow();  // this run's start (a sweep runs many in one process)
  manifest["run_id"] = result.run_id;
  manifest["axes"] = nlohmann::json::object();
  for (const auto& [k, v] : axes) manifest["axes"][k] = v;
  manifest["seeds"] = {{"noise.seed", config.noise.seed},
                       {"tuner.seed", config.tuner.seed},
                       {"scenario.uncertainty.seed", config.scenario.uncertainty.seed}};

  Problem problem = setup.MakeProblem(config.tuner.budget);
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

  const fs::path dir = run_dir;
  WriteFileAtomically(dir / "config.toml", ToToml(config));
  WriteFileAtomically(dir / "experiments.csv", log.str());
  WriteFileAtomically(dir / "iterations.csv",
                      IterationsCsv(result.run_id, tuner->name(), setup.gains.names, summary));
  manifest["tuner"] = tuner->name();
  manifest["controller"] = setup.controller->name();
  manifest["gain_names"] = setup.gains.names;
  manifest["lambda"] = setup.lambda.value;
  manifest["lambda_how"] = setup.lambda.how;
  manifest["result"] = ResultJson(result, summary, setup.gains.names);
  manifest["status"] = "complete";
  manifest["finished"] = UtcNow();
  WriteFileAtomically(dir / "manifest.json", manifest.dump(2) + "\n");
  return result;
}

}  // namespace tunebench
