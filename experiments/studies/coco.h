// COCO's performance measures (Hansen et al., "COCO: performance assessment", 2016/2021), on
// runs recorded as the normalised gap of their record after each experiment (compare grades
// the recommendation's noise-free J: docs/tuners.md#grading).
//
//   targets      51 log-spaced gaps 10^2 … 10^-8 in fifths of a decade: COCO's ladder
//   hit          the first experiment (1-based) at which a run's gap <= target; 0 if never
//   ERT          (experiments spent by all runs until they hit the target, or until they stopped
//                when they did not) / (number of runs that hit it); +∞ without a hit. This is
//                the expected cost of restarting the tuner until it succeeds (COCO's aRT).
//   runtime ECDF fraction of (run, target) pairs hit within e experiments, e = 1 … budget, with
//                COCO's simulated restarts: a run that stopped before the budget without hitting
//                a target continues, in simulation, with runs drawn from its restart group (the
//                same tuner on the same instance) until one hits or the budget is spent. Pairs
//                whose target the run's instance cannot grade are left out.
//   ECDF area    the exact area under that step function over log e ∈ [log 1, log budget],
//                divided by log budget (1 = every pair at the first experiment).
//
// A gap may be +∞ (no finite J yet): it hits no target. No statistic is NaN.
#pragma once

#include <cstdint>
#include <vector>

namespace tunebench {

struct CocoRun {
  std::vector<double> gap;  // after experiment 1 … spent (length = spent)
  int spent() const { return static_cast<int>(gap.size()); }
};

// 10^first … 10^last in steps of `decades` (51 targets by default).
std::vector<double> CocoTargets(double first_exponent = 2, double last_exponent = -8,
                                double decades = 0.2);
int HitAt(const CocoRun& run, double target);
// COCO's ERT of one target over runs.
double ExpectedRunningTime(const std::vector<CocoRun>& runs, double target);
// ERT from hits and spends (hit = 0: no success); the same definition.
double ExpectedRunningTime(const std::vector<int>& hit_at, const std::vector<int>& spent);

// The runs of one runtime ECDF: per run its restart group and the targets it is graded on.
struct EcdfRuns {
  std::vector<CocoRun> runs;
  std::vector<int> group;                     // runs of one group restart from each other
  std::vector<std::vector<double>> targets;   // per run: its gradable targets
  std::vector<std::uint64_t> seed;            // per run: its simulated restarts' stream
  std::vector<int> budget;                    // per run: its budget (its group shares it)
  void Add(CocoRun run, int restart_group, std::vector<double> gradable_targets, std::uint64_t run_seed,
           int run_budget);
};
// One run's share of a runtime ECDF: the weight of its (run, target) pairs first hit at each
// e = 1 … budget (fractions from simulated restarts) and its number of pairs. An ECDF over any
// set of runs — a problem, a dimension, a bootstrap sample — sums their contributions.
struct EcdfContribution {
  std::vector<double> hits;  // index e (0 unused)
  double pairs = 0;
};
inline constexpr int kSimulatedRestarts = 32;  // draws per unfinished (run, target) pair
// Each run's contribution; a run's simulated restarts draw (from its group, in order) with a
// generator seeded by the run's own seed and the target's index, so a run gets the same
// contribution in every study that holds its group.
std::vector<EcdfContribution> EcdfContributions(const EcdfRuns& runs);
// The runtime ECDF at e = 1 … budget of the given runs.
std::vector<double> RuntimeEcdf(const std::vector<const EcdfContribution*>& runs, int budget);
// Without restarts, one target set for every run (a run that stops keeps its last gap).
std::vector<double> RuntimeEcdf(const std::vector<CocoRun>& runs, const std::vector<double>& targets,
                                int budget);
double EcdfArea(const std::vector<double>& ecdf);
// The same area from contributions, each on its own budget B (a pair first hit at e adds
// log(B/e)/log B): the exact area of the pooled step function when every run has one budget,
// and the area on the normalised log-runtime axis when budgets differ (scaled with dimension).
double EcdfArea(const std::vector<const EcdfContribution*>& runs);

}  // namespace tunebench
