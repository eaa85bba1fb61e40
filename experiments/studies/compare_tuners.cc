#include "experiments/studies/compare_tuners.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <numeric>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

#include "experiments/io/atomic_file.h"
#include "experiments/io/figures.h"
#include "experiments/io/manifest.h"
#include "experiments/tuner_registry.h"
#include "lib/core/random.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

// Times the experiments a tuner runs, so the report can split wall time.
class TimedRunner final : public ExperimentRunner {
 public:
  explicit TimedRunner(std::shared_ptr<const ExperimentRunner> inner) : inner_(std::move(inner)) {}
  int num_samples() const override { return inner_->num_samples(); }
  int num_outputs() const override { return inner_->num_outputs(); }
  double sample_time() const override { return inner_->sample_time(); }
  bool noisy() const override { return inner_->noisy(); }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    const auto start = std::chrono::steady_clock::now();
    inner_->Run(input, trace);
    seconds_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  double seconds() const { return seconds_; }

 private:
  std::shared_ptr<const ExperimentRunner> inner_;
  mutable double seconds_ = 0;  // one runner per tuner run: no sharing across threads
};

class BestSoFar final : public ExperimentObserver {
 public:
  void OnExperiment(const ExperimentRecord& record) override { curve.push_back(record.best_J); }
  std::vector<double> curve;
};

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const double pos = q * (v.size() - 1);
  const std::size_t lo = static_cast<std::size_t>(std::floor(pos));
  const std::size_t hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

std::string Num(double v) { return std::isfinite(v) ? fmt::format("{:.4g}", v) : (v > 0 ? "∞" : "—"); }

std::string Values(const GainVector& v) {
  std::vector<std::string> items;
  for (Eigen::Index i = 0; i < v.size(); ++i) items.push_back(fmt::format("{}", v[i]));
  return fmt::format("{}", fmt::join(items, ","));
}

int Threads(int requested) {
  return requested > 0 ? requested : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

// The set-up compare runs on: with --noise, σ1 = σ2 = noise_fraction × RMS(y) at ρ0.
StudySetup CompareSetup(const Config& base, bool noise, double* sigma) {
  const StudySetup clean = BuildSetup(base);
  *sigma = 0;
  if (!noise) return clean;
  const Trace t = clean.RunClean();
  *sigma = base.compare.noise_fraction * std::sqrt(t.y.squaredNorm() / t.num_samples);
  Config noisy = base;
  noisy.noise.sigma_y = noisy.noise.sigma_ydot = *sigma;
  noisy.cost.lambda = {false, clean.lambda.value};  // λ stays the noise-free calibration's
  StudySetup s = BuildSetup(noisy);
  s.lambda = clean.lambda;
  return s;
}

// One tuner run of repetition r: its own noise stream and tuner seed, the shared start.
CompareRun RunOne(const StudySetup& setup, const std::string& tuner, int r, const GainVector& start,
                  double J0) {
  const Config& config = setup.config;
  CompareRun run;
  run.tuner = tuner;
  run.repetition = r;
  run.rho0 = start;
  run.J0 = J0;
  auto timed = std::make_shared<TimedRunner>(
      setup.RunnerWithNoiseSeed(StreamSeed(config.noise.seed, static_cast<std::uint64_t>(r))));
  Problem problem(timed, setup.lambda.value, setup.gains.box, config.compare.budget);
  BestSoFar best;
  TuneOptions tune;
  tune.budget = config.compare.budget;
  tune.max_iterations = config.compare.budget;  // the budget is the binding limit
  tune.seed = StreamSeed(config.compare.seed ^ 0x5bd1e995ULL, static_cast<std::uint64_t>(r));
  tune.observers = {&best};
  try {
    const TuneSummary s = TunerRegistry::Global().Create(tuner, config)->Tune(problem, start, tune);
    run.reason = ToString(s.reason);
    run.message = s.message;
    run.experiments = s.experiments;
    run.wall_seconds = s.wall_seconds;
    run.best_rho = s.best_rho;
    run.best_J = s.best_J;
  } catch (const std::exception& e) {  // a failed run ends with its reason; the study goes on
    run.reason = "failure";
    run.message = e.what();
    run.experiments = problem.experiments_used();
  }
  run.experiment_seconds = timed->seconds();
  run.best_so_far = best.curve;
  const double last = run.best_so_far.empty() ? std::numeric_limits<double>::infinity()
                                              : run.best_so_far.back();
  run.best_so_far.resize(static_cast<std::size_t>(config.compare.budget), last);
  if (!run.best_rho.size()) run.best_rho = GainVector::Constant(setup.gains.size(), NAN);
  return run;
}

// Every tuner × repetition in parallel; each run writes only its own slot.
std::vector<CompareRun> RunAll(const StudySetup& setup, const std::vector<std::string>& tuners,
                               int threads) {
  const int R = setup.config.compare.repetitions;
  std::vector<GainVector> starts(R);
  std::vector<double> J0(R);
  for (int r = 0; r < R; ++r) {  // every tuner gets the same starts
    Random rng(StreamSeed(setup.config.compare.seed, static_cast<std::uint64_t>(r)));
    starts[r] = setup.gains.DrawStart(rng);
    J0[r] = setup.CleanJ(starts[r]);
  }
  std::vector<CompareRun> runs(tuners.size() * R);
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<std::size_t>(threads));
  const ProgressCallback progress = TerminalProgress("runs");
  std::atomic<int> finished{0};
  std::mutex print;
  tbb::parallel_for(std::size_t{0}, runs.size(), [&](std::size_t i) {
    const int r = static_cast<int>(i % R);
    runs[i] = RunOne(setup, tuners[i / R], r, starts[r], J0[r]);
    const int n = ++finished;
    if (progress) {
      std::lock_guard<std::mutex> lock(print);
      progress(n, static_cast<int>(runs.size()));
    }
  });
  return runs;
}

