// Constraints for serial manipulators (lib/model/serial_constraints.h,
// docs/model.md#constraints-for-serial-manipulators).
//
// 1. A, c and b of JointTrajectoryConstraint and TaskSpacePathConstraint against central finite
//    differences of f along random paths, with β̇1 = β2 and β̇2 = A q̈ − b (as
//    tests/constraint_test.cc does for the two-link constraints), on every built-in arm.
// 2. Values, satisfied trajectories and periods.
// 3. Bad options refused with messages naming field and value.
// 4. The robust Udwadia–Kalaba controller makes the three-link arm's end effector follow a
//    circle: β1 small after the transient on the nominal plant, and O(1/kP) on an uncertain one.
#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <numbers>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <Eigen/Dense>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/model/kdl_manipulator.h"
#include "lib/model/serial_constraints.h"
#include "lib/model/uncertainty.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

using ::testing::HasSubstr;
using testing::Sci;
using testing::StateGenerator;

std::shared_ptr<const KdlManipulator> Arm(const std::string& urdf_name) {
  const std::optional<KdlManipulator::Options> o = KdlManipulator::BuiltinOptions(urdf_name);
  if (!o) throw std::invalid_argument("no built-in arm " + urdf_name);
  return std::make_shared<KdlManipulator>(*o);
}

JointTrajectoryConstraint::Options JointOptions(int n, std::vector<int> joints) {
  JointTrajectoryConstraint::Options o;
  o.num_positions = n;
  const int h = static_cast<int>(joints.size());
  o.joints = std::move(joints);
  for (int j = 0; j < h; ++j) {
    o.offset.push_back(0.1 * j - 0.2);
    o.amplitude.push_back(0.3 + 0.1 * j);
    o.frequency.push_back(0.5 * (j + 1));
    o.phase.push_back(0.7 * j);
  }
  return o;
}

TaskSpacePathConstraint::Options PathOptions(std::shared_ptr<const KdlManipulator> arm) {
  TaskSpacePathConstraint::Options o;
  o.manipulator = std::move(arm);
  o.centre = Eigen::Vector3d(0.9, 0.3, 0.0);
  o.radius_u = 0.3;
  o.radius_v = 0.2;
  o.frequency = 1.0;
  o.phase = 0.4;
  return o;
}

// ---------------------------------------------------------------------------------------------
// 1. Finite differences.

