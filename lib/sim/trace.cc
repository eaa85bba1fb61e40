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

void Trace::Resize(int N, int n, int m, int h) {
  num_samples = N;
  num_recorded = 0;
  t.resize(N);
  q.resize(N, n);
  qdot.resize(N, n);
  tau.resize(N, m);
  mu1.resize(N, m);
  mu2.resize(N, m);
  y.resize(N, h);
  ydot.resize(N, h);
  r.resize(N, h);
  w.resize(N, h);
  status = ExperimentStatus{};
}

}  // namespace tunebench
