#include "lib/sim/cost.h"

#include <cmath>
#include <limits>

namespace tunebench {

CostParts ComputeCostParts(const Trace& trace) {
  if (!trace.status.ok() || trace.num_samples == 0) {
    constexpr double inf = std::numeric_limits<double>::infinity();
    return {inf, inf};
  }
  const double scale = 1.0 / (2.0 * trace.num_samples);
  return {scale * trace.y.squaredNorm(), scale * trace.w.squaredNorm()};
}

double ComputeCost(const Trace& trace, double lambda) {
  return ComputeCostParts(trace).Total(lambda);
}

void ComputeResiduals(const Trace& trace, double lambda, Eigen::VectorXd* residuals) {
  const int N = trace.num_samples;
  const int h = static_cast<int>(trace.y.cols());
  residuals->resize(2 * N * h);
  if (!trace.status.ok()) {
    residuals->setConstant(std::numeric_limits<double>::infinity());
    return;
  }
  const double s = 1.0 / std::sqrt(static_cast<double>(N));
  const double sw = std::sqrt(lambda) * s;
  for (int k = 0; k < N; ++k) {
    for (int j = 0; j < h; ++j) {
      (*residuals)[k * h + j] = s * trace.y(k, j);
      (*residuals)[N * h + k * h + j] = sw * trace.w(k, j);
    }
  }
}

}  // namespace tunebench
