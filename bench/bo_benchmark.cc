// Time per Bayesian-optimisation iteration outside experiments (tuners/bo/bo_tuner.h): one
// BayesianOptimizer::Propose() — the GP refit (standardise, hyper-parameters by LBFGS on the log
// marginal likelihood from a warm start, the default and the random starts) and the acquisition
// maximisation (candidates + LBFGS polish) — with 10, 50 and 200 observations.
//
// The observations are those of a real BoTuner run on the tests' stand-in runner
// (tests/function_runner.h: J = J* + a rotated quadratic in log ρ with condition 10, one sample
// per experiment, microseconds each), so the points cluster
// around the minimum as they do in practice. Each timed iteration proposes from a fresh copy of
// the optimiser state after n − 1 observations plus the n-th one, so its warm start is the one a
// run would have; copying is outside the timing.
//
//   ./build/bench/tunebench_bench --benchmark_filter=BM_Bo
//
// Measured (2 cores shared with other jobs, load 5–6, CPU time, range of medians over runs):
// 10 points 0.46–0.62 ms, 50 points 5.7–7.4 ms, 51 points 3.1–3.5 ms, 200 points 116–148 ms,
// 201 points 28–32 ms. The restart fits take 58–64 likelihood evaluations, the warm-start-only
// ones 10–15; each is O(n³) (Cholesky, and K⁻¹ for the gradient), about 2 ms at n = 200. The
// counter "whole run s" is the wall time of the BoTuner run that produced the n points.
#include <cmath>
#include <map>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <benchmark/benchmark.h>

#include "tests/function_runner.h"
#include "tuners/bo/bo_tuner.h"
#include "tuners/problem.h"

namespace tunebench {
namespace {

struct Observations {
  std::vector<Eigen::VectorXd> u;
  std::vector<double> J;
  double tune_seconds = 0.0;  // the whole BoTuner run that produced them
};

struct Collect final : ExperimentObserver {
  GainVector lo, width;
  Observations* out = nullptr;
  void OnExperiment(const ExperimentRecord& r) override {
    out->u.push_back(((r.rho.array().log() - lo.array()) / width.array()).matrix());
    out->J.push_back(r.J);
  }
};

// The first n observations of one BoTuner run (cached: the 200-point run takes seconds).
const Observations& RunObservations(int n) {
  static std::map<int, Observations> cache;
  auto it = cache.find(n);
  if (it != cache.end()) return it->second;
  Observations& obs = cache[n];
  const GainBox box = GainBox::PaperDefault();
  Problem problem(std::make_shared<testing::FunctionRunner>(testing::LogQuadratic), testing::kLambda,
                  box, n);
  Collect collect;
  collect.lo = box.SearchLower(true);
  collect.width = box.SearchUpper(true) - collect.lo;
  collect.out = &obs;
  TuneOptions options;
  options.budget = n;
  options.seed = 1;
  options.observers = {&collect};
  obs.tune_seconds = BoTuner().Tune(problem, testing::kRho0, options).wall_seconds;
  return obs;
}

void BM_BoIteration(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Observations& obs = RunObservations(n);
  if (static_cast<int>(obs.u.size()) != n) {
    state.SkipWithError("the BoTuner run did not produce n observations");
    return;
  }
  const BoTuner::Options options;
  BayesianOptimizer prototype(options, 2, /*noisy=*/false, 7);
  for (std::size_t i = 0; i + 1 < obs.u.size(); ++i) prototype.Add(obs.u[i], obs.J[i]);
  prototype.Propose();  // the fit at n − 1 points: the warm start
  prototype.Add(obs.u.back(), obs.J.back());
  double evaluations = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    BayesianOptimizer bo = prototype;
    state.ResumeTiming();
    Eigen::VectorXd next = bo.Propose();
    benchmark::DoNotOptimize(next);
    evaluations += bo.gp().last_fit_evaluations();
  }
  state.counters["points"] = n;
  state.counters["whole run s"] = obs.tune_seconds;  // n experiments of BoTuner, wall clock
  state.counters["LML evaluations"] =
      benchmark::Counter(evaluations, benchmark::Counter::kAvgIterations);
}
// 10, 50 and 200 observations refit the hyper-parameters with random restarts (every fit below
// 50, every 10th above); 51 and 201 are the warm-start-only refits in between.
BENCHMARK(BM_BoIteration)
    ->Arg(10)
    ->Arg(50)
    ->Arg(51)
    ->Arg(200)
    ->Arg(201)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace tunebench
