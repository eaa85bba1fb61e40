#include "experiments/studies/compare_tuners.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <iostream>
#include <limits>
#include <map>
#include <mutex>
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

std::uint64_t Mix(const std::string& text, int instance) {
  return StreamSeed(Fnv1a64(text), static_cast<std::uint64_t>(instance));
}

// Runs the tuner's experiments and, beside each, what the grading needs: the noise-free trace
// (a second, uncharged experiment when the problem is noisy) for J and for what the plant
// suffered. Timed, so the report can split wall time. One per tuner run: not shared by threads.
class GradingRunner final : public ExperimentRunner {
 public:
  GradingRunner(std::shared_ptr<const ExperimentRunner> measured,
                std::shared_ptr<const ExperimentRunner> clean, double lambda)
      : measured_(std::move(measured)), clean_(std::move(clean)), lambda_(lambda) {}
  int num_samples() const override { return measured_->num_samples(); }
  int num_outputs() const override { return measured_->num_outputs(); }
  double sample_time() const override { return measured_->sample_time(); }
  bool noisy() const override { return measured_->noisy(); }
  double output_noise_sigma() const override { return measured_->output_noise_sigma(); }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    const auto start = std::chrono::steady_clock::now();
    measured_->Run(input, trace);
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const Trace* clean = trace;
    if (measured_->noisy()) {
      clean_->Run(input, &shadow_);
      clean = &shadow_;
    }
    const int n = clean->num_recorded;
    last_clean_J_ = input.reference == nullptr && clean->status.ok() ? ComputeCost(*clean, lambda_) : kInf;
    if (!clean->status.ok()) ++diverged_;
    if (n > 0) {
      peak_error_ = std::max(peak_error_, clean->y.topRows(n).cwiseAbs().maxCoeff());
      peak_torque_ = std::max(peak_torque_, clean->tau.topRows(n).cwiseAbs().maxCoeff());
    }
  }
  double last_clean_J() const { return last_clean_J_; }
  double seconds() const { return seconds_; }
  int diverged() const { return diverged_; }
  double peak_error() const { return peak_error_; }
  double peak_torque() const { return peak_torque_; }

 private:
  std::shared_ptr<const ExperimentRunner> measured_, clean_;
  double lambda_;
  mutable Trace shadow_;
  mutable double last_clean_J_ = kInf, seconds_ = 0, peak_error_ = 0, peak_torque_ = 0;
  mutable int diverged_ = 0;
};

// After every experiment e: the noise-free J of the recommendation formed from experiments
// 1 … e — the point the tuner would hand over (Problem::Recommend: IFT's iterate, CMA-ES's mean,
// BO's posterior-mean minimiser, ...), or its best measured point while it never recommends
// (Nevergrad's grading) — and the best noise-free J of the evaluated points (the oracle view).
// A tuner recommends after an experiment, before the next one, so entry e is settled when
// experiment e + 1 arrives (or at Finish): at gains an un-injected experiment of the run has
// used (that one included; Ceres's and IFT's iterates mostly are), by that experiment's
// noise-free J — the clean simulation is deterministic, so these are the bits a new run would
// give; otherwise by one uncounted noise-free run, remembered too.
class Recorder final : public ExperimentObserver {
 public:
  Recorder(const GradingRunner& runner, const StudySetup& setup) : runner_(runner), setup_(setup) {}
  void OnExperiment(const ExperimentRecord& r) override {
    const double clean = runner_.last_clean_J();
    if (!r.injected) graded_.emplace(Key(r.rho), clean);
    Settle();
    if (clean < best_clean_) {
      best_clean_ = clean;
      best_rho = r.rho;
    }
    if (!r.injected && r.ok && r.J == r.best_J && r.J < best_measured_) {
      best_measured_ = r.J;
      best_measured_clean_ = clean;
      best_measured_rho_ = r.rho;
    }
    best.push_back(best_clean_);
    recommended.push_back(best_measured_clean_);  // provisional: settled by the next event
    open_ = true;
  }
  void OnRecommendation(const GainVector& rho) override {
    explicit_ = true;
    recommendation_ = rho;
  }
  // Settles the last entry (a recommendation made after the last experiment counts for it).
  void Finish() { Settle(); }
  // The recommendation at the end: the tuner's, or its best measured point.
  GainVector final_recommendation() const { return explicit_ ? recommendation_ : best_measured_rho_; }
  std::vector<double> best, recommended;
  GainVector best_rho;

