// Time per Bayesian-optimisation iteration outside experiments (tuners/bo/bo_tuner.h): one
// BayesianOptimizer::Propose() — the GP's refactorisation, its hyper-parameter fit when the
// schedule asks for one (LBFGS on the log marginal likelihood from a warm start, plus random
// starts), and the acquisition maximisation (candidates + LBFGS polish).
//
// The observations are those of a real BoTuner run on the tests' stand-in runner
// (tests/function_runner.h: J = J* + a rotated quadratic in log ρ with condition 10, one sample
// per experiment, microseconds each), so the points cluster around the minimum as they do in
// practice. The optimiser state is built as a run builds it — a proposal after every
// observation, so the fit schedule and its warm start are a run's — up to n − 1 observations
// plus the n-th; each timed iteration proposes from a fresh copy of it (copying untimed).
//
//   ./build/bench/tunebench_bench --benchmark_filter=BM_Bo
//
// The schedule (bo_tuner.cc, Fit): a fit with random starts at every n ≤ 50; beyond, a warm fit
// when n has grown by 10 % since the last fit and random starts when by 50 % since the last
// ones. So n = 10 and 50 fit with random starts, 206 with the warm start alone, 255 with random
// starts, and 51 and 256 keep θ (refactorisation and acquisition only). The counter "LML
// evaluations" says which; "whole run s" is the wall time of the BoTuner run that produced the
// points. Measured values are in bench/RESULTS.md.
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
  // As a run: a proposal after each observation once the 5-point design is in.
  for (std::size_t i = 0; i + 1 < obs.u.size(); ++i) {
    prototype.Add(obs.u[i], obs.J[i]);
    if (i + 1 >= 5) prototype.Propose();
  }
  prototype.Add(obs.u.back(), obs.J.back());
  double evaluations = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    BayesianOptimizer bo = prototype;
    state.ResumeTiming();
    Eigen::VectorXd next = bo.Propose();
    benchmark::DoNotOptimize(next);
    if (bo.hyperparameter_fits() > prototype.hyperparameter_fits()) {
      evaluations += bo.gp().last_fit_evaluations();  // 0 when θ was kept
    }
  }
  state.counters["points"] = n;
  state.counters["whole run s"] = obs.tune_seconds;  // n experiments of BoTuner, wall clock
  state.counters["LML evaluations"] =
      benchmark::Counter(evaluations, benchmark::Counter::kAvgIterations);
}
// 10, 50, 255: a fit with random starts; 206: the warm start alone; 51, 256: θ kept.
BENCHMARK(BM_BoIteration)
    ->Arg(10)
    ->Arg(50)
    ->Arg(51)
    ->Arg(206)
    ->Arg(255)
    ->Arg(256)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace tunebench
