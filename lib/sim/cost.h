// The tuning criterion (docs/cost.md, paper eq. 29) computed from a trace:
//
//   J(ρ) = 1/(2N) Σ_{k=0}^{N−1} ( ‖ỹ_k‖² + λ ‖w_k‖² ),   ỹ_k = y_k − y_d,k,  y_d = 0
//
// and its least-squares form: e_k = ỹ_k/√N, e_{N+k} = √λ w_k/√N, so J = ½ Σ e².
#pragma once

#include <limits>

#include <Eigen/Core>

#include "lib/sim/trace.h"

namespace tunebench {

// J = tracking + λ · effort. J is affine in λ and the trace does not depend on λ.
struct CostParts {
  double tracking = 0.0;  // 1/(2N) Σ ‖ỹ_k‖²
  double effort = 0.0;    // 1/(2N) Σ ‖w_k‖²
  // +∞ for a failed run whatever λ is (0 · ∞ would be NaN).
  double Total(double lambda) const {
    return tracking == std::numeric_limits<double>::infinity() ? tracking
                                                               : tracking + lambda * effort;
  }
};

// +∞ in both parts for a run that did not complete.
CostParts ComputeCostParts(const Trace& trace);
double ComputeCost(const Trace& trace, double lambda);

// The 2·N·h residuals, sample-major within each half: [ỹ_0 … ỹ_{N−1}, √λ w_0 … √λ w_{N−1}]/√N.
// A failed run gives +∞ residuals.
void ComputeResiduals(const Trace& trace, double lambda, Eigen::VectorXd* residuals);

}  // namespace tunebench
