// `tunebench compare`: tuners × problem instances × repetitions on one budget, graded the way
// COCO/BBOB, IOHprofiler and Nevergrad grade optimisers (experiments/studies/coco.h,
// docs/tuners.md#grading).
//
// What a run is graded on is what a user would get: the noise-free J of its recommendation
// (the point it would hand over after B experiments, formed from those B), computed beside the
// noisy experiments, not charged to the tuner and not visible to it. The best noise-free J of
// the points it evaluated is kept beside it as the oracle view. Every gap is
// (J − J*)/(J_ref − J*) with J_ref and J* the instance's reference (experiments/suite/
// reference.h): fixed before any run and the same in every study, never lowered by one; a run
// below J* − precision is reported. Beside speed, every run reports what a real plant would
// suffer while being tuned: diverged experiments, the worst constraint error and peak torque.
//
// Two modes: a suite (--suite NAME, or --problems with --instances) of named problems; or, with
// neither, the single problem of the configuration (its scenario, controller and gains),
// instance 1, optionally with --noise.
//
// RunCompareStudy computes (a CompareResult); WriteCompareResults turns it into files.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <fmt/format.h>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "experiments/studies/coco.h"
#include "experiments/suite/reference.h"

namespace tunebench {

struct CompareOptions {
  std::string out_dir = "notebooks-data/results/compare";
  std::string truth_dir = "notebooks-data/results/truth";  // the ground-truth cache
  bool refresh_truth = false;
  bool noise = false;   // single-config mode: noise of compare.noise_fraction × RMS(y) at ρ0
  std::string suite;    // a named suite, or
  std::vector<std::string> problems;  // named problems, with
  std::vector<int> instances;         // their instances ([] = 1)
  int budget_per_gain = 0;  // > 0: each instance's budget is this × its dimension
  int threads = 0;      // 0: all cores; results do not depend on it
  bool figures = true;
  // A cluster: shard K of N runs the runs with index ≡ K (mod N) and writes them raw
  // (shard_runs.json); --merge with the shards' folders grades them all, bit for bit as one run.
  int shard = 0, num_shards = 1;
  std::vector<std::string> merge_dirs;
  // Run records of outside tuners (experiments/studies/run_records.h), graded beside the native
  // runs; with `recorded_only`, no native tuner runs (the records are the whole study).
  std::vector<std::string> external_dirs;
  bool recorded_only = false;
  // The shipped archive's folders (compare --against-archive): records of the study's instances
  // are graded, the archive's other instances passed over.
  std::vector<std::string> archive_dirs;
  std::string archive_out;  // non-empty: the native runs also go here as an archive
  // RunCompare takes `out_dir`/.locks/compare.lock once every name is checked, before anything
  // runs, so two compares never write one folder (the second stops, naming it, or waits).
  bool wait_for_lock = false;
  std::function<void()> on_validated;  // called by RunCompareStudy at that point (may be empty)
};

// One (problem, instance) of the study, with its set-up and reference.
struct CompareInstance {
  std::string problem, base;
  int instance = 1;
  int dimension = 0;
  double noise_sigma = 0;
  std::shared_ptr<const StudySetup> setup;
  InstanceReference reference;  // J_ref, J*, precision: the instance's fixed scale
  // The rank bootstrap's cluster: base problem and instance (a noise variant moves with it).
  std::string cluster() const { return fmt::format("{}#{}", base, instance); }
  int budget() const { return setup->config.compare.budget; }  // experiments per run
  // The finest gap this instance can grade: targets below it are "not gradable".
  double gap_precision() const { return reference.GapPrecision(); }
};

// One experiment of a run, as compare's per-experiment table keeps it.
struct ExperimentRow {
  GainVector rho;
  double J = 0;        // measured (what the tuner saw; noisy on a noisy problem), +∞ if it failed
  double J_clean = 0;  // noise-free J at ρ (uncharged, hidden from the tuner), +∞ if it failed
  bool ok = true;      // the experiment completed
  bool injected = false;  // a reference was injected (IFT's gradient experiments): J is not J(ρ)
};

// One tuner run on one instance.
struct CompareRun {
  std::size_t instance = 0;  // index into CompareResult::instances
  std::string tuner;
  int repetition = 0;
  GainVector rho0;
  double J0 = 0;                        // noise-free J(ρ0), not charged to the tuner
  // After experiment e (index e − 1): the noise-free J of the recommendation formed from e
  // experiments (the primary record) and the best noise-free J among the evaluated points (the
  // oracle view, which the tuner cannot know under noise). +∞ until a finite J.
  std::vector<double> recommended_clean, best_clean;
  GainVector recommended;               // the final recommendation
  GainVector best_rho;                  // the evaluated point of the best noise-free J
  int experiments = 0;
  std::string reason, message;
  double wall_seconds = 0, experiment_seconds = 0;
  int diverged = 0;                     // experiments that did not complete
  double peak_error = 0, peak_torque = 0;  // over every experiment, noise-free
  std::vector<ExperimentRow> rows;      // every experiment, in order
  bool external = false;                // read from a run record (an outside tuner or the archive)
};

struct TunerStatistics {
  std::string problem, tuner;
  // Gaps of the recommendation (median, quartiles) and the oracle's median, after `budget`.
  struct AtBudget { int budget; double median, q25, q75, oracle_median; };
  // On the recommendation; `gradable_runs` = 0: no instance can grade the target (no rate, ERT).
  struct AtTarget { double target; int gradable_runs; double success_rate, ert, ert_lo95, ert_hi95; };
  std::vector<AtBudget> fixed_budget;
  std::vector<AtTarget> fixed_target;
  std::vector<double> ecdf;  // COCO's runtime ECDF over the 51 targets (gradable pairs only)
  double wall_seconds = 0, experiment_seconds = 0;
  double mean_diverged = 0, worst_peak_error = 0, worst_peak_torque = 0;
};

// A ranking scope ("all problems", "dimension 4") ranks the tuners that ran every problem in it
// (common ground); the others are listed as not applicable.
struct RankEntry {
  std::string scope, tuner;
  bool applicable = true;
  int problems = 0;  // problems of the scope this tuner ran
  double area = 0;   // exact area under the pooled runtime ECDF (log experiments), in [0, 1]
  double rank = 0, rank_lo = 0, rank_hi = 0;  // bootstrap 95 % over clusters (base instances)
};

// A point of a run that beats the instance's reference by more than its precision: reported,
// never folded silently (`tunebench reference fold`).
struct ReferenceBeater {
  std::size_t instance = 0;
  std::string tuner;
  int repetition = 0;
  GainVector rho;
  double J = 0;
};

struct CompareResult {
  std::vector<std::string> tuners;
  std::vector<std::string> skipped;   // "tuner on problem: why"
  std::vector<CompareInstance> instances;
  std::vector<std::string> problems;  // distinct, in order
  int repetitions = 0, threads = 0;
  int budget = 0;  // the largest instance budget (budgets may scale with the dimension)
  int budget_per_gain = 0;  // > 0: every instance's budget is this × its dimension
  std::vector<double> targets;        // COCO’s fifths of a decade, 10^2 … 10^-8: 51
  std::vector<CompareRun> runs;
  std::vector<std::size_t> shard_jobs;                        // the runs this process ran
  std::vector<TunerStatistics> statistics;                    // per (problem, tuner)
  std::vector<std::pair<std::string, TunerStatistics>> pooled;  // per ("dim N" | "all", tuner)
  std::vector<RankEntry> ranking;     // every scope: "all problems", then "dimension N"
  std::vector<ReferenceBeater> beaters;
  std::vector<std::string> notes;
  double wall_seconds = 0;
  // (J − J*)/(J_ref − J*) of the run's instance; +∞ for J = +∞.
  double Gap(const CompareRun& run, double J) const;
};

// Instance `instance` of a suite problem as compare meets it: its configuration with the study's
// [compare] and [tuner.*] tables, λ = `lambda` (the problem's calibration), a budget of
// budget_per_gain × dimension when budget_per_gain > 0, else compare.budget. No reference yet.
struct BenchmarkProblem;
CompareInstance SuiteInstance(const Config& config, const BenchmarkProblem& problem, int instance, double lambda,
                              int budget_per_gain);

// compare.budgets below `budget`, then the budget itself: the fixed-budget view's columns.
std::vector<int> Budgets(const Config& config, int budget);

// Runs the study; ConfigError before anything runs for bad names, dimensions, empty suites.
CompareResult RunCompareStudy(const Config& config, const CompareOptions& options);
void WriteCompareResults(const CompareResult& result, const Config& config,
                         const CompareOptions& options);
int RunCompare(const Config& config, const CompareOptions& options);

}  // namespace tunebench
