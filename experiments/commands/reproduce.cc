// `tunebench reproduce`: the paper's tuning study with figures and REPORT.md.
#include <memory>

#include "experiments/commands/commands.h"
#include "experiments/io/atomic_file.h"
#include "experiments/studies/reproduce.h"

namespace tunebench {

void RegisterReproduceCommand(CLI::App& app, int* exit_code) {
  auto options = std::make_shared<ReproduceOptions>();
  auto config_path = std::make_shared<std::string>();
  CLI::App* cmd = app.add_subcommand(
      "reproduce",
      "Reproduce the paper's study (Figs. 4–9): IFT tuning runs, traces, the true optimum, the ARC comparison, "
      "figures and REPORT.md.");
  cmd->add_option("--config", *config_path, "TOML config (defaults: the paper's set-up)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", options->out_dir, "output folder")->capture_default_str();
  cmd->add_flag("--calibrate", options->calibrate,
                "rerun the scan of the step size a against the paper's reported trajectory and "
                "use its best value");
  cmd->add_option("--grid", options->grid_points, "landscape grid points per axis (>= 3)")
      ->check(CLI::Range(3, 1000))
      ->capture_default_str();
  cmd->add_option("--threads", options->threads, "threads for the landscape (0: all cores)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_flag("!--no-figures", options->figures, "write the CSVs and report only");
  cmd->add_option("--truth-dir", options->truth_dir, "cache folder: the ground truth (the landscape), and in figures/ the figures by their inputs")
      ->capture_default_str();
  cmd->callback([=] {
    const Config config = config_path->empty() ? Config{} : LoadConfig(*config_path);
    CheckOutputDir(options->out_dir, {"REPORT.md", "manifest.json", "config.toml", "landscape.csv",
                                      "controllers.csv", "iterations_8.csv", "iterations_50.csv"});
    *exit_code = RunReproduce(config, *options);
  });
}

}  // namespace tunebench