TunerStatistics Statistics(const CompareResult& result, std::size_t ti, const Config& config,
                           Random& boot_rng) {
  const auto& cmp = config.compare;
  const int R = result.repetitions;
  TunerStatistics st;
  st.tuner = result.tuners[ti];
  std::vector<const CompareRun*> mine;
  for (int r = 0; r < R; ++r) mine.push_back(&result.runs[ti * R + r]);
  for (double bd : cmp.budgets) {
    const int b = std::min(static_cast<int>(bd), cmp.budget);
    std::vector<double> gaps;
    for (const auto* run : mine) gaps.push_back(result.Gap(*run, run->best_so_far[b - 1]));
    st.fixed_budget.push_back({b, Quantile(gaps, 0.5), Quantile(gaps, 0.25), Quantile(gaps, 0.75)});
  }
  std::vector<int> all_hits;
  for (double target : cmp.targets) {
    std::vector<int> hit_at;
    for (const auto* run : mine) {
      int hit = 0;
      for (int e = 0; e < cmp.budget && hit == 0; ++e) {
        if (result.Gap(*run, run->best_so_far[e]) <= target) hit = e + 1;
      }
      hit_at.push_back(hit);
      all_hits.push_back(hit);
    }
    const double success =
        static_cast<double>(std::count_if(hit_at.begin(), hit_at.end(), [](int h) { return h > 0; })) / R;
    std::vector<double> boot;
    for (int bsample = 0; bsample < 1000; ++bsample) {
      std::vector<int> resample;
      for (int r = 0; r < R; ++r) resample.push_back(hit_at[static_cast<std::size_t>(boot_rng.Uniform() * R) % R]);
      boot.push_back(ExpectedRunningTime(resample, cmp.budget));
    }
    st.fixed_target.push_back({target, success, ExpectedRunningTime(hit_at, cmp.budget),
                               Quantile(boot, 0.025), Quantile(boot, 0.975)});
  }
  for (int e = 1; e <= cmp.budget; ++e) {
    st.ecdf.push_back(static_cast<double>(std::count_if(all_hits.begin(), all_hits.end(),
                                                        [e](int h) { return h > 0 && h <= e; })) /
                      all_hits.size());
  }
  for (const auto* run : mine) {
    st.wall_seconds += run->wall_seconds;
    st.experiment_seconds += run->experiment_seconds;
  }
  return st;
}

