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
#include "experiments/setup/setup.h"
#include "experiments/setup/setup.h"
#include "tuners/registry.h"
#include "tuners/ift/ift_tuner.h"
#include "lib/control/robust_controller.h"

namespace tunebench {
namespace {

struct CompareFlags {
  std::string config_path;
  std::optional<double> kp, kd;
  std::string out = "notebooks-data/results/compare-controllers";
  bool figures = true;
};

// The tuned gains: the user's (--kp/--kd), or iteration 8 of IFT on the config's set-up.
TunedGains ChooseTunedGains(const CompareFlags& flags, const Config& config, const StudySetup& setup) {
  if (flags.kp.has_value() != flags.kd.has_value()) {
    throw ConfigError("--kp and --kd go together: give both, or neither to tune by IFT");
  }
  TunedGains tuned;
  if (flags.kp) {
    for (const auto& [name, v] : {std::pair{"--kp", *flags.kp}, std::pair{"--kd", *flags.kd}}) {
      if (!(std::isfinite(v) && v > 0)) {
        throw ConfigError(fmt::format("{} = {} is invalid: expected a finite number > 0", name, v));
      }
    }
    tuned.rho = GainVector(2);
    tuned.rho << *flags.kp, *flags.kd;
    tuned.legend = "your gains";
    tuned.how = "given by --kp/--kd";
    return tuned;
  }
  Problem problem = setup.MakeProblem(config.tuner.budget);
  TuneOptions options;
  options.max_iterations = 8;
  const TuneSummary s = MakeTunerFor("ift", config, setup.gains.box)
                            ->Tune(problem, setup.gains.initial, options);
  if (s.trace.size() < 9) throw std::runtime_error("the IFT run stopped early: " + s.message);
  tuned.rho = s.trace[8].rho;
  tuned.how = fmt::format("iteration 8 of IFT from ρ0 (λ = {:.6g}, a = {:.6g}, p = {})",
                          setup.lambda.value, config.tuner.options.Table<IftTuner::Options>("ift").step_a, config.tuner.options.Table<IftTuner::Options>("ift").step_p);
  return tuned;
}

int RunComparison(const CompareFlags& flags) {
  Config config = flags.config_path.empty() ? Config{} : LoadConfig(flags.config_path);
  if (config.controller.kind != "robust" || config.controller.options.Table<RobustController::Options>("robust").layout != RobustController::Layout::kShared) {
    throw ConfigError(fmt::format(
        "compare-controllers compares the robust controller's [kp, kd] with ARC and the nominal "
        "controller: controller.kind = \"robust\" with controller.robust.layout = \"shared\" "
        "expected, got \"{}\" / \"{}\"",
        config.controller.kind, ToString(config.controller.options.Table<RobustController::Options>("robust").layout)));
  }
  CheckOutputDir(flags.out, {"COMPARISON.md", "config.toml", "manifest.json", "controllers.csv"});
  const StudySetup setup = BuildSetup(config);
  const TunedGains tuned = ChooseTunedGains(flags, config, setup);
  std::cout << "tunebench compare-controllers: writing to " << flags.out << "\n";
  const ComparisonResult result = RunControllerComparison(config, setup.gains.initial, tuned);
  const std::filesystem::path out = flags.out;
  WriteComparisonFiles(result, flags.out);
  WriteFileAtomically(out / "COMPARISON.md", "# Controller comparison\n\nTuned gains: " +
                                                 tuned.how + ".\n\n" +
                                                 ComparisonMarkdown(result, config));
  WriteFileAtomically(out / "config.toml", ToToml(config));
  const std::string figures = flags.figures ? DrawFigures("plot_reproduce.py", flags.out) : "not drawn";
  nlohmann::json manifest = NewManifest("compare-controllers");
  manifest["tuned_gains"] = {{"kp", tuned.rho[0]}, {"kd", tuned.rho[1]}};
  manifest["tuned_how"] = tuned.how;
  manifest["figures"] = figures;
  manifest["finished"] = UtcNow();
  WriteFileAtomically(out / "manifest.json", manifest.dump(2) + "\n");
  for (const auto& m : result.metrics) {
    std::cout << fmt::format("  {:20s} {:10s} RMS |θ1+θ2| {:.4g} rad (late {:.4g} rad), peak τ {:.4g} N·m, "
                             "energy ∫‖τ‖²dt {:.4g} N²·m²·s\n",
                             m.label, m.outcome, m.rms_error, m.rms_error_late,
                             *std::max_element(m.peak_tau.begin(), m.peak_tau.end()), m.energy);
  }
  // The plotting script has said what it drew; only a failure to draw is repeated here.
  if (figures != "drawn" && flags.figures) std::cout << "  figures " << figures << "\n";
  std::cout << "  COMPARISON.md: " << (out / "COMPARISON.md").string() << "\n";
  // Last, so the page holds every file above; the script prints "report: <path>".
  if (flags.figures) {
    const std::string html = WriteHtmlReport(out.string());
    if (html != "written") std::cout << "  report.html: " << html << "\n";
  }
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
  cmd->callback([flags, exit_code] { *exit_code = RunComparison(*flags); });
}

}  // namespace tunebench
