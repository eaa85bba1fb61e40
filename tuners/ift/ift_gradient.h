// The IFT gradient estimate of docs/ift.md from the traces of one iteration's experiments.
//
//   est ∂y/∂ρ_j = C⁻¹ ∂C/∂ρ_j (y² − y³) / s,    est ∂w/∂ρ_j = C⁻¹ ∂C/∂ρ_j (w² − w³) / s
//   est ∇J = 1/N Σ_k (ỹ¹_k est ∂y_k + λ w¹_k est ∂w_k)                       (42)
//   R      = 1/N Σ_k (est ∂y_k est ∂y_kᵀ + λ est ∂w_k est ∂w_kᵀ)             (44)
//
// with the discrete PD C(ρ, z) = kP + kD (1 − z⁻¹)/T (37–39), so
//   C⁻¹ ∂C/∂kP = T / ((kP T + kD) − kD z⁻¹),  C⁻¹ ∂C/∂kD = (1 − z⁻¹) / ((kP T + kD) − kD z⁻¹),
// both filters at rest before k = 0. Experiment 2 injects r² = −s·y¹ (s = 1 is the paper's).
#pragma once

#include <Eigen/Core>

#include "lib/core/types.h"
#include "lib/sim/trace.h"

namespace tunebench {

enum class IftGradientVariant {
  kCorrected,  // docs/ift.md: both rows C⁻¹ C'_j (y² − y³)/s, with r² = −s·y¹
  kPaper,      // the printed (40)–(41), with r² = +s·y¹: kP row (y³ − y²), kD row −y² (ablation)
};

struct IftGradientEstimate {
  Eigen::Vector2d gradient;  // est ∇J at ρ, [∂J/∂kP, ∂J/∂kD]
  Eigen::Matrix2d R;         // Gauss–Newton matrix (44)
  Eigen::MatrixXd dy_dkp, dy_dkd, dw_dkp, dw_dkd;  // N × h estimated sensitivities
};

// `e1`, `e2`, `e3`: experiments 1–3 of the iteration at ρ = [kP, kD] (e3 may be e1 when the
// data are noise-free). All must have completed with the same N and h.
IftGradientEstimate EstimateIftGradient(const Trace& e1, const Trace& e2, const Trace& e3,
                                        const GainVector& rho, double lambda,
                                        double injection_scale, IftGradientVariant variant);

// The filter C⁻¹ ∂C/∂ρ_j applied column-wise to x (N × h), at rest: j = 0 for kP, 1 for kD.
Eigen::MatrixXd ApplyIftFilter(const Eigen::MatrixXd& x, const GainVector& rho, double T, int j);

}  // namespace tunebench
