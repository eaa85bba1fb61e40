// The grading's own cost (issue 20): COCO's runtime-ECDF shares with simulated restarts and the
// exact ECDF areas a ranking bootstrap recomputes, on synthetic runs shaped like the default
// suite's (runs of 250 experiments, 51 targets, a fifth of them stopping early).
#include <benchmark/benchmark.h>

#include <cmath>
#include <vector>

#include "experiments/studies/coco.h"
#include "lib/core/random.h"

namespace tunebench {
namespace {

// `runs` synthetic runs in groups of 2 (a tuner's repetitions on one instance): gaps falling
// log-linearly with noise; every fifth run stops at a third of the budget.
EcdfRuns SyntheticRuns(int runs, int budget) {
  EcdfRuns in;
  Random rng(7);
  const std::vector<double> targets = CocoTargets();
  for (int r = 0; r < runs; ++r) {
    CocoRun run;
    const int spent = r % 5 == 4 ? budget / 3 : budget;
    const double rate = rng.Uniform(0.5, 8.0);  // decades over the budget
    double best = 1.0;
    for (int e = 1; e <= spent; ++e) {
      best = std::min(best, std::pow(10.0, -rate * e / budget + 0.3 * rng.Uniform(-1, 1)));
      run.gap.push_back(best);
    }
    in.Add(std::move(run), r / 2, targets, StreamSeed(11, static_cast<std::uint64_t>(r)), budget);
  }
  return in;
}

void BM_EcdfContributions(benchmark::State& state) {
  const EcdfRuns in = SyntheticRuns(static_cast<int>(state.range(0)), 250);
  for (auto _ : state) benchmark::DoNotOptimize(EcdfContributions(in));
  state.counters["runs"] = static_cast<double>(state.range(0));
}
BENCHMARK(BM_EcdfContributions)->Arg(120)->Arg(1890)->Unit(benchmark::kMillisecond);

// One bootstrap resample of a ranking scope: the exact area of each of 18 tuners' pooled ECDF.
void BM_RankResampleAreas(benchmark::State& state) {
  const int per_tuner = static_cast<int>(state.range(0));
  const EcdfRuns in = SyntheticRuns(18 * per_tuner, 250);
  const std::vector<EcdfContribution> c = EcdfContributions(in);
  for (auto _ : state) {
    double total = 0;
    for (int t = 0; t < 18; ++t) {
      std::vector<const EcdfContribution*> pooled;
      for (int i = 0; i < per_tuner; ++i) pooled.push_back(&c[static_cast<std::size_t>(t * per_tuner + i)]);
      total += EcdfArea(pooled);
    }
    benchmark::DoNotOptimize(total);
  }
}
BENCHMARK(BM_RankResampleAreas)->Arg(120)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace tunebench
