// Small fixed-capacity linear-algebra types used on the experiment's hot path.
//
// Sizes are dynamic (a system says how many positions, inputs and constraints it has) but
// bounded at compile time, so Eigen keeps every vector and matrix on the stack: nothing in the
// sample loop touches the heap.
#pragma once

#include <Eigen/Core>

namespace tunebench {

inline constexpr int kMaxPositions = 6;         // n: generalised coordinates q
inline constexpr int kMaxInputs = 6;            // m: actuator inputs τ
inline constexpr int kMaxConstraints = 6;       // h: holonomic constraints f(q,t) = 0
inline constexpr int kMaxParameters = 8;        // physical parameters (masses, ...)
inline constexpr int kMaxControllerStates = 4;  // controller state (ARC's adaptive gain α̂, ...)
inline constexpr int kMaxGains = 12;            // tunable gains ρ
// The robust controller with per-constraint gains tunes a PD pair per constraint.
static_assert(kMaxGains >= 2 * kMaxConstraints, "kMaxGains must hold a PD pair per constraint");

template <int kMax>
using BoundedVector = Eigen::Matrix<double, Eigen::Dynamic, 1, Eigen::ColMajor, kMax, 1>;
template <int kMaxRows, int kMaxCols>
using BoundedMatrix =
    Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, kMaxRows, kMaxCols>;

using PositionVector = BoundedVector<kMaxPositions>;     // q, q̇, q̈, generalised forces (n)
using InputVector = BoundedVector<kMaxInputs>;           // τ, μ1, μ2 (m)
using ConstraintVector = BoundedVector<kMaxConstraints>; // f, c, b, β1, β2, r, w (h)
using ParameterVector = BoundedVector<kMaxParameters>;
using GainVector = BoundedVector<kMaxGains>;             // ρ
using ControllerStateVector = BoundedVector<kMaxControllerStates>;

using MassMatrix = BoundedMatrix<kMaxPositions, kMaxPositions>;        // M (n × n)
using InputMatrix = BoundedMatrix<kMaxPositions, kMaxInputs>;          // B (n × m)
using ConstraintJacobian = BoundedMatrix<kMaxConstraints, kMaxPositions>;  // A (h × n)
using ControlGainMatrix = BoundedMatrix<kMaxInputs, kMaxConstraints>;  // K (m × h)

}  // namespace tunebench
