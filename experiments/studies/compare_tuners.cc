#include "experiments/studies/compare_tuners.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <unordered_map>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include <filesystem>
#include <fstream>

#include <nlohmann/json.hpp>

#include "experiments/setup/threads.h"
#include "experiments/studies/graded_run.h"
#include "experiments/studies/run_records.h"
#include "experiments/io/atomic_file.h"
#include "experiments/io/manifest.h"
#include "experiments/suite/landscape.h"
#include "experiments/suite/problems.h"
#include "experiments/setup/setup.h"
#include "tuners/registry.h"
#include "lib/core/random.h"
#include "lib/sim/cost.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;
constexpr double kInf = std::numeric_limits<double>::infinity();

CompareRun RunOne(const CompareInstance& inst, std::size_t index, const std::string& tuner, const RunStart& start) {
  GradedRun graded(inst, index, tuner, start);
  TuneOptions tune;
  tune.budget = inst.budget();
  tune.max_iterations = inst.budget();  // the budget is the binding limit
  tune.seed = graded.tuner_seed();
  std::string reason, message;
  double wall_seconds = 0;
  try {
    const TuneSummary s = MakeTuner(tuner, inst.setup->config)->Tune(graded.problem(), start.rho0, tune);
    reason = ToString(s.reason);
    message = s.message;
    wall_seconds = s.wall_seconds;
  } catch (const std::exception& e) {  // a failed run ends with its reason; the study goes on
    reason = "failure";
    message = e.what();
  }
  return graded.Finish(std::move(reason), std::move(message), wall_seconds);
}

}  // namespace

CompareInstance SuiteInstance(const Config& config, const BenchmarkProblem& p, int instance, double lambda,
                              int budget_per_gain) {
  CompareInstance inst;
  inst.problem = p.name;
  inst.base = p.base;
  inst.instance = instance;
  Config c = InstanceConfig(p, instance, lambda);
  c.compare = config.compare;
  if (budget_per_gain > 0) {
    if (static_cast<long long>(budget_per_gain) * p.dimension > kMaxCompareBudget) {
      throw ConfigError(fmt::format("--budget-per-gain = {} gives problem '{}' ({} gains) a budget of {}: "
                                    "expected at most {} experiments per run",
                                    budget_per_gain, p.name, p.dimension,
                                    static_cast<long long>(budget_per_gain) * p.dimension, kMaxCompareBudget));
    }
    c.compare.budget = budget_per_gain * p.dimension;
  }
  // Every tuner table of the user's config reaches the instance; the instance keeps its gain
  // space and ρ0 (the problem's), and compare sets budget and seed per run.
  Config::Tuner tuner = config.tuner;
  tuner.gains = c.tuner.gains;
  tuner.initial_gains = c.tuner.initial_gains;
  c.tuner = std::move(tuner);
  inst.setup = std::make_shared<const StudySetup>(BuildSetup(c));
  inst.dimension = inst.setup->gains.size();
  inst.noise_sigma = inst.setup->config.noise.sigma_y;
  return inst;
}

