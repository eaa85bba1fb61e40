#include "experiments/studies/landscape.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <thread>

#include <fmt/format.h>

namespace tunebench {

CostParts EvaluateCostParts(const ExperimentRunner& runner, const GainVector& rho) {
  ExperimentInput input;
  input.gains = rho;
  Trace trace;
  runner.Run(input, &trace);
  return ComputeCostParts(trace);
}

double EvaluateJ(const ExperimentRunner& runner, double lambda, const GainVector& rho) {
  return EvaluateCostParts(runner, rho).Total(lambda);
}

void WriteLandscapeCsv(const Landscape& landscape, std::ostream& out) {
  out << "kp,kd,J,J_tracking,J_effort\n";
  for (const auto& p : landscape.grid) {
    out << fmt::format("{},{},{},{},{}\n", p.kp, p.kd, p.J, p.tracking, p.effort);
  }
}

Landscape ComputeLandscape(const ExperimentRunner& runner, double lambda, const GainBox& box,
                           int points, int threads) {
  Landscape out;
  out.grid.resize(static_cast<std::size_t>(points) * points);
  auto axis = [&](int d, int i) {
    const double lo = std::log(box.lower[d]), hi = std::log(box.upper[d]);
    return std::exp(lo + (hi - lo) * i / (points - 1));
  };
  std::atomic<int> next{0};
  auto work = [&] {
    for (int idx; (idx = next++) < points * points;) {
      GainVector rho(2);
      rho << axis(0, idx / points), axis(1, idx % points);
      const CostParts parts = EvaluateCostParts(runner, rho);
      out.grid[static_cast<std::size_t>(idx)] = {rho[0], rho[1], parts.Total(lambda), parts.tracking,
                                                 parts.effort};
    }
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < std::max(1, threads); ++t) pool.emplace_back(work);
  work();
  for (auto& t : pool) t.join();
  out.experiments = points * points;

  // Compass search in log coordinates from the best grid point (deterministic).
  const auto best = std::min_element(out.grid.begin(), out.grid.end(),
                                     [](const auto& a, const auto& b) { return a.J < b.J; });
  Eigen::Vector2d x(std::log(best->kp), std::log(best->kd));
  double fx = best->J;
  double step = std::log(box.upper[0] / box.lower[0]) / (points - 1);
  const Eigen::Vector2d lo(std::log(box.lower[0]), std::log(box.lower[1]));
  const Eigen::Vector2d hi(std::log(box.upper[0]), std::log(box.upper[1]));
  while (step > 1e-6) {
    bool improved = false;
    for (int d = 0; d < 2 && !improved; ++d) {
      for (double sign : {1.0, -1.0}) {
        Eigen::Vector2d y = x;
        y[d] = std::clamp(y[d] + sign * step, lo[d], hi[d]);
        GainVector rho(2);
        rho << std::exp(y[0]), std::exp(y[1]);
        const double fy = EvaluateJ(runner, lambda, rho);
        ++out.experiments;
        if (fy < fx) {
          x = y;
          fx = fy;
          improved = true;
          break;
        }
      }
    }
    if (!improved) step *= 0.5;
  }
  out.best_rho.resize(2);
  out.best_rho << std::exp(x[0]), std::exp(x[1]);
  out.best_J = fx;
  return out;
}

Eigen::Vector2d FiniteDifferenceGradient(const ExperimentRunner& runner, double lambda,
                                         const GainVector& rho, double h) {
  Eigen::Vector2d g;
  for (int j = 0; j < 2; ++j) {
    GainVector plus = rho, minus = rho;
    const double dj = h * rho[j];
    plus[j] += dj;
    minus[j] -= dj;
    g[j] = (EvaluateJ(runner, lambda, plus) - EvaluateJ(runner, lambda, minus)) / (2 * dj);
  }
  return g;
}

}  // namespace tunebench
