// COCO's performance measures (Hansen et al., "COCO: performance assessment", 2016/2021), on
// runs recorded as the normalised gap of their best noise-free J after each experiment.
//
//   targets      41 log-spaced gaps 10^0 … 10^-8 (0.2 decades; COCO’s 51 start at 10^2,
//                which a gap <= 1 reaches at once)
//   hit          the first experiment (1-based) at which a run's gap <= target; 0 if never
//   ERT          (experiments spent by all runs until they hit the target, or until they stopped
//                when they did not) / (number of runs that hit it); +∞ without a hit
//   runtime ECDF fraction of (run, target) pairs hit within e experiments, e = 1 … budget —
//                COCO's empirical runtime distribution; aggregated over problems of one
//                dimension by pooling their pairs
//
// Runs that stop early are charged what they spent, not the budget: a tuner that quits does not
// pay for experiments it did not run (COCO's rule; it is then also never "solved" later).
#pragma once

#include <vector>

namespace tunebench {

struct CocoRun {
  std::vector<double> gap;  // after experiment 1 … spent (length = spent)
  int spent() const { return static_cast<int>(gap.size()); }
};

// 10^first … 10^last in steps of `decades` (41 targets by default).
std::vector<double> CocoTargets(double first_exponent = 0, double last_exponent = -8,
                                double decades = 0.2);
int HitAt(const CocoRun& run, double target);
// COCO's ERT of one target over runs.
double ExpectedRunningTime(const std::vector<CocoRun>& runs, double target);
// ERT from hits and spends (hit = 0: no success); the same definition.
double ExpectedRunningTime(const std::vector<int>& hit_at, const std::vector<int>& spent);
// The runtime ECDF over every (run, target) pair, at e = 1 … budget.
std::vector<double> RuntimeEcdf(const std::vector<CocoRun>& runs, const std::vector<double>& targets,
                                int budget);
// The area under a runtime ECDF in log(experiments), normalised to [0, 1]: the ranking score
// (1 = every target at the first experiment).
double EcdfArea(const std::vector<double>& ecdf);

}  // namespace tunebench