namespace {

// The instances of the study: a suite or named problems, or the configuration's own problem.
std::vector<CompareInstance> Instances(const Config& config, const CompareOptions& options) {
  std::vector<CompareInstance> out;
  std::vector<std::string> problems = options.problems;
  std::vector<int> instances = options.instances.empty() ? std::vector<int>{1} : options.instances;
  if (!options.suite.empty()) {
    const SuiteSelection s = FindSuite(options.suite);
    if (problems.empty()) problems = s.problems;
    if (options.instances.empty()) instances = s.instances;
  }
  if (problems.empty()) {  // the configuration's problem, instance 1
    CompareInstance inst;
    inst.problem = inst.base = "config";
    const StudySetup clean = BuildSetup(config);
    Config c = config;
    c.cost.lambda = {false, clean.lambda.value};
    if (options.noise) {
      const Trace t = clean.RunClean();
      c.noise.sigma_y = c.noise.sigma_ydot =
          config.compare.noise_fraction * std::sqrt(t.y.squaredNorm() / t.y.size());
    }
    if (options.budget_per_gain > 0) {
      const long long budget = static_cast<long long>(options.budget_per_gain) * clean.gains.size();
      if (budget > kMaxCompareBudget) {
        throw ConfigError(fmt::format("--budget-per-gain = {} gives the configuration's problem a budget of {}: "
                                      "expected at most {} experiments per run",
                                      options.budget_per_gain, budget, kMaxCompareBudget));
      }
      c.compare.budget = static_cast<int>(budget);
    }
    inst.setup = std::make_shared<const StudySetup>(BuildSetup(c));
    out.push_back(std::move(inst));
  }
  std::map<std::string, double> lambda;  // per problem, from its instance 1
  for (const std::string& name : problems) {
    const BenchmarkProblem& p = FindProblem(name);
    if (!lambda.count(p.base)) lambda[p.base] = ProblemLambda(p);
    for (int i : instances) out.push_back(SuiteInstance(config, p, i, lambda[p.base], options.budget_per_gain));
  }
  for (CompareInstance& inst : out) {
    inst.dimension = inst.setup->gains.size();
    inst.noise_sigma = inst.setup->config.noise.sigma_y;
  }
  return out;
}

// Which tuners run: the named ones (each must accept at least one instance), or every registered
// tuner that accepts at least one. Pairs a tuner cannot tune are listed, not run.
void ChooseTuners(const Config& config, CompareResult* result) {
  const bool all = config.compare.tuners.empty();
  const std::vector<std::string> names = all ? Tuners().names() : config.compare.tuners;
  for (const std::string& name : names) {
    const auto tuner = MakeTuner(name, config, "compare.tuners");  // validates the name
    int accepted = 0;
    std::string why;
    for (const CompareInstance& inst : result->instances) {
      if (tuner->Accepts(inst.setup->gains.box, &why)) ++accepted;
    }
    if (accepted == 0) {
      if (!all) throw ConfigError(fmt::format("tuner '{}' cannot tune any problem of this study: {}", name, why));
      result->skipped.push_back(fmt::format("{}: {}", name, why));
      continue;
    }
    if (std::find(result->tuners.begin(), result->tuners.end(), name) != result->tuners.end()) {
      throw ConfigError(fmt::format("compare.tuners names '{}' twice", name));
    }
    result->tuners.push_back(name);
    if (accepted < static_cast<int>(result->instances.size())) {
      result->skipped.push_back(fmt::format("{} on the problems it cannot tune: {}", name, why));
    }
  }
  if (result->tuners.empty()) throw ConfigError("compare: no tuner can tune these problems");
}

// The fixed scale of every instance: the shipped reference (noise variants share their base
// problem's), or a local campaign cached in the truth folder.
void References(CompareResult* result, const CompareOptions& options) {
  const ProgressCallback progress = ReportProgress("references", static_cast<int>(result->instances.size()));
  int done = 0;
  for (CompareInstance& inst : result->instances) {
    std::string note;
    inst.reference = ResolveReference(inst.base, inst.instance, inst.setup->config, options.truth_dir,
                                      result->threads, options.refresh_truth, &note);
    if (!note.empty()) result->notes.push_back(note);
    if (inst.reference.names != inst.setup->gains.names) {
      throw ConfigError(fmt::format("the reference of {} instance {} names the gains [{}], the instance [{}]",
                                    inst.problem, inst.instance, fmt::join(inst.reference.names, ", "),
                                    fmt::join(inst.setup->gains.names, ", ")));
    }
    if (progress) progress(++done, static_cast<int>(result->instances.size()));
  }
}

struct Job {
  std::size_t instance;
  std::string tuner;
  int r;
};
// The study's runs in a fixed order (instance, tuner, repetition), with their shared starts.
struct JobList {
  std::vector<Job> jobs;
  std::vector<std::vector<RunStart>> starts;  // per instance, per repetition
};

JobList BuildJobs(const Config& config, const CompareResult& result, bool native_runs) {
  const int R = config.compare.repetitions;
  JobList list;
  list.starts.resize(result.instances.size());
  for (std::size_t k = 0; k < result.instances.size(); ++k) {
    const CompareInstance& inst = result.instances[k];
    // A noise variant is its own problem: its own starts and noise seeds (not its base's).
    for (int r = 0; r < R; ++r) list.starts[k].push_back(DrawRunStart(inst, r, config.compare.seed));
    if (!native_runs) continue;
    for (const std::string& tuner : result.tuners) {
      std::string why;
      if (!MakeTuner(tuner, config)->Accepts(inst.setup->gains.box, &why)) continue;
      for (int r = 0; r < R; ++r) list.jobs.push_back({k, tuner, r});
    }
  }
  return list;
}

// Runs the jobs of this shard (index ≡ shard mod num_shards), in parallel, each into its slot.
void RunJobs(const JobList& list, const CompareOptions& options, CompareResult* result) {
  std::vector<std::size_t> mine;
  for (std::size_t i = 0; i < list.jobs.size(); ++i) {
    if (static_cast<int>(i % static_cast<std::size_t>(options.num_shards)) == options.shard) mine.push_back(i);
  }
  result->runs.resize(list.jobs.size());
  result->shard_jobs = mine;
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<std::size_t>(result->threads));
  const ProgressCallback progress = ReportProgress("runs", static_cast<int>(mine.size()));
  std::atomic<int> finished{0};
  tbb::parallel_for(std::size_t{0}, mine.size(), [&](std::size_t m) {
    const std::size_t i = mine[m];
    const Job& job = list.jobs[i];
    result->runs[i] = RunOne(result->instances[job.instance], job.instance, job.tuner,
                             list.starts[job.instance][static_cast<std::size_t>(job.r)]);
    const int n = ++finished;
    if (progress) progress(n, static_cast<int>(mine.size()));  // thread-safe (io/progress.h)
  });
}

