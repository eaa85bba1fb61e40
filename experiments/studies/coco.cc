#include "experiments/studies/coco.h"

#include <cmath>
#include <limits>

namespace tunebench {

std::vector<double> CocoTargets(double first_exponent, double last_exponent, double decades) {
  std::vector<double> targets;
  const int steps = static_cast<int>(std::lround((first_exponent - last_exponent) / decades));
  for (int i = 0; i <= steps; ++i) targets.push_back(std::pow(10.0, first_exponent - i * decades));
  return targets;
}

int HitAt(const CocoRun& run, double target) {
  for (int e = 0; e < run.spent(); ++e) {
    if (run.gap[static_cast<std::size_t>(e)] <= target) return e + 1;
  }
  return 0;
}

double ExpectedRunningTime(const std::vector<int>& hit_at, const std::vector<int>& spent) {
  double total = 0;
  int successes = 0;
  for (std::size_t i = 0; i < hit_at.size(); ++i) {
    if (hit_at[i] > 0) {
      total += hit_at[i];
      ++successes;
    } else {
      total += spent[i];
    }
  }
  return successes > 0 ? total / successes : std::numeric_limits<double>::infinity();
}

double ExpectedRunningTime(const std::vector<CocoRun>& runs, double target) {
  std::vector<int> hits, spent;
  for (const CocoRun& run : runs) {
    hits.push_back(HitAt(run, target));
    spent.push_back(run.spent());
  }
  return ExpectedRunningTime(hits, spent);
}

std::vector<double> RuntimeEcdf(const std::vector<CocoRun>& runs, const std::vector<double>& targets,
                                int budget) {
  std::vector<double> count(static_cast<std::size_t>(budget) + 1, 0.0);  // hits at exactly e
  for (const CocoRun& run : runs) {
    for (double target : targets) {
      const int hit = HitAt(run, target);
      if (hit > 0 && hit <= budget) count[static_cast<std::size_t>(hit)] += 1;
    }
  }
  const double pairs = static_cast<double>(runs.size() * targets.size());
  std::vector<double> ecdf(static_cast<std::size_t>(budget));
  double cumulative = 0;
  for (int e = 1; e <= budget; ++e) {
    cumulative += count[static_cast<std::size_t>(e)];
    ecdf[static_cast<std::size_t>(e - 1)] = pairs > 0 ? cumulative / pairs : 0.0;
  }
  return ecdf;
}

double EcdfArea(const std::vector<double>& ecdf) {
  if (ecdf.size() < 2) return ecdf.empty() ? 0.0 : ecdf[0];
  // Trapezoids in log e over [1, budget], divided by log(budget).
  double area = 0;
  for (std::size_t e = 1; e < ecdf.size(); ++e) {
    area += 0.5 * (ecdf[e - 1] + ecdf[e]) * (std::log(e + 1.0) - std::log(static_cast<double>(e)));
  }
  return area / std::log(static_cast<double>(ecdf.size()));
}

}  // namespace tunebench
