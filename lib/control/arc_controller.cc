#include "lib/control/arc_controller.h"

#include <cmath>
#include <stdexcept>
#include <type_traits>

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <fmt/format.h>

#include "lib/core/small_linear_algebra.h"

namespace tunebench {

bool ArcController::Options::IsValid(std::string* error) const {
  auto positive = [&](const char* key, double v) {
    if (std::isfinite(v) && v > 0) return true;
    *error = fmt::format("{} = {} is invalid: expected a finite number > 0", key, v);
    return false;
  };
  if (!(std::isfinite(box_factor) && box_factor > 1)) {
    *error = fmt::format("box_factor = {} is invalid: expected a finite number > 1", box_factor);
    return false;
  }
  if (!positive("kappa", kappa) || !positive("k1", k1) || !positive("k2", k2) ||
      !positive("alpha0", alpha0) || !positive("epsilon", epsilon)) {
    return false;
  }
  const auto side = static_cast<std::size_t>(std::lround(std::sqrt(static_cast<double>(P.size()))));
  if (side * side != P.size() || side > static_cast<std::size_t>(kMaxConstraints)) {
    *error = fmt::format("P has {} entries: expected h × h (row-major), h <= {}", P.size(),
                         kMaxConstraints);
    return false;
  }
  if (P.empty()) return true;
  const auto n = static_cast<Eigen::Index>(side);
  const Eigen::MatrixXd M =
      Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(P.data(), n, n);
  if (tune_P && !M.isDiagonal()) {
    *error = "P is invalid: expected a diagonal matrix when tune_P";
    return false;
  }
  if (!M.allFinite() || (M - M.transpose()).norm() > 1e-12 * M.norm()) {
    *error = "P is invalid: expected a finite symmetric matrix";
    return false;
  }
  const Eigen::LLT<Eigen::MatrixXd> llt(M);
  if (llt.info() != Eigen::Success) {
    *error = "P is invalid: expected a positive definite matrix";
    return false;
  }
  return true;
}

bool ArcController::Options::IsValid(int h, std::string* error) const {
  if (!IsValid(error)) return false;
  if (!P.empty() && P.size() != static_cast<std::size_t>(h) * static_cast<std::size_t>(h)) {
    *error = fmt::format("P has {} entries: expected h × h = {} × {} (row-major) for {} constraints",
                         P.size(), h, h, h);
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
    P_ = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        options_.P.data(), num_constraints, num_constraints);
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

// A subclass would inherit law_description() while it could change Compute, and the fused loop
// would then run the wrong law.
static_assert(std::is_final_v<ArcController>,
              "ArcController describes its law to the fused loop: keep it final");

std::optional<ControlLawDescription> ArcController::law_description() const {
  ControlLawDescription law;
  law.kind = ControlLawDescription::Kind::kArc;
  law.model = &uk_.system();
  law.rank_tolerance = uk_.options().rank_tolerance;
  law.P = P_;
  law.tune_P = options_.tune_P;
  return law;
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