// J*: the polished grid optimum (two gains), or the best J any run found if that is lower
// (COCO's practice when the optimum is not known in closed form), so gaps are >= 0.
void GroundTruth(CompareResult* result) {
  double J_best_run = std::numeric_limits<double>::infinity();
  for (const auto& run : result->runs) {
    if (!run.best_so_far.empty()) J_best_run = std::min(J_best_run, run.best_so_far.back());
  }
  if (result->landscape) {
    const Landscape& land = *result->landscape;
    result->J_star = std::min(land.best_J, J_best_run);
    result->truth_how = fmt::format(
        "grid: {:.10g} at ρ* = [{}], {} × {} log grid + compass polish, {} experiments; J* is the "
        "lower of it and the best J of any run",
        land.best_J, Values(land.best_rho), static_cast<int>(std::sqrt(land.grid.size())),
        static_cast<int>(std::sqrt(land.grid.size())), land.experiments);
  } else {
    result->J_star = J_best_run;
    result->truth_how = fmt::format(
        "no grid in {} dimensions: J* is the best J of any run (COCO's practice when the optimum "
        "is not known), so the gaps are relative to the best tuner here",
        result->gain_names.size());
  }
}

}  // namespace

double ExpectedRunningTime(const std::vector<int>& hit_at, int budget) {
  double total = 0;
  int successes = 0;
  for (int h : hit_at) {
    if (h > 0) {
      total += h;
      ++successes;
    } else {
      total += budget;
    }
  }
  return successes > 0 ? total / successes : std::numeric_limits<double>::infinity();
}

CompareResult RunCompareStudy(const Config& config, const CompareOptions& options) {
  const auto start_all = std::chrono::steady_clock::now();
  CompareResult result;
  result.repetitions = config.compare.repetitions;
  result.budget = config.compare.budget;
  result.threads = Threads(options.threads);
  const StudySetup setup = CompareSetup(config, options.noise, &result.noise_sigma);
  if (config.compare.tuners.empty()) {  // every registered tuner that can tune this gain space
    for (const std::string& name : TunerRegistry::Global().names()) {
      std::string why;
      if (TunerRegistry::Global().Create(name, config)->Accepts(setup.gains.box, &why)) {
        result.tuners.push_back(name);
      } else {
        result.skipped.push_back(name + ": " + why);
      }
    }
  } else {
    result.tuners = config.compare.tuners;
    for (const auto& name : result.tuners) {  // names and dimensions, before anything runs
      TunerRegistry::Global().CreateFor(name, config, setup.gains.box);
    }
  }
  result.gain_names = setup.gains.names;
  result.lambda = setup.lambda;
  const int g = config.compare.grid_points;
  std::cout << fmt::format("tunebench compare: {} tuners × {} repetitions × {} experiments{}{}\n",
                           result.tuners.size(), result.repetitions, result.budget,
                           options.noise ? fmt::format(", noise σ = {:.3g}", result.noise_sigma) : "",
                           setup.gains.size() == 2 ? fmt::format("; ground truth on a {} × {} grid", g, g) : "");
  if (setup.gains.size() == 2 && setup.gains.box.all_log()) {
    result.landscape = ComputeLandscape(*setup.clean_runner, setup.lambda.value, setup.gains.box,
                                        g, result.threads, TerminalProgress("ground truth"));
  }
  result.runs = RunAll(setup, result.tuners, result.threads);
  GroundTruth(&result);
  Random boot_rng(StreamSeed(config.compare.seed, 0xB007ULL));
  for (std::size_t ti = 0; ti < result.tuners.size(); ++ti) {
    result.statistics.push_back(Statistics(result, ti, config, boot_rng));
  }
  result.wall_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_all).count();
  return result;
}