 private:
  void Settle() {
    if (!open_) return;
    open_ = false;
    if (explicit_) recommended.back() = Grade(recommendation_);
  }
  // The gains' bits: equal keys, equal inputs to the deterministic clean simulation.
  static std::string Key(const GainVector& rho) {
    return std::string(reinterpret_cast<const char*>(rho.data()),
                       static_cast<std::size_t>(rho.size()) * sizeof(double));
  }
  double Grade(const GainVector& rho) {
    const auto [it, inserted] = graded_.try_emplace(Key(rho), 0.0);
    if (inserted) it->second = setup_.CleanJ(rho);
    return it->second;
  }

  const GradingRunner& runner_;
  const StudySetup& setup_;
  // Noise-free J by gains, of the run's experiments and graded recommendations (≤ budget +
  // recommendations entries).
  std::unordered_map<std::string, double> graded_;
  double best_clean_ = kInf, best_measured_ = kInf, best_measured_clean_ = kInf;
  GainVector recommendation_, best_measured_rho_;
  bool explicit_ = false, open_ = false;
};

CompareRun RunOne(const CompareInstance& inst, std::size_t index, const std::string& tuner, int r,
                  const GainVector& start, double J0, std::uint64_t seed) {
  const StudySetup& setup = *inst.setup;
  const Config& config = setup.config;
  CompareRun run;
  run.instance = index;
  run.tuner = tuner;
  run.repetition = r;
  run.rho0 = start;
  run.J0 = J0;
  auto grading = std::make_shared<GradingRunner>(
      setup.RunnerWithNoiseSeed(StreamSeed(config.noise.seed ^ seed, static_cast<std::uint64_t>(r))),
      setup.clean_runner, setup.lambda.value);
  Problem problem(grading, setup.lambda.value, setup.gains.box, inst.budget());
  Recorder recorder(*grading, setup);
  TuneOptions tune;
  tune.budget = inst.budget();
  tune.max_iterations = inst.budget();  // the budget is the binding limit
  tune.seed = StreamSeed(config.compare.seed ^ 0x5bd1e995ULL ^ seed, static_cast<std::uint64_t>(r));
  tune.observers = {&recorder};
  try {
    const TuneSummary s = MakeTuner(tuner, config)->Tune(problem, start, tune);
    run.reason = ToString(s.reason);
    run.message = s.message;
    run.wall_seconds = s.wall_seconds;
  } catch (const std::exception& e) {  // a failed run ends with its reason; the study goes on
    run.reason = "failure";
    run.message = e.what();
  }
  recorder.Finish();
  run.experiments = problem.experiments_used();
  run.experiment_seconds = grading->seconds();
  run.best_clean = recorder.best;
  run.recommended_clean = recorder.recommended;
  const GainVector final_recommendation = recorder.final_recommendation();
  run.recommended = final_recommendation.size() ? final_recommendation : start;
  run.best_rho = recorder.best_rho.size() ? recorder.best_rho : start;
  run.diverged = grading->diverged();
  run.peak_error = grading->peak_error();
  run.peak_torque = grading->peak_torque();
  return run;
}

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
    for (int i : instances) {
      CompareInstance inst;
      inst.problem = p.name;
      inst.base = p.base;
      inst.instance = i;
      Config c = InstanceConfig(p, i, lambda[p.base]);
      c.compare = config.compare;
      if (options.budget_per_gain > 0) {
        if (static_cast<long long>(options.budget_per_gain) * p.dimension > kMaxCompareBudget) {
          throw ConfigError(fmt::format("--budget-per-gain = {} gives problem '{}' ({} gains) a budget of {}: "
                                        "expected at most {} experiments per run",
                                        options.budget_per_gain, p.name, p.dimension,
                                        static_cast<long long>(options.budget_per_gain) * p.dimension,
                                        kMaxCompareBudget));
        }
        c.compare.budget = options.budget_per_gain * p.dimension;
      }
      // Every tuner table of the user's config reaches the instance; the instance keeps its
      // gain space and ρ0 (the problem's), and compare sets budget and seed per run.
      Config::Tuner tuner = config.tuner;
      tuner.gains = c.tuner.gains;
      tuner.initial_gains = c.tuner.initial_gains;
      c.tuner = std::move(tuner);
      inst.setup = std::make_shared<const StudySetup>(BuildSetup(c));
      out.push_back(std::move(inst));
    }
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
  const ProgressCallback progress = TerminalProgress("references");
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
  std::vector<std::vector<GainVector>> starts;
  std::vector<std::vector<double>> J0;
  std::vector<std::uint64_t> seeds;
};

