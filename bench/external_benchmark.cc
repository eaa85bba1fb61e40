// What an outside tuner pays per experiment (issue 22's targets): the native Problem::Run on
// the instance's runner, the same inside compare's grading (what a native tuner in compare
// pays), EvaluationSession::Evaluate (the Python module's call minus the ~1 µs of pybind11), and
// one JSON-lines protocol line (parse, evaluate, answer). Noise-free paper instance 1, whose
// experiment the fast path runs.
#include <benchmark/benchmark.h>

#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "experiments/external/protocol.h"
#include "experiments/external/session.h"

namespace tunebench {
namespace {

constexpr int kBudget = 1000000;

SessionOptions PaperSession() {
  SessionOptions o;
  o.problem = "paper";
  o.budget = kBudget;
  o.threads = 1;
  return o;
}

void BM_ExternalNativeProblemRun(benchmark::State& state) {
  const CompareInstance inst = SessionInstance(PaperSession());
  Problem problem(inst.setup->runner, inst.setup->lambda.value, inst.setup->gains.box, kBudget);
  const GainVector rho = DrawRunStart(inst, 0, 0).rho0;  // the session's ρ0: the same experiment
  Trace trace;
  for (auto _ : state) {
    problem.Run(rho, &trace);
    benchmark::DoNotOptimize(problem.Cost(trace));
  }
}
BENCHMARK(BM_ExternalNativeProblemRun)->Unit(benchmark::kMillisecond);

void BM_ExternalGradedProblemRun(benchmark::State& state) {
  const CompareInstance inst = SessionInstance(PaperSession());
  GradedRun run(inst, 0, "bench", DrawRunStart(inst, 0, 0));
  const GainVector rho = DrawRunStart(inst, 0, 0).rho0;  // the session's ρ0: the same experiment
  Trace trace;
  for (auto _ : state) {
    run.problem().Run(rho, &trace);
    benchmark::DoNotOptimize(run.problem().Cost(trace));
  }
}
BENCHMARK(BM_ExternalGradedProblemRun)->Unit(benchmark::kMillisecond);

void BM_ExternalSessionEvaluate(benchmark::State& state) {
  EvaluationSession session(PaperSession());
  const GainVector rho = session.info().rho0;
  for (auto _ : state) benchmark::DoNotOptimize(session.Evaluate(rho).J);
}
BENCHMARK(BM_ExternalSessionEvaluate)->Unit(benchmark::kMillisecond);

void BM_ExternalProtocolLine(benchmark::State& state) {
  EvaluationSession session(PaperSession());
  const GainVector rho = session.info().rho0;
  const std::string line =
      nlohmann::json{{"op", "evaluate"}, {"x", std::vector<double>(rho.data(), rho.data() + rho.size())}}.dump();
  ProtocolOptions options;
  bool finished = false;
  for (auto _ : state) benchmark::DoNotOptimize(AnswerRequest(session, line, options, &finished));
}
BENCHMARK(BM_ExternalProtocolLine)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace tunebench
