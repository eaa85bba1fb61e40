#include "tuners/bo/gaussian_process.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <exception>
#include <limits>
#include <numbers>
#include <stdexcept>
#include <vector>

#include <fmt/format.h>
#include <nlopt.hpp>

namespace tunebench {
namespace {

const double kSqrt5 = std::sqrt(5.0);
constexpr double kFirstJitter = 1e-10;  // × s²
constexpr double kLastJitter = 1e-2;    // × s²
constexpr double kMinPivot = 1e-12;     // × s²: smallest Cholesky pivot L_ii² accepted
constexpr double kVarianceBoundSlack = 1e-4;  // × s², added to PredictBatch's variance bound
constexpr double kDefaultLengthScale = 0.3;

// What NLopt minimises: −log p(z | θ) over the free entries of θ (all but the noise when it is
// fixed). Keeps the best point seen, so a stop on roundoff or an exception loses nothing.
struct FitObjective {
  const GaussianProcess* gp = nullptr;
  Eigen::VectorXd theta;  // the full θ; the free entries are overwritten per evaluation
  int free = 0;
  double best_value = std::numeric_limits<double>::infinity();
  Eigen::VectorXd best_theta;

  int evaluations = 0;

  double operator()(const double* x, double* grad) {
    ++evaluations;
    for (int i = 0; i < free; ++i) theta[i] = x[i];
    Eigen::VectorXd g;
    const double lml = gp->LogMarginalLikelihood(theta, grad != nullptr ? &g : nullptr);
    if (!std::isfinite(lml)) {
      if (grad != nullptr) std::fill(grad, grad + free, 0.0);
      return 1e30;  // finite: LBFGS's line search backs off
    }
    if (grad != nullptr) {
      for (int i = 0; i < free; ++i) grad[i] = -g[i];
    }
    if (-lml < best_value) {
      best_value = -lml;
      best_theta = theta;
    }
    return -lml;
  }
};

double FitThunk(unsigned /*n*/, const double* x, double* grad, void* data) {
  return (*static_cast<FitObjective*>(data))(x, grad);
}

// K⁻¹ = L⁻ᵀ L⁻¹ from the lower Cholesky factor in the lower triangle of `factor`, with the
// triangles exploited: 2n³/3 flops, against 2n³ for solving K X = I (which took most of a
// likelihood gradient). L⁻¹ by block columns, each a triangular solve of the part of L below
// its diagonal block; K⁻¹'s lower triangle as a sum over L⁻¹'s block rows of symmetric rank-b
// updates (block row r is zero right of its diagonal block); then the upper triangle copied.
void InverseFromCholesky(const Eigen::MatrixXd& factor, Eigen::MatrixXd* Linv,
                         Eigen::MatrixXd* inverse) {
  constexpr Eigen::Index kBlock = 32;
  const Eigen::Index n = factor.rows();
  Linv->setZero(n, n);
  for (Eigen::Index j = 0; j < n; j += kBlock) {
    const Eigen::Index b = std::min(kBlock, n - j);
    auto panel = Linv->block(j, j, n - j, b);
    panel.topRows(b).setIdentity();
    factor.bottomRightCorner(n - j, n - j).triangularView<Eigen::Lower>().solveInPlace(panel);
  }
  inverse->setZero(n, n);
  for (Eigen::Index r = 0; r < n; r += kBlock) {
    const Eigen::Index b = std::min(kBlock, n - r);
    inverse->topLeftCorner(r + b, r + b).selfadjointView<Eigen::Lower>().rankUpdate(
        Linv->block(r, 0, b, r + b).transpose());
  }
  for (Eigen::Index c = 0; c + 1 < n; ++c) {
    inverse->row(c).tail(n - c - 1) = inverse->col(c).tail(n - c - 1).transpose();
  }
}

}  // namespace

double GaussianProcess::Matern52(double r) {
  return (1.0 + kSqrt5 * r + (5.0 / 3.0) * r * r) * std::exp(-kSqrt5 * r);
}

GaussianProcess::GaussianProcess(int dim, const Options& options)
    : dim_(dim), options_(options) {
  if (dim < 1) throw std::invalid_argument(fmt::format("GaussianProcess: dim = {} < 1", dim));
  if (!(options.min_length_scale > 0 && options.min_length_scale < options.max_length_scale &&
        options.min_signal_variance > 0 &&
        options.min_signal_variance < options.max_signal_variance &&
        options.noise_variance > 0 &&
        (!options.learn_noise || options.noise_variance < options.max_noise_variance))) {
    throw std::invalid_argument("GaussianProcess: hyper-parameter bounds must be positive and "
                                "ordered");
  }
  theta_ = DefaultHyperparameters();
  X_.resize(dim, 0);
}

Eigen::VectorXd GaussianProcess::DefaultHyperparameters() const {
  Eigen::VectorXd theta(dim_ + 2);
  const double ell = std::clamp(kDefaultLengthScale, options_.min_length_scale,
                                options_.max_length_scale);
  theta.head(dim_).setConstant(std::log(ell));
  theta[dim_] = std::log(std::clamp(1.0, options_.min_signal_variance,
                                    options_.max_signal_variance));
  theta[dim_ + 1] = std::log(options_.noise_variance);
  return theta;
}

Eigen::VectorXd GaussianProcess::LowerBounds() const {
  Eigen::VectorXd lo(dim_ + 2);
  lo.head(dim_).setConstant(std::log(options_.min_length_scale));
  lo[dim_] = std::log(options_.min_signal_variance);
  lo[dim_ + 1] = std::log(options_.noise_variance);
  return lo;
}

Eigen::VectorXd GaussianProcess::UpperBounds() const {
  Eigen::VectorXd hi(dim_ + 2);
  hi.head(dim_).setConstant(std::log(options_.max_length_scale));
  hi[dim_] = std::log(options_.max_signal_variance);
  hi[dim_ + 1] = std::log(options_.learn_noise ? options_.max_noise_variance
                                               : options_.noise_variance);
  return hi;
}

void GaussianProcess::SetData(const Eigen::MatrixXd& X, const Eigen::VectorXd& y) {
  if (X.rows() != dim_ || X.cols() != y.size()) {
    throw std::invalid_argument(fmt::format("GaussianProcess::SetData: X is {} × {} and y has {} "
                                            "entries: expected {} × n and n",
                                            X.rows(), X.cols(), y.size(), dim_));
  }
  if (!X.allFinite() || !y.allFinite()) {
    throw std::invalid_argument("GaussianProcess::SetData: non-finite data");
  }
  // New observations appended to the old ones at an unchanged θ: the factor grows by bordering,
  // O(n²) per point, instead of a new O(n³) factorisation.
  const int old_n = static_cast<int>(X_.cols());
  const bool extends = factorized_ && old_n > 0 && X.cols() > old_n &&
                       X.leftCols(old_n) == X_;
  X_ = X;
  y_ = y;
  const int n = size();
  sqdist_.resize(static_cast<std::size_t>(dim_));
  for (int i = 0; i < dim_; ++i) {
    sqdist_[static_cast<std::size_t>(i)] =
        (X.row(i).transpose().replicate(1, n) - X.row(i).replicate(n, 1)).array().square();
  }
  y_mean_ = 0.0;
  y_scale_ = 1.0;
  if (options_.standardize && n > 0) {
    const double mean = y.mean();
    y_mean_ = options_.center == Center::kMax ? y.maxCoeff() : mean;
    if (n > 1) {
      const double sd = std::sqrt((y.array() - mean).square().sum() / (n - 1));
      if (sd > 1e-12 * std::max(1.0, std::abs(mean))) y_scale_ = sd;
    }
  }
  z_ = (y.array() - y_mean_) / y_scale_;
  if (extends && ExtendFactor(old_n)) {
    alpha_ = L_.triangularView<Eigen::Lower>().solve(z_);
    L_.transpose().triangularView<Eigen::Upper>().solveInPlace(alpha_);
  } else {
    Refactorize();
  }
}

bool GaussianProcess::ExtendFactor(int old_n) {
  const int n = size();
  const Eigen::ArrayXd inv_ell2 = (-2.0 * theta_.head(dim_)).array().exp();
  const double s2 = std::exp(theta_[dim_]);
  const double diagonal = FactorDiagonal();
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(n, n);
  L.topLeftCorner(old_n, old_n) = L_;
  for (int i = old_n; i < n; ++i) {
    // k(x_i, x_b), b < i, entry by entry as KernelMatrices computes it.
    Eigen::ArrayXd r2 = Eigen::ArrayXd::Zero(i);
    for (int d = 0; d < dim_; ++d) {
      r2 += sqdist_[static_cast<std::size_t>(d)].row(i).head(i).transpose() * inv_ell2[d];
    }
    const Eigen::ArrayXd r = r2.sqrt();
    Eigen::VectorXd l = (s2 * (1.0 + kSqrt5 * r + (5.0 / 3.0) * r2) * (-kSqrt5 * r).exp()).matrix();
    L.topLeftCorner(i, i).triangularView<Eigen::Lower>().solveInPlace(l);
    const double pivot = diagonal - l.squaredNorm();
    // Factorize's acceptance test; below it, a full factorisation chooses the jitter again.
    if (!(pivot > kMinPivot * s2)) return false;
    L.row(i).head(i) = l.transpose();
    L(i, i) = std::sqrt(pivot);
  }
  L_ = std::move(L);
  return true;
}

void GaussianProcess::SetHyperparameters(const Eigen::VectorXd& theta) {
  if (theta.size() != dim_ + 2 || !theta.allFinite()) {
    throw std::invalid_argument(fmt::format(
        "GaussianProcess::SetHyperparameters: expected {} finite entries, got {}", dim_ + 2,
        theta.size()));
  }
  theta_ = theta;
  Refactorize();
}

void GaussianProcess::KernelMatrices(const Eigen::VectorXd& theta, Eigen::MatrixXd* K,
                                     Eigen::ArrayXXd* G) const {
  const int n = size();
  const Eigen::ArrayXd inv_ell2 = (-2.0 * theta.head(dim_)).array().exp();
  const double s2 = std::exp(theta[dim_]);
  // In place, into the workspace: n × n temporaries would cost page faults per evaluation.
  Eigen::ArrayXXd& r2 = ws_.r2;
  Eigen::ArrayXXd& r = ws_.r;
  Eigen::ArrayXXd& e = ws_.e;
  r2.resize(n, n);
  r2.setZero();
  for (int i = 0; i < dim_; ++i) r2 += sqdist_[static_cast<std::size_t>(i)] * inv_ell2[i];
  r.resize(n, n);
  r = r2.sqrt();
  e.resize(n, n);
  e = (-kSqrt5 * r).exp();
  K->resize(n, n);
  K->array() = s2 * (1.0 + kSqrt5 * r + (5.0 / 3.0) * r2) * e;
  // ∂k/∂log ℓ_i = G ∘ (x_i − x'_i)²/ℓ_i², G = s² (5/3)(1 + √5 r) e^{−√5 r} (finite at r = 0).
  if (G != nullptr) {
    G->resize(n, n);
    *G = s2 * (5.0 / 3.0) * (1.0 + kSqrt5 * r) * e;
  }
}

bool GaussianProcess::Factorize(const Eigen::MatrixXd& K, const Eigen::VectorXd& theta,
                                Eigen::LLT<Eigen::MatrixXd>* llt, double* jitter) const {
  const int n = size();
  const double s2 = std::exp(theta[dim_]);
  const double noise = std::exp(theta[dim_ + 1]);
  Eigen::MatrixXd& A = ws_.A;
  A.resize(n, n);
  for (double j = 0.0; j <= kLastJitter * s2 * 1.0000001;
       j = j == 0.0 ? kFirstJitter * s2 : 10.0 * j) {
    A = K;
    A.diagonal().array() += noise + j;
    llt->compute(A);
    // Pivots at rounding level (coincident points, a tiny nugget) count as failures.
    if (llt->info() == Eigen::Success &&
        (n == 0 || llt->matrixLLT().diagonal().array().square().minCoeff() > kMinPivot * s2)) {
      *jitter = j;
      return true;
    }
  }
  return false;
}

double GaussianProcess::FactorDiagonal() const {
  return std::exp(theta_[dim_]) + std::exp(theta_[dim_ + 1]) + jitter_;
}

void GaussianProcess::Refactorize() {
  ++factorizations_;
  KernelMatrices(theta_, &ws_.K, nullptr);
  factorized_ = Factorize(ws_.K, theta_, &ws_.llt, &jitter_);
  if (!factorized_) {
    throw std::runtime_error(fmt::format(
        "GaussianProcess: the {} × {} kernel matrix is not positive definite even with jitter "
        "{:.1e} · s²",
        size(), size(), kLastJitter));
  }
  L_ = ws_.llt.matrixL();
  alpha_ = ws_.llt.solve(z_);
}

double GaussianProcess::LogMarginalLikelihood(const Eigen::VectorXd& theta,
                                              Eigen::VectorXd* gradient) const {
  const int n = size();
  Eigen::MatrixXd& K = ws_.K;
  Eigen::ArrayXXd& G = ws_.G;
  KernelMatrices(theta, &K, gradient != nullptr ? &G : nullptr);
  Eigen::LLT<Eigen::MatrixXd>& llt = ws_.llt;
  double jitter = 0.0;
  if (!Factorize(K, theta, &llt, &jitter)) return -std::numeric_limits<double>::infinity();
  const Eigen::VectorXd alpha = llt.solve(z_);
  const double log_det = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  const double lml =
      -0.5 * z_.dot(alpha) - 0.5 * log_det - 0.5 * n * std::log(2.0 * std::numbers::pi);
  if (gradient == nullptr) return lml;

  // W = α αᵀ − K⁻¹; ∂L/∂θ_j = ½ Σ_ab W_ab ∂K_ab/∂θ_j.
  Eigen::MatrixXd& W = ws_.W;
  InverseFromCholesky(llt.matrixLLT(), &ws_.Linv, &W);
  W *= -1.0;
  W.noalias() += alpha * alpha.transpose();
  const Eigen::ArrayXd inv_ell2 = (-2.0 * theta.head(dim_)).array().exp();
  gradient->resize(dim_ + 2);
  for (int i = 0; i < dim_; ++i) {
    (*gradient)[i] =
        0.5 * inv_ell2[i] * (W.array() * G * sqdist_[static_cast<std::size_t>(i)]).sum();
  }
  (*gradient)[dim_] = 0.5 * (W.array() * K.array()).sum();                 // ∂K/∂log s² = K_f
  (*gradient)[dim_ + 1] = 0.5 * std::exp(theta[dim_ + 1]) * W.trace();  // ∂K/∂log σ² = σ² I
  return lml;
}

double GaussianProcess::FitHyperparameters(Random& rng) {
  return FitHyperparameters(rng, options_.fit_starts);
}

double GaussianProcess::FitHyperparameters(Random& rng, int random_starts) {
  const Eigen::VectorXd lo = LowerBounds(), hi = UpperBounds();
  const int free = options_.learn_noise ? dim_ + 2 : dim_ + 1;

  // The previous fit (a warm start: over successive fits the random starts accumulate), or the
  // default before the first; then the random starts.
  std::vector<Eigen::VectorXd> starts;
  starts.push_back(fitted_ ? theta_ : DefaultHyperparameters());
  for (int s = 0; s < random_starts; ++s) {
    Eigen::VectorXd t(dim_ + 2);
    for (int i = 0; i < dim_ + 2; ++i) t[i] = lo[i] + (hi[i] - lo[i]) * rng.Uniform();
    starts.push_back(t);
  }

  FitObjective objective;
  objective.gp = this;
  objective.free = free;
  nlopt::opt opt(nlopt::LD_LBFGS, static_cast<unsigned>(free));
  opt.set_lower_bounds(std::vector<double>(lo.data(), lo.data() + free));
  opt.set_upper_bounds(std::vector<double>(hi.data(), hi.data() + free));
  opt.set_min_objective(FitThunk, &objective);
  opt.set_maxeval(options_.fit_max_evaluations);
  opt.set_ftol_rel(1e-9);
  opt.set_xtol_rel(1e-7);
  for (Eigen::VectorXd start : starts) {
    start = start.cwiseMax(lo).cwiseMin(hi);
    if (!options_.learn_noise) start[dim_ + 1] = std::log(options_.noise_variance);
    objective.theta = start;
    std::vector<double> x(start.data(), start.data() + free);
    double f = 0.0;
    try {
      opt.optimize(x, f);
    } catch (const std::exception&) {
      // Roundoff-limited or a failed line search: the best point seen is kept.
    }
  }
  last_fit_evaluations_ = objective.evaluations;
  if (objective.best_theta.size() == dim_ + 2) {
    SetHyperparameters(objective.best_theta);
    fitted_ = true;
  }
  return -objective.best_value;
}

void GaussianProcess::Predict(const Eigen::VectorXd& x, double* mean, double* variance,
                              Eigen::VectorXd* mean_gradient,
                              Eigen::VectorXd* variance_gradient) const {
  const int n = size();
  const Eigen::ArrayXd inv_ell2 = (-2.0 * theta_.head(dim_)).array().exp();
  const double s2 = std::exp(theta_[dim_]);
  const bool gradients = mean_gradient != nullptr || variance_gradient != nullptr;
  const Eigen::ArrayXXd D = (-X_).colwise() + x;  // dim × n: x − X_b
  const Eigen::ArrayXd r2 = (D.square().colwise() * inv_ell2).colwise().sum().transpose();
  const Eigen::ArrayXd r = r2.sqrt();
  const Eigen::ArrayXd e = (-kSqrt5 * r).exp();
  const Eigen::VectorXd k = (s2 * (1.0 + kSqrt5 * r + (5.0 / 3.0) * r2) * e).matrix();
  const double mean_z = n > 0 ? k.dot(alpha_) : 0.0;
  *mean = y_mean_ + y_scale_ * mean_z;
  // The variance needs L⁻¹k, O(n²); the mean alone is O(n).
  const bool wants_variance = variance != nullptr || variance_gradient != nullptr;
  Eigen::VectorXd v;
  double var_z = 0.0;
  if (wants_variance) {
    v = k;
    if (n > 0) L_.triangularView<Eigen::Lower>().solveInPlace(v);
    var_z = std::max(s2 - v.squaredNorm(), 0.0);
    if (variance != nullptr) *variance = y_scale_ * y_scale_ * var_z;
  }
  if (!gradients) return;
  // ∂k(x, X_b)/∂x = −(5/3) s² (1 + √5 r) e^{−√5 r} (x − X_b)/ℓ².
  const Eigen::ArrayXd g = -(5.0 / 3.0) * s2 * (1.0 + kSqrt5 * r) * e;
  const Eigen::MatrixXd dk = ((D.colwise() * inv_ell2).rowwise() * g.transpose()).matrix();
  if (mean_gradient != nullptr) {
    *mean_gradient = n > 0 ? Eigen::VectorXd(y_scale_ * (dk * alpha_))
                           : Eigen::VectorXd::Zero(dim_);
  }
  if (variance_gradient != nullptr) {
    if (n > 0 && var_z > 0) {
      L_.transpose().triangularView<Eigen::Upper>().solveInPlace(v);  // K⁻¹ k
      *variance_gradient = -2.0 * y_scale_ * y_scale_ * (dk * v);
    } else {
      variance_gradient->setZero(dim_);
    }
  }
}

void GaussianProcess::PredictBatch(const Eigen::MatrixXd& U, Eigen::VectorXd* mean,
                                   Eigen::VectorXd* variance,
                                   Eigen::VectorXd* variance_bound) const {
  const int n = size();
  const Eigen::Index m = U.cols();
  const Eigen::ArrayXd inv_ell2 = (-2.0 * theta_.head(dim_)).array().exp();
  const double s2 = std::exp(theta_[dim_]);
  const double y2 = y_scale_ * y_scale_;
  mean->resize(m);
  if (variance != nullptr) variance->resize(m);
  if (variance_bound != nullptr) variance_bound->resize(m);
  if (n == 0) {
    mean->setConstant(y_mean_);
    if (variance != nullptr) variance->setConstant(y2 * s2);
    if (variance_bound != nullptr) variance_bound->setConstant(y2 * s2);
    return;
  }
  // In blocks of columns, so the n × block temporaries stay small (and in cache).
  constexpr Eigen::Index kBlock = 64;
  Eigen::ArrayXXd r2(n, kBlock);
  Eigen::MatrixXd Ks(n, kBlock);
  for (Eigen::Index c0 = 0; c0 < m; c0 += kBlock) {
    const Eigen::Index b = std::min(kBlock, m - c0);
    r2.resize(n, b);
    r2.setZero();
    for (int i = 0; i < dim_; ++i) {
      for (Eigen::Index c = 0; c < b; ++c) {
        r2.col(c) += (X_.row(i).transpose().array() - U(i, c0 + c)).square() * inv_ell2[i];
      }
    }
    Ks.resize(n, b);
    Ks.array() = r2.sqrt();  // r
    Ks.array() = s2 * (1.0 + kSqrt5 * Ks.array() + (5.0 / 3.0) * r2) * (-kSqrt5 * Ks.array()).exp();
    mean->segment(c0, b) = (y_mean_ + y_scale_ * (Ks.transpose() * alpha_).array()).matrix();
    if (variance_bound != nullptr) {
      for (Eigen::Index c = 0; c < b; ++c) {
        (*variance_bound)[c0 + c] = y2 * NearestVarianceBound(Ks.col(c), s2, inv_ell2);
      }
    }
    if (variance == nullptr) continue;
    L_.triangularView<Eigen::Lower>().solveInPlace(Ks);
    variance->segment(c0, b) =
        (y2 * (s2 - Ks.colwise().squaredNorm().transpose().array()).max(0.0)).matrix();
  }
}

double GaussianProcess::NearestVarianceBound(const Eigen::Ref<const Eigen::VectorXd>& k, double s2,
                                             const Eigen::ArrayXd& inv_ell2) const {
  // The kBoundPoints observations most correlated with x (largest k_j), in descending order.
  constexpr int kBoundPoints = 8;
  const int n = size();
  const int p = std::min(kBoundPoints, n);
  std::array<int, kBoundPoints> near{};
  int found = 0;
  for (int j = 0; j < n; ++j) {
    if (found == p && k[j] <= k[near[static_cast<std::size_t>(p - 1)]]) continue;
    int at = found < p ? found++ : p - 1;
    while (at > 0 && k[near[static_cast<std::size_t>(at - 1)]] < k[j]) {
      near[static_cast<std::size_t>(at)] = near[static_cast<std::size_t>(at - 1)];
      --at;
    }
    near[static_cast<std::size_t>(at)] = j;
  }
  // K_SS (with K's diagonal: s² + σ² + jitter) and k_S, then s² − k_Sᵀ K_SS⁻¹ k_S.
  using Small = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, kBoundPoints, kBoundPoints>;
  using SmallVector = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, kBoundPoints, 1>;
  const double diagonal = FactorDiagonal();
  Small KSS(p, p);
  SmallVector kS(p);
  for (int a = 0; a < p; ++a) {
    const int ia = near[static_cast<std::size_t>(a)];
    kS[a] = k[ia];
    KSS(a, a) = diagonal;
    for (int b = 0; b < a; ++b) {
      const int ib = near[static_cast<std::size_t>(b)];
      double r2 = 0.0;
      for (int d = 0; d < dim_; ++d) r2 += sqdist_[static_cast<std::size_t>(d)](ia, ib) * inv_ell2[d];
      KSS(a, b) = KSS(b, a) = s2 * Matern52(std::sqrt(r2));
    }
  }
  const Eigen::LLT<Small> llt(KSS);
  double bound = s2 - kS[0] * kS[0] / diagonal;  // the most correlated point alone
  if (llt.info() == Eigen::Success) {
    SmallVector v = kS;
    llt.matrixL().solveInPlace(v);
    bound = std::min(bound, s2 - v.squaredNorm());
  }
  // Slack for rounding: the full variance s² − ‖L⁻¹k‖² of clustered points under a small nugget
  // carries errors of order ε · cond(K) · s², and cond(K) reaches ~1e10. Far from the best
  // acquisition values, the slack costs the pruning nothing.
  return std::max(bound, 0.0) + kVarianceBoundSlack * s2;
}

}  // namespace tunebench
