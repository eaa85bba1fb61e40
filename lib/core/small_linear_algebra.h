// Solves with the small symmetric positive definite matrices of the hot path (M, M̄: n × n).
//
// Eigen's LLT is general and blocked; for the n ≤ 2 systems that dominate this project its
// overhead exceeds the arithmetic. These closed forms are exact up to rounding and fall back to
// LLT for n > 2.
#pragma once

#include <Eigen/Cholesky>

#include "lib/core/types.h"

namespace tunebench {

// M⁻¹ for a symmetric positive definite M. Returns false when M is not positive definite.
inline bool InvertSymmetricPositiveDefinite(const MassMatrix& M, MassMatrix* inverse) {
  const Eigen::Index n = M.rows();
  if (n == 1) {
    if (!(M(0, 0) > 0)) return false;
    inverse->resize(1, 1);
    (*inverse)(0, 0) = 1.0 / M(0, 0);
    return true;
  }
  if (n == 2) {
    const double a = M(0, 0), b = M(0, 1), d = M(1, 1);
    const double det = a * d - b * b;
    if (!(a > 0) || !(det > 0)) return false;
    const double s = 1.0 / det;
    inverse->resize(2, 2);
    (*inverse)(0, 0) = d * s;
    (*inverse)(0, 1) = -b * s;
    (*inverse)(1, 0) = -b * s;
    (*inverse)(1, 1) = a * s;
    return true;
  }
  const Eigen::LLT<MassMatrix> llt(M);
  if (llt.info() != Eigen::Success) return false;
  *inverse = llt.solve(MassMatrix::Identity(n, n));
  return true;
}

// x = M⁻¹ v for a symmetric positive definite M (no check: a non-SPD M gives a non-finite or
// meaningless x, which the caller's divergence check catches).
inline void SolveSymmetricPositiveDefinite(const MassMatrix& M, const PositionVector& v,
                                           PositionVector* x) {
  const Eigen::Index n = M.rows();
  if (n == 1) {
    x->resize(1);
    (*x)[0] = v[0] / M(0, 0);
  } else if (n == 2) {
    const double a = M(0, 0), b = M(0, 1), d = M(1, 1);
    const double s = 1.0 / (a * d - b * b);
    x->resize(2);
    (*x)[0] = (d * v[0] - b * v[1]) * s;
    (*x)[1] = (a * v[1] - b * v[0]) * s;
  } else {
    *x = M.llt().solve(v);
  }
}

// x = M⁻¹ (v + u) for a symmetric positive definite M: the acceleration of an identity-actuated
// system, v = Q and u = τ. The sum is formed entry by entry inside the closed forms instead of by
// an Eigen expression first: that expression reads v as one SIMD packet right after the system
// wrote it as two scalars, a store-forwarding stall that cost more than the solve itself.
// Rounding is that of `v + u` followed by the solve above.
inline void SolveSymmetricPositiveDefiniteSum(const MassMatrix& M, const PositionVector& v,
                                              const PositionVector& u, PositionVector* x) {
  const Eigen::Index n = M.rows();
  if (n == 1) {
    x->resize(1);
    (*x)[0] = (v[0] + u[0]) / M(0, 0);
  } else if (n == 2) {
    const double a = M(0, 0), b = M(0, 1), d = M(1, 1);
    const double s = 1.0 / (a * d - b * b);
    const double v0 = v[0] + u[0], v1 = v[1] + u[1];
    x->resize(2);
    (*x)[0] = (d * v0 - b * v1) * s;
    (*x)[1] = (a * v1 - b * v0) * s;
  } else {
    const PositionVector sum = v + u;
    *x = M.llt().solve(sum);
  }
}

}  // namespace tunebench
