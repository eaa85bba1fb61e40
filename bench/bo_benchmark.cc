// Time per Bayesian-optimisation iteration outside experiments (tuners/bo/bo_tuner.h): one
// BayesianOptimizer::Propose() — the GP refit (standardise, hyper-parameters by LBFGS on the log
// marginal likelihood from a warm start, the default and the random starts) and the acquisition
// maximisation (candidates + LBFGS polish) — with 10, 50 and 200 observations.
//
// The observations are those of a real BoTuner run on a cheap fake runner (J = 0.1 + a rotated
// quadratic in log ρ, one sample per experiment, microseconds each), so the points cluster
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

#include "tuners/bo/bo_tuner.h"
#include "tuners/problem.h"

namespace tunebench {
namespace {

// J(ρ) = 0.1 + ½ uᵀ Q u, u = log ρ − log [30, 2], Q with eigenvalues 1 and 10.
class CheapRunner final : public ExperimentRunner {
 public:
  int num_samples() const override { return 1; }
  int num_outputs() const override { return 1; }
  double sample_time() const override { return 1.0; }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
    const double u0 = std::log(input.gains[0] / 30.0), u1 = std::log(input.gains[1] / 2.0);
    const double v0 = c * u0 + s * u1, v1 = -s * u0 + c * u1;
    trace->Resize(1, 1, 1, 1);
    trace->sample_time = 1.0;
    trace->num_samples = 1;
    trace->num_recorded = 1;
    trace->status = ExperimentStatus{};
    trace->status.q = PositionVector::Zero(1);
    trace->status.qdot = PositionVector::Zero(1);
    trace->t.setZero();
    trace->q.setZero();
    trace->qdot.setZero();
    trace->tau.setZero();
    trace->mu1.setZero();
    trace->mu2.setZero();
    trace->ydot.setZero();
    trace->r.setZero();
    trace->y(0, 0) = std::sqrt(2.0 * (0.1 + 0.5 * (v0 * v0 + 10.0 * v1 * v1)));
    trace->w(0, 0) = 0.0;
  }
};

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
  Problem problem(std::make_shared<CheapRunner>(), 1.0, box, n);
  Collect collect;
  collect.lo = box.SearchLower(true);
  collect.width = box.SearchUpper(true) - collect.lo;
  collect.out = &obs;
  TuneOptions options;
  options.budget = n;
  options.seed = 1;
  options.observers = {&collect};
  GainVector rho0(2);
  rho0 << 5.0, 0.2;
  obs.tune_seconds = BoTuner().Tune(problem, rho0, options).wall_seconds;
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
