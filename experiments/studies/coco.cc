#include "experiments/studies/coco.h"

#include <cmath>
#include <limits>

#include "lib/core/random.h"

namespace tunebench {

std::vector<double> CocoTargets(double first_exponent, double last_exponent, double decades) {
  std::vector<double> targets;
  const int steps = static_cast<int>(std::lround((first_exponent - last_exponent) / decades));
  // 10^(k/5) from its integer exponent: the decades (1, 0.1, …) come out exact.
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

void EcdfRuns::Add(CocoRun run, int restart_group, std::vector<double> gradable_targets,
                   std::uint64_t run_seed, int run_budget) {
  seed.push_back(run_seed);
  budget.push_back(run_budget);
  runs.push_back(std::move(run));
  group.push_back(restart_group);
  targets.push_back(std::move(gradable_targets));
}

namespace {

std::vector<double> Cumulate(const std::vector<double>& count, double pairs, int budget) {
  std::vector<double> ecdf(static_cast<std::size_t>(budget));
  double cumulative = 0;
  for (int e = 1; e <= budget; ++e) {
    cumulative += count[static_cast<std::size_t>(e)];
    ecdf[static_cast<std::size_t>(e - 1)] = pairs > 0 ? cumulative / pairs : 0.0;
  }
  return ecdf;
}

}  // namespace

std::vector<EcdfContribution> EcdfContributions(const EcdfRuns& in) {
  std::vector<EcdfContribution> out(in.runs.size());
  for (std::size_t i = 0; i < in.runs.size(); ++i) {
    const int budget = in.budget[i];
    EcdfContribution& c = out[i];
    c.hits.assign(static_cast<std::size_t>(budget) + 1, 0.0);
    std::vector<std::size_t> pool;  // the run's restart group
    for (std::size_t j = 0; j < in.runs.size(); ++j) {
      if (in.group[j] == in.group[i]) pool.push_back(j);
    }
    const CocoRun& run = in.runs[i];
    for (std::size_t t = 0; t < in.targets[i].size(); ++t) {
      const double target = in.targets[i][t];
      c.pairs += 1;
      const int hit = HitAt(run, target);
      if (hit > 0) {
        if (hit <= budget) c.hits[static_cast<std::size_t>(hit)] += 1;
        continue;
      }
      if (run.spent() >= budget) continue;  // used the whole budget: unsolved
      // Simulated restarts (COCO): continue with drawn runs until one hits or the budget ends.
      Random rng(StreamSeed(in.seed[i], t));
      for (int d = 0; d < kSimulatedRestarts; ++d) {
        long total = run.spent();
        for (int draws = 0; draws < 4 * budget && total < budget; ++draws) {
          const CocoRun& next = in.runs[pool[static_cast<std::size_t>(rng.Uniform() * pool.size()) % pool.size()]];
          const int h = HitAt(next, target);
          if (h > 0) {
            if (total + h <= budget) c.hits[static_cast<std::size_t>(total + h)] += 1.0 / kSimulatedRestarts;
            break;
          }
          total += next.spent() > 0 ? next.spent() : 1;  // a run that spent nothing still costs a try
        }
      }
    }
  }
  return out;
}

std::vector<double> RuntimeEcdf(const std::vector<const EcdfContribution*>& runs, int budget) {
  std::vector<double> count(static_cast<std::size_t>(budget) + 1, 0.0);
  double pairs = 0;
  for (const EcdfContribution* c : runs) {
    pairs += c->pairs;
    for (std::size_t e = 1; e < count.size() && e < c->hits.size(); ++e) count[e] += c->hits[e];
  }
  return Cumulate(count, pairs, budget);
}

std::vector<double> RuntimeEcdf(const std::vector<CocoRun>& runs, const std::vector<double>& targets,
                                int budget) {
  std::vector<double> count(static_cast<std::size_t>(budget) + 1, 0.0);
  for (const CocoRun& run : runs) {
    for (double target : targets) {
      const int hit = HitAt(run, target);
      if (hit > 0 && hit <= budget) count[static_cast<std::size_t>(hit)] += 1;
    }
  }
  return Cumulate(count, static_cast<double>(runs.size() * targets.size()), budget);
}

double EcdfArea(const std::vector<const EcdfContribution*>& runs) {
  double area = 0, pairs = 0;
  for (const EcdfContribution* c : runs) {
    pairs += c->pairs;
    const double B = static_cast<double>(c->hits.size() - 1);
    for (std::size_t e = 1; e < c->hits.size(); ++e) {
      if (c->hits[e] != 0) area += c->hits[e] * (B > 1 ? std::log(B / static_cast<double>(e)) / std::log(B) : 1.0);
    }
  }
  return pairs > 0 ? area / pairs : 0.0;
}

double EcdfArea(const std::vector<double>& ecdf) {
  // F is a right-continuous step function of the runtime with steps at whole experiments:
  // ∫_1^B F d(log e) = Σ_{e=1}^{B−1} F(e) · log((e + 1)/e), exactly.
  if (ecdf.size() < 2) return ecdf.empty() ? 0.0 : ecdf[0];
  double area = 0;
  for (std::size_t e = 1; e < ecdf.size(); ++e) {
    area += ecdf[e - 1] * (std::log(e + 1.0) - std::log(static_cast<double>(e)));
  }
  return area / std::log(static_cast<double>(ecdf.size()));
}

}  // namespace tunebench
