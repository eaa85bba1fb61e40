#include "lib/control/arc_controller.h"

#include <cmath>
#include <stdexcept>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <fmt/format.h>

#include "lib/core/small_linear_algebra.h"

namespace tunebench {

bool ArcController::Options::IsValid(int h, std::string* error) const {
  auto positive = [&](const char* key, double v) {
    if (std::isfinite(v) && v > 0) return true;
    *error = fmt::format("controller.arc.{} = {} is invalid: expected a finite number > 0", key, v);
    return false;
  };
  if (!(std::isfinite(box_factor) && box_factor > 1)) {
    *error = fmt::format("controller.arc.box_factor = {} is invalid: expected a finite number > 1",
                         box_factor);
    return false;
  }
  if (!positive("kappa", kappa) || !positive("k1", k1) || !positive("k2", k2) ||
      !positive("alpha0", alpha0) || !positive("epsilon", epsilon)) {
    return false;
  }
  if (P.size() == 0) return true;
  if (tune_P && !P.isDiagonal()) {
    *error = "controller.arc.P is invalid: expected a diagonal matrix when controller.arc.tune_P";
    return false;
  }
  if (P.rows() != h || P.cols() != h) {
    *error = fmt::format("controller.arc.P is {} × {}: expected h × h = {} × {}", P.rows(),
                         P.cols(), h, h);
    return false;
  }
  if (!P.allFinite() || (P - P.transpose()).norm() > 1e-12 * P.norm()) {
    *error = "controller.arc.P is invalid: expected a finite symmetric matrix";
    return false;
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(P);
  if (llt.info() != Eigen::Success) {
    *error = "controller.arc.P is invalid: expected a positive definite matrix";
    return false;
  }
  return true;
}

ArcController::ArcController(std::shared_ptr<const MechanicalSystem> system, int num_constraints,
                             Options options)
    : uk_(std::move(system)), options_(std::move(options)) {
  std::string error;
  if (num_constraints < 1 || num_constraints > kMaxConstraints) {
    throw std::invalid_argument(fmt::format("ArcController: h = {} constraints, expected 1..{}",
                                            num_constraints, kMaxConstraints));
  }
  if (!options_.IsValid(num_constraints, &error)) throw std::invalid_argument(error);
  h_ = num_constraints;
  const MechanicalSystem& sys = uk_.system();
  constant_actuation_ = sys.actuation_is_constant();
  if (constant_actuation_) {
    const int n = sys.num_positions();
    sys.Actuation(0.0, PositionVector::Zero(n), &B_);
    B_pinv_ = Eigen::CompleteOrthogonalDecomposition<InputMatrix>(B_).pseudoInverse();
    identity_actuation_ = B_.rows() == B_.cols() && B_ == InputMatrix::Identity(n, n);
  }
  if (options_.P.size() == 0) {
    P_ = BoundedMatrix<kMaxConstraints, kMaxConstraints>::Identity(num_constraints, num_constraints);
  } else {
    P_ = options_.P;
  }
}

std::vector<GainSpec> ArcController::gain_specs() const {
  const double f = options_.box_factor;
  auto spec = [f](const char* name, const char* unit, const char* what, double value) {
    return GainSpec{name, unit, what, value, value / f, value * f, value / 2, value * 2, true};
  };
  std::vector<GainSpec> specs = {
      spec("kappa", "1/s", "κ: gain of the linear feedback p2 = −κ M̄ v", options_.kappa),
      spec("k1", "", "k1: adaptation gain of α̂", options_.k1),
      spec("k2", "1/s", "k2: leakage of α̂", options_.k2),
      spec("epsilon", "", "ε: boundary layer of p3", options_.epsilon)};
  if (options_.tune_P) {
    for (int i = 0; i < h_; ++i) {
      const std::string name = fmt::format("p_{}", i + 1);
      specs.push_back(GainSpec{name, "", fmt::format("P's diagonal entry {} (v = Aᵀ P β)", i + 1),
                               P_(i, i), P_(i, i) / f, P_(i, i) * f, P_(i, i) / 2, P_(i, i) * 2, true});
    }
  }
  return specs;
}

ControllerStateVector ArcController::InitialState() const {
  ControllerStateVector z(1);
  z[0] = options_.alpha0;
  return z;
}

bool ArcController::Compute(const ControllerInput& in, ControllerOutput* out,
                            std::string* error) const {
  UdwadiaKalabaTerms terms;
  if (!uk_.Compute(in.t, in.q, in.qdot, in.constraint, &terms, error)) return false;
  const MechanicalSystem& system = uk_.system();
  const double alpha = in.state[0];

  // v = Aᵀ P β with the measured first-order error β = ydot.
  PositionVector v;
  if (options_.tune_P) {  // P = diag(ρ_4 … ρ_{4+h−1})
    ConstraintVector Pb = in.ydot;
    for (int i = 0; i < h_; ++i) Pb[i] *= in.gains[4 + i];
    v = in.constraint.A.transpose() * Pb;
  } else {
    v = in.constraint.A.transpose() * (P_ * in.ydot);
  }
  const double qdot_norm = in.qdot.norm();
  const double pi_hat = (1.0 + qdot_norm) * (1.0 + qdot_norm);
  const double pi = alpha * pi_hat;
  const PositionVector mu = v * pi;
  const double mu_norm = mu.norm();
  const double kappa = in.gains[0], epsilon = in.gains[3];
  const double gamma = mu_norm > epsilon ? 1.0 / mu_norm : 1.0 / epsilon;
  // p2 + p3 = −M̄ (κ v + γ Π μ)
  const PositionVector feedback = -(terms.M * (kappa * v + gamma * pi * mu));

  out->mu1 = terms.mu1;
  MassMatrix M_inv;
  InvertSymmetricPositiveDefinite(terms.M, &M_inv);
  if (identity_actuation_) {
    out->mu2 = feedback;
    out->w = in.constraint.A * (M_inv * out->mu2);
  } else if (constant_actuation_) {
    out->mu2.noalias() = B_pinv_ * feedback;  // B⁺ (p2 + p3)
    out->w = in.constraint.A * (M_inv * (B_ * out->mu2));
  } else {
    InputMatrix B;
    system.Actuation(in.t, in.q, &B);
    const Eigen::CompleteOrthogonalDecomposition<InputMatrix> cod(B);
    out->mu2 = cod.solve(feedback);  // the minimum-norm least-squares solution is B⁺ x
    out->w = in.constraint.A * (M_inv * (B * out->mu2));
  }
  out->tau = out->mu1 + out->mu2;
  out->state_derivative.resize(1);
  out->state_derivative[0] = in.gains[1] * pi_hat * v.norm() - in.gains[2] * alpha;
  return true;
}

}  // namespace tunebench
