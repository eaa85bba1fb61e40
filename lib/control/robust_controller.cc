#include "lib/control/robust_controller.h"

namespace tunebench {

bool RobustController::Compute(const ControllerInput& in, ControllerOutput* out,
                               std::string* error) const {
  UdwadiaKalabaTerms terms;
  if (!uk_.Compute(in.t, in.q, in.qdot, in.constraint, &terms, error)) return false;
  const double kp = in.gains[0], kd = in.gains[1];
  out->w = kp * (in.r - in.y) + kd * (in.rdot - in.ydot);
  out->mu1 = terms.mu1;
  out->mu2.noalias() = terms.K * out->w;
  out->tau = out->mu1 + out->mu2;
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
