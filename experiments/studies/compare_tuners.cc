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
#include <nlohmann/json.hpp>

#include "experiments/io/atomic_file.h"
#include "experiments/io/figures.h"
#include "experiments/io/manifest.h"
#include "experiments/studies/landscape.h"
#include "experiments/tuner_registry.h"
#include "lib/control/robust_controller.h"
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

int RunCompare(const Config& base, const CompareOptions& options) {
  Config config = base;
  const auto& cmp = config.compare;
  const fs::path out = options.out_dir;
  const int threads = options.threads > 0 ? options.threads
                                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const auto start_all = std::chrono::steady_clock::now();
  std::vector<std::string> tuners = cmp.tuners.empty() ? TunerRegistry::Global().names() : cmp.tuners;
  for (const auto& name : tuners) TunerRegistry::Global().Create(name, config);  // validates names

  const LambdaChoice lambda = ResolveLambda(config);
  const Scenario scenario = BuildScenario(config);
  const GainVector paper_rho0 = BuildInitialGains(config);
  double sigma = 0;
  if (options.noise) {
    // σ as a fraction of y's RMS at the paper's ρ0, noise-free.
    const Experiment clean(scenario, std::make_shared<RobustController>(scenario.system),
                           BuildSimulationOptions(config));
    ExperimentInput in;
    in.gains = paper_rho0;
    const Trace t = clean.Run(in);
    sigma = cmp.noise_fraction * std::sqrt(t.y.squaredNorm() / t.num_samples);
    config.noise.sigma_y = config.noise.sigma_ydot = sigma;
  }
  const SimulationOptions sim = BuildSimulationOptions(config);
  auto experiment = std::make_shared<const Experiment>(
      scenario, std::make_shared<RobustController>(scenario.system), sim);
  const auto runner = MakeSimulatedRunner(experiment);
  // The ground truth is the noise-free J (for noisy studies, the criterion the tuners estimate).
  Config clean_config = config;
  clean_config.noise.sigma_y = clean_config.noise.sigma_ydot = 0;
  const auto clean_runner = MakeSimulatedRunner(std::make_shared<const Experiment>(
      scenario, std::make_shared<RobustController>(scenario.system), BuildSimulationOptions(clean_config)));
  const GainBox box = BuildGainBox(config);

  std::cout << fmt::format("tunebench compare: {} tuners × {} repetitions × {} experiments{}; "
                           "ground truth on a {} × {} grid\n",
                           tuners.size(), cmp.repetitions, cmp.budget,
                           options.noise ? fmt::format(", noise σ = {:.3g}", sigma) : "",
                           cmp.grid_points, cmp.grid_points);
  const Landscape land = ComputeLandscape(*clean_runner, lambda.value, box, cmp.grid_points, threads);

  // Starts: repetition r's ρ0 is log-uniform in the start box from stream (seed, r); every
  // tuner gets the same starts.
  const int R = cmp.repetitions;
  std::vector<GainVector> starts(R);
  std::vector<double> J0(R);
  for (int r = 0; r < R; ++r) {
    Random rng(StreamSeed(cmp.seed, static_cast<std::uint64_t>(r)));
    starts[r].resize(2);
    starts[r] << std::exp(rng.Uniform(std::log(cmp.start_box_kp[0]), std::log(cmp.start_box_kp[1]))),
        std::exp(rng.Uniform(std::log(cmp.start_box_kd[0]), std::log(cmp.start_box_kd[1])));
    J0[r] = EvaluateJ(*clean_runner, lambda.value, starts[r]);
  }

  // The runs, in parallel; each writes only its own slot.
  std::vector<CompareRun> runs(tuners.size() * R);
  std::atomic<std::size_t> next{0};
  std::atomic<int> finished{0};
  std::mutex print;
  const bool show_progress = ::isatty(STDOUT_FILENO) == 1;
  auto work = [&] {
    for (std::size_t i; (i = next++) < runs.size();) {
      const std::string& name = tuners[i / R];
      const int r = static_cast<int>(i % R);
      CompareRun& run = runs[i];
      run.tuner = name;
      run.repetition = r;
      run.rho0 = starts[r];
      run.J0 = J0[r];
      Config run_config = config;
      run_config.noise.seed = StreamSeed(config.noise.seed, static_cast<std::uint64_t>(r));
      auto timed = std::make_shared<TimedRunner>(
          options.noise ? MakeSimulatedRunner(std::make_shared<const Experiment>(
                              scenario, std::make_shared<RobustController>(scenario.system),
                              BuildSimulationOptions(run_config)))
                        : runner);
      Problem problem(timed, lambda.value, box, cmp.budget);
      problem.set_noisy(options.noise);
      BestSoFar best;
      TuneOptions tune;
      tune.budget = cmp.budget;
      tune.max_iterations = cmp.budget;  // the budget is the binding limit
      tune.seed = StreamSeed(cmp.seed ^ 0x5bd1e995ULL, static_cast<std::uint64_t>(r));
      tune.observers = {&best};
      try {
        const TuneSummary s = TunerRegistry::Global().Create(name, run_config)->Tune(problem, starts[r], tune);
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
      run.best_so_far.resize(static_cast<std::size_t>(cmp.budget), last);
      if (!run.best_rho.size()) run.best_rho = GainVector::Constant(2, NAN);
      const int n = ++finished;
      if (show_progress) {  // on a terminal only; logs stay quiet
        std::lock_guard<std::mutex> lock(print);
        const double elapsed =
            std::chrono::duration<double>(std::chrono::steady_clock::now() - start_all).count();
        const double rate = n / std::max(elapsed, 1e-9);
        std::cout << fmt::format("\r  {}/{} runs, {:.2f} runs/s, {:.0f} s left   ", n, runs.size(),
                                 rate, (runs.size() - n) / rate)
                  << std::flush;
      }
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  if (show_progress) std::cout << "\n";

  // J* is the polished grid optimum, or the best J any run found if that is lower (COCO's
  // practice when the optimum is not known in closed form), so gaps are >= 0.
  double J_best_run = std::numeric_limits<double>::infinity();
  for (const auto& run : runs) {
    if (!run.best_so_far.empty()) J_best_run = std::min(J_best_run, run.best_so_far.back());
  }
  const double J_star = std::min(land.best_J, J_best_run);
  auto gap = [&](const CompareRun& run, double J) { return (J - J_star) / (run.J0 - J_star); };

  // Long-format curves and per-run results.
  WriteFileAtomically(out / "curves.csv", [&](std::ostream& s) {
    s << "tuner,repetition,experiments,best_J,gap\n";
    for (const auto& run : runs) {
      for (std::size_t e = 0; e < run.best_so_far.size(); ++e) {
        s << fmt::format("{},{},{},{},{}\n", run.tuner, run.repetition, e + 1, run.best_so_far[e],
                         gap(run, run.best_so_far[e]));
      }
    }
  });
  WriteFileAtomically(out / "runs.csv", [&](std::ostream& s) {
    s << "tuner,repetition,kp0,kd0,J0,experiments,best_kp,best_kd,best_J,gap,reason,wall_s,experiment_s,message\n";
    for (const auto& run : runs) {
      std::string msg = run.message;
      std::replace(msg.begin(), msg.end(), '"', '\'');
      s << fmt::format("{},{},{},{},{},{},{},{},{},{},{},{},{},\"{}\"\n", run.tuner, run.repetition,
                       run.rho0[0], run.rho0[1], run.J0, run.experiments, run.best_rho[0],
                       run.best_rho[1], run.best_so_far.back(), gap(run, run.best_so_far.back()),
                       run.reason, run.wall_seconds, run.experiment_seconds, msg);
    }
  });

  // Fixed budget, fixed target (ERT with bootstrap), ECDF.
  std::ostringstream fb, ft, ecdf, md;
  fb << "tuner,budget,median_gap,q25_gap,q75_gap\n";
  ft << "tuner,target,success_rate,ert,ert_lo95,ert_hi95\n";
  ecdf << "tuner,experiments,fraction\n";
  md << "# Tuner comparison\n\n"
     << fmt::format("Generated by `tunebench compare` on {} (commit {}). {} tuners × {} repetitions, "
                    "budget {} experiments per run, {}. λ = {:.6g} ({}).\n\n",
                    UtcNow(), BuildInfo()["git_commit"].get<std::string>(), tuners.size(), R,
                    cmp.budget, options.noise ? fmt::format("measurement noise σ1 = σ2 = {:.3g}", sigma) : "noise-free",
                    lambda.value, lambda.how)
     << fmt::format("Ground truth: J* = {:.10g} (grid: {:.10g} at ρ* = [{:.6g}, {:.6g}], {} × {} log grid + compass "
                    "polish, {} experiments; J* is the lower of it and the best J of any run). Starts ρ0 log-uniform in kP ∈ [{}, {}], kD ∈ [{}, {}] "
                    "(the same for every tuner). Gap = (J − J*)/(J(ρ0) − J*) of the best J seen.\n\n",
                    J_star, land.best_J, land.best_rho[0], land.best_rho[1], cmp.grid_points, cmp.grid_points,
                    land.experiments, cmp.start_box_kp[0], cmp.start_box_kp[1], cmp.start_box_kd[0],
                    cmp.start_box_kd[1]);
  std::string sep = "|---|";
  for (std::size_t i = 0; i < cmp.budgets.size(); ++i) sep += "---|";
  std::string fixed_budget_table, fixed_target_table, time_table;
  Random boot_rng(StreamSeed(cmp.seed, 0xB007ULL));
  for (std::size_t ti = 0; ti < tuners.size(); ++ti) {
    std::vector<const CompareRun*> mine;
    for (int r = 0; r < R; ++r) mine.push_back(&runs[ti * R + r]);
    fixed_budget_table += "| " + tuners[ti] + " |";
    for (double bd : cmp.budgets) {
      const int b = std::min(static_cast<int>(bd), cmp.budget);
      std::vector<double> gaps;
      for (const auto* run : mine) gaps.push_back(gap(*run, run->best_so_far[b - 1]));
      const double med = Quantile(gaps, 0.5), q25 = Quantile(gaps, 0.25), q75 = Quantile(gaps, 0.75);
      fb << fmt::format("{},{},{},{},{}\n", tuners[ti], b, med, q25, q75);
      fixed_budget_table += fmt::format(" {} [{}, {}] |", Num(med), Num(q25), Num(q75));
    }
    fixed_budget_table += "\n";
    fixed_target_table += "| " + tuners[ti] + " |";
    std::vector<int> all_hits;
    for (double target : cmp.targets) {
      std::vector<int> hit_at;
      for (const auto* run : mine) {
        int hit = 0;
        for (int e = 0; e < cmp.budget; ++e) {
          if (gap(*run, run->best_so_far[e]) <= target) {
            hit = e + 1;
            break;
          }
        }
        hit_at.push_back(hit);
        all_hits.push_back(hit);
      }
      const double success = static_cast<double>(std::count_if(hit_at.begin(), hit_at.end(), [](int h) { return h > 0; })) / R;
      const double ert = ExpectedRunningTime(hit_at, cmp.budget);
      std::vector<double> boot;
      for (int bsample = 0; bsample < 1000; ++bsample) {
        std::vector<int> resample;
        for (int r = 0; r < R; ++r) resample.push_back(hit_at[static_cast<std::size_t>(boot_rng.Uniform() * R) % R]);
        boot.push_back(ExpectedRunningTime(resample, cmp.budget));
      }
      const double lo = Quantile(boot, 0.025), hi = Quantile(boot, 0.975);
      ft << fmt::format("{},{},{},{},{},{}\n", tuners[ti], target, success, ert, lo, hi);
      fixed_target_table += fmt::format(" {:.0f} % · {} [{}, {}] |", 100 * success, Num(ert), Num(lo), Num(hi));
    }
    fixed_target_table += "\n";
    for (int e = 1; e <= cmp.budget; ++e) {
      const double frac = static_cast<double>(std::count_if(all_hits.begin(), all_hits.end(),
                                                            [e](int h) { return h > 0 && h <= e; })) /
                          all_hits.size();
      ecdf << fmt::format("{},{},{}\n", tuners[ti], e, frac);
    }
    double wall = 0, exp_s = 0;
    for (const auto* run : mine) {
      wall += run->wall_seconds;
      exp_s += run->experiment_seconds;
    }
    time_table += fmt::format("| {} | {:.2f} | {:.1f} % |\n", tuners[ti], wall,
                              wall > 0 ? 100 * (wall - exp_s) / wall : 0.0);
  }
  WriteFileAtomically(out / "fixed_budget.csv", fb.str());
  WriteFileAtomically(out / "fixed_target.csv", ft.str());
  WriteFileAtomically(out / "ecdf.csv", ecdf.str());

  std::ostringstream report;
  report << md.str();
  report << "## Fixed budget: median gap [interquartile range] after B experiments\n\n| tuner |";
  for (double b : cmp.budgets) report << fmt::format(" B = {} |", static_cast<int>(b));
  report << "\n" << sep << "\n" << fixed_budget_table
         << "\n## Fixed target: success rate · ERT in experiments [bootstrap 95 %]\n\n"
            "ERT (COCO): experiments of all runs until they reached the target (their whole budget "
            "when they did not), divided by the number of successes.\n\n| tuner |";
  for (double g : cmp.targets) report << fmt::format(" gap ≤ {:g} |", g);
  report << "\n|---|";
  for (std::size_t i = 0; i < cmp.targets.size(); ++i) report << "---|";
  report << "\n" << fixed_target_table
         << "\n## Time\n\n| tuner | wall time of all its runs [s] | share outside experiments |\n|---|---|---|\n"
         << time_table;
  const double total = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_all).count();
  report << fmt::format("\nWhole study: {:.1f} s on {} threads.\n\nFiles: `runs.csv`, `curves.csv` "
                        "(best-so-far J after every experiment, long format), `fixed_budget.csv`, "
                        "`fixed_target.csv`, `ecdf.csv`, `landscape.csv`; figures "
                        "`convergence.png`, `ecdf.png`.\n",
                        total, threads);
  WriteFileAtomically(out / "landscape.csv", [&](std::ostream& s) { WriteLandscapeCsv(land, s); });
  WriteFileAtomically(out / "config.toml", ToToml(config));
  const std::string figures = options.figures ? DrawFigures("plot_compare.py", out.string()) : "not drawn";
  WriteFileAtomically(out / "SUMMARY.md", report.str());
  nlohmann::json manifest = NewManifest("compare");
  manifest["tuners"] = tuners;
  manifest["lambda"] = lambda.value;
  manifest["J_star"] = J_star;
  manifest["J_star_grid"] = land.best_J;
  manifest["noise_sigma"] = sigma;
  manifest["threads"] = threads;
  manifest["wall_seconds"] = total;
  manifest["figures"] = figures;
  manifest["finished"] = UtcNow();
  WriteFileAtomically(out / "manifest.json", manifest.dump(2) + "\n");
  std::cout << fmt::format("  done in {:.1f} s; figures: {}; summary: {}\n", total, figures,
                           (out / "SUMMARY.md").string());
  return 0;
}

}  // namespace tunebench
