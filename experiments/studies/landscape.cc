#include "experiments/studies/landscape.h"

#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <iostream>
#include <mutex>
#include <stdexcept>
#include <thread>

#include <fmt/format.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>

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
  out << landscape.names[0] << "," << landscape.names[1] << ",J,J_tracking,J_effort\n";
  for (const auto& p : landscape.grid) {
    out << fmt::format("{},{},{},{},{}\n", p.gains[0], p.gains[1], p.J, p.tracking, p.effort);
  }
}

ProgressCallback TerminalProgress(const std::string& label) {
  if (::isatty(STDOUT_FILENO) != 1) return {};
  const auto start = std::chrono::steady_clock::now();
  return [label, start](int done, int total) {
    const double elapsed =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    const double rate = done / std::max(elapsed, 1e-9);
    std::cout << fmt::format("\r  {}: {}/{}, {:.0f}/s, {:.0f} s left   ", label, done, total, rate,
                             (total - done) / std::max(rate, 1e-9))
              << (done == total ? "\n" : "") << std::flush;
  };
}

namespace {

// The grid, in parallel: each point writes only its own slot, so any thread count gives the
// same bits.
void FillGrid(const ExperimentRunner& runner, double lambda, const GainBox& box, int points,
              int threads, const ProgressCallback& progress, Landscape* out) {
  out->grid.resize(static_cast<std::size_t>(points) * points);
  auto axis = [&](int d, int i) {
    const double lo = std::log(box.lower[d]), hi = std::log(box.upper[d]);
    return std::exp(lo + (hi - lo) * i / (points - 1));
  };
  const int workers = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<std::size_t>(workers));
  std::atomic<int> done{0};
  std::mutex print;
  tbb::parallel_for(0, points * points, [&](int idx) {
    GainVector rho(2);
    rho << axis(0, idx / points), axis(1, idx % points);
    const CostParts parts = EvaluateCostParts(runner, rho);
    out->grid[static_cast<std::size_t>(idx)] = {{rho[0], rho[1]}, parts.Total(lambda),
                                                parts.tracking, parts.effort};
    const int n = ++done;
    if (progress && (n % 64 == 0 || n == points * points)) {
      std::lock_guard<std::mutex> lock(print);
      progress(n, points * points);
    }
  });
  out->experiments = points * points;
}

}  // namespace

Landscape ComputeLandscape(const ExperimentRunner& runner, double lambda, const GainBox& box,
                           int points, int threads, const ProgressCallback& progress) {
  if (box.size() != 2 || !box.all_log()) {
    throw std::invalid_argument(fmt::format(
        "the landscape is a log grid over exactly two log-scale gains; this gain space has {} "
        "(choose two with tuner.gains.names)",
        box.size()));
  }
  if (points < 3 || points > 2000) {
    throw std::invalid_argument(fmt::format("landscape points = {}: expected 3 … 2000", points));
  }
  Landscape out;
  out.names = {box.name(0), box.name(1)};
  FillGrid(runner, lambda, box, points, threads, progress, &out);

  // Compass search in log coordinates from the best grid point (deterministic).
  const auto best = std::min_element(out.grid.begin(), out.grid.end(),
                                     [](const auto& a, const auto& b) { return a.J < b.J; });
  Eigen::Vector2d x(std::log(best->gains[0]), std::log(best->gains[1]));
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

GainVector FiniteDifferenceGradient(const ExperimentRunner& runner, double lambda,
                                    const GainVector& rho, double h) {
  GainVector g(rho.size());
  for (int j = 0; j < rho.size(); ++j) {
    GainVector plus = rho, minus = rho;
    const double dj = h * rho[j];
    plus[j] += dj;
    minus[j] -= dj;
    g[j] = (EvaluateJ(runner, lambda, plus) - EvaluateJ(runner, lambda, minus)) / (2 * dj);
  }
  return g;
}

}  // namespace tunebench
