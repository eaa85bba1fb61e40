#include "lib/sim/experiment_internal.h"

#include <limits>
#include <sstream>

#include <fmt/format.h>

namespace tunebench {

TrueParameterTable::TrueParameterTable(const UncertaintyModel& model,
                                       const ParameterVector& nominal, int N, double T)
    : np_(static_cast<int>(nominal.size())),
      two_over_T_(2.0 / T),
      times_(3 * N),
      values_(3 * N * np_) {
  ParameterVector p;
  for (int k = 0; k < N; ++k) {
    const double t = k * T;
    const double stage_times[3] = {t, t + 0.5 * T, t + 1.0 * T};
    for (int s = 0; s < 3; ++s) {
      times_[3 * k + s] = stage_times[s];
      model.TrueParameters(stage_times[s], nominal, &p);
      for (int i = 0; i < np_; ++i) values_[(3 * k + s) * np_ + i] = p[i];
    }
  }
}

namespace {

std::string VectorText(const PositionVector& v) {
  std::ostringstream s;
  s.precision(17);
  s << "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  s << "]";
  return s.str();
}

void FillUnrecordedRows(Trace* trace) {
  const int rows = trace->num_samples - trace->num_recorded;
  if (rows <= 0) return;
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  if (trace->t.size() > 0) trace->t.tail(rows).setConstant(nan);
  for (Eigen::MatrixXd* mat : {&trace->q, &trace->qdot, &trace->tau, &trace->mu1, &trace->mu2,
                               &trace->y, &trace->ydot, &trace->r, &trace->w}) {
    if (mat->rows() > 0) mat->bottomRows(rows).setConstant(nan);  // kTuning leaves some at 0
  }
}

}  // namespace

void RecordFailure(ExperimentOutcome outcome, double t, const std::string& what,
                   const PositionVector& q, const PositionVector& qdot, ExperimentStatus* status) {
  status->outcome = outcome;
  status->time = t;
  status->q = q;
  status->qdot = qdot;
  status->message = fmt::format("{} at t = {} s: {} (q = {}, qdot = {})", ToString(outcome), t,
                                what, VectorText(q), VectorText(qdot));
}

std::string DivergenceMessage(bool finite, double peak_velocity, double velocity_bound) {
  if (!finite) return "the state is not finite";
  return fmt::format("|qdot| = {:.4g} exceeds simulation.velocity_bound = {:.4g}", peak_velocity,
                     velocity_bound);
}

void FinishRun(double end_time, const PositionVector& q, const PositionVector& qdot,
               Trace* trace) {
  ExperimentStatus& status = trace->status;
  if (!status.ok()) {
    FillUnrecordedRows(trace);
    return;
  }
  status.time = end_time;
  status.q = q;
  status.qdot = qdot;
}

}  // namespace tunebench
