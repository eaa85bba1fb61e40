#include "experiments/sweep/tuning_run.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "experiments/io/atomic_file.h"
#include "experiments/io/manifest.h"
#include "experiments/tuner_registry.h"
#include "lib/control/robust_controller.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

// Rows of experiments.csv, kept in memory and written once at the end.
class ExperimentLog final : public ExperimentObserver {
 public:
  ExperimentLog(std::string run_id, std::string tuner) : run_id_(std::move(run_id)), tuner_(std::move(tuner)) {
    rows_ << "run_id,tuner,experiment,kp,kd,injected,completed,J,J_tracking,J_effort,best_J\n";
  }
  void OnExperiment(const ExperimentRecord& r) override {
    rows_ << fmt::format("{},{},{},{},{},{},{},{},{},{},{}\n", run_id_, tuner_, r.index + 1, r.rho[0],
                         r.rho[1], r.injected ? 1 : 0, r.ok ? 1 : 0, r.J, r.parts.tracking,
                         r.parts.effort, r.best_J);
  }
  std::string str() const { return rows_.str(); }

 private:
  std::string run_id_, tuner_;
  std::ostringstream rows_;
};

}  // namespace

std::string RunId(const Config& config) {
  const std::string text = ToToml(config);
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
  Validate(config);
  TuningRunResult result;
  result.run_id = RunId(config);
  result.tuner = config.tuner.kind;
  auto tuner = TunerRegistry::Global().Create(config.tuner.kind, config);  // validates the name
  nlohmann::json manifest = NewManifest(command);
  manifest["run_id"] = result.run_id;
  manifest["axes"] = nlohmann::json::object();
  for (const auto& [k, v] : axes) manifest["axes"][k] = v;
  manifest["seeds"] = {{"noise.seed", config.noise.seed},
                       {"tuner.seed", config.tuner.seed},
                       {"scenario.uncertainty.seed", config.scenario.uncertainty.seed}};

  const LambdaChoice lambda = ResolveLambda(config);
  const Scenario scenario = BuildScenario(config);
  auto experiment = std::make_shared<const Experiment>(
      scenario, std::make_shared<RobustController>(scenario.system), BuildSimulationOptions(config));
  Problem problem(MakeSimulatedRunner(experiment), lambda.value, BuildGainBox(config), config.tuner.budget);
  problem.set_noisy(config.noise.sigma_y > 0 || config.noise.sigma_ydot > 0);
  ExperimentLog log(result.run_id, tuner->name());
  TuneOptions options;
  options.max_iterations = config.tuner.max_iterations;
  options.budget = config.tuner.budget;
  options.step_tolerance = config.tuner.step_tolerance;
  options.seed = config.tuner.seed;
  options.observers = {&log};
  TuneSummary summary;
  std::string status = "complete";
  try {
    summary = tuner->Tune(problem, BuildInitialGains(config), options);
  } catch (const std::exception& e) {  // invalid ρ0 or options: the run ends, the sweep goes on
    summary.reason = StopReason::kFailure;
    summary.message = e.what();
  }
  result.reason = ToString(summary.reason);
  result.experiments = problem.experiments_used();
  result.best_J = problem.best_J();
  result.best_rho = problem.best_rho();

  std::ostringstream iterations;
  // grad_*: the tuner's gradient estimate at the previous iterate (empty when it has none).
  iterations << "run_id,tuner,iteration,experiments,kp,kd,J,J_tracking,J_effort,grad_kp,grad_kd\n";
  for (const IterationInfo& it : summary.trace) {
    const std::string grad = it.gradient ? fmt::format("{},{}", (*it.gradient)[0], (*it.gradient)[1]) : ",";
    iterations << fmt::format("{},{},{},{},{},{},{},{},{},{}\n", result.run_id, tuner->name(), it.iteration,
                              it.experiments, it.rho[0], it.rho[1], it.J, it.parts.tracking,
                              it.parts.effort, grad);
  }
  const fs::path dir = run_dir;
  WriteFileAtomically(dir / "config.toml", ToToml(config));
  WriteFileAtomically(dir / "experiments.csv", log.str());
  WriteFileAtomically(dir / "iterations.csv", iterations.str());
  manifest["tuner"] = tuner->name();
  manifest["lambda"] = lambda.value;
  manifest["lambda_how"] = lambda.how;
  manifest["result"] = {{"reason", result.reason},
                        {"message", summary.message},
                        {"experiments", result.experiments},
                        {"best_J", std::isfinite(result.best_J) ? nlohmann::json(result.best_J) : nlohmann::json(nullptr)},
                        {"best_rho", {result.best_rho[0], result.best_rho[1]}},
                        {"iterations", summary.iterations}};
  manifest["status"] = status;
  manifest["finished"] = UtcNow();
  WriteFileAtomically(dir / "manifest.json", manifest.dump(2) + "\n");
  return result;
}

}  // namespace tunebench
