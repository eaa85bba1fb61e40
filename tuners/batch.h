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
#include <limits>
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

// A tuner's points that are known ahead of their results (random samples, an initial design, a
// population), run through problem.RunBatch a batch at a time and handed back one by one, in
// order, so the tuner's loop keeps its one-point-at-a-time shape:
//
//   BatchedPoints points(problem, [&](int i) { return Sample(i); });
//   GainVector rho;
//   const Trace* trace;
//   while (points.Next(&rho, &trace)) { … problem.Cost(*trace) … }   // false: budget spent
//
// A batch holds BatchWorkers(problem.batch_threads()) points (never more than the budget left):
// one at batch_threads() = 1, which is then exactly a sequence of Problem::Run calls. With more,
// each batch's experiments are run (and counted) before the tuner sees the first of them, so a
// callback that stops the run at point i has paid for the rest of i's batch, and observers see
// a batch's experiments before the tuner's response to the first (say, a recommendation). The
// points, their J and noise streams, and so the result, do not depend on the thread count.
class BatchedPoints {
 public:
  // point(i) gives point i, called in order, a batch ahead of use; `count` is how many there are
  // (the default: as many as the budget allows). Points must lie in the box.
  BatchedPoints(Problem& problem, std::function<GainVector(int)> point,
                int count = std::numeric_limits<int>::max());

  // The next point and its trace (valid until the next call); false when every point has been
  // handed out or the budget is spent (next_index() then tells how many were).
  bool Next(GainVector* rho, const Trace** trace);
  int next_index() const { return next_; }
  // Experiments used up to and including the last point handed out (what
  // problem.experiments_used() was right after it ran; IterationInfo::experiments).
  int experiments_through() const { return batch_start_ + static_cast<int>(at_); }

 private:
  Problem& problem_;
  std::function<GainVector(int)> point_;
  int count_;
  int next_ = 0;                 // points handed out
  std::vector<GainVector> rhos_;  // the current batch
  std::vector<Trace> traces_;     // its traces (as many as ran)
  std::size_t at_ = 0;           // next in the batch
  int batch_start_ = 0;          // experiments used before the batch ran
};

// `runner` with every experiment recorded as TraceRecording::kTuning (y, w, τ): what J, IFT and
// compare's grading read, at the fast path's cost. Wrap a Problem's runner in it when nothing
// downstream writes trace CSVs from the tuner's traces.
std::shared_ptr<const ExperimentRunner> WithTuningRecording(
    std::shared_ptr<const ExperimentRunner> runner);

}  // namespace tunebench
