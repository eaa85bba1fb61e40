#include "experiments/suite/landscape.h"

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

#include "tuners/batch.h"

namespace tunebench {

CostParts EvaluateCostParts(const ExperimentRunner& runner, const GainVector& rho) {
  ExperimentInput input;
  input.gains = rho;
  input.recording = TraceRecording::kTuning;  // J needs y and w only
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

namespace {

// The grid, in parallel (tuners/batch.h): each point writes only its own slot, so any thread count
// gives the same bits.
void FillGrid(const ExperimentRunner& runner, double lambda, const GainBox& box, int points,
              int threads, const ProgressCallback& progress, Landscape* out) {
  const int total = points * points;
  auto axis = [&](int d, int i) {
    const double lo = std::log(box.lower[d]), hi = std::log(box.upper[d]);
    return std::exp(lo + (hi - lo) * i / (points - 1));
  };
  std::vector<GainVector> rhos(static_cast<std::size_t>(total), GainVector(2));
  for (int idx = 0; idx < total; ++idx) {
    rhos[static_cast<std::size_t>(idx)] << axis(0, idx / points), axis(1, idx % points);
  }
  std::function<void(int)> done;
  if (progress) {
    done = [&](int n) {
      if (n % 64 == 0 || n == total) progress(n, total);
    };
  }
  const std::vector<CostParts> parts = BatchCostParts(runner, rhos, threads, done);
  out->grid.resize(static_cast<std::size_t>(total));
  for (std::size_t i = 0; i < rhos.size(); ++i) {
    out->grid[i] = {{rhos[i][0], rhos[i][1]}, parts[i].Total(lambda), parts[i].tracking,
                    parts[i].effort};
  }
  out->experiments = total;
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

  // Compass search in log coordinates from the best grid point (deterministic): the four moves
  // in the order (+ρ1, −ρ1, +ρ2, −ρ2), the first that improves is taken, else the step halves.
  // With several workers the moves are tried in chunks of that many at once, and a chunk is
  // read in order up to its first improvement: the moves and the count of experiments are the
  // one-at-a-time search's (the rest of the chunk is work thrown away).
  const auto best = std::min_element(out.grid.begin(), out.grid.end(),
                                     [](const auto& a, const auto& b) { return a.J < b.J; });
  Eigen::Vector2d x(std::log(best->gains[0]), std::log(best->gains[1]));
  double fx = best->J;
  double step = std::log(box.upper[0] / box.lower[0]) / (points - 1);
  const Eigen::Vector2d lo(std::log(box.lower[0]), std::log(box.lower[1]));
  const Eigen::Vector2d hi(std::log(box.upper[0]), std::log(box.upper[1]));
  const std::size_t chunk = static_cast<std::size_t>(BatchWorkers(threads));
  while (step > 1e-6) {
    std::vector<Eigen::Vector2d> moves;
    std::vector<GainVector> rhos;
    for (int d = 0; d < 2; ++d) {
      for (double sign : {1.0, -1.0}) {
        Eigen::Vector2d y = x;
        y[d] = std::clamp(y[d] + sign * step, lo[d], hi[d]);
        GainVector rho(2);
        rho << std::exp(y[0]), std::exp(y[1]);
        moves.push_back(y);
        rhos.push_back(rho);
      }
    }
    bool improved = false;
    for (std::size_t first = 0; first < moves.size() && !improved; first += chunk) {
      const std::size_t last = std::min(moves.size(), first + chunk);
      const std::vector<GainVector> tried(rhos.begin() + static_cast<std::ptrdiff_t>(first),
                                          rhos.begin() + static_cast<std::ptrdiff_t>(last));
      const std::vector<CostParts> parts =
          BatchCostParts(runner, tried, static_cast<int>(tried.size()));
      for (std::size_t j = first; j < last; ++j) {
        const double fy = parts[j - first].Total(lambda);
        ++out.experiments;
        if (fy < fx) {
          x = moves[j];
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
                                    const GainVector& rho, double h, int threads) {
  const int n = static_cast<int>(rho.size());
  std::vector<GainVector> points;  // ρ + d_j e_j, ρ − d_j e_j for j = 0 … n − 1
  for (int j = 0; j < n; ++j) {
    GainVector plus = rho, minus = rho;
    const double dj = h * rho[j];
    plus[j] += dj;
    minus[j] -= dj;
    points.push_back(plus);
    points.push_back(minus);
  }
  const std::vector<CostParts> parts = BatchCostParts(runner, points, threads);
  GainVector g(n);
  for (int j = 0; j < n; ++j) {
    const double dj = h * rho[j];
    g[j] = (parts[2 * static_cast<std::size_t>(j)].Total(lambda) -
            parts[2 * static_cast<std::size_t>(j) + 1].Total(lambda)) /
           (2 * dj);
  }
  return g;
}

}  // namespace tunebench
