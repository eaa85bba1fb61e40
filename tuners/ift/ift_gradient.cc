#include "tuners/ift/ift_gradient.h"

#include <stdexcept>

namespace tunebench {

Eigen::MatrixXd ApplyIftFilter(const Eigen::MatrixXd& x, const GainVector& rho, double T, int j) {
  const double kp = rho[0], kd = rho[1];
  const double denominator = kp * T + kd;
  Eigen::MatrixXd g(x.rows(), x.cols());
  for (Eigen::Index c = 0; c < x.cols(); ++c) {
    double g_prev = 0.0, x_prev = 0.0;  // at rest
    for (Eigen::Index k = 0; k < x.rows(); ++k) {
      const double input = j == 0 ? T * x(k, c) : x(k, c) - x_prev;
      const double value = (input + kd * g_prev) / denominator;
      g(k, c) = value;
      g_prev = value;
      x_prev = x(k, c);
    }
  }
  return g;
}

IftGradientEstimate EstimateIftGradient(const Trace& e1, const Trace& e2, const Trace& e3,
                                        const GainVector& rho, double lambda,
                                        double injection_scale, IftGradientVariant variant) {
  if (!e1.status.ok() || !e2.status.ok() || !e3.status.ok()) {
    throw std::invalid_argument("EstimateIftGradient: every experiment must have completed");
  }
  if (e1.y.rows() != e2.y.rows() || e1.y.rows() != e3.y.rows() || e1.y.cols() != e2.y.cols() ||
      e1.y.cols() != e3.y.cols() || rho.size() != 2) {
    throw std::invalid_argument("EstimateIftGradient: traces must have equal sizes, ρ two gains");
  }
  const double T = e1.sample_time;
  const double inv_s = 1.0 / injection_scale;
  IftGradientEstimate est;
  if (variant == IftGradientVariant::kCorrected) {
    const Eigen::MatrixXd dy = (e2.y - e3.y) * inv_s;
    const Eigen::MatrixXd dw = (e2.w - e3.w) * inv_s;
    est.dy_dkp = ApplyIftFilter(dy, rho, T, 0);
    est.dy_dkd = ApplyIftFilter(dy, rho, T, 1);
    est.dw_dkp = ApplyIftFilter(dw, rho, T, 0);
    est.dw_dkd = ApplyIftFilter(dw, rho, T, 1);
  } else {
    est.dy_dkp = ApplyIftFilter((e3.y - e2.y) * inv_s, rho, T, 0);
    est.dy_dkd = -ApplyIftFilter(e2.y * inv_s, rho, T, 1);
    est.dw_dkp = ApplyIftFilter((e3.w - e2.w) * inv_s, rho, T, 0);
    est.dw_dkd = -ApplyIftFilter(e2.w * inv_s, rho, T, 1);
  }
  const double inv_n = 1.0 / static_cast<double>(e1.y.rows());
  // ỹ = y − y_d with y_d = 0.
  est.gradient[0] = inv_n * ((e1.y.array() * est.dy_dkp.array()).sum() +
                             lambda * (e1.w.array() * est.dw_dkp.array()).sum());
  est.gradient[1] = inv_n * ((e1.y.array() * est.dy_dkd.array()).sum() +
                             lambda * (e1.w.array() * est.dw_dkd.array()).sum());
  auto dot = [&](const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
    return (a.array() * b.array()).sum();
  };
  est.R(0, 0) = inv_n * (dot(est.dy_dkp, est.dy_dkp) + lambda * dot(est.dw_dkp, est.dw_dkp));
  est.R(1, 1) = inv_n * (dot(est.dy_dkd, est.dy_dkd) + lambda * dot(est.dw_dkd, est.dw_dkd));
  est.R(0, 1) = est.R(1, 0) =
      inv_n * (dot(est.dy_dkp, est.dy_dkd) + lambda * dot(est.dw_dkp, est.dw_dkd));
  return est;
}

}  // namespace tunebench
