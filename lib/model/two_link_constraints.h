// The two constraints docs/model.md#servo-constraints ships for the two-link manipulator.
#pragma once

#include "lib/model/constraint.h"

namespace tunebench {

// The paper's θ1 + θ2 = 0 (eq. 48): link 2 stays horizontal. A = [1 1], c = 0, b = 0.
class LinkTwoHorizontalConstraint final : public Constraint {
 public:
  std::string name() const override { return "link2_horizontal"; }
  int num_constraints() const override { return 1; }
  int num_positions() const override { return 2; }
  void Evaluate(double t, const PositionVector& q, const PositionVector& qdot,
                ConstraintValues* out) const override;
  // A = [1 1]: the experiment's fused loop writes this constraint out.
  std::optional<ConstraintJacobian> linear_form() const override;
};

// θ1 − a sin(ω t) = 0 together with θ1 + θ2 = 0 (h = 2): link 1 follows a sinusoid while link 2
// stays horizontal. Defaults a = 0.5, ω = 0.5 give period 4π; then
// A = [[1, 0], [1, 1]], c = [a ω cos(ω t), 0], b = [−a ω² sin(ω t), 0].
class SwingingLinkConstraint final : public Constraint {
 public:
  struct Options {
    double amplitude = 0.5;  // a [rad]
    double frequency = 0.5;  // ω [rad/s]
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("amplitude", &amplitude, "a of θ1 = a sin(ω t) [rad]");
      v.Field("frequency", &frequency, "ω > 0 [rad/s]");
    }
    bool IsValid(std::string* error) const;  // finite amplitude, finite frequency > 0
  };
  explicit SwingingLinkConstraint(double amplitude = 0.5, double frequency = 0.5);
  explicit SwingingLinkConstraint(const Options& o) : SwingingLinkConstraint(o.amplitude, o.frequency) {}
  std::string name() const override { return "swinging_link"; }
  int num_constraints() const override { return 2; }
  int num_positions() const override { return 2; }
  void Evaluate(double t, const PositionVector& q, const PositionVector& qdot,
                ConstraintValues* out) const override;
  double period() const override;

 private:
  double amplitude_;  // a [rad]
  double frequency_;  // ω [rad/s]
};

}  // namespace tunebench
