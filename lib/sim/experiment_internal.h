// What the experiment's two sample loops share: the general loop (experiment.cc) and the fused
// two-link loop (fused_two_link.cc). Internal to lib/sim, not part of the library's interface.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "lib/core/random.h"
#include "lib/core/types.h"
#include "lib/model/constraint.h"
#include "lib/model/uncertainty.h"
#include "lib/sim/experiment.h"
#include "lib/sim/trace.h"

namespace tunebench {

// p(t) of the uncertainty model at every time classic RK4 evaluates on the sample grid:
// t_k, t_k + T/2 and t_k + T, computed exactly as odeint computes them (t + c·dt). p depends on
// t alone, so the table is built once per Experiment and a lookup returns the very bits a direct
// evaluation would; any other t (dopri5) misses and is evaluated directly.
class TrueParameterTable {
 public:
  TrueParameterTable(const UncertaintyModel& model, const ParameterVector& nominal, int N,
                     double T);

  // p at tabulated slot 3k + s (s = 0, 1, 2: t_k, t_k + T/2, t_k + T): np() doubles.
  const double* Slot(long slot) const { return values_.data() + slot * np_; }
  int np() const { return np_; }

  // True and fills *p when t is a tabulated stage time. Inline: the general loop asks at every
  // RK4 stage.
  bool Find(double t, ParameterVector* p) const {
    const long j = static_cast<long>(t * two_over_T_ + 0.5);  // nearest half-sample, t >= 0
    const long slots = static_cast<long>(times_.size());
    auto hit = [&](long slot) {
      if (slot < 0 || slot >= slots || times_[slot] != t) return false;
      p->resize(np_);
      for (int i = 0; i < np_; ++i) (*p)[i] = values_[slot * np_ + i];
      return true;
    };
    if (j % 2 == 1) return hit(3 * (j / 2) + 1);
    return hit(3 * (j / 2)) || hit(3 * (j / 2 - 1) + 2);
  }

 private:
  int np_;
  double two_over_T_;
  std::vector<double> times_;
  std::vector<double> values_;
};

// q and q̇ of an integrator state x = [q (n), q̇ (n), …] (an array or a pointer to one).
template <class State>
void UnpackState(const State& x, int n, PositionVector* q, PositionVector* qdot) {
  q->resize(n);
  qdot->resize(n);
  for (int i = 0; i < n; ++i) {
    (*q)[i] = x[i];
    (*qdot)[i] = x[n + i];
  }
}

// The measured β1 = f and β2 = A q̇ − c of `cv`, with the measurement noise drawn as v_k
// (h values) then v'_k (h values) when it is on.
inline void MeasureConstraint(const ConstraintValues& cv, const PositionVector& qdot,
                              const NoiseOptions& noise, Random* rng, ConstraintVector* y,
                              ConstraintVector* ydot) {
  *y = cv.f;
  ydot->noalias() = cv.A * qdot;
  *ydot -= cv.c;
  if (noise.enabled()) {
    const int h = static_cast<int>(y->size());
    for (int i = 0; i < h; ++i) (*y)[i] += noise.sigma_y * rng->Gaussian();
    for (int i = 0; i < h; ++i) (*ydot)[i] += noise.sigma_ydot * rng->Gaussian();
  }
}

// r_k, row k of the reference, and its backward difference ṙ_k = (r_k − r_{k−1}) / T with
// r_{−1} = r_0; *r_prev carries r_{k−1} from one sample to the next.
inline void ReadReference(const Eigen::MatrixXd& reference, int k, double T,
                          ConstraintVector* r_prev, ConstraintVector* r, ConstraintVector* rdot) {
  *r = reference.row(k).transpose();
  if (k == 0) *r_prev = *r;
  *rdot = (*r - *r_prev) / T;
  *r_prev = *r;
}

// Ends a run that failed at time t in state (q, q̇): outcome, time, state and the message
// "<outcome> at t = … s: <what> (q = […], qdot = […])".
void RecordFailure(ExperimentOutcome outcome, double t, const std::string& what,
                   const PositionVector& q, const PositionVector& qdot, ExperimentStatus* status);

// What ended a run after its step to t_{k+1}: "the state is not finite" or the velocity above
// simulation.velocity_bound (asked only when one of the two happened).
std::string DivergenceMessage(bool finite, double peak_velocity, double velocity_bound);

// The end of every run. A completed run ends at `end_time` (N T) in state (q, q̇). A failed one
// keeps the status RecordFailure gave it, and the rows it never recorded become NaN, so nothing
// downstream mistakes them for data.
void FinishRun(double end_time, const PositionVector& q, const PositionVector& qdot, Trace* trace);

}  // namespace tunebench
