#include "lib/sim/trace.h"

#include <limits>

namespace tunebench {

std::string ToString(ExperimentOutcome outcome) {
  switch (outcome) {
    case ExperimentOutcome::kCompleted: return "completed";
    case ExperimentOutcome::kDiverged: return "diverged";
    case ExperimentOutcome::kModelError: return "model_error";
  }
  return "unknown";
}

std::string ToString(TraceRecording recording) {
  return recording == TraceRecording::kFull ? "full" : "tuning";
}

void Trace::Resize(int N, int n, int m, int h, TraceRecording what) {
  num_samples = N;
  num_recorded = 0;
  recording = what;
  const int all = what == TraceRecording::kFull ? N : 0;  // rows of the signals tuning leaves out
  t.resize(all);
  q.resize(all, n);
  qdot.resize(all, n);
  tau.resize(N, m);
  mu1.resize(all, m);
  mu2.resize(all, m);
  y.resize(N, h);
  ydot.resize(all, h);
  r.resize(all, h);
  w.resize(N, h);
  // Only the fields a run sets: the message keeps its capacity, so a reused trace does not
  // allocate for it.
  status.outcome = ExperimentOutcome::kCompleted;
  status.time = 0.0;
  status.q.resize(0);
  status.qdot.resize(0);
  status.message.clear();
}

}  // namespace tunebench