// Every run of a merged study, from the shards' files; each job must appear exactly once and
// match the job list (problem, instance, tuner, repetition, start), every value verified
// (RunFromJson) and the graded points re-simulated.
void ReadShards(const JobList& list, const CompareOptions& options, CompareResult* result) {
  result->runs.assign(list.jobs.size(), CompareRun{});
  std::vector<int> seen(list.jobs.size(), 0);
  // The most a shard can hold: every run of the study, and its config (≤ the config limit).
  std::uintmax_t limit = 2u << 20;
  for (const Job& job : list.jobs) {
    const CompareInstance& inst = result->instances[job.instance];
    limit += MaxRunJsonBytes(inst.budget(), inst.dimension);
  }
  for (const std::string& dir : options.merge_dirs) {
    const fs::path file = fs::path(dir) / "shard_runs.json";
    std::vector<std::size_t> mine;  // the runs of this file
    try {
      const nlohmann::json j = nlohmann::json::parse(ReadRegularFile(file, static_cast<std::size_t>(limit), "shard file"));
      if (!j.is_object() || !j.at("jobs").is_number_unsigned() || j.at("jobs").get<std::size_t>() != list.jobs.size()) {
        throw std::runtime_error("it belongs to another study (job count)");
      }
      if (!j.at("runs").is_array()) throw std::runtime_error("'runs' is not an array");
      for (const auto& r : j.at("runs")) {
        if (!r.is_object() || !r.at("index").is_number_unsigned()) throw std::runtime_error("a run has no index");
        const std::size_t i = r.at("index").get<std::size_t>();
        if (i >= list.jobs.size()) throw std::runtime_error("a run index is out of range");
        const Job& job = list.jobs[i];
        const CompareInstance& inst = result->instances[job.instance];
        try {
          CompareRun run = RunFromJson(r, inst, job.instance, list.starts[job.instance][static_cast<std::size_t>(job.r)]);
          if (run.tuner != job.tuner) throw std::runtime_error(fmt::format("its tuner is '{}', expected '{}'", run.tuner, job.tuner));
          result->runs[i] = std::move(run);
        } catch (const std::exception& e) {
          throw std::runtime_error(fmt::format("run {} ({} on {} instance {}, repetition {}): {}", i, job.tuner,
                                               inst.problem, inst.instance, job.r, e.what()));
        }
        ++seen[i];
        mine.push_back(i);
      }
      std::vector<const CompareRun*> runs;  // this file's runs, not copied
      for (std::size_t i : mine) runs.push_back(&result->runs[i]);
      VerifyRuns(runs, *result, "its graded points");
    } catch (const std::exception& e) {
      // A damaged or forged shard is a damaged file (exit 3), not bad flags.
      throw DamagedFileError(fmt::format("compare --merge: cannot use '{}': {}", file.string(), e.what()));
    }
  }
  for (std::size_t i = 0; i < seen.size(); ++i) {
    if (seen[i] != 1) {
      throw ConfigError(fmt::format("compare --merge: run {} ({} on {} instance {}, repetition {}) is "
                                    "in {} of the shard folders: expected exactly one",
                                    i, list.jobs[i].tuner, result->instances[list.jobs[i].instance].problem,
                                    result->instances[list.jobs[i].instance].instance, list.jobs[i].r, seen[i]));
    }
  }
}

