// `tunebench simulate`: one closed-loop experiment from a configuration.
#include <chrono>
#include <filesystem>
#include <iostream>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "experiments/commands/commands.h"
#include "experiments/commands/flags.h"
#include "experiments/config/config.h"
#include "experiments/io/atomic_file.h"
#include "experiments/io/manifest.h"
#include "experiments/io/trace_csv.h"
#include "experiments/setup/setup.h"
#include "lib/sim/cost.h"
#include "lib/control/robust_controller.h"

namespace tunebench {
namespace {

struct SimulateFlags {
  std::string config_path;
  std::optional<double> kp, kd;
  std::vector<double> gains;
  std::string lambda;
  std::string controller;
  std::string out;
  bool json = false;
  bool print_config = false;
  bool print_gains = false;
};

// Lambda from --lambda: a number >= 0 or "calibrated".
LambdaSetting ParseLambdaFlag(const std::string& text) {
  if (text == "calibrated") return LambdaSetting{true, 0.0};
  std::size_t used = 0;
  double value = 0;
  try {
    value = std::stod(text, &used);
  } catch (const std::exception&) {
    used = 0;
  }
  if (used != text.size() || text.empty()) {
    throw ConfigError(fmt::format(
        "--lambda = \"{}\" is invalid: expected a number >= 0 or \"calibrated\"", text));
  }
  return LambdaSetting{false, value};
}

// The config with the flags applied; --kp/--kd only where they mean something.
Config ApplyFlags(const SimulateFlags& flags) {
  Config config = flags.config_path.empty() ? Config{} : LoadConfig(flags.config_path);
  if (!flags.controller.empty()) config.controller.kind = flags.controller;
  if ((flags.kp || flags.kd) && config.controller.kind != "robust") {
    throw ConfigError(fmt::format(
        "--kp/--kd set the robust controller's gains; controller '{}' has other gains: give them "
        "with --gains (see --print-gains)",
        config.controller.kind));
  }
  if (flags.kp) config.controller.options.Table<RobustController::Options>("robust").kp = *flags.kp;
  if (flags.kd) config.controller.options.Table<RobustController::Options>("robust").kd = *flags.kd;
  if (!flags.gains.empty()) config.controller.gains = flags.gains;
  if (!flags.lambda.empty()) config.cost.lambda = ParseLambdaFlag(flags.lambda);
  Validate(config);
  return config;
}

std::string GainTable(const Controller& controller) {
  std::string out = fmt::format("controller '{}' gains (name, unit, value, default box, start box):\n",
                                controller.name());
  for (const GainSpec& g : controller.gain_specs()) {
    out += fmt::format("  {:10s} {:5s} {:<10g} [{:g}, {:g}]  [{:g}, {:g}]  {}{}\n", g.name, g.unit,
                       g.value, g.lower, g.upper, g.start_lower, g.start_upper, g.description,
                       g.log_scale ? "" : " (linear scale)");
  }
  return out;
}

// The result as JSON (JSON has no +inf: J of a failed run is null).
nlohmann::json ResultSummary(const Trace& trace, const Controller& controller,
                             const GainVector& gains, const LambdaChoice& lambda, double wall_ms) {
  const CostParts parts = ComputeCostParts(trace);
  const double J = parts.Total(lambda.value);
  nlohmann::json summary;
  const bool ok = trace.status.ok();
  summary["J"] = ok ? nlohmann::json(J) : nlohmann::json(nullptr);  // JSON has no +inf
  summary["J_tracking"] = ok ? nlohmann::json(parts.tracking) : nlohmann::json(nullptr);
  summary["J_effort"] = ok ? nlohmann::json(parts.effort) : nlohmann::json(nullptr);
  summary["gains"] = nlohmann::json::object();
  const auto names = controller.gain_names();
  for (std::size_t i = 0; i < names.size(); ++i) {
    summary["gains"][names[i]] = gains[static_cast<Eigen::Index>(i)];
  }
  summary["lambda"] = lambda.value;
  summary["lambda_calibrated"] = lambda.calibrated;
  summary["controller"] = controller.name();
  summary["N"] = trace.num_samples;
  summary["T"] = trace.sample_time;
  summary["diverged"] = !ok;
  summary["outcome"] = ToString(trace.status.outcome);
  summary["end_time"] = trace.status.time;
  summary["message"] = trace.status.message;
  summary["wall_ms"] = wall_ms;

  return summary;
}

int RunSimulate(const SimulateFlags& flags) {
  const Config config = ApplyFlags(flags);
  std::filesystem::path meta = flags.out;
  meta.replace_extension(".manifest.json");
  if (!flags.out.empty()) {  // before any work: the trace and its manifest can be written
    CheckOutputFile(flags.out);
    CheckOutputFile(meta.string());
  }
  if (flags.print_config) {
    std::cout << ToToml(config);
    return kExitOk;
  }
  const StudySetup setup = BuildSetup(config);
  const Scenario& scenario = setup.scenario;
  const auto& controller = setup.controller;
  const LambdaChoice& lambda = setup.lambda;
  if (flags.print_gains) {
    std::cout << GainTable(*controller);
    return kExitOk;
  }

  ExperimentInput input;
  input.gains = setup.gains.all_gains;
  const auto start = std::chrono::steady_clock::now();
  const Trace trace = setup.experiment->Run(input);
  const double wall_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  const CostParts parts = ComputeCostParts(trace);
  const double J = parts.Total(lambda.value);

  const bool ok = trace.status.ok();
  nlohmann::json summary = ResultSummary(trace, *controller, input.gains, lambda, wall_ms);
  if (!flags.out.empty()) {
    const std::filesystem::path csv = flags.out;
    WriteFileAtomically(csv, [&](std::ostream& out) {
      WriteTraceCsv(trace, scenario.system->position_names(), out);
    });
    nlohmann::json manifest = NewManifest("simulate");
    manifest["config_toml"] = ToToml(config);
    manifest["lambda_how"] = lambda.how;
    manifest["result"] = summary;
    manifest["finished"] = UtcNow();
    WriteFileAtomically(meta, manifest.dump(2) + "\n");
    summary["out"] = csv.string();
    summary["manifest"] = meta.string();
  }

  if (flags.json) {
    std::cout << summary.dump() << std::endl;
  } else {
    std::cout << fmt::format("tunebench simulate: {} controller on '{}' ({} samples, T = {} s)\n",
                             controller->name(), scenario.name, trace.num_samples,
                             trace.sample_time);
    if (ok) {
      std::cout << fmt::format("  J = {:.6g}  (tracking {:.6g} + λ {:.6g} × effort {:.6g})\n", J,
                               parts.tracking, lambda.value, parts.effort);
    } else {
      std::cout << "  " << trace.status.message << "\n";
    }
    std::cout << fmt::format("  λ: {}\n  wall time {:.2f} ms\n", lambda.how, wall_ms);
    if (!flags.out.empty()) {
      std::cout << fmt::format("  trace written to {}\n", flags.out);
    }
  }
  return ok ? kExitOk : kExitRunFailed;
}

}  // namespace

void RegisterSimulateCommand(CLI::App& app, int* exit_code) {
  auto flags = std::make_shared<SimulateFlags>();
  CLI::App* cmd = app.add_subcommand(
      "simulate",
      "Run one closed-loop experiment (one period) and report J; optionally write the trace.");
  cmd->add_option("--config", flags->config_path,
                  "TOML config file; keys not given keep the built-in defaults (the paper's "
                  "scenario). See --print-config.")
      ->check(CLI::ExistingFile);
  cmd->add_option("--kp", flags->kp, "robust controller: kP > 0 (overrides controller.kp)");
  cmd->add_option("--kd", flags->kd, "robust controller: kD > 0 (overrides controller.kd)");
  cmd->add_option("--gains", flags->gains,
                  "every gain of the controller in its order, comma-separated (overrides "
                  "controller.gains; see --print-gains)")
      ->delimiter(',');
  cmd->add_option("--lambda", flags->lambda,
                  "effort weight λ >= 0 of J, or \"calibrated\" (overrides cost.lambda)");
  cmd->add_option("--controller", flags->controller,
                  "controller: robust | nominal | arc (overrides controller.kind)")
      ->check(ControllerName());
  cmd->add_option("--out", flags->out,
                  "write the per-sample trace to this CSV file, and a manifest (config, "
                  "versions, result) beside it as <name>.manifest.json");
  cmd->add_flag("--json", flags->json, "print one JSON object with the result on stdout");
  cmd->add_flag("--print-config", flags->print_config,
                "print the effective configuration as documented TOML and exit");
  cmd->add_flag("--print-gains", flags->print_gains,
                "print the controller's gains (names, units, values, default boxes) and exit");
  cmd->callback([flags, exit_code] { *exit_code = RunSimulate(*flags); });
}

}  // namespace tunebench