JobList BuildJobs(const Config& config, const CompareResult& result) {
  const int R = config.compare.repetitions;
  JobList list;
  list.starts.resize(result.instances.size());
  list.J0.resize(result.instances.size());
  list.seeds.resize(result.instances.size());
  for (std::size_t k = 0; k < result.instances.size(); ++k) {
    const CompareInstance& inst = result.instances[k];
    // A noise variant is its own problem: its own starts and noise seeds (not its base's).
    list.seeds[k] = inst.problem == "config" ? 0 : Mix(inst.problem, inst.instance);
    for (int r = 0; r < R; ++r) {  // every tuner gets the same starts
      Random rng(StreamSeed(config.compare.seed ^ list.seeds[k], static_cast<std::uint64_t>(r)));
      list.starts[k].push_back(inst.setup->gains.DrawStart(rng));
      list.J0[k].push_back(inst.setup->CleanJ(list.starts[k].back()));
    }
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
  const ProgressCallback progress = TerminalProgress("runs");
  std::atomic<int> finished{0};
  std::mutex print;
  tbb::parallel_for(std::size_t{0}, mine.size(), [&](std::size_t m) {
    const std::size_t i = mine[m];
    const Job& job = list.jobs[i];
    result->runs[i] = RunOne(result->instances[job.instance], job.instance, job.tuner, job.r,
                             list.starts[job.instance][static_cast<std::size_t>(job.r)],
                             list.J0[job.instance][static_cast<std::size_t>(job.r)], list.seeds[job.instance]);
    const int n = ++finished;
    if (progress) {
      std::lock_guard<std::mutex> lock(print);
      progress(n, static_cast<int>(mine.size()));
    }
  });
}

nlohmann::json Numbers(const std::vector<double>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(std::isfinite(x) ? nlohmann::json(x) : nlohmann::json(nullptr));
  return a;
}
std::vector<double> FromNumbers(const nlohmann::json& a) {
  std::vector<double> v;
  for (const auto& x : a) v.push_back(x.is_null() ? kInf : x.get<double>());
  return v;
}
GainVector ToGains(const std::vector<double>& v) {
  return Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size()));
}

