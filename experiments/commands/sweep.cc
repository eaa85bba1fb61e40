// `tunebench tune`, `sweep`, `merge` and `rerun`: tuning runs one at a time or by the hundred.
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <memory>
#include <optional>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "experiments/commands/commands.h"
#include "experiments/sweep/sweep.h"
#include "experiments/sweep/tuning_run.h"

namespace tunebench {
namespace {

// "K/N", or the Slurm job-array variables when --shard is not given.
void ResolveShard(const std::string& text, int* shard, int* num_shards) {
  if (!text.empty()) {
    const auto slash = text.find('/');
    try {
      if (slash == std::string::npos) throw std::invalid_argument("no slash");
      *shard = std::stoi(text.substr(0, slash));
      *num_shards = std::stoi(text.substr(slash + 1));
    } catch (const std::exception&) {
      throw ConfigError(fmt::format("--shard = \"{}\" is invalid: expected K/N, e.g. 0/8", text));
    }
    return;
  }
  const char* id = std::getenv("SLURM_ARRAY_TASK_ID");
  const char* count = std::getenv("SLURM_ARRAY_TASK_COUNT");
  if (id != nullptr && count != nullptr) {
    const char* min = std::getenv("SLURM_ARRAY_TASK_MIN");
    *shard = std::atoi(id) - (min != nullptr ? std::atoi(min) : 0);
    *num_shards = std::atoi(count);
  }
}

void RegisterTuneCommand(CLI::App& app, int* exit_code) {
  {
    auto config_path = std::make_shared<std::string>();
    auto out = std::make_shared<std::string>();
    auto tuner = std::make_shared<std::string>();
    auto controller = std::make_shared<std::string>();
    auto budget = std::make_shared<int>(0);
    auto iterations = std::make_shared<std::optional<int>>();
    CLI::App* cmd = app.add_subcommand(
        "tune", "One tuning run (tuner.kind on the configured controller's gains, from ρ0) into a "
                "run folder.");
    cmd->add_option("--config", *config_path, "TOML config")->check(CLI::ExistingFile);
    cmd->add_option("--tuner", *tuner, "overrides tuner.kind (see `tunebench tuners`)");
    cmd->add_option("--controller", *controller,
                    "overrides controller.kind: robust | arc (its gains kappa, k1, k2, epsilon)");
    cmd->add_option("--budget", *budget, "overrides tuner.budget (experiments)")
        ->check(CLI::Range(1, 100000000));
    cmd->add_option("--max-iterations", *iterations,
                    "overrides tuner.max_iterations (default: the tuner's own; ift: 8)")
        ->check(CLI::Range(0, 100000000));
    cmd->add_option("--out", *out, "run folder (default notebooks-data/results/runs/<run id>)");
    cmd->callback([=] {
      Config config = config_path->empty() ? Config{} : LoadConfig(*config_path);
      if (!tuner->empty()) config.tuner.kind = *tuner;
      if (!controller->empty()) config.controller.kind = *controller;
      if (*budget > 0) config.tuner.budget = *budget;
      if (*iterations) config.tuner.max_iterations = **iterations;
      Validate(config);
      const std::string dir = out->empty() ? "notebooks-data/results/runs/" + RunId(config) : *out;
      const TuningRunResult r = RunTuning(config, dir);
      std::vector<std::string> best;
      for (std::size_t i = 0; i < r.gain_names.size(); ++i) {
        best.push_back(fmt::format("{} = {:.6g}", r.gain_names[i], r.best_rho[static_cast<Eigen::Index>(i)]));
      }
      std::cout << fmt::format("{}: {} after {} experiments, best J = {:.6g} at {}\n  {}\n  run folder: {}\n",
                               r.tuner, r.reason, r.experiments, r.best_J, fmt::join(best, ", "),
                               r.message, dir);
      *exit_code = r.reason == "failure" ? kExitRunFailed : kExitOk;
    });
  }
}

void RegisterSweepCommand(CLI::App& app, int* exit_code) {
  {
    auto study_path = std::make_shared<std::string>();
    auto options = std::make_shared<SweepOptions>();
    auto shard = std::make_shared<std::string>();
    auto dry_run = std::make_shared<bool>(false);
    CLI::App* cmd = app.add_subcommand(
        "sweep", "Run a study file's runs (axes over config keys) in parallel; resumes, shards.");
    cmd->add_option("STUDY", *study_path, "study TOML file (see experiments/study-files/)")
        ->required()
        ->check(CLI::ExistingFile);
    cmd->add_flag("--dry-run", *dry_run, "list the runs with their ids and axis values; run nothing");
    cmd->add_option("--shard", *shard,
                    "K/N: run only runs with index ≡ K (mod N); default from SLURM_ARRAY_TASK_ID "
                    "and SLURM_ARRAY_TASK_COUNT when set");
    cmd->add_option("--threads", options->threads, "threads (0: all cores)")->check(CLI::NonNegativeNumber);
    cmd->add_option("--out", options->out_dir, "output folder (default notebooks-data/results/sweeps/<name>)");
    cmd->callback([=] {
      const Study study = LoadStudy(*study_path);
      SweepOptions o = *options;
      if (o.out_dir.empty()) o.out_dir = "notebooks-data/results/sweeps/" + study.name;
      ResolveShard(*shard, &o.shard, &o.num_shards);
      const auto mine = ShardRuns(study, o.shard, o.num_shards);
      if (*dry_run) {
        std::cout << fmt::format("study '{}': {} runs; shard {}/{} holds {}\n", study.name,
                                 study.runs.size(), o.shard, o.num_shards, mine.size());
        for (const SweepRun* run : mine) {
          std::string axes;
          for (const auto& [k, v] : run->axes) axes += (axes.empty() ? "" : ", ") + k + " = " + v;
          std::cout << fmt::format("{:5d}  {}  {}\n", run->index, run->run_id, axes);
        }
        *exit_code = kExitOk;
        return;
      }
      const SweepReport r = RunSweep(study, o);
      std::cout << fmt::format("study '{}', shard {}/{}: {} runs, {} already complete, {} run, {} "
                               "failed; results in {}/runs (combine with `tunebench merge {}`)\n",
                               study.name, o.shard, o.num_shards, r.selected, r.skipped, r.ran,
                               r.failed, o.out_dir, o.out_dir);
      *exit_code = kExitOk;
    });
  }
}

void RegisterMergeCommand(CLI::App& app, int* exit_code) {
  {
    auto dirs = std::make_shared<std::vector<std::string>>();
    auto out = std::make_shared<std::string>();
    CLI::App* cmd = app.add_subcommand("merge", "Combine run folders (of one or many shards) into tidy CSVs.");
    cmd->add_option("DIRS", *dirs, "sweep output folders (each with runs/)")->required();
    cmd->add_option("--out", *out, "where to write runs.csv, experiments.csv, iterations.csv (default: the first DIR)");
    cmd->callback([=] {
      const std::string target = out->empty() ? dirs->front() : *out;
      const int n = MergeRuns(*dirs, target);
      std::cout << fmt::format("merged {} complete runs into {}/{{runs,experiments,iterations}}.csv\n", n, target);
      *exit_code = kExitOk;
    });
  }
}

void RegisterRerunCommand(CLI::App& app, int* exit_code) {
  {
    auto dir = std::make_shared<std::string>();
    CLI::App* cmd = app.add_subcommand("rerun", "Reproduce a run from its folder and compare the results bit for bit.");
    cmd->add_option("RUN_DIR", *dir, "a run folder (with config.toml)")->required()->check(CLI::ExistingDirectory);
    cmd->callback([=] {
      std::string report;
      const bool same = RerunAndCompare(*dir, &report);
      std::cout << (same ? "identical: " : "DIFFERENT: ") << *dir << "\n" << report;
      *exit_code = same ? kExitOk : kExitRunFailed;
    });
  }
}

}  // namespace

void RegisterSweepCommands(CLI::App& app, int* exit_code) {
  RegisterTuneCommand(app, exit_code);
  RegisterSweepCommand(app, exit_code);
  RegisterMergeCommand(app, exit_code);
  RegisterRerunCommand(app, exit_code);
}

}  // namespace tunebench