// Points below J* − precision: reported (the reference is never lowered by a study).
void FindBeaters(CompareResult* result) {
  for (const CompareRun& run : result->runs) {
    const CompareInstance& inst = result->instances[run.instance];
    const double floor = inst.reference.J_star - inst.reference.precision;
    if (!run.best_clean.empty() && run.best_clean.back() < floor) {
      result->beaters.push_back({run.instance, run.tuner, run.repetition, run.best_rho, run.best_clean.back()});
    }
  }
}

// The q-quantile with linear interpolation; +∞ values sort last and an interpolation that
// touches one is +∞ (never ∞ − ∞).
double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return kInf;
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  const double w = pos - static_cast<double>(lo);
  if (w == 0 || v[lo] == v[hi]) return v[lo];
  if (!std::isfinite(v[hi])) return kInf;
  return v[lo] + w * (v[hi] - v[lo]);
}

}  // namespace

std::vector<int> Budgets(const Config& config, int budget) {
  std::vector<int> out;
  for (double b : config.compare.budgets) {
    if (b < budget) out.push_back(static_cast<int>(b));
  }
  out.push_back(budget);
  return out;
}

namespace {

// The primary record: the recommendation's gap after each experiment.
CocoRun ToCoco(const CompareResult& result, const CompareRun& run) {
  CocoRun c;
  for (double J : run.recommended_clean) c.gap.push_back(result.Gap(run, J));
  return c;
}

// A value after `b` experiments of a per-experiment curve (its last value if it stopped early).
double At(const std::vector<double>& curve, int b) {
  if (curve.empty()) return kInf;
  return curve[static_cast<std::size_t>(std::min<int>(b, static_cast<int>(curve.size())) - 1)];
}

// Clusters of the runs (by base instance) for a bootstrap: resampling clusters keeps a noise
// variant with its instance and the repetitions of one instance together.
std::vector<std::vector<const CompareRun*>> Clusters(const CompareResult& result,
                                                     const std::vector<const CompareRun*>& runs) {
  std::vector<std::string> names;
  std::vector<std::vector<const CompareRun*>> out;
  for (const CompareRun* run : runs) {
    const std::string name = result.instances[run->instance].cluster();
    const auto it = std::find(names.begin(), names.end(), name);
    if (it == names.end()) {
      names.push_back(name);
      out.push_back({run});
    } else {
      out[static_cast<std::size_t>(it - names.begin())].push_back(run);
    }
  }
  return out;
}

bool Gradable(const CompareResult& result, const CompareRun& run, double target) {
  return target >= result.instances[run.instance].gap_precision();
}

TunerStatistics Statistics(const CompareResult& result, const std::vector<const CompareRun*>& runs,
                           const std::vector<EcdfContribution>& contributions, const Config& config,
                           Random& boot) {
  TunerStatistics st;
  const int budget = result.instances[runs.front()->instance].budget();  // one per problem and dimension
  for (const int b : Budgets(config, budget)) {
    std::vector<double> rec, oracle;
    for (const CompareRun* run : runs) {
      rec.push_back(result.Gap(*run, At(run->recommended_clean, b)));
      oracle.push_back(result.Gap(*run, At(run->best_clean, b)));
    }
    st.fixed_budget.push_back({b, Quantile(rec, 0.5), Quantile(rec, 0.25), Quantile(rec, 0.75), Quantile(oracle, 0.5)});
  }
  for (double target : config.compare.targets) {
    std::vector<const CompareRun*> gradable;
    for (const CompareRun* run : runs) {
      if (Gradable(result, *run, target)) gradable.push_back(run);
    }
    TunerStatistics::AtTarget at{target, static_cast<int>(gradable.size()), 0, kInf, kInf, kInf};
    if (!gradable.empty()) {
      std::vector<CocoRun> coco;
      for (const CompareRun* run : gradable) coco.push_back(ToCoco(result, *run));
      const auto clusters = Clusters(result, gradable);
      std::vector<double> bootstrap;
      for (int s = 0; s < 1000; ++s) {
        std::vector<CocoRun> resample;
        for (std::size_t c = 0; c < clusters.size(); ++c) {
          for (const CompareRun* run : clusters[static_cast<std::size_t>(boot.Uniform() * clusters.size()) % clusters.size()]) {
            resample.push_back(ToCoco(result, *run));
          }
        }
        bootstrap.push_back(ExpectedRunningTime(resample, target));
      }
      const double hits = static_cast<double>(std::count_if(coco.begin(), coco.end(), [&](const CocoRun& c) { return HitAt(c, target) > 0; }));
      at.success_rate = hits / coco.size();
      at.ert = ExpectedRunningTime(coco, target);
      at.ert_lo95 = Quantile(bootstrap, 0.025);
      at.ert_hi95 = Quantile(bootstrap, 0.975);
    }
    st.fixed_target.push_back(at);
  }
  std::vector<const EcdfContribution*> mine;
  for (const CompareRun* run : runs) mine.push_back(&contributions[static_cast<std::size_t>(run - result.runs.data())]);
  st.ecdf = RuntimeEcdf(mine, budget);
  for (const CompareRun* run : runs) {
    st.wall_seconds += run->wall_seconds;
    st.experiment_seconds += run->experiment_seconds;
    st.mean_diverged += static_cast<double>(run->diverged) / runs.size();
    st.worst_peak_error = std::max(st.worst_peak_error, run->peak_error);
    st.worst_peak_torque = std::max(st.worst_peak_torque, run->peak_torque);
  }
  return st;
}

// Every run's share of the runtime ECDFs: its recommendation's hits over the targets its
// instance can grade, with simulated restarts drawn from the same tuner's runs on the same
// instance. A run's seed is its identity (problem, instance, tuner, repetition), so a run has
// the same share in every study that holds its repetitions.
std::vector<EcdfContribution> Contributions(const CompareResult& result) {
  EcdfRuns in;
  std::vector<std::string> groups;
  for (const CompareRun& run : result.runs) {
    const CompareInstance& inst = result.instances[run.instance];
    const std::string group = fmt::format("{}#{}#{}", inst.problem, inst.instance, run.tuner);
    auto it = std::find(groups.begin(), groups.end(), group);
    if (it == groups.end()) it = groups.insert(groups.end(), group);
    std::vector<double> targets;
    for (double t : result.targets) {
      if (Gradable(result, run, t)) targets.push_back(t);
    }
    in.Add(ToCoco(result, run), static_cast<int>(it - groups.begin()), std::move(targets),
           StreamSeed(Fnv1a64(group), static_cast<std::uint64_t>(run.repetition)), inst.budget());
  }
  return EcdfContributions(in);
}

// A ranking scope: its name and its problems.
using RankScope = std::pair<std::string, std::vector<std::string>>;

// "all problems", then, when the problems differ in dimension, one scope per dimension.
std::vector<RankScope> RankScopes(const CompareResult& result) {
  std::vector<RankScope> scopes = {{"all problems", result.problems}};
  std::vector<int> dims;
  for (const CompareInstance& inst : result.instances) {
    if (std::find(dims.begin(), dims.end(), inst.dimension) == dims.end()) dims.push_back(inst.dimension);
  }
  std::sort(dims.begin(), dims.end());
  if (dims.size() > 1) {
    for (int d : dims) {
      std::vector<std::string> problems;
      for (const std::string& p : result.problems) {
        for (const CompareInstance& inst : result.instances) {
          if (inst.problem == p && inst.dimension == d) {
            problems.push_back(p);
            break;
          }
        }
      }
      scopes.emplace_back(fmt::format("dimension {}", d), problems);
    }
  }
  return scopes;
}

// The scope's clusters (base instances), in the instances' order.
std::vector<std::string> ScopeClusters(const CompareResult& result, const std::vector<std::string>& problems) {
  std::vector<std::string> clusters;
  for (const CompareInstance& inst : result.instances) {
    if (std::find(problems.begin(), problems.end(), inst.problem) != problems.end() &&
        std::find(clusters.begin(), clusters.end(), inst.cluster()) == clusters.end()) {
      clusters.push_back(inst.cluster());
    }
  }
  return clusters;
}

// The tuners that ran every problem of the scope (common ground); each other tuner is appended
// to result->ranking as not applicable, with the number of the scope's problems it ran.
std::vector<std::string> TunersOnCommonGround(const RankScope& scope, CompareResult* result) {
  const auto& [name, problems] = scope;
  std::vector<std::string> ranked;
  for (const std::string& tuner : result->tuners) {
    int ran = 0;
    for (const std::string& p : problems) {
      bool has = false;
      for (const CompareRun& run : result->runs) has = has || (run.tuner == tuner && result->instances[run.instance].problem == p);
      ran += has ? 1 : 0;
    }
    if (ran == static_cast<int>(problems.size())) {
      ranked.push_back(tuner);
    } else {
      RankEntry na;
      na.scope = name;
      na.tuner = tuner;
      na.applicable = false;
      na.problems = ran;
      result->ranking.push_back(na);
    }
  }
  return ranked;
}

// by[t][c]: the contributions of ranked tuner t's runs on cluster c of a scope.
using ContributionsByTunerAndCluster = std::vector<std::vector<std::vector<const EcdfContribution*>>>;

ContributionsByTunerAndCluster ScopeContributions(const std::vector<EcdfContribution>& contributions,
                                                  const CompareResult& result,
                                                  const std::vector<std::string>& problems,
                                                  const std::vector<std::string>& ranked,
                                                  const std::vector<std::string>& clusters) {
  ContributionsByTunerAndCluster by(ranked.size(), std::vector<std::vector<const EcdfContribution*>>(clusters.size()));
  for (std::size_t i = 0; i < result.runs.size(); ++i) {
    const CompareRun& run = result.runs[i];
    if (std::find(problems.begin(), problems.end(), result.instances[run.instance].problem) == problems.end()) continue;
    const auto t = std::find(ranked.begin(), ranked.end(), run.tuner);
    if (t == ranked.end()) continue;
    const auto c = std::find(clusters.begin(), clusters.end(), result.instances[run.instance].cluster());
    by[static_cast<std::size_t>(t - ranked.begin())][static_cast<std::size_t>(c - clusters.begin())].push_back(&contributions[i]);
  }
  return by;
}

// Per tuner: the area under the ECDF pooled over the picked clusters (a cluster drawn twice
// counts twice).
std::vector<double> PooledAreas(const ContributionsByTunerAndCluster& by, const std::vector<std::size_t>& picks) {
  std::vector<double> out;
  for (const auto& tuner : by) {
    std::vector<const EcdfContribution*> pooled;
    for (std::size_t c : picks) pooled.insert(pooled.end(), tuner[c].begin(), tuner[c].end());
    out.push_back(EcdfArea(pooled));
  }
  return out;
}

// 1 + the number of larger areas: ties share the better rank.
std::vector<double> RanksOfAreas(const std::vector<double>& a) {
  std::vector<double> r(a.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    r[i] = 1;
    for (std::size_t j = 0; j < a.size(); ++j) r[i] += a[j] > a[i] ? 1 : 0;
  }
  return r;
}

// The scope's ranked tuners, best first: the rank on every cluster and its 95 % interval from
// resampling the clusters with replacement 500 times.
std::vector<RankEntry> RankedEntries(const std::string& scope, int num_problems,
                                     const std::vector<std::string>& ranked, std::size_t num_clusters,
                                     const ContributionsByTunerAndCluster& by, Random& boot) {
  std::vector<std::size_t> all(num_clusters);
  for (std::size_t k = 0; k < all.size(); ++k) all[k] = k;
  const std::vector<double> area = PooledAreas(by, all), rank = RanksOfAreas(area);
  std::vector<std::vector<double>> samples(ranked.size());
  for (int s = 0; s < 500 && num_clusters > 0; ++s) {
    std::vector<std::size_t> picks;
    for (std::size_t k = 0; k < num_clusters; ++k) picks.push_back(static_cast<std::size_t>(boot.Uniform() * num_clusters) % num_clusters);
    const std::vector<double> r = RanksOfAreas(PooledAreas(by, picks));
    for (std::size_t t = 0; t < r.size(); ++t) samples[t].push_back(r[t]);
  }
  std::vector<RankEntry> entries;
  for (std::size_t t = 0; t < ranked.size(); ++t) {
    entries.push_back({scope, ranked[t], true, num_problems, area[t], rank[t],
                       Quantile(samples[t], 0.025), Quantile(samples[t], 0.975)});
  }
  std::stable_sort(entries.begin(), entries.end(), [](const RankEntry& a, const RankEntry& b) { return a.rank < b.rank; });
  return entries;
}

// Ranks per scope ("all problems", each dimension) by the area under the ECDF pooled over the
// scope's problems, among the tuners that ran every problem of the scope (common ground); the
// others are listed as not applicable. Intervals by resampling the scope's clusters (base
// instances) with replacement 500 times.
void Rank(const std::vector<EcdfContribution>& contributions, CompareResult* result, Random& boot) {
  for (const RankScope& scope : RankScopes(*result)) {
    const auto& [name, problems] = scope;
    const std::vector<std::string> clusters = ScopeClusters(*result, problems);
    const std::vector<std::string> ranked = TunersOnCommonGround(scope, result);
    const ContributionsByTunerAndCluster by = ScopeContributions(contributions, *result, problems, ranked, clusters);
    const std::vector<RankEntry> entries =
        RankedEntries(name, static_cast<int>(problems.size()), ranked, clusters.size(), by, boot);
    // Ranked tuners first, then the scope's not-applicable ones (already appended above).
    auto first_na = std::find_if(result->ranking.begin(), result->ranking.end(), [&](const RankEntry& e) { return e.scope == name; });
    result->ranking.insert(first_na, entries.begin(), entries.end());
  }
}

void AllStatistics(const Config& config, CompareResult* result) {
  Random boot(StreamSeed(config.compare.seed, 0xB007ULL));
  const std::vector<EcdfContribution> contributions = Contributions(*result);
  for (const std::string& problem : result->problems) {
    for (const std::string& tuner : result->tuners) {
      std::vector<const CompareRun*> mine;
      for (const CompareRun& run : result->runs) {
        if (run.tuner == tuner && result->instances[run.instance].problem == problem) mine.push_back(&run);
      }
      if (mine.empty()) continue;
      TunerStatistics st = Statistics(*result, mine, contributions, config, boot);
      st.problem = problem;
      st.tuner = tuner;
      result->statistics.push_back(std::move(st));
    }
  }
  std::vector<int> dims;
  for (const CompareInstance& inst : result->instances) {
    if (std::find(dims.begin(), dims.end(), inst.dimension) == dims.end()) dims.push_back(inst.dimension);
  }
  std::sort(dims.begin(), dims.end());
  for (int d : dims) {
    for (const std::string& tuner : result->tuners) {
      std::vector<const CompareRun*> mine;
      for (const CompareRun& run : result->runs) {
        if (run.tuner == tuner && result->instances[run.instance].dimension == d) mine.push_back(&run);
      }
      if (mine.empty()) continue;
      TunerStatistics st = Statistics(*result, mine, contributions, config, boot);
      st.problem = fmt::format("dimension {}", d);
      st.tuner = tuner;
      result->pooled.emplace_back(st.problem, std::move(st));
    }
  }
  Rank(contributions, result, boot);
}

}  // namespace

