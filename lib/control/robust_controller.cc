#include "lib/control/robust_controller.h"

namespace tunebench {

bool RobustController::Compute(const ControllerInput& in, ControllerOutput* out,
                               std::string* error) const {
  UdwadiaKalabaTerms terms;
  if (!uk_.Compute(in.t, in.q, in.qdot, in.constraint, &terms, error)) return false;
  const double kp = in.gains[0], kd = in.gains[1];
  // Plain loops over h and m rather than Eigen expressions: these are 1- and 2-element vectors
  // on the hot path, where each dynamic-size expression's size dispatch costs more than its
  // arithmetic. K w sums over j in Eigen's order (sequential for the h ≤ 3 of practice).
  const int h = static_cast<int>(in.y.size()), m = static_cast<int>(terms.mu1.size());
  out->w.resize(h);
  for (int j = 0; j < h; ++j) out->w[j] = kp * (in.r[j] - in.y[j]) + kd * (in.rdot[j] - in.ydot[j]);
  out->mu1.resize(m);
  out->mu2.resize(m);
  out->tau.resize(m);
  for (int i = 0; i < m; ++i) {
    double Kw = 0.0;
    for (int j = 0; j < h; ++j) Kw += terms.K(i, j) * out->w[j];
    out->mu1[i] = terms.mu1[i];
    out->mu2[i] = Kw;
    out->tau[i] = terms.mu1[i] + Kw;
  }
  out->state_derivative.resize(0);
  return true;
}

bool NominalController::Compute(const ControllerInput& in, ControllerOutput* out,
                                std::string* error) const {
  UdwadiaKalabaTerms terms;
  if (!uk_.Compute(in.t, in.q, in.qdot, in.constraint, &terms, error)) return false;
  out->w = ConstraintVector::Zero(in.constraint.f.size());
  out->mu1 = terms.mu1;
  out->mu2 = InputVector::Zero(terms.mu1.size());
  out->tau = out->mu1;
  out->state_derivative.resize(0);
  return true;
}

}  // namespace tunebench
