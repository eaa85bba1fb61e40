// Ground truth on the gain box: J on a log-spaced grid (in parallel), polished by a compass
// search in log-gain coordinates; and central finite differences of J.
#pragma once

#include <vector>

#include "tuners/problem.h"

namespace tunebench {

struct LandscapePoint {
  double kp = 0, kd = 0, J = 0;
  // J's parts: the trace does not depend on λ, so J*(λ) for any λ follows from one grid.
  double tracking = 0, effort = 0;
};

struct Landscape {
  std::vector<LandscapePoint> grid;  // row-major: kp index outer
  GainVector best_rho;               // after polish
  double best_J = 0;
  int experiments = 0;
};

// J at ρ by one experiment with r = 0 (outside any Problem: ground truth, not a tuner's data).
double EvaluateJ(const ExperimentRunner& runner, double lambda, const GainVector& rho);
CostParts EvaluateCostParts(const ExperimentRunner& runner, const GainVector& rho);

// landscape.csv: kp, kd, J, J_tracking, J_effort.
void WriteLandscapeCsv(const Landscape& landscape, std::ostream& out);

// `points` per axis; `threads` workers (results do not depend on it).
Landscape ComputeLandscape(const ExperimentRunner& runner, double lambda, const GainBox& box,
                           int points, int threads);

// Central differences of J at ρ with relative step h (4 experiments).
Eigen::Vector2d FiniteDifferenceGradient(const ExperimentRunner& runner, double lambda,
                                         const GainVector& rho, double h);

}  // namespace tunebench
