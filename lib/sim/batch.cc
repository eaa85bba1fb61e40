#include "lib/sim/batch.h"

#include <algorithm>
#include <thread>

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/partitioner.h>
#include <tbb/task_arena.h>

namespace tunebench {

int BatchWorkers(int threads) {
  if (threads >= 1) return threads;
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

void ParallelForEach(std::size_t count, int threads,
                     const std::function<void(std::size_t, Trace*)>& body) {
  const int workers = BatchWorkers(threads);
  if (workers == 1 || count <= 1) {
    Trace trace;
    for (std::size_t i = 0; i < count; ++i) body(i, &trace);
    return;
  }
  // One scratch trace per worker thread. An item runs isolated, so a thread blocked inside body
  // (body itself running a parallel loop) never picks up another item of this loop, which would
  // share its scratch trace.
  tbb::enumerable_thread_specific<Trace> traces;
  tbb::task_arena arena(workers);
  arena.execute([&] {
    tbb::parallel_for(
        tbb::blocked_range<std::size_t>(0, count, 1),
        [&](const tbb::blocked_range<std::size_t>& range) {
          for (std::size_t i = range.begin(); i != range.end(); ++i) {
            tbb::this_task_arena::isolate([&] { body(i, &traces.local()); });
          }
        },
        tbb::simple_partitioner());  // one item per task: items take milliseconds, and vary
  });
}

void RunBatch(const Experiment& experiment, const std::vector<ExperimentInput>& inputs, int threads,
              const std::function<void(std::size_t, const Trace&)>& consume) {
  ParallelForEach(inputs.size(), threads, [&](std::size_t i, Trace* trace) {
    experiment.Run(inputs[i], trace);
    consume(i, *trace);
  });
}

std::vector<CostParts> RunBatchCostParts(const Experiment& experiment,
                                         const std::vector<ExperimentInput>& inputs, int threads) {
  std::vector<CostParts> parts(inputs.size());
  ParallelForEach(inputs.size(), threads, [&](std::size_t i, Trace* trace) {
    ExperimentInput input = inputs[i];
    input.recording = TraceRecording::kTuning;
    experiment.Run(input, trace);
    parts[i] = ComputeCostParts(*trace);
  });
  return parts;
}

}  // namespace tunebench
