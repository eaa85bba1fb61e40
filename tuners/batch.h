// Batches on an ExperimentRunner (the tuned gains' coordinates of experiments/setup, a test
// stand-in, …): lib/sim/batch.h for runners, and a runner that records only what tuners read.
//
//   const std::vector<CostParts> parts = BatchCostParts(*setup.clean_runner, grid, threads);
//
// For tuners, Problem::RunBatch (problem.h) is the counted door: it runs a batch through this
// and then counts, records the best and notifies observers in input order.
//
// The runner is called from several threads when threads != 1: the simulated runners are safe to
// call concurrently (Experiment::Run is); a runner with per-call state is not.
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <vector>

#include "lib/sim/batch.h"
#include "tuners/problem.h"

namespace tunebench {

// runner.Run(inputs[i]) for every i over `threads` workers (lib/sim/batch.h: 1 = in order in this
// thread, 0 = every core; the same bits on any count); consume(i, trace) on the worker that ran it.
void RunBatch(const ExperimentRunner& runner, const std::vector<ExperimentInput>& inputs,
              int threads, const std::function<void(std::size_t, const Trace&)>& consume);

// J's parts at every ρ (r = 0, noise stream 0, kTuning traces); +∞ for a run that did not
// complete. `done`, when given, is called with the number finished so far, from one thread at a
// time.
std::vector<CostParts> BatchCostParts(const ExperimentRunner& runner,
                                      const std::vector<GainVector>& rhos, int threads,
                                      const std::function<void(int done)>& done = {});

// `runner` with every experiment recorded as TraceRecording::kTuning (y, w, τ): what J, IFT and
// compare's grading read, at the fast path's cost. Wrap a Problem's runner in it when nothing
// downstream writes trace CSVs from the tuner's traces.
std::shared_ptr<const ExperimentRunner> WithTuningRecording(
    std::shared_ptr<const ExperimentRunner> runner);

}  // namespace tunebench
