// What this round's checks cost beside an experiment (issue 23/24): the scenario's check of the
// true plant over the period (1 001 samples of p(t), run once per set-up) and one progress
// report (a mutex and, at most every tenth, a line), against an experiment's ~1.6 ms.
#include <benchmark/benchmark.h>

#include <iostream>
#include <sstream>
#include <string>

#include "experiments/io/progress.h"
#include "lib/sim/scenario.h"

namespace tunebench {
namespace {

void BM_ScenarioIsValid(benchmark::State& state) {
  const Scenario scenario = PaperScenario();
  std::string error;
  for (auto _ : state) benchmark::DoNotOptimize(scenario.IsValid(&error));
}
BENCHMARK(BM_ScenarioIsValid)->Unit(benchmark::kMicrosecond);

void BM_ProgressReport(benchmark::State& state) {
  std::ostringstream sink;  // the lines go nowhere: only their cost is measured
  std::streambuf* old = std::cerr.rdbuf(sink.rdbuf());
  const int total = 1 << 30;  // never reached: every call is a live update, none the early return of an ended stage
  const ProgressCallback progress = ReportProgress("runs", total);
  int done = 0;
  for (auto _ : state) {
    if (done == total) done = 0;
    progress(++done, total);
  }
  std::cerr.rdbuf(old);
}
BENCHMARK(BM_ProgressReport)->Unit(benchmark::kNanosecond);

}  // namespace
}  // namespace tunebench