struct Case {
  std::string name;
  std::function<std::shared_ptr<const Constraint>()> make;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

// q(t) = q0 + v (t − t0) + ½ a (t − t0)²: smooth, with a known q̇ and q̈. Sampled within 0.5 s
// of t0, so that q̇ stays at arm-like speeds (the kinematic terms grow as q̇², their finite
// differences' errors as q̇³).
struct Path {
  double t0 = 0.0;
  Eigen::VectorXd q0, v, a;
  PositionVector q(double t) const { return q0 + v * (t - t0) + 0.5 * a * (t - t0) * (t - t0); }
  PositionVector qdot(double t) const { return v + a * (t - t0); }
  PositionVector qddot(double /*t*/) const { return a; }
};

ConstraintValues Eval(const Constraint& c, double t, const PositionVector& q,
                      const PositionVector& qdot) {
  ConstraintValues cv;
  c.Evaluate(t, q, qdot, &cv);
  return cv;
}

class SerialConstraintFiniteDifferenceTest : public ::testing::TestWithParam<Case> {};

TEST_P(SerialConstraintFiniteDifferenceTest, MatchesFiniteDifferencesAlongRandomPaths) {
  const auto constraint = GetParam().make();
  const int n = constraint->num_positions();
  const int h = constraint->num_constraints();
  StateGenerator gen;
  constexpr double kDq = 1e-6;         // step in q for ∂f/∂q
  constexpr double kDt = 1e-5;         // step in t along the path
  constexpr double kTolFirst = 1e-8;   // per unit of magnitude (below)
  constexpr double kTolSecond = 1e-7;
  double worst_first = 0, worst_second = 0;
  for (int path_index = 0; path_index < 10; ++path_index) {
    Path path;
    path.t0 = gen.Uniform(0.0, 4.0 * std::numbers::pi);
    path.q0 = gen.Positions(n, -1.5, 1.5);
    path.v = gen.Positions(n, -2.0, 2.0);
    path.a = gen.Positions(n, -3.0, 3.0);
    for (int sample = 0; sample < 10; ++sample) {
      const double t = path.t0 + gen.Uniform(-0.5, 0.5);
      const PositionVector q = path.q(t), qdot = path.qdot(t), qddot = path.qddot(t);
      const ConstraintValues cv = Eval(*constraint, t, q, qdot);
      const double magnitude = 1.0 + q.cwiseAbs().maxCoeff() + qdot.cwiseAbs().maxCoeff() + t;
      ASSERT_EQ(cv.f.size(), h);
      ASSERT_EQ(cv.A.rows(), h);
      ASSERT_EQ(cv.A.cols(), n);
      ASSERT_EQ(cv.c.size(), h);
      ASSERT_EQ(cv.b.size(), h);
      auto check_first = [&](double value, double reference, const char* what) {
        worst_first = std::max(worst_first, std::abs(value - reference) / magnitude);
        EXPECT_NEAR(value, reference, kTolFirst * magnitude) << what << " at t = " << t;
      };
      auto check_second = [&](double value, double reference, const char* what) {
        worst_second = std::max(worst_second, std::abs(value - reference) / magnitude);
        EXPECT_NEAR(value, reference, kTolSecond * magnitude) << what << " at t = " << t;
      };

      for (int j = 0; j < n; ++j) {  // A = ∂f/∂q
        PositionVector qp = q, qm = q;
        qp[j] += kDq;
        qm[j] -= kDq;
        const Eigen::VectorXd column =
            (Eval(*constraint, t, qp, qdot).f - Eval(*constraint, t, qm, qdot).f) / (2 * kDq);
        for (int i = 0; i < h; ++i) check_first(cv.A(i, j), column[i], "A");
      }
      const Eigen::VectorXd c_fd =  // c = −∂f/∂t
          -(Eval(*constraint, t + kDt, q, qdot).f - Eval(*constraint, t - kDt, q, qdot).f) /
          (2 * kDt);
      for (int i = 0; i < h; ++i) check_first(cv.c[i], c_fd[i], "c");

      // b = ċ − Ȧ q̇, total derivatives along the path.
      const ConstraintValues plus =
          Eval(*constraint, t + kDt, path.q(t + kDt), path.qdot(t + kDt));
      const ConstraintValues minus =
          Eval(*constraint, t - kDt, path.q(t - kDt), path.qdot(t - kDt));
      const Eigen::VectorXd c_dot = (plus.c - minus.c) / (2 * kDt);
      const Eigen::MatrixXd A_dot = (plus.A - minus.A) / (2 * kDt);
      const Eigen::VectorXd b_fd = c_dot - A_dot * Eigen::VectorXd(qdot);
      for (int i = 0; i < h; ++i) check_second(cv.b[i], b_fd[i], "b");

      const Eigen::VectorXd beta2 = cv.beta2(qdot);  // β̇1 = β2
      const Eigen::VectorXd f_dot = (plus.f - minus.f) / (2 * kDt);
      for (int i = 0; i < h; ++i) check_first(beta2[i], f_dot[i], "beta2");

      const Eigen::VectorXd beta2_dot =  // β̇2 = A q̈ − b
          (plus.beta2(path.qdot(t + kDt)) - minus.beta2(path.qdot(t - kDt))) / (2 * kDt);
      const Eigen::VectorXd second = cv.A * qddot - cv.b;
      for (int i = 0; i < h; ++i) check_second(second[i], beta2_dot[i], "A qddot - b");
    }
  }
  RecordProperty("worst_first_order_error", Sci(worst_first));
  RecordProperty("worst_second_order_error", Sci(worst_second));
}

INSTANTIATE_TEST_SUITE_P(
    Serial, SerialConstraintFiniteDifferenceTest,
    ::testing::Values(
        Case{"joints_three_link",
             [] { return std::make_shared<JointTrajectoryConstraint>(JointOptions(3, {2, 0})); }},
        Case{"joints_puma",
             [] {
               return std::make_shared<JointTrajectoryConstraint>(JointOptions(6, {0, 2, 3, 5}));
             }},
        Case{"path_two_link",
             [] {
               return std::make_shared<TaskSpacePathConstraint>(PathOptions(Arm("two_link")));
             }},
        Case{"path_three_link",
             [] {
               return std::make_shared<TaskSpacePathConstraint>(
                   PathOptions(Arm("three_link_planar")));
             }},
        Case{"path_puma_xyz_tilted",
             [] {
               TaskSpacePathConstraint::Options o = PathOptions(Arm("puma560"));
               o.coordinates = {0, 1, 2};
               o.centre = Eigen::Vector3d(0.5, 0.1, 0.9);
               o.axis_u = Eigen::Vector3d(1, 0, 1).normalized();
               o.axis_v = Eigen::Vector3d(0, 1, 0);
               return std::make_shared<TaskSpacePathConstraint>(o);
             }},
        Case{"path_puma_zx",
             [] {
               TaskSpacePathConstraint::Options o = PathOptions(Arm("puma560"));
               o.coordinates = {2, 0};
               o.axis_v = Eigen::Vector3d(0, 0, 1);
               return std::make_shared<TaskSpacePathConstraint>(o);
             }}),
    [](const ::testing::TestParamInfo<Case>& info) { return info.param.name; });

// ---------------------------------------------------------------------------------------------
// 2. Values and periods.

TEST(SerialJointTrajectoryTest, ValuesSatisfiedTrajectoryAndPeriod) {
  JointTrajectoryConstraint::Options o;
  o.num_positions = 3;
  o.joints = {2, 0};
  o.offset = {0.1, -0.2};
  o.amplitude = {0.5, 0.25};
  o.frequency = {0.5, 1.5};
  o.phase = {0.0, 0.3};
  const JointTrajectoryConstraint c(o);
  EXPECT_EQ(c.name(), "joint_trajectory");
  EXPECT_EQ(c.num_constraints(), 2);
  EXPECT_EQ(c.num_positions(), 3);
  EXPECT_NEAR(c.period(), 4 * std::numbers::pi, 1e-14);  // 1.5 = 3 × 0.5
  // The motion that follows the references exactly, with anything on the free joint 1.
  for (double t : {0.0, 0.7, 2.1, 5.0}) {
    PositionVector q(3), qdot(3), qddot(3);
    q << -0.2 + 0.25 * std::sin(1.5 * t + 0.3), 0.9, 0.1 + 0.5 * std::sin(0.5 * t);
    qdot << 0.25 * 1.5 * std::cos(1.5 * t + 0.3), -2.0, 0.5 * 0.5 * std::cos(0.5 * t);
    qddot << -0.25 * 2.25 * std::sin(1.5 * t + 0.3), 3.0, -0.5 * 0.25 * std::sin(0.5 * t);
    const ConstraintValues cv = Eval(c, t, q, qdot);
    EXPECT_NEAR(cv.f.norm(), 0.0, 1e-15);
    EXPECT_NEAR(cv.beta2(qdot).norm(), 0.0, 1e-15);
    EXPECT_NEAR((cv.A * qddot - cv.b).norm(), 0.0, 1e-15);
    Eigen::MatrixXd A(2, 3);
    A << 0, 0, 1, 1, 0, 0;
    EXPECT_EQ(Eigen::MatrixXd(cv.A), A);
  }
  // No common period: 0 (informational); no motion: 0.
  o.frequency = {0.5, std::sqrt(2.0)};
  EXPECT_EQ(JointTrajectoryConstraint(o).period(), 0.0);
  o.amplitude = {0.0, 0.0};
  EXPECT_EQ(JointTrajectoryConstraint(o).period(), 0.0);
  o.amplitude = {0.0, 0.3};  // only joint 0 moves
  EXPECT_NEAR(JointTrajectoryConstraint(o).period(), 2 * std::numbers::pi / std::sqrt(2.0), 1e-14);
}

TEST(SerialTaskSpacePathTest, PathPeriodAndSatisfiedMotion) {
  const auto arm = Arm("three_link_planar");
  TaskSpacePathConstraint::Options o = PathOptions(arm);
  o.phase = 0.0;
  const TaskSpacePathConstraint c(o);
  EXPECT_EQ(c.name(), "task_space_path");
  EXPECT_EQ(c.num_constraints(), 2);
  EXPECT_EQ(c.num_positions(), 3);
  EXPECT_NEAR(c.period(), 2 * std::numbers::pi, 1e-15);
  Eigen::Vector3d r, rdot, rddot;
  c.Path(0.0, &r, &rdot, &rddot);
  EXPECT_LE((r - Eigen::Vector3d(1.2, 0.3, 0.0)).norm(), 1e-15);
  EXPECT_LE((rdot - Eigen::Vector3d(0.0, 0.2, 0.0)).norm(), 1e-15);
  EXPECT_LE((rddot - Eigen::Vector3d(-0.3, 0.0, 0.0)).norm(), 1e-15);
  // At q with the end effector on r(t) and J q̇ = ṙ, β1 = β2 = 0.
  PositionVector q(3);
  q << 0.4, -0.9, -0.5;
  const Eigen::Vector3d x = arm->EndEffectorPosition(q);
  o.centre = x - Eigen::Vector3d(0.3, 0, 0);  // r(0) = x
  const TaskSpacePathConstraint on_path(o);
  EndEffectorJacobian J;
  arm->EndEffectorKinematics(q, q, nullptr, &J, nullptr);
  const Eigen::MatrixXd J2 = J.topRows(2);
  const PositionVector qdot = J2.completeOrthogonalDecomposition().solve(Eigen::Vector2d(0, 0.2));
  const ConstraintValues cv = Eval(on_path, 0.0, q, qdot);
  EXPECT_LE(cv.f.norm(), 1e-15);
  EXPECT_LE(cv.beta2(qdot).norm(), 1e-14);
  o.frequency = 0.0;
  EXPECT_EQ(TaskSpacePathConstraint(o).period(), 0.0);
}

// ---------------------------------------------------------------------------------------------
// 3. Bad options.

template <class Options>
void ExpectRefused(const Options& o, const std::vector<std::string>& parts,
                   const std::string& what) {
  std::string error;
  EXPECT_FALSE(o.IsValid(&error)) << what;
  for (const std::string& part : parts) EXPECT_THAT(error, HasSubstr(part)) << what;
}

TEST(SerialConstraintOptionsTest, JointTrajectoryRefusesBadOptions) {
  const JointTrajectoryConstraint::Options good = JointOptions(3, {0, 2});
  std::string error;
  EXPECT_TRUE(good.IsValid(&error)) << error;
  auto spoilt = [&](auto spoil) {
    JointTrajectoryConstraint::Options o = good;
    spoil(&o);
    return o;
  };
  ExpectRefused(spoilt([](auto* o) { o->num_positions = 7; }),
                {"joint_trajectory.num_positions = 7", "1 to 6"}, "n");
  ExpectRefused(spoilt([](auto* o) { o->joints = {}; }), {"joint_trajectory.joints has 0"},
                "no joints");
  ExpectRefused(spoilt([](auto* o) { o->joints = {0, 3}; }),
                {"joint_trajectory.joints[1] = 3", "0 to 2"}, "joint range");
  ExpectRefused(spoilt([](auto* o) { o->joints = {2, 2}; }),
                {"joint_trajectory.joints[1] = 2", "once"}, "duplicate");
  ExpectRefused(spoilt([](auto* o) { o->amplitude = {0.1}; }),
                {"joint_trajectory.amplitude has 1 entries", "one per constrained joint (2)"},
                "size");
  ExpectRefused(spoilt([](auto* o) { o->frequency[1] = -1.0; }),
                {"joint_trajectory.frequency[1] = -1", ">= 0"}, "frequency");
  ExpectRefused(spoilt([](auto* o) { o->phase[0] = std::nan(""); }),
                {"joint_trajectory.phase[0] = nan"}, "phase");
  EXPECT_THROW(JointTrajectoryConstraint(spoilt([](auto* o) { o->offset[0] = INFINITY; })),
               std::invalid_argument);
}

TEST(SerialConstraintOptionsTest, TaskSpacePathRefusesBadOptions) {
  const TaskSpacePathConstraint::Options good = PathOptions(Arm("three_link_planar"));
  std::string error;
  EXPECT_TRUE(good.IsValid(&error)) << error;
  auto spoilt = [&](auto spoil) {
    TaskSpacePathConstraint::Options o = good;
    spoil(&o);
    return o;
  };
  ExpectRefused(spoilt([](auto* o) { o->manipulator = nullptr; }),
                {"task_space_path.manipulator is null"}, "manipulator");
  ExpectRefused(spoilt([](auto* o) { o->coordinates = {0}; }),
                {"task_space_path.coordinates has 1 entries", "2 or 3"}, "h");
  ExpectRefused(spoilt([](auto* o) { o->coordinates = {0, 3}; }),
                {"task_space_path.coordinates[1] = 3"}, "coordinate range");
  ExpectRefused(spoilt([](auto* o) { o->coordinates = {1, 1}; }),
                {"task_space_path.coordinates[1] = 1", "once"}, "duplicate");
  ExpectRefused(spoilt([](auto* o) { o->radius_v = -0.1; }),
                {"task_space_path.radius_v = -0.1", ">= 0"}, "radius");
  ExpectRefused(spoilt([](auto* o) { o->axis_u = Eigen::Vector3d(2, 0, 0); }),
                {"task_space_path.axis_u = [2, 0, 0]", "unit vector"}, "axis length");
  ExpectRefused(spoilt([](auto* o) { o->axis_v = Eigen::Vector3d(1, 0, 0); }),
                {"task_space_path.axis_u = [1, 0, 0] and axis_v = [1, 0, 0]", "orthogonal"},
                "axes");
  ExpectRefused(spoilt([](auto* o) { o->frequency = -2; }),
                {"task_space_path.frequency = -2"}, "frequency");
  ExpectRefused(spoilt([](auto* o) { o->centre.z() = std::nan(""); }),
                {"task_space_path.centre = [0.9, 0.3, nan]"}, "centre");
  // Three coordinates need three joints.
  TaskSpacePathConstraint::Options two = PathOptions(Arm("two_link"));
  two.coordinates = {0, 1, 2};
  ExpectRefused(two, {"task_space_path.coordinates has 3 entries", "n = 2"}, "h > n");
  EXPECT_THROW(TaskSpacePathConstraint{two}, std::invalid_argument);
}

// ---------------------------------------------------------------------------------------------
// 4. Tracking a circle with the robust controller.

// Joint angles that put the three-link arm's end effector at `target` (Gauss–Newton on the
// minimum-norm step from `guess`).
PositionVector ReachFor(const KdlManipulator& arm, const Eigen::Vector2d& target,
                        PositionVector guess) {
  for (int iteration = 0; iteration < 50; ++iteration) {
    Eigen::Vector3d x;
    EndEffectorJacobian J;
    arm.EndEffectorKinematics(guess, guess, &x, &J, nullptr);
    const Eigen::Vector2d error = target - x.head<2>();
    if (error.norm() < 1e-14) break;
    const Eigen::MatrixXd J2 = J.topRows(2);
    guess += J2.completeOrthogonalDecomposition().solve(error);
  }
  return guess;
}

struct TrackingResult {
  bool ok = false;
  std::string message;
  double initial_error = 0, late_error = 0;  // max ‖β1‖ at t = 0 and over the second half
  double peak_joint_speed = 0;                // max |q̇_i| over the run
};

TrackingResult TrackCircle(std::shared_ptr<const UncertaintyModel> uncertainty, double kp) {
  const auto arm = Arm("three_link_planar");
  TaskSpacePathConstraint::Options path;
  path.manipulator = arm;
  // A circle of 0.3 m radius below the shoulder, once in 2π s, with the arm hanging. The arm is
  // redundant (n = 3, h = 2) and the Udwadia–Kalaba law leaves the motion it does not constrain
  // to gravity (Gauss's principle): hanging, that motion is a gentle swing about a stable pose
  // (|q̇| < 1 rad/s). With the circle above the shoulder the elbow-up arm folds over, its joints
  // whip through tens of rad/s and the digital loop's O(T) error grows to millimetres.
  path.centre = Eigen::Vector3d(0.8, -0.6, 0.0);
  path.radius_u = path.radius_v = 0.3;
  path.frequency = 1.0;
  const auto constraint = std::make_shared<TaskSpacePathConstraint>(path);
  Scenario s;
  s.name = "three_link_circle";
  s.system = arm;
  s.constraint = constraint;
  s.uncertainty = std::move(uncertainty);
  PositionVector guess(3);
  guess << -0.3, 0.9, 0.9;
  // Start 1 cm off r(0) = (1.1, −0.6) in x and y, at rest: a transient in both β1 and β2.
  s.q0 = ReachFor(*arm, Eigen::Vector2d(1.11, -0.61), guess);
  s.qdot0 = PositionVector::Zero(3);
  s.period = constraint->period();
  // Critically damped nominal error dynamics β̈ + kD β̇ + kP β = 0, kD = 2 √kP.
  const Experiment e(s, std::make_shared<RobustController>(arm), SimulationOptions{});
  const Trace trace = e.Run(testing::Input(testing::Gains(kp, 2.0 * std::sqrt(kp))));
  TrackingResult result;
  result.ok = trace.status.ok();
  result.message = trace.status.message;
  if (!result.ok) return result;
  result.initial_error = trace.y.row(0).norm();
  result.peak_joint_speed = trace.qdot.cwiseAbs().maxCoeff();
  for (int k = trace.num_samples / 2; k < trace.num_samples; ++k) {
    result.late_error = std::max(result.late_error, trace.y.row(k).norm());
  }
  return result;
}

TEST(SerialTaskSpaceTrackingTest, RobustControllerTracksACircleOnTheThreeLinkArm) {
  // The nominal plant: the error has decayed by e^{−10 t} (1 + 10 t) at t = π to 1e-11 of its
  // start, down to the digital loop's O(T) error.
  const TrackingResult nominal = TrackCircle(std::make_shared<NoUncertainty>(), 100.0);
  ASSERT_TRUE(nominal.ok) << nominal.message;
  EXPECT_NEAR(nominal.initial_error, std::sqrt(2.0) * 0.01, 1e-9);
  EXPECT_LE(nominal.late_error, 2e-4);
  EXPECT_LE(nominal.peak_joint_speed, 2.0);

  // The uncertain plant, p = [m_link1, m_link2, m_link3, m_payload]: the links ±10 % around
  // their nominal masses at two frequencies, and an unmodelled 0.1 kg payload. The model error
  // acts as a bounded disturbance d on β̈ + kD β̇ + kP β = d, so the late error is O(‖d‖/kP):
  // millimetres at kP = 1600, about four times as much at kP = 400.
  std::vector<SinusoidalUncertainty::Term> terms(4);
  terms[0].sin_amplitude = 0.24;
  terms[0].frequency = 0.5;
  terms[1].cos_amplitude = 0.18;
  terms[1].frequency = 0.5;
  terms[2].sin_amplitude = 0.12;
  terms[2].frequency = 1.3;
  terms[3].cos_amplitude = 0.1;  // frequency 0: a constant offset
  const auto uncertainty = std::make_shared<SinusoidalUncertainty>(std::move(terms));
  const TrackingResult stiff = TrackCircle(uncertainty, 1600.0);
  const TrackingResult soft = TrackCircle(uncertainty, 400.0);
  ASSERT_TRUE(stiff.ok) << stiff.message;
  ASSERT_TRUE(soft.ok) << soft.message;
  RecordProperty("late_error_nominal_kp100_m", Sci(nominal.late_error));
  RecordProperty("late_error_uncertain_kp400_m", Sci(soft.late_error));
  RecordProperty("late_error_uncertain_kp1600_m", Sci(stiff.late_error));
  RecordProperty("peak_joint_speed_uncertain_kp1600", Sci(stiff.peak_joint_speed));
  EXPECT_LE(stiff.late_error, 3e-3);
  EXPECT_LT(stiff.late_error, 0.25 * stiff.initial_error);
  const double ratio = soft.late_error / stiff.late_error;
  EXPECT_GT(ratio, 3.0);
  EXPECT_LT(ratio, 5.0);
}

}  // namespace
}  // namespace tunebench