// Every run of a merged study, from the shards' files; each job must appear exactly once and
// match the job list (problem, instance, tuner, repetition, start).
void ReadShards(const JobList& list, const CompareOptions& options, CompareResult* result) {
  result->runs.assign(list.jobs.size(), CompareRun{});
  std::vector<int> seen(list.jobs.size(), 0);
  for (const std::string& dir : options.merge_dirs) {
    const fs::path file = fs::path(dir) / "shard_runs.json";
    try {
      std::ifstream in(file);
      if (!in) throw std::runtime_error("missing or unreadable");
      const nlohmann::json j = nlohmann::json::parse(in);
      if (j.at("jobs").get<std::size_t>() != list.jobs.size()) throw std::runtime_error("it belongs to another study (job count)");
      for (const auto& r : j.at("runs")) {
        const std::size_t i = r.at("index").get<std::size_t>();
        if (i >= list.jobs.size()) throw std::runtime_error("a run index is out of range");
        const Job& job = list.jobs[i];
        const CompareInstance& inst = result->instances[job.instance];
        if (r.at("problem") != inst.problem || r.at("instance") != inst.instance ||
            r.at("tuner") != job.tuner || r.at("repetition") != job.r ||
            r.at("J0").get<double>() != list.J0[job.instance][static_cast<std::size_t>(job.r)]) {
          throw std::runtime_error(fmt::format("run {} does not match this study's run {}", i, i));
        }
        CompareRun& run = result->runs[i];
        run.instance = job.instance;
        run.tuner = job.tuner;
        run.repetition = job.r;
        run.rho0 = list.starts[job.instance][static_cast<std::size_t>(job.r)];
        run.J0 = r.at("J0").get<double>();
        run.best_clean = FromNumbers(r.at("best_clean"));
        run.recommended_clean = FromNumbers(r.at("recommended_clean"));
        run.recommended = ToGains(r.at("recommended").get<std::vector<double>>());
        run.best_rho = ToGains(r.at("best_rho").get<std::vector<double>>());
        const std::size_t curve = run.best_clean.size();
        if (run.recommended_clean.size() != curve || curve > static_cast<std::size_t>(inst.budget()) ||
            run.recommended.size() != inst.setup->gains.size() || run.best_rho.size() != inst.setup->gains.size()) {
          throw std::runtime_error(fmt::format("run {}: its curves or gains do not fit this study", i));
        }
        run.experiments = r.at("experiments").get<int>();
        run.reason = r.at("reason").get<std::string>();
        run.message = r.at("message").get<std::string>();
        run.wall_seconds = r.at("wall_seconds").get<double>();
        run.experiment_seconds = r.at("experiment_seconds").get<double>();
        run.diverged = r.at("diverged").get<int>();
        run.peak_error = r.at("peak_error").get<double>();
        run.peak_torque = r.at("peak_torque").get<double>();
        ++seen[i];
      }
    } catch (const std::exception& e) {
      throw ConfigError(fmt::format("compare --merge: cannot use '{}': {}", file.string(), e.what()));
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
  ChooseTuners(config, &result);  // every name and dimension checked before anything runs
  std::cout << fmt::format("tunebench compare: {} tuners × {} problem instances ({} problems) × {} "
                           "repetitions × {} experiments\n",
                           result.tuners.size(), result.instances.size(), result.problems.size(),
                           result.repetitions, result.budget);
  References(&result, options);
  const JobList jobs = BuildJobs(config, result);
  if (!options.merge_dirs.empty()) {
    ReadShards(jobs, options, &result);
  } else {
    RunJobs(jobs, options, &result);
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
    const CompareRun& run = result.runs[i];
    const CompareInstance& inst = result.instances[run.instance];
    runs.push_back({{"index", i}, {"problem", inst.problem}, {"instance", inst.instance},
                    {"tuner", run.tuner}, {"repetition", run.repetition}, {"J0", run.J0},
                    {"best_clean", Numbers(run.best_clean)},
                    {"recommended_clean", Numbers(run.recommended_clean)},
                    {"recommended", std::vector<double>(run.recommended.data(), run.recommended.data() + run.recommended.size())},
                    {"best_rho", std::vector<double>(run.best_rho.data(), run.best_rho.data() + run.best_rho.size())},
                    {"experiments", run.experiments}, {"reason", run.reason}, {"message", run.message},
                    {"wall_seconds", run.wall_seconds}, {"experiment_seconds", run.experiment_seconds},
                    {"diverged", run.diverged}, {"peak_error", run.peak_error}, {"peak_torque", run.peak_torque}});
  }
  return {{"jobs", result.runs.size()}, {"runs", runs}};
}

int RunCompare(const Config& config, const CompareOptions& options) {
  const CompareResult result = RunCompareStudy(config, options);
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
  return 0;
}

}  // namespace tunebench