namespace {

void WriteCurvesAndRuns(const CompareResult& result, const fs::path& out) {
  WriteFileAtomically(out / "curves.csv", [&](std::ostream& s) {
    s << "tuner,repetition,experiments,best_J,gap\n";
    for (const auto& run : result.runs) {
      for (std::size_t e = 0; e < run.best_so_far.size(); ++e) {
        s << fmt::format("{},{},{},{},{}\n", run.tuner, run.repetition, e + 1, run.best_so_far[e],
                         result.Gap(run, run.best_so_far[e]));
      }
    }
  });
  std::string start_cols, best_cols;
  for (const auto& n : result.gain_names) {
    start_cols += "," + n + "0";
    best_cols += ",best_" + n;
  }
  WriteFileAtomically(out / "runs.csv", [&](std::ostream& s) {
    s << "tuner,repetition" << start_cols << ",J0,experiments" << best_cols
      << ",best_J,gap,reason,wall_s,experiment_s,message\n";
    for (const auto& run : result.runs) {
      std::string msg = run.message;
      std::replace(msg.begin(), msg.end(), '"', '\'');
      s << fmt::format("{},{},{},{},{},{},{},{},{},{},{},\"{}\"\n", run.tuner, run.repetition,
                       Values(run.rho0), run.J0, run.experiments, Values(run.best_rho),
                       run.best_so_far.back(), result.Gap(run, run.best_so_far.back()), run.reason,
                       run.wall_seconds, run.experiment_seconds, msg);
    }
  });
}

void WriteStatistics(const CompareResult& result, const fs::path& out) {
  std::ostringstream fb, ft, ecdf;
  fb << "tuner,budget,median_gap,q25_gap,q75_gap\n";
  ft << "tuner,target,success_rate,ert,ert_lo95,ert_hi95\n";
  ecdf << "tuner,experiments,fraction\n";
  for (const TunerStatistics& st : result.statistics) {
    for (const auto& b : st.fixed_budget) {
      fb << fmt::format("{},{},{},{},{}\n", st.tuner, b.budget, b.median, b.q25, b.q75);
    }
    for (const auto& t : st.fixed_target) {
      ft << fmt::format("{},{},{},{},{},{}\n", st.tuner, t.target, t.success_rate, t.ert,
                        t.ert_lo95, t.ert_hi95);
    }
    for (std::size_t e = 0; e < st.ecdf.size(); ++e) {
      ecdf << fmt::format("{},{},{}\n", st.tuner, e + 1, st.ecdf[e]);
    }
  }
  WriteFileAtomically(out / "fixed_budget.csv", fb.str());
  WriteFileAtomically(out / "fixed_target.csv", ft.str());
  WriteFileAtomically(out / "ecdf.csv", ecdf.str());
}

std::string SummaryTables(const CompareResult& result, const Config& config) {
  std::ostringstream r;
  r << "## Fixed budget: median gap [interquartile range] after B experiments\n\n| tuner |";
  for (const auto& b : result.statistics.front().fixed_budget) r << fmt::format(" B = {} |", b.budget);
  r << "\n|---|";
  for (std::size_t i = 0; i < config.compare.budgets.size(); ++i) r << "---|";
  r << "\n";
  for (const auto& st : result.statistics) {
    r << "| " << st.tuner << " |";
    for (const auto& b : st.fixed_budget) r << fmt::format(" {} [{}, {}] |", Num(b.median), Num(b.q25), Num(b.q75));
    r << "\n";
  }
  r << "\n## Fixed target: success rate · ERT in experiments [bootstrap 95 %]\n\n"
       "ERT (COCO): experiments of all runs until they reached the target (their whole budget "
       "when they did not), divided by the number of successes.\n\n| tuner |";
  for (double t : config.compare.targets) r << fmt::format(" gap ≤ {:g} |", t);
  r << "\n|---|";
  for (std::size_t i = 0; i < config.compare.targets.size(); ++i) r << "---|";
  r << "\n";
  for (const auto& st : result.statistics) {
    r << "| " << st.tuner << " |";
    for (const auto& t : st.fixed_target) {
      r << fmt::format(" {:.0f} % · {} [{}, {}] |", 100 * t.success_rate, Num(t.ert), Num(t.ert_lo95), Num(t.ert_hi95));
    }
    r << "\n";
  }
  r << "\n## Time\n\n| tuner | wall time of all its runs [s] | share outside experiments |\n|---|---|---|\n";
  for (const auto& st : result.statistics) {
    r << fmt::format("| {} | {:.2f} | {:.1f} % |\n", st.tuner, st.wall_seconds,
                     st.wall_seconds > 0 ? 100 * (st.wall_seconds - st.experiment_seconds) / st.wall_seconds : 0.0);
  }
  return r.str();
}

std::string Summary(const CompareResult& result, const Config& config, const StudySetup& setup) {
  std::ostringstream md;
  std::vector<std::string> start_box;
  for (int i = 0; i < setup.gains.size(); ++i) {
    start_box.push_back(fmt::format("{} ∈ [{}, {}]", setup.gains.names[static_cast<std::size_t>(i)],
                                    setup.gains.start.lower[i], setup.gains.start.upper[i]));
  }
  md << "# Tuner comparison\n\n"
     << fmt::format("Generated by `tunebench compare` on {} (commit {}). Controller `{}`, gains "
                    "[{}]. {} tuners × {} repetitions, budget {} experiments per run, {}. λ = "
                    "{:.6g} ({}).\n\n",
                    UtcNow(), BuildInfo()["git_commit"].get<std::string>(), setup.controller->name(),
                    fmt::join(result.gain_names, ", "), result.tuners.size(), result.repetitions,
                    result.budget,
                    result.noise_sigma > 0 ? fmt::format("measurement noise σ1 = σ2 = {:.3g}", result.noise_sigma)
                                           : "noise-free",
                    result.lambda.value, result.lambda.how)
     << fmt::format("Ground truth: J* = {:.10g} ({}). Starts ρ0 drawn in {} (the same for every "
                    "tuner). Gap = (J − J*)/(J(ρ0) − J*) of the best J seen.\n\n",
                    result.J_star, result.truth_how, fmt::join(start_box, ", "))
     << (result.skipped.empty() ? std::string()
                                : fmt::format("Not run (they cannot tune these gains): {}.\n\n",
                                              fmt::join(result.skipped, "; ")))
     << SummaryTables(result, config)
     << fmt::format("\nWhole study: {:.1f} s on {} threads.\n\nFiles: `runs.csv`, `curves.csv` "
                    "(best-so-far J after every experiment, long format), `fixed_budget.csv`, "
                    "`fixed_target.csv`, `ecdf.csv`{}; figures `convergence.png`, `ecdf.png`.\n",
                    result.wall_seconds, result.threads, result.landscape ? ", `landscape.csv`" : "");
  return md.str();
}

}  // namespace

