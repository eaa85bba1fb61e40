// `tunebench tune`, `sweep`, `merge` and `rerun`: tuning runs one at a time or by the hundred.
#include <charconv>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <iostream>
#include <memory>
#include <optional>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "experiments/commands/commands.h"
#include "experiments/commands/flags.h"
#include "experiments/io/atomic_file.h"
#include "experiments/io/figures.h"
#include "experiments/setup/threads.h"
#include "experiments/sweep/sweep.h"
#include "experiments/sweep/tuning_run.h"

namespace tunebench {
namespace {


// --shard K/N, else the Slurm job-array variables, else 0/1.
void ResolveShard(const std::optional<std::string>& text, int* shard, int* num_shards) {
  if (text) {
    const Shard s = ParseShard(*text);
    *shard = s.index;
    *num_shards = s.count;
    return;
  }
  if (const std::optional<Shard> s = ShardFromSlurm()) {
    *shard = s->index;
    *num_shards = s->count;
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
    auto threads = std::make_shared<int>(0);
    CLI::App* cmd = app.add_subcommand(
        "tune", "One tuning run (tuner.kind on the configured controller's gains, from ρ0) into a "
                "run folder.");
    cmd->add_option("--config", *config_path, "TOML config")->check(CLI::ExistingFile);
    cmd->add_option("--tuner", *tuner, "overrides tuner.kind (see `tunebench tuners`)")->check(TunerName());
    cmd->add_option("--controller", *controller,
                    "overrides controller.kind: robust | arc (its gains kappa, k1, k2, epsilon)")
        ->check(ControllerName());
    cmd->add_option("--budget", *budget, "overrides tuner.budget (experiments, <= 1000000)")
        ->check(IntegerIn(1, 1000000));
    cmd->add_option("--max-iterations", *iterations,
                    "overrides tuner.max_iterations (default: the tuner's own; ift: 8)")
        ->check(IntegerIn(0, 1000000));
    cmd->add_option("--out", *out, "run folder (default notebooks-data/results/runs/<run id>)");
    cmd->add_option("--threads", *threads,
                    "workers for the points a tuner knows ahead (random search's samples, BO's "
                    "initial design, DE's and PSO's initial population; 0: all cores); the "
                    "results do not depend on it")
        ->check(IntegerIn(0, 4096));
    cmd->callback([=] {
      Config config = config_path->empty() ? Config{} : LoadConfig(*config_path);
      if (!tuner->empty()) config.tuner.kind = *tuner;
      if (!controller->empty()) config.controller.kind = *controller;
      if (*budget > 0) config.tuner.budget = *budget;
      if (*iterations) config.tuner.max_iterations = **iterations;
      Validate(config);
      const std::string dir = out->empty() ? "notebooks-data/results/runs/" + RunId(config) : *out;
      CheckOutputDir(dir, {"config.toml", "experiments.csv", "iterations.csv", "manifest.json"});
      const TuningRunResult r = RunTuning(config, dir, "tune", {}, ResolveThreads(*threads, "tune"));
      std::vector<std::string> best;
      for (std::size_t i = 0; i < r.gain_names.size(); ++i) {
        best.push_back(fmt::format("{} = {:.6g}", r.gain_names[i], r.best_rho[static_cast<Eigen::Index>(i)]));
      }
      std::cout << fmt::format("{}: {} after {} experiments, best J = {:.6g} at {}\n  {}\n  run folder: {}\n",
                               r.tuner, r.reason, r.experiments, r.best_J, fmt::join(best, ", "),
                               r.message, dir);
      if (!r.near_bounds.empty()) {
        std::cerr << fmt::format("tunebench tune: warning: the best gains end on the box's edge "
                                 "(within 1 % of its log-width): {}; the optimum may lie beyond "
                                 "it (widen tuner.gains.lower / tuner.gains.upper)\n",
                                 fmt::join(r.near_bounds, "; "));
      }
      *exit_code = r.reason == "failure" ? kExitRunFailed : kExitOk;
    });
  }
}

void RegisterSweepCommand(CLI::App& app, int* exit_code) {
  {
    auto study_path = std::make_shared<std::string>();
    auto options = std::make_shared<SweepOptions>();
    auto shard = std::make_shared<std::optional<std::string>>();
    auto dry_run = std::make_shared<bool>(false);
    CLI::App* cmd = app.add_subcommand(
        "sweep", "Run a study file's runs (axes over config keys) in parallel; resumes, shards.");
    cmd->add_option("STUDY", *study_path, "study TOML file (see experiments/study-files/)")
        ->required()
        ->check(CLI::ExistingFile);
    cmd->add_flag("--dry-run", *dry_run, "list the runs with their ids and axis values; run nothing");
    cmd->add_option("--shard", *shard,
                    "K/N (integers, 0 <= K < N): run only runs with index ≡ K (mod N); default from "
                    "SLURM_ARRAY_TASK_ID, _COUNT, _MIN and _STEP when set");
    cmd->add_option("--threads", options->threads, "threads (0: all cores)")->check(IntegerIn(0, 4096));
    cmd->add_option("--out", options->out_dir, "output folder (default notebooks-data/results/sweeps/<name>)");
    cmd->add_flag("--wait", options->wait,
                  "when another sweep of the same shard is running into the folder, wait for it "
                  "(default: fail at once)");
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
      CheckOutputDir(o.out_dir, {"study_runs.csv"});
      const SweepReport r = RunSweep(study, o);
      std::cout << fmt::format("study '{}', shard {}/{}: {} runs, {} already complete, {} run, {} "
                               "failed; results in {}/runs (combine with `{}`)\n",
                               study.name, o.shard, o.num_shards, r.selected, r.skipped, r.ran,
                               r.failed, o.out_dir, ShellQuote({"tunebench", "merge", o.out_dir}));
      if (r.redone > 0) {
        std::cout << fmt::format("  {} of them were damaged run folders, run again\n", r.redone);
      }
      if (r.failed > 0) {
        std::cerr << fmt::format("tunebench sweep: {} run{} failed (listed above); sweep again to "
                                 "retry {}\n", r.failed, r.failed == 1 ? "" : "s",
                                 r.failed == 1 ? "it" : "them");
      }
      *exit_code = r.failed > 0 ? kExitRunFailed : kExitOk;
    });
  }
}

