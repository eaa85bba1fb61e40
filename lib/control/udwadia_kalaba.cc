#include "lib/control/udwadia_kalaba.h"

#include <cmath>
#include <sstream>
#include <stdexcept>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <fmt/format.h>

#include "lib/core/small_linear_algebra.h"

namespace tunebench {
namespace {

using PinvMatrix = BoundedMatrix<kMaxInputs, kMaxPositions>;

PinvMatrix PseudoInverse(const InputMatrix& B) {
  Eigen::CompleteOrthogonalDecomposition<InputMatrix> cod(B);
  return cod.pseudoInverse();
}

std::string StateText(double t, const PositionVector& q, const PositionVector& qdot) {
  Eigen::IOFormat fmt_row(Eigen::FullPrecision, Eigen::DontAlignCols, ", ", ", ", "", "", "[", "]");
  std::ostringstream s;
  s << "t = " << t << " s, q = " << q.transpose().format(fmt_row)
    << ", qdot = " << qdot.transpose().format(fmt_row);
  return s.str();
}

}  // namespace

bool UdwadiaKalaba::Options::IsValid(std::string* error) const {
  if (!(rank_tolerance > 0 && rank_tolerance < 1)) {
    *error = fmt::format("rank_tolerance = {} is invalid: expected a number in (0, 1)",
                         rank_tolerance);
    return false;
  }
  if (!(assumption2_tolerance > 0 && assumption2_tolerance < 1)) {
    *error = fmt::format("assumption2_tolerance = {} is invalid: expected a number in (0, 1)",
                         assumption2_tolerance);
    return false;
  }
  return true;
}

UdwadiaKalaba::UdwadiaKalaba(std::shared_ptr<const MechanicalSystem> system,
                             const Options& options)
    : system_(std::move(system)), options_(options) {
  if (!system_) throw std::invalid_argument("UdwadiaKalaba: system is null");
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
  nominal_ = system_->nominal_parameters();
  constant_actuation_ = system_->actuation_is_constant();
  if (constant_actuation_) {
    InputMatrix B;
    system_->Actuation(0.0, PositionVector::Zero(system_->num_positions()), &B);
    B_pinv_ = PseudoInverse(B);
    const int n = system_->num_positions();
    B_complement_ = MassMatrix::Identity(n, n) - B * B_pinv_;
    assumption2_trivial_ = B_complement_.norm() <= 1e-14 * n;
    actuation_is_identity_ = B.rows() == B.cols() && B == InputMatrix::Identity(n, n);
  }
}

bool UdwadiaKalaba::Compute(double t, const PositionVector& q, const PositionVector& qdot,
                            const ConstraintValues& cv, UdwadiaKalabaTerms* out,
                            std::string* error) const {
  system_->Dynamics(t, q, qdot, nominal_, &out->M, &out->Q);
  if (cv.A.rows() == 1 && actuation_is_identity_) return ComputeOneConstraint(t, q, qdot, cv, out, error);
  MassMatrix M_inv;
  if (!InvertSymmetricPositiveDefinite(out->M, &M_inv)) {
    *error = "nominal mass matrix is not positive definite at " + StateText(t, q, qdot);
    return false;
  }
  // X = M̄⁻¹ Aᵀ (n × h), G = A M̄⁻¹ Aᵀ (h × h, symmetric positive semi-definite).
  const BoundedMatrix<kMaxPositions, kMaxConstraints> X = M_inv * cv.A.transpose();
  const BoundedMatrix<kMaxConstraints, kMaxConstraints> G = cv.A * X;
  const int h = static_cast<int>(G.rows());

  // (A M̄^{-1/2})⁺ needs full row rank: eigenvalues of G are the squared singular values.
  BoundedMatrix<kMaxConstraints, kMaxConstraints> G_inv;
  if (h == 1) {
    // One row: A M̄^{-1/2} loses rank when g = ‖A M̄^{-1/2}‖² is negligible against
    // ‖A‖² λ_min(M̄⁻¹) ≥ ‖A‖² / trace(M̄).
    const double g = G(0, 0);
    const double scale = cv.A.squaredNorm() / out->M.trace();
    if (!(g > options_.rank_tolerance * options_.rank_tolerance * scale) || !std::isfinite(g)) {
      *error = "constraint Jacobian A has lost rank (A M̄⁻¹ Aᵀ = " + std::to_string(g) +
               ") at " + StateText(t, q, qdot);
      return false;
    }
    G_inv.resize(1, 1);
    G_inv(0, 0) = 1.0 / g;
  } else if (h == 2) {
    // Two rows (the swinging-link task): the symmetric 2 × 2 eigenproblem in closed form (from G's
    // lower triangle, as the solver below reads it) and G⁻¹ by the adjugate. The same check and
    // message as the general case; a third of the h = 2 experiment's time less than the iterative solver, and the
    // same J to rounding (tests/performance_paths_test.cc: ≤ 1e-13 relative).
    const double a = G(0, 0), b = G(1, 0), d = G(1, 1);
    const double half_difference = 0.5 * (a - d);
    const double radius = std::sqrt(half_difference * half_difference + b * b);
    const double mean = 0.5 * (a + d);
    const double ev_min = mean - radius, ev_max = mean + radius;
    const double tol = options_.rank_tolerance * options_.rank_tolerance;
    if (!(ev_min > tol * ev_max)) {
      *error = fmt::format(
          "constraint Jacobian A has lost rank (singular values of A M̄^(-1/2): min² = {:.3g}, "
          "max² = {:.3g}, ratio below rank_tolerance {:.3g}) at {}",
          ev_min, ev_max, options_.rank_tolerance, StateText(t, q, qdot));
      return false;
    }
    const double inv_det = 1.0 / (a * d - b * b);
    G_inv.resize(2, 2);
    G_inv(0, 0) = d * inv_det;
    G_inv(0, 1) = G_inv(1, 0) = -b * inv_det;
    G_inv(1, 1) = a * inv_det;
  } else {
    const Eigen::SelfAdjointEigenSolver<BoundedMatrix<kMaxConstraints, kMaxConstraints>> eig(G);
    const auto& ev = eig.eigenvalues();  // ascending
    const double tol = options_.rank_tolerance * options_.rank_tolerance;
    if (eig.info() != Eigen::Success || !(ev[0] > tol * ev[h - 1])) {
      *error = fmt::format(
          "constraint Jacobian A has lost rank (singular values of A M̄^(-1/2): min² = {:.3g}, "
          "max² = {:.3g}, ratio below rank_tolerance {:.3g}) at {}",
          ev[0], ev[h - 1], options_.rank_tolerance, StateText(t, q, qdot));
      return false;
    }
    G_inv = eig.eigenvectors() * ev.cwiseInverse().asDiagonal() * eig.eigenvectors().transpose();
  }

  // Assumption 2: A M̄⁻¹ B B⁺ = A M̄⁻¹, i.e. Xᵀ (I − B B⁺) = 0.
  PinvMatrix B_pinv_local;
  const PinvMatrix* B_pinv = &B_pinv_;
  if (!constant_actuation_) {
    InputMatrix B;
    system_->Actuation(t, q, &B);
    B_pinv_local = PseudoInverse(B);
    B_pinv = &B_pinv_local;
    const int n = static_cast<int>(q.size());
    const MassMatrix complement = MassMatrix::Identity(n, n) - B * B_pinv_local;
    const double violation = (X.transpose() * complement).norm();
    if (violation > options_.assumption2_tolerance * X.norm()) {
      *error = fmt::format(
          "Assumption 2 (A M̄⁻¹ B B⁺ = A M̄⁻¹) is violated: ‖A M̄⁻¹ (I − B B⁺)‖ = {:.3g} at {}",
          violation, StateText(t, q, qdot));
      return false;
    }
  } else if (!assumption2_trivial_) {
    const double violation = (X.transpose() * B_complement_).norm();
    if (violation > options_.assumption2_tolerance * X.norm()) {
      *error = fmt::format(
          "Assumption 2 (A M̄⁻¹ B B⁺ = A M̄⁻¹) is violated: ‖A M̄⁻¹ (I − B B⁺)‖ = {:.3g} at {}",
          violation, StateText(t, q, qdot));
      return false;
    }
  }

  if (actuation_is_identity_) {
    out->K.noalias() = cv.A.transpose() * G_inv;
  } else {
    out->K.noalias() = (*B_pinv) * (cv.A.transpose() * G_inv);
  }
  const ConstraintVector rhs = cv.b - X.transpose() * out->Q;  // b − A M̄⁻¹ Q̄
  out->mu1.noalias() = out->K * rhs;
  return true;
}

// The general path above for h = 1 and B = I (the paper's scenario), written out with scalar loops
// over n: there every "matrix" but M̄⁻¹ is a vector or a number, and the dynamic-size Eigen
// products (each with its runtime size dispatch and SIMD prologue) cost more than the arithmetic.
// The loops sum in the order Eigen's coefficient-based products use for n ≤ 3, so the results
// agree with the general path to the last bit there (up to the sign of a zero) and to rounding
// beyond.
bool UdwadiaKalaba::ComputeOneConstraint(double t, const PositionVector& q,
                                         const PositionVector& qdot, const ConstraintValues& cv,
                                         UdwadiaKalabaTerms* out, std::string* error) const {
  const int n = static_cast<int>(q.size());
  MassMatrix M_inv;
  if (!InvertSymmetricPositiveDefinite(out->M, &M_inv)) {
    *error = "nominal mass matrix is not positive definite at " + StateText(t, q, qdot);
    return false;
  }
  // X = M̄⁻¹ aᵀ (n) and g = a M̄⁻¹ aᵀ for the single row a = A.
  PositionVector X(n);
  double g = 0.0, a_squared = 0.0, trace = 0.0;
  for (int i = 0; i < n; ++i) {
    double sum = 0.0;
    for (int j = 0; j < n; ++j) sum += M_inv(i, j) * cv.A(0, j);
    X[i] = sum;
    g += cv.A(0, i) * sum;
    a_squared += cv.A(0, i) * cv.A(0, i);
    trace += out->M(i, i);
  }
  // Rank check as in the general path: g negligible against ‖a‖² / trace(M̄).
  const double scale = a_squared / trace;
  if (!(g > options_.rank_tolerance * options_.rank_tolerance * scale) || !std::isfinite(g)) {
    *error = "constraint Jacobian A has lost rank (A M̄⁻¹ Aᵀ = " + std::to_string(g) + ") at " +
             StateText(t, q, qdot);
    return false;
  }
  // With B = I Assumption 2 holds trivially; K = aᵀ g⁻¹ and μ1 = K (b − X·Q̄).
  const double g_inv = 1.0 / g;
  double XQ = 0.0;
  for (int j = 0; j < n; ++j) XQ += X[j] * out->Q[j];
  const double rhs = cv.b[0] - XQ;
  out->K.resize(n, 1);
  out->mu1.resize(n);
  for (int i = 0; i < n; ++i) {
    out->K(i, 0) = cv.A(0, i) * g_inv;
    out->mu1[i] = out->K(i, 0) * rhs;
  }
  return true;
}

}  // namespace tunebench