void WriteCompareResults(const CompareResult& result, const Config& config,
                         const CompareOptions& options) {
  const fs::path out = options.out_dir;
  const StudySetup setup = BuildSetup(config);  // for names and boxes; runs no experiment but λ's
  WriteCurvesAndRuns(result, out);
  WriteStatistics(result, out);
  if (result.landscape) {
    WriteFileAtomically(out / "landscape.csv", [&](std::ostream& s) { WriteLandscapeCsv(*result.landscape, s); });
  }
  WriteFileAtomically(out / "config.toml", ToToml(config));
  const std::string figures = options.figures ? DrawFigures("plot_compare.py", out.string()) : "not drawn";
  WriteFileAtomically(out / "SUMMARY.md", Summary(result, config, setup));
  nlohmann::json manifest = NewManifest("compare");
  manifest["tuners"] = result.tuners;
  manifest["gain_names"] = result.gain_names;
  manifest["lambda"] = result.lambda.value;
  manifest["J_star"] = result.J_star;
  manifest["J_star_how"] = result.truth_how;
  if (result.landscape) manifest["J_star_grid"] = result.landscape->best_J;
  manifest["noise_sigma"] = result.noise_sigma;
  manifest["threads"] = result.threads;
  manifest["wall_seconds"] = result.wall_seconds;
  manifest["figures"] = figures;
  manifest["finished"] = UtcNow();
  WriteFileAtomically(out / "manifest.json", manifest.dump(2) + "\n");
  std::cout << fmt::format("  done in {:.1f} s; figures: {}; summary: {}\n", result.wall_seconds,
                           figures, (out / "SUMMARY.md").string());
}

int RunCompare(const Config& config, const CompareOptions& options) {
  const CompareResult result = RunCompareStudy(config, options);
  WriteCompareResults(result, config, options);
  return 0;
}

}  // namespace tunebench
