// Many experiments in one call, spread over threads with oneTBB.
//
//   std::vector<CostParts> parts = RunBatchCostParts(experiment, inputs, /*threads=*/2);
//
//   RunBatch(experiment, inputs, 2, [&](std::size_t i, const Trace& trace) {
//     peak[i] = trace.tau.cwiseAbs().maxCoeff();   // on a worker thread: touch only slot i
//   });
//
// Each experiment is deterministic and independent of the others (experiment.h), and each result
// goes to its own slot, so a batch gives the same bits on any number of threads and in any
// schedule as one experiment after the other. `threads` is explicit: 1 runs the items in order in
// the caller's thread (no task scheduler involved), n > 1 uses n workers (the caller's thread
// among them, in a task arena of its own), 0 every core.
#pragma once

#include <cstddef>
#include <functional>
#include <vector>

#include "lib/sim/cost.h"
#include "lib/sim/experiment.h"
#include "lib/sim/trace.h"

namespace tunebench {

// The number of workers `threads` stands for: itself when >= 1, every core when 0.
int BatchWorkers(int threads);

// Calls body(i, trace) for i = 0 … count − 1 over BatchWorkers(threads) workers. `trace` is the
// worker's own scratch Trace, reused from item to item (buffers sized once per worker). body may
// run concurrently for different i: it must only write what item i owns. An exception thrown by
// body is rethrown here (other items may or may not have run).
void ParallelForEach(std::size_t count, int threads,
                     const std::function<void(std::size_t, Trace*)>& body);

// Runs experiment inputs[i] for every i and hands its trace to consume(i, trace) on the worker
// that ran it (the trace is valid during the call only). Inputs are used as given, recording
// included: ask for TraceRecording::kTuning unless every signal is needed.
void RunBatch(const Experiment& experiment, const std::vector<ExperimentInput>& inputs, int threads,
              const std::function<void(std::size_t, const Trace&)>& consume);

// J's parts of every input (+∞ for a run that did not complete), recorded as kTuning whatever the
// inputs say: a landscape, a population, the same gains under several noise streams.
std::vector<CostParts> RunBatchCostParts(const Experiment& experiment,
                                         const std::vector<ExperimentInput>& inputs, int threads);

}  // namespace tunebench
