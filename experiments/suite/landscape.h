// Ground truth on a two-gain box: J on a log-spaced grid (a batch over threads, tuners/batch.h),
// polished by a compass search in log-gain coordinates; and central finite differences of J in
// any dimension. Every experiment here records the tuning trace (y, w, τ): only J is read.
#pragma once

#include <array>
#include <functional>
#include <ostream>
#include <string>
#include <vector>

#include "experiments/io/progress.h"  // ProgressCallback
#include "tuners/problem.h"

namespace tunebench {

struct LandscapePoint {
  std::array<double, 2> gains{};  // (ρ_1, ρ_2), in the box's order
  double J = 0;
  // J's parts: the trace does not depend on λ, so J*(λ) for any λ follows from one grid.
  double tracking = 0, effort = 0;
};

struct Landscape {
  std::vector<std::string> names;    // the two gains
  std::vector<LandscapePoint> grid;  // row-major: first gain's index outer
  GainVector best_rho;               // after polish
  double best_J = 0;
  int experiments = 0;
};

// J at ρ by one experiment with r = 0 (outside any Problem: ground truth, not a tuner's data).
double EvaluateJ(const ExperimentRunner& runner, double lambda, const GainVector& rho);
CostParts EvaluateCostParts(const ExperimentRunner& runner, const GainVector& rho);

// landscape.csv: <gain 1>, <gain 2>, J, J_tracking, J_effort.
void WriteLandscapeCsv(const Landscape& landscape, std::ostream& out);


// `points` per axis (3 … 2000); `threads` workers (0: all cores, 1: this thread only; results do
// not depend on it: the polish tries its moves `threads` at a time but takes the one-at-a-time
// search's, and counts its experiments). Throws std::invalid_argument unless the box has
// exactly two log-scale gains.
Landscape ComputeLandscape(const ExperimentRunner& runner, double lambda, const GainBox& box,
                           int points, int threads, const ProgressCallback& progress = {});

// Central differences of J at ρ with relative step h (2n experiments, a batch on `threads`).
GainVector FiniteDifferenceGradient(const ExperimentRunner& runner, double lambda,
                                    const GainVector& rho, double h, int threads = 1);

}  // namespace tunebench
