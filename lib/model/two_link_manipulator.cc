#include "lib/model/two_link_manipulator.h"

#include <cmath>
#include <bit>
#include <cstdint>
#include <stdexcept>

#include <fmt/format.h>

namespace tunebench {

bool TwoLinkManipulator::Options::IsValid(std::string* error) const {
  auto positive = [&](const char* field, double v) {
    if (std::isfinite(v) && v > 0) return true;
    *error = fmt::format("two_link.{} = {} is invalid: expected a finite number > 0", field, v);
    return false;
  };
  return positive("l1", l1) && positive("l2", l2) && positive("g", g) &&
         positive("m1", m1_nominal) && positive("m2", m2_nominal);
}

TwoLinkManipulator::TwoLinkManipulator(const Options& options)
    : options_(options),
      l1_squared_(options.l1 * options.l1),
      l2_squared_(options.l2 * options.l2),
      l1_l2_(options.l1 * options.l2),
      two_l1_l2_(2.0 * options.l1 * options.l2) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
}

ParameterVector TwoLinkManipulator::nominal_parameters() const {
  ParameterVector p(2);
  p << options_.m1_nominal, options_.m2_nominal;
  return p;
}

void TwoLinkManipulator::Dynamics(double /*t*/, const PositionVector& q,
                                  const PositionVector& qdot, const ParameterVector& p,
                                  MassMatrix* M, PositionVector* Q) const {
  const double l1 = options_.l1, l2 = options_.l2, g = options_.g;
  const double m1 = p[0], m2 = p[1];
  // The trigonometry is most of the cost of this function (two sincos calls). In a digital
  // experiment the controller's nominal model and RK4's first stage evaluate M and Q at the very
  // same q (with different masses), so the last evaluation is remembered and reused when q
  // matches bit for bit: the values are exactly those a recomputation would give. The memo is
  // per thread because a system is a const description shared by concurrent experiments.
  struct TrigMemo {
    std::uint64_t q0_bits = 0, q1_bits = 0;  // the q of the remembered evaluation
    bool valid = false;
    double c1 = 0, s1 = 0, c2 = 0, s2 = 0;
  };
  thread_local TrigMemo memo;
  const std::uint64_t q0_bits = std::bit_cast<std::uint64_t>(q[0]);
  const std::uint64_t q1_bits = std::bit_cast<std::uint64_t>(q[1]);
  if (!memo.valid || q0_bits != memo.q0_bits || q1_bits != memo.q1_bits) {
    memo = {q0_bits, q1_bits, true, std::cos(q[0]), std::sin(q[0]), std::cos(q[1]),
            std::sin(q[1])};
  }
  const double c1 = memo.c1, s1 = memo.s1, c2 = memo.c2, s2 = memo.s2;
  // cos(θ1+θ2) by the addition theorem (agrees with std::cos(θ1+θ2) to a few ulps, and costs no
  // third transcendental on the hot path).
  const double c12 = c1 * c2 - s1 * s2;
  const double w1 = qdot[0], w2 = qdot[1];

  M->resize(2, 2);
  // Products of lengths are precomputed where they lead an expression: C++ multiplies left to
  // right, so (l2·l2)·m2 is the same double whether l2·l2 is formed here or in the constructor.
  const double m22 = l2_squared_ * m2;
  const double m12 = m22 + l1_l2_ * m2 * c2;
  (*M)(0, 0) = m22 + two_l1_l2_ * m2 * c2 + l1_squared_ * (m1 + m2);
  (*M)(0, 1) = m12;
  (*M)(1, 0) = m12;
  (*M)(1, 1) = m22;

  Q->resize(2);
  const double h = m2 * l1 * l2 * s2;
  const double gravity2 = m2 * l2 * g * c12;
  (*Q)[0] = h * w2 * w2 + 2.0 * h * w1 * w2 - gravity2 - (m1 + m2) * l1 * g * c1;
  (*Q)[1] = -h * w1 * w1 - gravity2;
}

void TwoLinkManipulator::Actuation(double /*t*/, const PositionVector& /*q*/,
                                   InputMatrix* B) const {
  *B = InputMatrix::Identity(2, 2);
}

}  // namespace tunebench
