// `tunebench compare` (tuners on one budget) and `tunebench landscape` (the ground truth).
#include <filesystem>
#include <iostream>
#include <memory>
#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>

#include "experiments/commands/commands.h"
#include "experiments/commands/flags.h"
#include "experiments/io/atomic_file.h"
#include "experiments/io/csv.h"
#include "experiments/io/figures.h"
#include "experiments/io/manifest.h"
#include "experiments/studies/compare_tuners.h"
#include "experiments/studies/run_records.h"
#include "experiments/setup/setup.h"
#include "experiments/setup/threads.h"
#include "experiments/suite/landscape.h"
#include "experiments/suite/problems.h"
#include "experiments/suite/reference.h"
#include "experiments/suite/truth.h"
#include "lib/core/random.h"
#include "lib/sim/cost.h"

namespace tunebench {

namespace {

namespace fs = std::filesystem;

// "K/N" with integers 0 <= K < N <= 100000, nothing else.
void ParseComparisonShard(const std::string& text, int* shard, int* num_shards) {
  const auto slash = text.find('/');
  auto digits = [](const std::string& s) {
    return !s.empty() && s.size() <= 6 && s.find_first_not_of("0123456789") == std::string::npos;
  };
  const std::string k = text.substr(0, slash), n = slash == std::string::npos ? "" : text.substr(slash + 1);
  if (slash == std::string::npos || !digits(k) || !digits(n) || std::stoi(n) < 1 ||
      std::stoi(n) > 100000 || std::stoi(k) >= std::stoi(n)) {
    throw ConfigError(fmt::format("--shard = \"{}\" is invalid: expected K/N with integers 0 <= K < N, "
                                  "e.g. 0/8",
                                  text));
  }
  *shard = std::stoi(k);
  *num_shards = std::stoi(n);
}

// `compare`'s command line: the study's options and the flags that adjust the config.
struct CompareFlags {
  CompareOptions options;
  std::string config_path;
  std::vector<std::string> tuners;
  std::string instances;
  int repetitions = 0, budget = 0;
  std::string reference;  // a reference file instead of the shipped one
  std::string shard;      // "K/N"
  bool against_archive = false;
  bool wait = false;  // for another compare into the same folder
};

void AddCompareOptions(CLI::App* cmd, CompareFlags* flags) {
  CompareOptions& options = flags->options;
  cmd->add_option("--config", flags->config_path, "TOML config ([compare], [tuner.*]; without --suite "
                                                  "or --problems also the problem itself)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--suite", options.suite,
                  "a named suite: default | quick | paper (`tunebench problems`); it sets "
                  "repetitions and budget unless --repetitions / --budget");
  cmd->add_option("--problems", options.problems, "named problems (`tunebench problems`)")->delimiter(',');
  cmd->add_option("--instances", flags->instances, "instances of each problem, e.g. 1-5 or 1,3 (default: the suite's, or 1)");
  cmd->add_option("--tuners", flags->tuners, "tuner names (overrides compare.tuners; default: every tuner that fits)")
      ->delimiter(',')
      ->check(TunerName());
  cmd->add_option("--repetitions", flags->repetitions, "overrides compare.repetitions")
      ->check(CLI::Range(1, kMaxCompareRepetitions));
  cmd->add_option("--budget", flags->budget, "overrides compare.budget (experiments per run) and a suite's "
                                             "budget per gain")
      ->check(CLI::Range(1, kMaxCompareBudget));
  cmd->add_option("--budget-per-gain", options.budget_per_gain,
                  "each instance's budget = this × its number of gains (COCO's scaling; the default "
                  "suite's 50)")
      ->check(CLI::Range(1, 100000));
  cmd->add_flag("--noise", options.noise,
                "without --suite/--problems: measurement noise of compare.noise_fraction × RMS(y)");
  cmd->add_option("--threads", options.threads, "worker threads (0: all cores)")
      ->check(CLI::Range(0, 1024));
  cmd->add_option("--out", options.out_dir, "output folder")->capture_default_str();
  cmd->add_option("--truth-dir", options.truth_dir, "ground-truth cache folder")->capture_default_str();
  cmd->add_flag("--refresh-truth", options.refresh_truth, "recompute locally cached references");
  cmd->add_option("--reference", flags->reference, "grade on this reference file instead of the shipped one "
                                                   "(`tunebench reference build` writes one)");
  cmd->add_option("--shard", flags->shard, "K/N: run only the runs with index ≡ K (mod N) and write them "
                                           "raw to --out (shard_runs.json), for a cluster");
  cmd->add_option("--merge", options.merge_dirs,
                  "grade the shards' folders together (the same flags and config as the shards)")
      ->delimiter(',');
  cmd->add_option("--external", options.external_dirs,
                  "folders of run records (an outside tuner's, from the Python module or `tunebench evaluate "
                  "--out`): graded beside the native tuners")
      ->delimiter(',');
  cmd->add_flag("--against-archive", flags->against_archive,
                "grade the --external records against the shipped archive of the native tuners' runs instead "
                "of running the native tuners (needs --suite or --problems)");
  cmd->add_option("--write-archive", options.archive_out,
                  "also write every native run as a compact run record, one gzipped file per tuner, into this "
                  "folder (how the shipped archive is made)");
  cmd->add_flag("--wait", flags->wait, "when another compare writes into --out, wait for it instead of stopping");
  cmd->add_flag("!--no-figures", options.figures, "write the CSVs and summary only");
}

// The config with the flags applied; a suite sets repetitions, budget and (unless a budget is
// given) its budget per gain.
Config CompareConfig(CompareFlags* flags) {
  CompareOptions& options = flags->options;
  Config config = flags->config_path.empty() ? Config{} : LoadConfig(flags->config_path);
  if (!flags->tuners.empty()) config.compare.tuners = flags->tuners;
  if (!options.suite.empty()) {  // the suite's repetitions and budget, unless given
    const SuiteSelection suite = FindSuite(options.suite);
    config.compare.repetitions = suite.repetitions;
    config.compare.budget = suite.budget;
    if (options.budget_per_gain == 0 && flags->budget == 0) options.budget_per_gain = suite.budget_per_gain;
  }
  if (flags->budget > 0 && options.budget_per_gain > 0 && options.suite.empty()) {
    throw ConfigError("--budget and --budget-per-gain go apart: one fixed budget, or one per gain");
  }
  if (flags->repetitions > 0) config.compare.repetitions = flags->repetitions;
  if (flags->budget > 0) config.compare.budget = flags->budget;
  return config;
}

// The study's options from the flags; ConfigError for flags that go apart.
void ResolveCompareOptions(CompareFlags* flags) {
  CompareOptions& options = flags->options;
  if (!flags->instances.empty()) options.instances = ParseInstances(flags->instances);
  if (!flags->shard.empty()) ParseComparisonShard(flags->shard, &options.shard, &options.num_shards);
  if (options.num_shards > 1 && !options.merge_dirs.empty()) {
    throw ConfigError("--shard and --merge go apart: run the shards, then merge their folders");
  }
  if (options.noise && (!options.suite.empty() || !options.problems.empty())) {
    throw ConfigError("--noise applies to the config's own problem; a suite has its noisy problems "
                      "(e.g. paper-noise-low)");
  }
  if (!options.instances.empty() && options.suite.empty() && options.problems.empty()) {
    throw ConfigError("--instances needs --suite or --problems");
  }
  if (flags->against_archive) {
    if (options.suite.empty() && options.problems.empty()) {
      throw ConfigError("--against-archive needs --suite or --problems (the archive holds suite instances)");
    }
    if (!options.merge_dirs.empty() || options.num_shards > 1) {
      throw ConfigError("--against-archive goes apart from --shard and --merge: nothing native is run");
    }
    options.archive_dirs.push_back(RunArchiveFolder());
    options.recorded_only = true;
  }
  if (!options.external_dirs.empty() && options.num_shards > 1) {
    throw ConfigError("--external goes with one process or --merge, not with --shard: the records are graded, "
                      "not run");
  }
}

int RunCompareCommand(CompareFlags* flags) {
  Config config = CompareConfig(flags);
  ResolveCompareOptions(flags);
  Validate(config);
  if (!flags->reference.empty()) UseReferenceFile(flags->reference);
  // Before any work: a folder we cannot write is found now, not after the runs.
  CheckOutputDir(flags->options.out_dir, {"runs.csv", "curves.csv", "reference.csv", "beaten_reference.csv", "fixed_budget.csv",
                                          "fixed_target.csv", "ecdf.csv", "ranking.csv", "config.toml",
                                          "SUMMARY.md", "manifest.json", "shard_runs.json", "experiments.csv.gz"});
  flags->options.wait_for_lock = flags->wait;
  return RunCompare(config, flags->options);
}

}  // namespace

void RegisterCompareCommand(CLI::App& app, int* exit_code) {
  auto flags = std::make_shared<CompareFlags>();
  CLI::App* cmd = app.add_subcommand(
      "compare", "Benchmark tuners on a suite of tuning problems (or the config's one problem), "
                 "graded the way COCO and Nevergrad do: the recommendation's noise-free J on "
                 "each instance's fixed, shipped reference scale; ERT, runtime ECDFs over 51 "
                 "targets, fixed-budget views, rankings on common ground, what tuning costs the plant.");
  AddCompareOptions(cmd, flags.get());
  cmd->callback([flags, exit_code] { *exit_code = RunCompareCommand(flags.get()); });
}

namespace {

// Where each instance's ρ* lies in its box (0 = lower bound, 1 = upper, log coordinates), from
// the reference; a coordinate closer than kInteriorMargin to a bound is marked, and a problem
// passes when every coordinate is interior in at least kInteriorShare of the instances listed.
constexpr double kInteriorMargin = 0.05, kInteriorShare = 0.8;

void PrintPositions(const std::vector<int>& instances, const std::string& truth_dir) {
  for (const BenchmarkProblem& p : BenchmarkProblems()) {
    if (p.base != p.name) continue;  // noise variants share their base's instances and reference
    std::cout << fmt::format("\n{} (dimension {}): position of ρ* in the box per gain, log scale; "
                             "* = within {:.0f} % of a bound\n",
                             p.name, p.dimension, 100 * kInteriorMargin);
    std::vector<int> interior(static_cast<std::size_t>(p.dimension), 0);
    std::vector<std::string> names;
    int listed = 0;
    for (int i : instances) {
      const Config config = InstanceConfig(p, i);
      const StudySetup setup = BuildSetup(config);
      names = setup.gains.names;
      std::string note;
      const InstanceReference ref = ResolveReference(p.name, i, config, truth_dir, 0, false, &note);
      if (!note.empty()) std::cout << note << "\n";
      std::vector<std::string> cells;
      const std::vector<double> pos = ref.Positions(setup.gains.box);
      for (std::size_t k = 0; k < pos.size(); ++k) {
        const bool inside = pos[k] >= kInteriorMargin && pos[k] <= 1 - kInteriorMargin;
        interior[k] += inside ? 1 : 0;
        cells.push_back(fmt::format("{}={:.3f}{}", names[k], pos[k], inside ? " " : "*"));
      }
      ++listed;
      std::cout << fmt::format("  instance {:3d}: {}   J* = {:.6g} ({})\n", i, fmt::join(cells, " "), ref.J_star, ref.source);
    }
    bool pass = true;
    std::vector<std::string> shares;
    for (std::size_t k = 0; k < interior.size(); ++k) {
      const double share = static_cast<double>(interior[k]) / listed;
      pass = pass && share >= kInteriorShare;
      shares.push_back(fmt::format("{} {:.0f} %", names[k], 100 * share));
    }
    std::cout << fmt::format("  interior in: {} — {}\n", fmt::join(shares, ", "),
                             pass ? fmt::format("every gain interior in >= {:.0f} % of the instances", 100 * kInteriorShare)
                             : p.optimum_on_bound ? "declared: its optimum lies on a bound (the name says -bound)"
                                                  : "NOT interior enough");
  }
}

// Issue 20 item 5: each noisy problem's fixed σ, and what it means for J per instance: the
// relative standard deviation of the measured J over kNoiseSeeds noise draws at the design's
// median point (J ≈ J_design, the reference level before its cap) and at ρ*.
constexpr int kNoiseSeeds = 16;

double RelativeNoise(const StudySetup& setup, const GainVector& rho) {
  const double clean = setup.CleanJ(rho);
  double sum = 0, sum2 = 0;
  Trace t;
  ExperimentInput input;
  input.gains = rho;
  input.recording = TraceRecording::kTuning;
  for (int k = 0; k < kNoiseSeeds; ++k) {
    input.experiment_index = static_cast<std::uint64_t>(k);  // the noise stream
    setup.runner->Run(input, &t);
    const double J = t.status.ok() ? ComputeCost(t, setup.lambda.value) : NAN;
    sum += J;
    sum2 += J * J;
  }
  const double mean = sum / kNoiseSeeds;
  return std::sqrt(std::max(0.0, sum2 / kNoiseSeeds - mean * mean)) / clean;
}

void PrintNoise(const std::vector<int>& instances, const std::string& truth_dir) {
  std::cout << "problem                    instance  σ [rad, rad/s]  rel. sd of J at the design median  at ρ*\n";
  for (const BenchmarkProblem& p : BenchmarkProblems()) {
    if (p.noise_sigma == 0) continue;
    for (int i : instances) {
      const Config config = InstanceConfig(p, i);
      const StudySetup setup = BuildSetup(config);
      std::string note;
      const InstanceReference ref = ResolveReference(p.base, i, config, truth_dir, 0, false, &note);
      std::cout << fmt::format("{:26s} {:8d}  {:<14.3g}  {:<33.3g}  {:.3g}\n", p.name, i, p.noise_sigma,
                               RelativeNoise(setup, DesignMedianPoint(setup, 0)), RelativeNoise(setup, ref.rho_star));
    }
  }
}

}  // namespace

void RegisterProblemsCommand(CLI::App& app, int* exit_code) {
  auto positions = std::make_shared<bool>(false);
  auto instances = std::make_shared<std::string>("1-15");
  auto reference = std::make_shared<std::string>();
  auto truth_dir = std::make_shared<std::string>(kDefaultTruthDir);
  CLI::App* cmd = app.add_subcommand("problems", "List the benchmark suite's problems and suites; "
                                                 "--positions: where each instance's optimum lies in its box.");
  cmd->add_flag("--positions", *positions, "list ρ*'s position in the box per instance (from the reference)");
  auto noise = std::make_shared<bool>(false);
  cmd->add_flag("--noise", *noise, "list each noisy problem's σ and the relative noise of J it gives per "
                                   "instance (default instances 1-5)");
  cmd->add_option("--instances", *instances, "with --positions: the instances")->capture_default_str();
  cmd->add_option("--reference", *reference, "with --positions: a reference file instead of the shipped one");
  cmd->add_option("--truth-dir", *truth_dir, "where references of unshipped instances are cached")->capture_default_str();
  auto show = std::make_shared<std::string>();
  cmd->add_option("--show", *show, "print the configuration of a problem's instance (with --instances N), "
                                   "ready for `--config`");
  cmd->callback([=] {
    if (!reference->empty()) UseReferenceFile(*reference);
    if (!show->empty()) {
      const std::vector<int> list = ParseInstances(*instances == "1-15" ? "1" : *instances);
      for (int i : list) std::cout << "# " << *show << " instance " << i << "\n" << ToToml(InstanceConfig(FindProblem(*show), i));
      *exit_code = kExitOk;
      return;
    }
    if (*noise) {
      PrintNoise(ParseInstances(*instances == "1-15" ? "1-5" : *instances), *truth_dir);
      *exit_code = kExitOk;
      return;
    }
    if (*positions) {
      PrintPositions(ParseInstances(*instances), *truth_dir);
      *exit_code = kExitOk;
      return;
    }
    std::cout << fmt::format("reference {} ({} instances shipped)\n", ShippedReferenceVersion(), ShippedReferences().size());
    for (const BenchmarkProblem& p : BenchmarkProblems()) {
      std::cout << fmt::format("{:3d} {:24s} dim {}  {}\n", ProblemId(p.name), p.name, p.dimension, p.description);
    }
    for (const std::string& name : SuiteNames()) {
      const SuiteSelection s = FindSuite(name);
      std::cout << fmt::format("suite {:8s} {} problems × instances [{}], {} repetitions, budget {}\n",
                               name, s.problems.size(), fmt::join(s.instances, ", "), s.repetitions,
                               s.budget);
    }
    *exit_code = kExitOk;
  });
}

void RegisterTruthCommand(CLI::App& app, int* exit_code) {
  auto problem = std::make_shared<std::string>();
  auto instance = std::make_shared<int>(1);
  auto dir = std::make_shared<std::string>("notebooks-data/results/truth");
  auto refresh = std::make_shared<bool>(false);
  auto threads = std::make_shared<int>(0);
  CLI::App* cmd = app.add_subcommand("truth", "Show (computing once, then from the cache) J* and ρ* "
                                              "of a problem instance.");
  cmd->add_option("--problem", *problem, "problem name (`tunebench problems`)")->required();
  cmd->add_option("--instance", *instance, "instance >= 1")->check(CLI::Range(1, 1000))->capture_default_str();
  cmd->add_option("--truth-dir", *dir, "cache folder")->capture_default_str();
  cmd->add_flag("--refresh", *refresh, "recompute and rewrite the cached value");
  cmd->add_option("--threads", *threads, "threads (0: all cores)")->check(CLI::Range(0, 1024));
  cmd->callback([=] {
    const BenchmarkProblem& p = FindProblem(*problem);
    const Config config = InstanceConfig(p, *instance);
    std::string note;
    const GroundTruth t = CachedGroundTruth(config, *dir, ResolveThreads(*threads, "truth"), *refresh, &note);
    if (!note.empty()) std::cout << note << "\n";
    std::vector<std::string> gains;
    for (std::size_t i = 0; i < t.names.size(); ++i) {
      gains.push_back(fmt::format("{} = {:.6g}", t.names[i], t.rho_star[static_cast<Eigen::Index>(i)]));
    }
    std::cout << fmt::format("{} instance {}: J* = {:.10g} at {} ({}; {} experiments{}); key {}\n",
                             p.name, *instance, t.J_star, fmt::join(gains, ", "), t.procedure,
                             t.experiments, t.from_cache ? ", from the cache" : "", t.key);
    *exit_code = kExitOk;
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
    CheckOutputDir(*out, {"landscape.csv", "landscape.json", "config.toml", "gains.csv"});
    const StudySetup setup = BuildSetup(config);
    const Landscape land = ComputeLandscape(*setup.clean_runner, setup.lambda.value,
                                            setup.gains.box, *points, ResolveThreads(*threads, "landscape"),
                                            ReportProgress("landscape", *points * *points));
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
    // The gains' units, as the controller declares them, for the figure's axes.
    std::string gains = "name,unit\n";
    for (std::size_t i = 0; i < setup.gains.names.size(); ++i) {
      gains += CsvField(setup.gains.names[i]) + "," +
               CsvField(i < setup.gains.units.size() ? setup.gains.units[i] : "") + "\n";
    }
    WriteFileAtomically(dir / "gains.csv", gains);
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