void RegisterMergeCommand(CLI::App& app, int* exit_code) {
  {
    auto dirs = std::make_shared<std::vector<std::string>>();
    auto out = std::make_shared<std::string>();
    auto options = std::make_shared<MergeOptions>();
    auto no_report = std::make_shared<bool>(false);
    CLI::App* cmd = app.add_subcommand(
        "merge", "Combine run folders (of one or many shards) into tidy CSVs. Every run folder is "
                 "checked first; exit 3 (nothing written) when any is damaged or incomplete.");
    cmd->add_option("DIRS", *dirs, "sweep output folders (each with runs/)")->required();
    cmd->add_option("--out", *out, "where to write runs.csv, experiments.csv, iterations.csv (default: the first DIR)");
    cmd->add_flag("--no-report", *no_report, "do not write report.html (tunebench report DIR writes it later)");
    cmd->add_flag("--skip-damaged", options->skip_damaged,
                  "merge the undamaged runs anyway (the damaged ones are still listed; exit 0)");
    cmd->callback([=] {
      const std::string target = out->empty() ? dirs->front() : *out;
      CheckOutputDir(target, {"runs.csv", "experiments.csv", "iterations.csv"});
      MergeReport r;
      try {
        r = MergeRunFolders(*dirs, target, *options);
      } catch (const DamagedRunsError& e) {
        std::cerr << "tunebench: error: " << e.what() << "\n";
        *exit_code = kExitDamagedRuns;
        return;
      }
      for (const std::string& d : r.damaged) std::cerr << "tunebench merge: skipped damaged " << d << "\n";
      for (const std::string& f : r.failed) std::cerr << "tunebench merge: not merged, failed " << f << "\n";
      std::cout << fmt::format("merged {} complete runs into {}/{{runs,experiments,iterations}}.csv{}\n",
                               r.merged, target,
                               r.failed.empty() ? std::string()
                                                : fmt::format(" ({} failed runs not merged)", r.failed.size()));
      // The study's page, last, so it holds the merged tables (it prints "report: <path>").
      if (!*no_report) {
        const std::string report = WriteHtmlReport(target);
        if (report != "written") std::cout << "  report.html: " << report << "\n";
      }
      *exit_code = kExitOk;
    });
  }
}

void RegisterRerunCommand(CLI::App& app, int* exit_code) {
  {
    auto dir = std::make_shared<std::string>();
    CLI::App* cmd = app.add_subcommand(
        "rerun", "Reproduce a run from its folder and compare the results bit for bit (exit 1 when "
                 "they differ, 3 when the stored run is damaged).");
    cmd->add_option("RUN_DIR", *dir, "a run folder (with config.toml)")->required()->check(CLI::ExistingDirectory);
    cmd->callback([=] {
      std::string report;
      bool same = false;
      try {
        same = RerunAndCompare(*dir, &report);
      } catch (const DamagedRunsError& e) {
        std::cerr << "tunebench: error: " << e.what() << "\n";
        *exit_code = kExitDamagedRuns;
        return;
      }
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
