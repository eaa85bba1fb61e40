// `tunebench compare-controllers`: the paper's Figs. 7–9 for any gains and scenario.
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "experiments/commands/commands.h"
#include "experiments/io/atomic_file.h"
#include "experiments/io/figures.h"
#include "experiments/io/manifest.h"
#include "experiments/studies/compare_controllers.h"
#include "experiments/tuner_registry.h"
#include "lib/control/robust_controller.h"

namespace tunebench {
namespace {

struct CompareFlags {
  std::string config_path;
  std::optional<double> kp, kd;
  std::string out = "notebooks-data/results/compare-controllers";
  bool figures = true;
};

int RunCompare(const CompareFlags& flags) {
  const Config config = flags.config_path.empty() ? Config{} : LoadConfig(flags.config_path);
  const GainVector rho0 = BuildInitialGains(config);
  GainVector tuned;
  tuned.resize(2);
  std::string tuned_how;
  if (flags.kp.has_value() != flags.kd.has_value()) {
    throw ConfigError("--kp and --kd go together: give both, or neither to tune by IFT");
  }
  if (flags.kp) {
    tuned << *flags.kp, *flags.kd;
    tuned_how = "given by --kp/--kd";
  } else {
    // ρ8 of the IFT run (tuner.* of the config, 8 iterations).
    const LambdaChoice lambda = ResolveLambda(config);
    const Scenario scenario = BuildScenario(config);
    auto e = std::make_shared<const Experiment>(
        scenario, std::make_shared<RobustController>(scenario.system), BuildSimulationOptions(config));
    const GainBox box = BuildGainBox(config);
    Problem problem(MakeSimulatedRunner(e), lambda.value, box, config.tuner.budget);
    TuneOptions options;
    options.max_iterations = 8;
    const TuneSummary s = TunerRegistry::Global().Create("ift", config)->Tune(problem, rho0, options);
    if (s.trace.size() < 9) throw std::runtime_error("the IFT run stopped early: " + s.message);
    tuned = s.trace[8].rho;
    tuned_how = fmt::format("iteration 8 of IFT from ρ0 (λ = {:.6g}, a = {:.6g}, p = {})",
                            lambda.value, config.tuner.ift.step_a, config.tuner.ift.step_p);
  }
  for (Eigen::Index i = 0; i < 2; ++i) {
    if (!(std::isfinite(tuned[i]) && tuned[i] > 0)) {
      throw ConfigError(fmt::format("--{} = {} is invalid: expected a finite number > 0",
                                    i == 0 ? "kp" : "kd", tuned[i]));
    }
  }
  std::cout << "tunebench compare-controllers: writing to " << flags.out << "\n";
  const ComparisonResult result = RunControllerComparison(config, rho0, tuned, flags.out);
  const std::filesystem::path out = flags.out;
  WriteFileAtomically(out / "COMPARISON.md",
                      "# Controller comparison\n\nTuned gains: " + tuned_how + ".\n\n" + result.markdown);
  WriteFileAtomically(out / "config.toml", ToToml(config));
  const std::string figures = flags.figures ? DrawFigures("plot_reproduce.py", flags.out) : "not drawn";
  nlohmann::json manifest = NewManifest("compare-controllers");
  manifest["tuned_gains"] = {tuned[0], tuned[1]};
  manifest["tuned_how"] = tuned_how;
  manifest["figures"] = figures;
  manifest["finished"] = UtcNow();
  WriteFileAtomically(out / "manifest.json", manifest.dump(2) + "\n");
  for (const auto& m : result.metrics) {
    std::cout << fmt::format("  {:20s} {:10s} RMS |θ1+θ2| {:.4g} (late {:.4g}), peak τ {:.4g}, energy {:.4g}\n",
                             m.label, m.outcome, m.rms_error, m.rms_error_late,
                             *std::max_element(m.peak_tau.begin(), m.peak_tau.end()), m.energy);
  }
  std::cout << "  figures: " << figures << "\n  report: " << (out / "COMPARISON.md").string() << "\n";
  return kExitOk;
}

}  // namespace

void RegisterCompareControllersCommand(CLI::App& app, int* exit_code) {
  auto flags = std::make_shared<CompareFlags>();
  CLI::App* cmd = app.add_subcommand(
      "compare-controllers",
      "Untuned vs tuned robust controller vs Chen's ARC vs the nominal controller (Figs. 7–9).");
  cmd->add_option("--config", flags->config_path, "TOML config (scenario, ARC parameters, tuner)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--kp", flags->kp, "tuned kP (with --kd); default: IFT's iteration 8");
  cmd->add_option("--kd", flags->kd, "tuned kD (with --kp)");
  cmd->add_option("--out", flags->out, "output folder")->capture_default_str();
  cmd->add_flag("!--no-figures", flags->figures, "write CSVs and the table only");
  cmd->callback([flags, exit_code] { *exit_code = RunCompare(*flags); });
}

}  // namespace tunebench
