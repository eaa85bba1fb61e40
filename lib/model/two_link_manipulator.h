// The paper's two-link rotational manipulator (Fig. 3, Table 1; docs/model.md).
//
// Point masses at the link tips, angles measured from the horizontal, q = [θ1, θ2] [rad],
// τ = [τ1, τ2] [N·m], B = I₂, parameters p = [m1, m2] [kg].
#pragma once

#include <cmath>

#include "lib/model/mechanical_system.h"

namespace tunebench {

class TwoLinkManipulator final : public MechanicalSystem {
 public:
  struct Options {
    double l1 = 1.0;         // length of link 1 [m]
    double l2 = 2.0;         // length of link 2 [m]
    double g = 9.8;          // gravitational acceleration [m/s²]
    double m1_nominal = 1.0; // nominal tip mass of link 1 [kg]
    double m2_nominal = 0.5; // nominal tip mass of link 2 [kg]
    // Empty when valid; otherwise names the field, the value and the bound.
    bool IsValid(std::string* error) const;
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("l1", &l1, "length of link 1 [m]");
      v.Field("l2", &l2, "length of link 2 [m]");
      v.Field("g", &g, "gravitational acceleration [m/s²]");
      v.Field("m1", &m1_nominal, "nominal tip mass of link 1 [kg]");
      v.Field("m2", &m2_nominal, "nominal tip mass of link 2 [kg]");
    }
  };

  TwoLinkManipulator() : TwoLinkManipulator(Options{}) {}
  explicit TwoLinkManipulator(const Options& options);  // throws std::invalid_argument

  std::string name() const override { return "two_link"; }
  int num_positions() const override { return 2; }
  int num_inputs() const override { return 2; }
  int num_parameters() const override { return 2; }
  ParameterVector nominal_parameters() const override;
  std::vector<std::string> parameter_names() const override { return {"m1", "m2"}; }
  std::vector<std::string> position_names() const override { return {"theta1", "theta2"}; }

  void Dynamics(double t, const PositionVector& q, const PositionVector& qdot,
                const ParameterVector& p, MassMatrix* M, PositionVector* Q) const override;
  void Actuation(double t, const PositionVector& q, InputMatrix* B) const override;
  bool actuation_is_constant() const override { return true; }
  // The arm of options(): the experiment's fused loop writes this system out.
  std::optional<PlanarTwoLinkArm> planar_two_link_arm() const override;

  const Options& options() const { return options_; }

  // cos and sin of θ1 and θ2: all the trigonometry M and Q need.
  struct Trig {
    double c1, s1, c2, s2;
  };
  static Trig TrigOf(double theta1, double theta2) {
    Trig t;
    SinCos(theta1, &t.s1, &t.c1);
    SinCos(theta2, &t.s2, &t.c2);
    return t;
  }
  // sin and cos of one angle, the very bits std::sin and std::cos give (glibc's sincos shares
  // their argument reduction and polynomials; tests/performance_paths_test.cc checks).
  static void SinCos(double x, double* s, double* c) {
#if defined(__GLIBC__)
    ::sincos(x, s, c);
#else
    *s = std::sin(x);
    *c = std::cos(x);
#endif
  }

  // M = [[M00, M01], [M01, M11]] and Q for masses m1, m2 at the positions of `trig` and the
  // velocities w1, w2: the one implementation of the formulas, which Dynamics calls and the
  // experiment's fused loop inlines (so both give the same bits).
  void DynamicsFromTrig(const Trig& trig, double w1, double w2, double m1, double m2, double* M00,
                        double* M01, double* M11, double* Q0, double* Q1) const {
    const double l1 = options_.l1, l2 = options_.l2, g = options_.g;
    const double c1 = trig.c1, s1 = trig.s1, c2 = trig.c2, s2 = trig.s2;
    // cos(θ1+θ2) by the addition theorem (agrees with std::cos(θ1+θ2) to a few ulps, and costs
    // no third transcendental on the hot path).
    const double c12 = c1 * c2 - s1 * s2;
    // Products of lengths are precomputed where they lead an expression: C++ multiplies left to
    // right, so (l2·l2)·m2 is the same double whether l2·l2 is formed here or in the constructor.
    const double m22 = l2_squared_ * m2;
    *M01 = m22 + l1_l2_ * m2 * c2;
    *M00 = m22 + two_l1_l2_ * m2 * c2 + l1_squared_ * (m1 + m2);
    *M11 = m22;
    const double h = m2 * l1 * l2 * s2;
    const double gravity2 = m2 * l2 * g * c12;
    *Q0 = h * w2 * w2 + 2.0 * h * w1 * w2 - gravity2 - (m1 + m2) * l1 * g * c1;
    *Q1 = -h * w1 * w1 - gravity2;
  }

 private:
  Options options_;
  // Length products of M (see Dynamics): l1², l2², l1·l2, 2·l1·l2.
  double l1_squared_, l2_squared_, l1_l2_, two_l1_l2_;
};

}  // namespace tunebench
