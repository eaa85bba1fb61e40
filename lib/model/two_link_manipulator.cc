#include "lib/model/two_link_manipulator.h"

#include <cmath>
#include <bit>
#include <cstdint>
#include <stdexcept>
#include <type_traits>

#include <fmt/format.h>

namespace tunebench {

bool TwoLinkManipulator::Options::IsValid(std::string* error) const {
  auto positive = [&](const char* field, double v) {
    if (std::isfinite(v) && v > 0) return true;
    *error = fmt::format("{} = {} is invalid: expected a finite number > 0", field, v);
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

// A subclass would inherit planar_two_link_arm() while it could change Dynamics, and the fused
// loop would then integrate the wrong plant.
static_assert(std::is_final_v<TwoLinkManipulator>,
              "TwoLinkManipulator declares its arm to the fused loop: keep it final");

std::optional<PlanarTwoLinkArm> TwoLinkManipulator::planar_two_link_arm() const {
  return PlanarTwoLinkArm{options_.l1, options_.l2, options_.g, options_.m1_nominal,
                          options_.m2_nominal};
}

ParameterVector TwoLinkManipulator::nominal_parameters() const {
  ParameterVector p(2);
  p << options_.m1_nominal, options_.m2_nominal;
  return p;
}

void TwoLinkManipulator::Dynamics(double /*t*/, const PositionVector& q,
                                  const PositionVector& qdot, const ParameterVector& p,
                                  MassMatrix* M, PositionVector* Q) const {
  // The trigonometry is most of the cost of this function (two sincos calls). In a digital
  // experiment the controller's nominal model and RK4's first stage evaluate M and Q at the very
  // same q (with different masses), so the last evaluation is remembered and reused when q
  // matches bit for bit: the values are exactly those a recomputation would give. The memo is
  // per thread because a system is a const description shared by concurrent experiments.
  // (The experiment's fused loop computes the trigonometry once per stage itself.)
  struct TrigMemo {
    std::uint64_t q0_bits = 0, q1_bits = 0;  // the q of the remembered evaluation
    bool valid = false;
    Trig trig{};
  };
  thread_local TrigMemo memo;
  const std::uint64_t q0_bits = std::bit_cast<std::uint64_t>(q[0]);
  const std::uint64_t q1_bits = std::bit_cast<std::uint64_t>(q[1]);
  if (!memo.valid || q0_bits != memo.q0_bits || q1_bits != memo.q1_bits) {
    // Field by field: sincos stores its results as 8-byte scalars, and copying them on as a
    // struct reads them back as 16-byte packets, which stall on store forwarding.
    memo.q0_bits = q0_bits;
    memo.q1_bits = q1_bits;
    memo.valid = true;
    SinCos(q[0], &memo.trig.s1, &memo.trig.c1);
    SinCos(q[1], &memo.trig.s2, &memo.trig.c2);
  }
  double M00, M01, M11, Q0, Q1;
  DynamicsFromTrig(memo.trig, qdot[0], qdot[1], p[0], p[1], &M00, &M01, &M11, &Q0, &Q1);
  M->resize(2, 2);
  (*M)(0, 0) = M00;
  (*M)(0, 1) = M01;
  (*M)(1, 0) = M01;
  (*M)(1, 1) = M11;
  Q->resize(2);
  (*Q)[0] = Q0;
  (*Q)[1] = Q1;
}

void TwoLinkManipulator::Actuation(double /*t*/, const PositionVector& /*q*/,
                                   InputMatrix* B) const {
  *B = InputMatrix::Identity(2, 2);
}

}  // namespace tunebench