double CompareResult::Gap(const CompareRun& run, double J) const {
  const InstanceReference& ref = instances[run.instance].reference;
  if (!(J < kInf)) return kInf;  // no finite J (yet): worse than every target
  return (J - ref.J_star) / (ref.J_ref - ref.J_star);
}

CompareResult RunCompareStudy(const Config& config, const CompareOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  CompareResult result;
  result.repetitions = config.compare.repetitions;
  result.budget = 0;
  result.budget_per_gain = options.budget_per_gain;
  result.threads = ResolveThreads(options.threads, "compare");
  result.targets = CocoTargets();
  result.instances = Instances(config, options);
  if (result.instances.empty()) throw ConfigError("compare: the selection holds no problem instance");
  for (const CompareInstance& inst : result.instances) result.budget = std::max(result.budget, inst.budget());
  for (const CompareInstance& inst : result.instances) {
    if (std::find(result.problems.begin(), result.problems.end(), inst.problem) == result.problems.end()) {
      result.problems.push_back(inst.problem);
    }
  }
  if (!options.recorded_only) ChooseTuners(config, &result);  // every name and dimension checked before anything runs
  if (options.on_validated) options.on_validated();
  std::cout << fmt::format("tunebench compare: {} tuners × {} problem instances ({} problems) × {} "
                           "repetitions × {} experiments\n",
                           result.tuners.size(), result.instances.size(), result.problems.size(),
                           result.repetitions, result.budget);
  References(&result, options);
  const JobList jobs = BuildJobs(config, result, !options.recorded_only);
  if (!options.merge_dirs.empty()) {
    ReadShards(jobs, options, &result);
  } else {
    RunJobs(jobs, options, &result);
  }
  if (!options.archive_dirs.empty()) {
    const std::size_t runs = result.runs.size();
    AddRecordedRuns(options.archive_dirs, "the archive", config.compare.seed, jobs.starts, &result, true);
    std::cout << fmt::format("  + {} archived runs of {} tuners (from {})\n", result.runs.size() - runs,
                             result.tuners.size(), fmt::join(options.archive_dirs, ", "));
    if (result.runs.size() == runs) {
      throw ConfigError(fmt::format("the archive ({}) holds no run of this study's instances", fmt::join(options.archive_dirs, ", ")));
    }
  }
  if (!options.external_dirs.empty() && options.num_shards == 1) {
    const std::size_t native = result.tuners.size(), runs = result.runs.size();
    AddRecordedRuns(options.external_dirs, "compare --external", config.compare.seed, jobs.starts, &result);
    std::cout << fmt::format("  + {} recorded tuners ({} runs from {}): {}\n", result.tuners.size() - native,
                             result.runs.size() - runs, fmt::join(options.external_dirs, ", "),
                             fmt::join(result.tuners.begin() + static_cast<std::ptrdiff_t>(native), result.tuners.end(), ", "));
  }
  if (options.num_shards > 1) {  // one shard's runs: written raw, graded when merged
    result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    return result;
  }
  FindBeaters(&result);
  AllStatistics(config, &result);
  result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return result;
}

