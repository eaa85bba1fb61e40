#include "lib/model/two_link_constraints.h"

#include <cmath>
#include <numbers>
#include <stdexcept>
#include <type_traits>

#include <fmt/format.h>

namespace tunebench {

void LinkTwoHorizontalConstraint::Evaluate(double /*t*/, const PositionVector& q,
                                           const PositionVector& /*qdot*/,
                                           ConstraintValues* out) const {
  out->f.resize(1);
  out->f[0] = q[0] + q[1];
  out->A.resize(1, 2);
  out->A << 1.0, 1.0;
  out->c = ConstraintVector::Zero(1);
  out->b = ConstraintVector::Zero(1);
}

// A subclass would inherit linear_form() while it could change Evaluate.
static_assert(std::is_final_v<LinkTwoHorizontalConstraint>,
              "LinkTwoHorizontalConstraint declares its linear form to the fused loop: keep it final");

std::optional<ConstraintJacobian> LinkTwoHorizontalConstraint::linear_form() const {
  ConstraintJacobian A(1, 2);
  A << 1.0, 1.0;
  return A;
}

bool SwingingLinkConstraint::Options::IsValid(std::string* error) const {
  if (!std::isfinite(amplitude)) {
    *error = fmt::format("amplitude = {} is invalid: expected a finite number", amplitude);
    return false;
  }
  if (!(std::isfinite(frequency) && frequency > 0)) {
    *error = fmt::format("frequency = {} is invalid: expected a finite number > 0", frequency);
    return false;
  }
  return true;
}

SwingingLinkConstraint::SwingingLinkConstraint(double amplitude, double frequency)
    : amplitude_(amplitude), frequency_(frequency) {
  std::string error;
  if (!Options{amplitude, frequency}.IsValid(&error)) {
    throw std::invalid_argument("swinging_link " + error);
  }
}

double SwingingLinkConstraint::period() const { return 2.0 * std::numbers::pi / frequency_; }

void SwingingLinkConstraint::Evaluate(double t, const PositionVector& q,
                                      const PositionVector& /*qdot*/,
                                      ConstraintValues* out) const {
  const double s = std::sin(frequency_ * t), c = std::cos(frequency_ * t);
  out->f.resize(2);
  out->f << q[0] - amplitude_ * s, q[0] + q[1];
  out->A.resize(2, 2);
  out->A << 1.0, 0.0, 1.0, 1.0;
  out->c.resize(2);
  out->c << amplitude_ * frequency_ * c, 0.0;
  out->b.resize(2);
  out->b << -amplitude_ * frequency_ * frequency_ * s, 0.0;
}

}  // namespace tunebench
