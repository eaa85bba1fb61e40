// Test 2: the shipped constraints' A, c and b against central finite differences of f (docs/model.md#servo-constraints).
//
//   A = ∂f/∂q,   c = −∂f/∂t,   b = ċ − Ȧ q̇   (total derivatives along a path q(t))
//
// and, along the same path, the first- and second-order forms that they exist for:
//   d/dt f(q(t), t) = A q̇ − c = β2,     d/dt β2(q(t), q̇(t), t) = A q̈ − b.
#include <cmath>
#include <functional>
#include <memory>
#include <ostream>
#include <numbers>
#include <string>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "lib/model/two_link_constraints.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

using testing::StateGenerator;

struct Case {
  std::string name;
  std::function<std::shared_ptr<const Constraint>()> make;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

// q(t) = q0 + v t + ½ a t²: smooth, with a known q̇ and q̈.
struct Path {
  Eigen::VectorXd q0, v, a;
  PositionVector q(double t) const { return q0 + v * t + 0.5 * a * t * t; }
  PositionVector qdot(double t) const { return v + a * t; }
  PositionVector qddot(double /*t*/) const { return a; }
};

ConstraintValues Eval(const Constraint& c, double t, const PositionVector& q,
                      const PositionVector& qdot) {
  ConstraintValues cv;
  c.Evaluate(t, q, qdot, &cv);
  return cv;
}

class ConstraintFiniteDifferenceTest : public ::testing::TestWithParam<Case> {};

TEST_P(ConstraintFiniteDifferenceTest, MatchesFiniteDifferencesAlongRandomPaths) {
  const auto constraint = GetParam().make();
  const int n = constraint->num_positions();
  const int h = constraint->num_constraints();
  ASSERT_EQ(n, 2);
  StateGenerator gen;

  constexpr double kDq = 1e-6;      // step in q for ∂f/∂q
  constexpr double kDt = 1e-5;      // step in t along the path
  constexpr double kTolFirst = 1e-8;  // first derivatives of smooth O(1) functions, per unit
  constexpr double kTolSecond = 1e-7; // of magnitude (below)

  for (int path_index = 0; path_index < 10; ++path_index) {
    Path path;
    path.q0 = gen.Positions(n, -1.5, 1.5);
    path.v = gen.Positions(n, -2.0, 2.0);
    path.a = gen.Positions(n, -3.0, 3.0);
    for (int sample = 0; sample < 10; ++sample) {
      const double t = gen.Uniform(0.0, 4.0 * std::numbers::pi);
      const PositionVector q = path.q(t), qdot = path.qdot(t), qddot = path.qddot(t);
      const ConstraintValues cv = Eval(*constraint, t, q, qdot);
      // Rounding of f(q ± δ) is ~ ε (1 + ‖q‖ + t) per evaluation; divided by 2δ it dominates
      // the truncation error of these smooth, low-order constraints.
      const double magnitude = 1.0 + q.cwiseAbs().maxCoeff() + qdot.cwiseAbs().maxCoeff() + t;
      const double tol_first = kTolFirst * magnitude, tol_second = kTolSecond * magnitude;
      ASSERT_EQ(cv.f.size(), h);
      ASSERT_EQ(cv.A.rows(), h);
      ASSERT_EQ(cv.A.cols(), n);
      ASSERT_EQ(cv.c.size(), h);
      ASSERT_EQ(cv.b.size(), h);

      // A = ∂f/∂q (partial, t fixed).
      for (int j = 0; j < n; ++j) {
        PositionVector qp = q, qm = q;
        qp[j] += kDq;
        qm[j] -= kDq;
        const Eigen::VectorXd column =
            (Eval(*constraint, t, qp, qdot).f - Eval(*constraint, t, qm, qdot).f) / (2 * kDq);
        for (int i = 0; i < h; ++i) {
          EXPECT_NEAR(cv.A(i, j), column[i], tol_first)
              << "A(" << i << "," << j << ") at t = " << t;
        }
      }
      // c = −∂f/∂t (partial, q fixed).
      const Eigen::VectorXd c_fd =
          -(Eval(*constraint, t + kDt, q, qdot).f - Eval(*constraint, t - kDt, q, qdot).f) /
          (2 * kDt);
      for (int i = 0; i < h; ++i) EXPECT_NEAR(cv.c[i], c_fd[i], tol_first) << "c at t = " << t;

      // b = ċ − Ȧ q̇ with total derivatives along the path.
      const ConstraintValues plus = Eval(*constraint, t + kDt, path.q(t + kDt), path.qdot(t + kDt));
      const ConstraintValues minus = Eval(*constraint, t - kDt, path.q(t - kDt), path.qdot(t - kDt));
      const Eigen::VectorXd c_dot = (plus.c - minus.c) / (2 * kDt);
      const Eigen::MatrixXd A_dot = (plus.A - minus.A) / (2 * kDt);
      const Eigen::VectorXd b_fd = c_dot - A_dot * Eigen::VectorXd(qdot);
      for (int i = 0; i < h; ++i) EXPECT_NEAR(cv.b[i], b_fd[i], tol_second) << "b at t = " << t;

      // β̇1 = β2:  d/dt f(q(t), t) = A q̇ − c.
      const Eigen::VectorXd beta2 = cv.beta2(qdot);
      const Eigen::VectorXd f_dot = (plus.f - minus.f) / (2 * kDt);
      for (int i = 0; i < h; ++i) EXPECT_NEAR(beta2[i], f_dot[i], tol_first) << "t = " << t;

      // Second order:  d/dt β2 = A q̈ − b.
      const Eigen::VectorXd beta2_dot =
          (plus.beta2(path.qdot(t + kDt)) - minus.beta2(path.qdot(t - kDt))) / (2 * kDt);
      const Eigen::VectorXd second = cv.A * qddot - cv.b;
      for (int i = 0; i < h; ++i) EXPECT_NEAR(second[i], beta2_dot[i], tol_second) << "t = " << t;

      // β1 = f.
      EXPECT_EQ(Eigen::VectorXd(cv.beta1()), Eigen::VectorXd(cv.f));
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    ShippedConstraints, ConstraintFiniteDifferenceTest,
    ::testing::Values(
        Case{"link2_horizontal", [] { return std::make_shared<LinkTwoHorizontalConstraint>(); }},
        Case{"swinging_default", [] { return std::make_shared<SwingingLinkConstraint>(); }},
        // a = 0.5, ω = 0.5 gives a ω² = a² ω = 0.125: a second (a, ω) tells them apart.
        Case{"swinging_a03_w17", [] { return std::make_shared<SwingingLinkConstraint>(0.3, 1.7); }}),
    [](const ::testing::TestParamInfo<Case>& info) { return info.param.name; });

TEST(ConstraintTest, PaperConstraintValues) {
  const LinkTwoHorizontalConstraint c;
  EXPECT_EQ(c.num_constraints(), 1);
  EXPECT_EQ(c.num_positions(), 2);
  EXPECT_EQ(c.period(), 0.0);
  PositionVector q(2), qdot(2);
  q << 0.15, -0.2;
  qdot << 0.3, 0.7;
  const ConstraintValues cv = Eval(c, 1.0, q, qdot);
  EXPECT_NEAR(cv.f[0], -0.05, 1e-16);
  EXPECT_NEAR(cv.beta2(qdot)[0], 1.0, 1e-15);
}

TEST(ConstraintTest, SwingingLinkPeriodAndSatisfiedTrajectory) {
  const SwingingLinkConstraint c(0.3, 1.7);
  EXPECT_EQ(c.num_constraints(), 2);
  EXPECT_NEAR(c.period(), 2 * std::numbers::pi / 1.7, 1e-15);
  EXPECT_NEAR(SwingingLinkConstraint().period(), 4 * std::numbers::pi, 1e-14);
  // The motion that satisfies it: θ1 = a sin ωt, θ2 = −θ1, so β1 = β2 = 0 and A q̈ = b.
  for (double t : {0.0, 0.4, 1.3, 2.9}) {
    PositionVector q(2), qdot(2), qddot(2);
    const double th = 0.3 * std::sin(1.7 * t), thd = 0.3 * 1.7 * std::cos(1.7 * t);
    const double thdd = -0.3 * 1.7 * 1.7 * std::sin(1.7 * t);
    q << th, -th;
    qdot << thd, -thd;
    qddot << thdd, -thdd;
    const ConstraintValues cv = Eval(c, t, q, qdot);
    EXPECT_NEAR(cv.f.norm(), 0.0, 1e-15);
    EXPECT_NEAR(cv.beta2(qdot).norm(), 0.0, 1e-15);
    EXPECT_NEAR((cv.A * qddot - cv.b).norm(), 0.0, 1e-14);
  }
}

TEST(ConstraintTest, SwingingLinkRejectsBadParameters) {
  EXPECT_THROW(SwingingLinkConstraint(std::nan(""), 0.5), std::invalid_argument);
  EXPECT_THROW(SwingingLinkConstraint(0.5, 0.0), std::invalid_argument);
  EXPECT_THROW(SwingingLinkConstraint(0.5, -1.0), std::invalid_argument);
}

}  // namespace
}  // namespace tunebench