static nlohmann::json ShardRunsJson(const CompareResult& result) {
  nlohmann::json runs = nlohmann::json::array();
  for (std::size_t i : result.shard_jobs) {
    nlohmann::json run = RunToJson(result.runs[i], result.instances[result.runs[i].instance]);
    run["index"] = i;
    runs.push_back(std::move(run));
  }
  return {{"jobs", result.runs.size()}, {"runs", runs}};
}

int RunCompare(const Config& config, const CompareOptions& options) {
  std::optional<FileLock> lock;
  CompareOptions locked = options;
  locked.on_validated = [&] {
    lock.emplace(fs::path(options.out_dir) / ".locks" / "compare.lock", options.wait_for_lock,
                 fmt::format("the compare folder '{}'", options.out_dir));
  };
  const CompareResult result = RunCompareStudy(config, locked);
  if (options.num_shards > 1) {
    nlohmann::json j = ShardRunsJson(result);
    j["shard"] = options.shard;
    j["num_shards"] = options.num_shards;
    j["config_toml"] = ToToml(config);
    j["finished"] = UtcNow();
    WriteFileAtomically(fs::path(options.out_dir) / "shard_runs.json", j.dump() + "\n");
    std::cout << fmt::format("  shard {}/{}: {} of {} runs in {:.1f} s; merge the shards' folders with "
                             "`tunebench compare <same flags> --merge DIR...`\n",
                             options.shard, options.num_shards, result.shard_jobs.size(),
                             result.runs.size(), result.wall_seconds);
    return 0;
  }
  WriteCompareResults(result, config, options);
  if (!options.archive_out.empty()) WriteRunArchive(result, options.archive_out);
  return 0;
}

}  // namespace tunebench
