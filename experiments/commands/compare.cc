// `tunebench compare` (tuners on one budget) and `tunebench landscape` (the ground truth).
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "experiments/commands/commands.h"
#include "experiments/io/atomic_file.h"
#include "experiments/io/figures.h"
#include "experiments/io/manifest.h"
#include "experiments/studies/compare_tuners.h"
#include "experiments/setup/setup.h"
#include "experiments/studies/landscape.h"

namespace tunebench {

void RegisterCompareCommand(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<CompareOptions>();
  auto config_path = std::make_shared<std::string>();
  auto tuners = std::make_shared<std::vector<std::string>>();
  auto repetitions = std::make_shared<int>(0);
  auto budget = std::make_shared<int>(0);
  CLI::App* cmd = app.add_subcommand(
      "compare", "Compare tuners on the same experiment budget: fixed-budget and fixed-target "
                 "views, ERT with bootstrap intervals, ECDFs, convergence curves.");
  cmd->add_option("--config", *config_path, "TOML config ([compare], [tuner.*], scenario, ...)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--tuners", *tuners, "tuner names (overrides compare.tuners; default: all)")
      ->delimiter(',');
  cmd->add_option("--repetitions", *repetitions, "overrides compare.repetitions")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--budget", *budget, "overrides compare.budget")->check(CLI::PositiveNumber);
  cmd->add_flag("--noise", options->noise,
                "measurement noise of compare.noise_fraction × RMS(y); IFT then runs 3 "
                "experiments per iteration");
  cmd->add_option("--threads", options->threads, "worker threads (0: all cores)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", options->out_dir, "output folder")->capture_default_str();
  cmd->add_flag("!--no-figures", options->figures, "write the CSVs and summary only");
  cmd->callback([=] {
    Config config = config_path->empty() ? Config{} : LoadConfig(*config_path);
    if (!tuners->empty()) config.compare.tuners = *tuners;
    if (*repetitions > 0) config.compare.repetitions = *repetitions;
    if (*budget > 0) config.compare.budget = *budget;
    Validate(config);
    *exit_code = RunCompare(config, *options);
  });
}

void RegisterLandscapeCommand(CLI::App& app, int* exit_code) {
  auto config_path = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>("notebooks-data/results/landscape");
  auto points = std::make_shared<int>(60);
  auto threads = std::make_shared<int>(0);
  auto figures = std::make_shared<bool>(true);
  CLI::App* cmd = app.add_subcommand(
      "landscape", "J on a log-spaced grid over the gain box (in parallel), polished: J*, ρ*, "
                   "the grid as CSV and a heat map.");
  cmd->add_option("--config", *config_path, "TOML config")->check(CLI::ExistingFile);
  cmd->add_option("--points", *points, "grid points per axis")->check(CLI::Range(3, 2000))->capture_default_str();
  cmd->add_option("--threads", *threads, "threads (0: all cores)")->check(CLI::NonNegativeNumber);
  cmd->add_option("--out", *out, "output folder")->capture_default_str();
  cmd->add_flag("!--no-figures", *figures, "write the CSV only");
  cmd->callback([=] {
    const Config config = config_path->empty() ? Config{} : LoadConfig(*config_path);
    const StudySetup setup = BuildSetup(config);
    const Landscape land = ComputeLandscape(*setup.clean_runner, setup.lambda.value,
                                            setup.gains.box, *points, *threads,
                                            TerminalProgress("landscape"));
    const std::filesystem::path dir = *out;
    WriteFileAtomically(dir / "landscape.csv", [&](std::ostream& s) { WriteLandscapeCsv(land, s); });
    nlohmann::json result = NewManifest("landscape");
    result["J_star"] = land.best_J;
    result["gain_names"] = land.names;
    result["rho_star"] = std::vector<double>(land.best_rho.data(), land.best_rho.data() + land.best_rho.size());
    result["lambda"] = setup.lambda.value;
    result["points"] = *points;
    result["experiments"] = land.experiments;
    WriteFileAtomically(dir / "config.toml", ToToml(config));
    result["figures"] = *figures ? DrawFigures("plot_compare.py", dir.string()) : "not drawn";
    result["finished"] = UtcNow();
    WriteFileAtomically(dir / "landscape.json", result.dump(2) + "\n");
    std::cout << fmt::format("J* = {:.6g} at ρ* = [{}] = [{:.6g}] ({} experiments); wrote {}\n",
                             land.best_J, fmt::join(land.names, ", "), fmt::join(land.best_rho, ", "),
                             land.experiments, (dir / "landscape.csv").string());
    *exit_code = kExitOk;
  });
}

}  // namespace tunebench
