// Serial manipulators from URDF through Orocos KDL (lib/model/kdl_manipulator.h,
// docs/model.md#serial-manipulators-from-urdf-kdl).
//
// 1. two_link.urdf through KDL is the paper's arm: M, C q̇ and G equal TwoLinkManipulator's to
//    1e-12 (relative) at 1000 random states and masses, and a closed-loop experiment with the
//    robust controller gives the hand model's J to 1e-9.
// 2. Independent truths for every built-in arm: M symmetric positive definite; C q̇ and G from
//    Lagrange's equations (finite differences of M and of the potential energy of the links'
//    centres of mass); energy conserved along an unforced simulation; the Jacobian and J̇ q̇
//    against finite differences of the forward kinematics; M affine in p.
// 3. The parameterisation: a link's parameter scales its whole inertia (as editing the URDF
//    would), the payload is a point mass at the tip.
// 4. The PUMA 560 against the Robotics Toolbox's own reference values (its tests/test_DHRobot.py)
//    and its DH forward kinematics.
// 5. Bad options refused with messages naming field and value; more than six joints refused.
// 6. Thread safety: concurrent calls equal serial ones bit for bit; workspaces follow objects,
//    not addresses.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <memory>
#include <numbers>
#include <optional>
#include <ostream>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/frames.hpp>
#include <kdl/jntarray.hpp>

#include "lib/control/robust_controller.h"
#include "lib/model/kdl_manipulator.h"
#include "lib/model/serial_constraints.h"
#include "lib/model/two_link_manipulator.h"
#include "lib/model/uncertainty.h"
#include "lib/sim/cost.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

using ::testing::HasSubstr;
using testing::Sci;
using testing::StateGenerator;

KdlManipulator::Options Builtin(const std::string& name) {
  std::optional<KdlManipulator::Options> o = KdlManipulator::BuiltinOptions(name);
  EXPECT_TRUE(o.has_value()) << name;
  return o.value_or(KdlManipulator::Options{});
}

// The two-link URDF with p = [m_link1, m_link2], the hand model's [m1, m2].
std::shared_ptr<KdlManipulator> KdlTwoLink() {
  KdlManipulator::Options o = Builtin("two_link");
  o.payload_is_parameter = false;
  return std::make_shared<KdlManipulator>(o);
}

// ‖a − b‖∞ / ‖b‖∞.
double RelativeError(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff() / b.cwiseAbs().maxCoeff();
}

// ---------------------------------------------------------------------------------------------
// 1. The paper's arm.

TEST(KdlTwoLinkTest, MatchesHandModelAtRandomStatesAndMasses) {
  const auto kdl = KdlTwoLink();
  ASSERT_EQ(kdl->num_positions(), 2);
  ASSERT_EQ(kdl->parameter_names(), (std::vector<std::string>{"m_link1", "m_link2"}));
  EXPECT_EQ(kdl->position_names(), (std::vector<std::string>{"theta1", "theta2"}));
  EXPECT_EQ(kdl->nominal_parameters(), TwoLinkManipulator().nominal_parameters());
  const TwoLinkManipulator hand;
  // With g = 1e-300 the hand model's Q is its velocity part alone (the gravity terms are 300
  // orders of magnitude below it), so C q̇ needs no difference of two large numbers.
  TwoLinkManipulator::Options weightless;
  weightless.g = 1e-300;
  const TwoLinkManipulator hand_without_gravity(weightless);

  StateGenerator gen;
  double worst_M = 0, worst_coriolis = 0, worst_gravity = 0, worst_Q = 0;
  for (int i = 0; i < 1000; ++i) {
    const StateGenerator::State s = gen.Next(2);
    ParameterVector p(2);
    p << gen.Uniform(0.3, 3.0), gen.Uniform(0.1, 2.0);
    MassMatrix M_kdl, M_hand;
    PositionVector coriolis, gravity, Q_kdl, Q_hand, Q_velocity, Q_static;
    kdl->DynamicsTerms(s.q, s.qdot, p, &M_kdl, &coriolis, &gravity);
    hand.Dynamics(s.t, s.q, s.qdot, p, &M_hand, &Q_hand);
    hand_without_gravity.Dynamics(s.t, s.q, s.qdot, p, &M_hand, &Q_velocity);
    hand.Dynamics(s.t, s.q, PositionVector::Zero(2), p, &M_hand, &Q_static);  // = −G exactly
    kdl->Dynamics(s.t, s.q, s.qdot, p, &M_kdl, &Q_kdl);
    worst_M = std::max(worst_M, RelativeError(M_kdl, M_hand));
    worst_coriolis = std::max(worst_coriolis, RelativeError(coriolis, -Q_velocity));
    worst_gravity = std::max(worst_gravity, RelativeError(gravity, -Q_static));
    // Q itself may cancel: relative to the size of its two parts.
    const double scale = Q_velocity.cwiseAbs().maxCoeff() + Q_static.cwiseAbs().maxCoeff();
    worst_Q = std::max(worst_Q, (Q_kdl - Q_hand).cwiseAbs().maxCoeff() / scale);
  }
  RecordProperty("worst_relative_M", Sci(worst_M));
  RecordProperty("worst_relative_coriolis", Sci(worst_coriolis));
  RecordProperty("worst_relative_gravity", Sci(worst_gravity));
  RecordProperty("worst_relative_Q", Sci(worst_Q));
  EXPECT_LE(worst_M, 1e-12);
  EXPECT_LE(worst_coriolis, 1e-12);
  EXPECT_LE(worst_gravity, 1e-12);
  EXPECT_LE(worst_Q, 1e-12);
}

TEST(KdlTwoLinkTest, ClosedLoopExperimentMatchesHandModel) {
  const Scenario hand_scenario = PaperScenario();
  Scenario kdl_scenario = hand_scenario;
  kdl_scenario.name = "paper_kdl";
  kdl_scenario.system = KdlTwoLink();
  SimulationOptions options;
  options.fused_loop = false;  // the hand model's general loop, as the KDL arm's
  const Experiment hand(hand_scenario, std::make_shared<RobustController>(hand_scenario.system),
                        options);
  const Experiment kdl(kdl_scenario, std::make_shared<RobustController>(kdl_scenario.system),
                       options);
  // The paper's initial and (reported) tuned gains.
  for (const auto& [kp, kd] : {std::pair{40.0, 0.1}, std::pair{40.32, 1.2}}) {
    const Trace hand_trace = hand.Run(testing::Input(testing::Gains(kp, kd)));
    const Trace kdl_trace = kdl.Run(testing::Input(testing::Gains(kp, kd)));
    ASSERT_TRUE(hand_trace.status.ok()) << hand_trace.status.message;
    ASSERT_TRUE(kdl_trace.status.ok()) << kdl_trace.status.message;
    const CostParts hand_cost = ComputeCostParts(hand_trace);
    const CostParts kdl_cost = ComputeCostParts(kdl_trace);
    const double lambda = 1e-3;
    const double relative_J = std::abs(kdl_cost.Total(lambda) - hand_cost.Total(lambda)) /
                              hand_cost.Total(lambda);
    const double relative_tracking =
        std::abs(kdl_cost.tracking - hand_cost.tracking) / hand_cost.tracking;
    const double relative_effort =
        std::abs(kdl_cost.effort - hand_cost.effort) / hand_cost.effort;
    RecordProperty(fmt::format("relative_J_kp{}_kd{}", kp, kd), Sci(relative_J));
    RecordProperty(fmt::format("max_abs_q_difference_kp{}_kd{}", kp, kd),
                   Sci((kdl_trace.q - hand_trace.q).cwiseAbs().maxCoeff()));
    EXPECT_LE(relative_J, 1e-9) << "kp = " << kp << ", kd = " << kd;
    EXPECT_LE(relative_tracking, 1e-9);
    EXPECT_LE(relative_effort, 1e-9);
  }
}

TEST(KdlTwoLinkTest, PayloadAtTheTipAddsToTheSecondMass) {
  // two_link.urdf's tip link sits where m2 does: a payload there is more m2.
  KdlManipulator::Options o = Builtin("two_link");
  ASSERT_EQ(o.tip_link, "tip");
  const KdlManipulator kdl(o);
  ASSERT_EQ(kdl.parameter_names(),
            (std::vector<std::string>{"m_link1", "m_link2", "m_payload"}));
  EXPECT_EQ(kdl.nominal_parameters()[2], 0.0);
  const TwoLinkManipulator hand;
  StateGenerator gen;
  for (int i = 0; i < 100; ++i) {
    const StateGenerator::State s = gen.Next(2);
    ParameterVector p(3), p_hand(2);
    p << gen.Uniform(0.5, 2.0), gen.Uniform(0.2, 1.0), gen.Uniform(0.0, 1.0);
    p_hand << p[0], p[1] + p[2];
    MassMatrix M_kdl, M_hand;
    PositionVector Q_kdl, Q_hand;
    kdl.Dynamics(s.t, s.q, s.qdot, p, &M_kdl, &Q_kdl);
    hand.Dynamics(s.t, s.q, s.qdot, p_hand, &M_hand, &Q_hand);
    EXPECT_LE(RelativeError(M_kdl, M_hand), 1e-12);
    EXPECT_LE((Q_kdl - Q_hand).cwiseAbs().maxCoeff(), 1e-12 * (1 + Q_hand.cwiseAbs().maxCoeff()));
  }
}

// ---------------------------------------------------------------------------------------------
// 2. Independent truths for every built-in arm.

struct ArmCase {
  std::string urdf_name;
};
void PrintTo(const ArmCase& c, std::ostream* os) { *os << c.urdf_name; }

// Every built-in arm with a payload off the tip link's origin, so the payload's moment arm is
// exercised too.
std::shared_ptr<KdlManipulator> ArmWithPayload(const std::string& name) {
  KdlManipulator::Options o = Builtin(name);
  o.payload_mass = 0.4;
  o.payload_offset = Eigen::Vector3d(0.05, -0.03, 0.02);
  return std::make_shared<KdlManipulator>(o);
}

// Link masses in [0.6, 1.4] × nominal, payload in [0, 1] kg.
ParameterVector RandomParameters(const KdlManipulator& arm, StateGenerator* gen) {
  ParameterVector p = arm.nominal_parameters();
  const std::vector<std::string> names = arm.parameter_names();
  for (int k = 0; k < p.size(); ++k) {
    p[k] = names[k] == "m_payload" ? gen->Uniform(0.0, 1.0) : p[k] * gen->Uniform(0.6, 1.4);
  }
  return p;
}

// V(q) = −Σ m_s g · c_s(q) over the chain's segments, from KDL's forward kinematics of each
// segment's frame and the segment's inertia for p (in that frame).
double PotentialEnergy(const KdlManipulator& arm, const PositionVector& q,
                       const ParameterVector& p) {
  const KDL::Chain chain = arm.ChainWithParameters(p);
  KDL::ChainFkSolverPos_recursive fk(chain);
  KDL::JntArray joints(static_cast<unsigned>(q.size()));
  for (int i = 0; i < q.size(); ++i) joints(i) = q[i];
  const Eigen::Vector3d g = arm.options().gravity;
  double V = 0.0;
  for (unsigned s = 0; s < chain.getNrOfSegments(); ++s) {
    KDL::Frame frame;
    fk.JntToCart(joints, frame, static_cast<int>(s + 1));
    const KDL::RigidBodyInertia& inertia = chain.getSegment(s).getInertia();
    const KDL::Vector com = frame * inertia.getCOG();
    V -= inertia.getMass() * (g.x() * com.x() + g.y() * com.y() + g.z() * com.z());
  }
  return V;
}

MassMatrix Mass(const KdlManipulator& arm, const PositionVector& q, const ParameterVector& p) {
  MassMatrix M;
  PositionVector Q;
  arm.Dynamics(0.0, q, PositionVector::Zero(q.size()), p, &M, &Q);
  return M;
}

class KdlArmTest : public ::testing::TestWithParam<ArmCase> {};

TEST_P(KdlArmTest, MassMatrixIsSymmetricPositiveDefinite) {
  const auto arm = ArmWithPayload(GetParam().urdf_name);
  const int n = arm->num_positions();
  StateGenerator gen;
  double worst_asymmetry = 0, smallest_eigenvalue = 1e300;
  for (int i = 0; i < 200; ++i) {
    const StateGenerator::State s = gen.Next(n);
    const Eigen::MatrixXd M = Mass(*arm, s.q, RandomParameters(*arm, &gen));
    worst_asymmetry = std::max(worst_asymmetry, (M - M.transpose()).cwiseAbs().maxCoeff());
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(M);
    smallest_eigenvalue = std::min(smallest_eigenvalue, eigen.eigenvalues().minCoeff());
  }
  RecordProperty("smallest_eigenvalue", Sci(smallest_eigenvalue));
  EXPECT_EQ(worst_asymmetry, 0.0);
  EXPECT_GT(smallest_eigenvalue, 0.0);
}

// M q̈ + C q̇ + G = τ from L = ½ q̇ᵀ M q̇ − V:  (C q̇)_i = (Ṁ q̇)_i − ½ q̇ᵀ (∂M/∂q_i) q̇,
// G_i = ∂V/∂q_i, with Ṁ = Σ_k (∂M/∂q_k) q̇_k, all by central differences.
TEST_P(KdlArmTest, CoriolisAndGravityFollowLagrangesEquations) {
  const auto arm = ArmWithPayload(GetParam().urdf_name);
  const int n = arm->num_positions();
  StateGenerator gen;
  constexpr double kStep = 1e-5;
  double worst_coriolis = 0, worst_gravity = 0;
  for (int i = 0; i < 50; ++i) {
    const StateGenerator::State s = gen.Next(n);
    const ParameterVector p = RandomParameters(*arm, &gen);
    MassMatrix M;
    PositionVector coriolis, gravity;
    arm->DynamicsTerms(s.q, s.qdot, p, &M, &coriolis, &gravity);
    const Eigen::MatrixXd M_dot =
        (Eigen::MatrixXd(Mass(*arm, s.q + kStep * s.qdot, p)) -
         Eigen::MatrixXd(Mass(*arm, s.q - kStep * s.qdot, p))) /
        (2 * kStep);
    Eigen::VectorXd coriolis_fd = M_dot * Eigen::VectorXd(s.qdot);
    Eigen::VectorXd gravity_fd(n);
    for (int k = 0; k < n; ++k) {
      PositionVector plus = s.q, minus = s.q;
      plus[k] += kStep;
      minus[k] -= kStep;
      const Eigen::MatrixXd dM =
          (Eigen::MatrixXd(Mass(*arm, plus, p)) - Eigen::MatrixXd(Mass(*arm, minus, p))) /
          (2 * kStep);
      coriolis_fd[k] -= 0.5 * s.qdot.dot(dM * Eigen::VectorXd(s.qdot));
      gravity_fd[k] =
          (PotentialEnergy(*arm, plus, p) - PotentialEnergy(*arm, minus, p)) / (2 * kStep);
    }
    const double scale_coriolis = 1.0 + coriolis_fd.cwiseAbs().maxCoeff();
    const double scale_gravity = 1.0 + gravity_fd.cwiseAbs().maxCoeff();
    worst_coriolis = std::max(
        worst_coriolis, (Eigen::VectorXd(coriolis) - coriolis_fd).cwiseAbs().maxCoeff() /
                            scale_coriolis);
    worst_gravity = std::max(
        worst_gravity,
        (Eigen::VectorXd(gravity) - gravity_fd).cwiseAbs().maxCoeff() / scale_gravity);
  }
  RecordProperty("worst_coriolis_error", Sci(worst_coriolis));
  RecordProperty("worst_gravity_error", Sci(worst_gravity));
  EXPECT_LE(worst_coriolis, 1e-7);
  EXPECT_LE(worst_gravity, 1e-7);
}

// d/dt (T + V) = q̇ᵀ τ = 0 without torque: the free arm, integrated by the library's Experiment
// (dopri5 at 1e-12), keeps its energy.
TEST_P(KdlArmTest, UnforcedMotionConservesEnergy) {
  const auto arm = ArmWithPayload(GetParam().urdf_name);
  const int n = arm->num_positions();
  Scenario s;
  s.name = "free_" + GetParam().urdf_name;
  s.system = arm;
  JointTrajectoryConstraint::Options task;  // any well-posed constraint: τ = 0 ignores it
  task.num_positions = n;
  task.joints = {0};
  task.offset = {0.0};
  task.amplitude = {0.0};
  task.frequency = {0.0};
  task.phase = {0.0};
  s.constraint = std::make_shared<JointTrajectoryConstraint>(task);
  s.uncertainty = std::make_shared<NoUncertainty>();
  StateGenerator gen;
  s.q0 = gen.Positions(n, -1.0, 1.0);
  s.qdot0 = gen.Positions(n, -1.0, 1.0);
  s.period = 2.0;
  const Experiment e(s, std::make_shared<testing::ZeroTorqueController>(n),
                     testing::DigitalDopri5(1e-12));
  const Trace trace = e.Run(testing::Input(GainVector(0)));
  ASSERT_TRUE(trace.status.ok()) << trace.status.message;
  const ParameterVector p = arm->nominal_parameters();
  auto energy = [&](int k) {
    const PositionVector q = trace.q.row(k).transpose(), qdot = trace.qdot.row(k).transpose();
    return 0.5 * qdot.dot(Mass(*arm, q, p) * qdot) + PotentialEnergy(*arm, q, p);
  };
  const double E0 = energy(0);
  double worst = 0, largest_kinetic = 0;
  for (int k = 0; k < trace.num_samples; k += 10) {
    worst = std::max(worst, std::abs(energy(k) - E0));
    const PositionVector q = trace.q.row(k).transpose(), qdot = trace.qdot.row(k).transpose();
    largest_kinetic = std::max(largest_kinetic, 0.5 * qdot.dot(Mass(*arm, q, p) * qdot));
  }
  RecordProperty("largest_kinetic_energy", Sci(largest_kinetic));
  RecordProperty("worst_energy_drift", Sci(worst));
  EXPECT_GT(largest_kinetic, 0.1);  // it did move
  EXPECT_LE(worst, 1e-8 * (largest_kinetic + std::abs(E0)));
}

TEST_P(KdlArmTest, JacobianMatchesFiniteDifferencesOfForwardKinematics) {
  const auto arm = ArmWithPayload(GetParam().urdf_name);
  const int n = arm->num_positions();
  StateGenerator gen;
  constexpr double kStep = 1e-6;
  double worst_jacobian = 0, worst_jacobian_dot = 0;
  for (int i = 0; i < 100; ++i) {
    const StateGenerator::State s = gen.Next(n);
    Eigen::Vector3d x, jacobian_dot_qdot;
    EndEffectorJacobian J;
    arm->EndEffectorKinematics(s.q, s.qdot, &x, &J, &jacobian_dot_qdot);
    EXPECT_EQ(x, arm->EndEffectorPosition(s.q));
    ASSERT_EQ(J.rows(), 3);
    ASSERT_EQ(J.cols(), n);
    for (int k = 0; k < n; ++k) {
      PositionVector plus = s.q, minus = s.q;
      plus[k] += kStep;
      minus[k] -= kStep;
      const Eigen::Vector3d column =
          (arm->EndEffectorPosition(plus) - arm->EndEffectorPosition(minus)) / (2 * kStep);
      worst_jacobian = std::max(worst_jacobian, (J.col(k) - column).cwiseAbs().maxCoeff());
    }
    // J̇ q̇ = d/dt (J(q(t)) q̇) along q(t) = q + t q̇ (q̈ = 0), which is ẍ there.
    EndEffectorJacobian J_plus, J_minus;
    arm->EndEffectorKinematics(s.q + kStep * s.qdot, s.qdot, nullptr, &J_plus, nullptr);
    arm->EndEffectorKinematics(s.q - kStep * s.qdot, s.qdot, nullptr, &J_minus, nullptr);
    const Eigen::Vector3d jacobian_dot_fd =
        (J_plus - J_minus) * Eigen::VectorXd(s.qdot) / (2 * kStep);
    worst_jacobian_dot =
        std::max(worst_jacobian_dot, (jacobian_dot_qdot - jacobian_dot_fd).cwiseAbs().maxCoeff() /
                                         (1.0 + jacobian_dot_fd.cwiseAbs().maxCoeff()));
  }
  RecordProperty("worst_jacobian_error", Sci(worst_jacobian));
  RecordProperty("worst_jacobian_dot_qdot_error", Sci(worst_jacobian_dot));
  EXPECT_LE(worst_jacobian, 1e-8);
  EXPECT_LE(worst_jacobian_dot, 1e-7);
}

// Link scaling and the payload are both linear in p: M(q, p) = M0(q) + Σ_k p_k M_k(q).
TEST_P(KdlArmTest, MassMatrixIsAffineInTheParameters) {
  const auto arm = ArmWithPayload(GetParam().urdf_name);
  const int n = arm->num_positions();
  StateGenerator gen;
  for (int i = 0; i < 20; ++i) {
    const PositionVector q = gen.Positions(n, -3.0, 3.0);
    const ParameterVector a = RandomParameters(*arm, &gen), b = RandomParameters(*arm, &gen);
    const double w = gen.Uniform(-0.5, 1.5);
    const ParameterVector mix = (1 - w) * a + w * b;
    const Eigen::MatrixXd expected =
        (1 - w) * Eigen::MatrixXd(Mass(*arm, q, a)) + w * Eigen::MatrixXd(Mass(*arm, q, b));
    EXPECT_LE(RelativeError(Mass(*arm, q, mix), expected), 1e-12);
  }
}

INSTANTIATE_TEST_SUITE_P(Kdl, KdlArmTest,
                         ::testing::Values(ArmCase{"two_link"}, ArmCase{"three_link_planar"},
                                           ArmCase{"puma560"}),
                         [](const ::testing::TestParamInfo<ArmCase>& info) {
                           return info.param.urdf_name;
                         });

// ---------------------------------------------------------------------------------------------
// 3. The parameterisation.

TEST(KdlManipulatorTest, LinkParameterScalesTheWholeLinkInertia) {
  // m_link2 = 1.5 × 1.8 kg is the URDF with link 2's mass and inertia both scaled by 1.5.
  KdlManipulator::Options o = Builtin("three_link_planar");
  const KdlManipulator arm(o);
  ASSERT_EQ(arm.parameter_names(),
            (std::vector<std::string>{"m_link1", "m_link2", "m_link3", "m_payload"}));
  std::string edited = o.urdf;
  for (const auto& [from, to] :
       {std::pair<std::string, std::string>{"<mass value=\"1.8\"/>", "<mass value=\"2.7\"/>"},
        {"iyy=\"0.054\" iyz=\"0\" izz=\"0.054\"", "iyy=\"0.081\" iyz=\"0\" izz=\"0.081\""}}) {
    const std::size_t at = edited.find(from);
    ASSERT_NE(at, std::string::npos) << from;
    edited.replace(at, from.size(), to);
  }
  o.urdf = edited;
  const KdlManipulator heavier(o);
  ParameterVector p = arm.nominal_parameters();
  p[1] = 2.7;
  StateGenerator gen;
  for (int i = 0; i < 50; ++i) {
    const StateGenerator::State s = gen.Next(3);
    MassMatrix M, M_edited;
    PositionVector Q, Q_edited;
    arm.Dynamics(s.t, s.q, s.qdot, p, &M, &Q);
    heavier.Dynamics(s.t, s.q, s.qdot, heavier.nominal_parameters(), &M_edited, &Q_edited);
    EXPECT_LE(RelativeError(M, M_edited), 1e-14);
    EXPECT_LE((Q - Q_edited).cwiseAbs().maxCoeff(), 1e-13 * Q_edited.cwiseAbs().maxCoeff());
  }
}

TEST(KdlManipulatorTest, PayloadIsAPointMassAtItsOffset) {
  // The payload equals a massive link fixed to the tip at the offset.
  KdlManipulator::Options o = Builtin("three_link_planar");
  o.payload_offset = Eigen::Vector3d(0.1, 0.05, 0.0);
  const KdlManipulator arm(o);
  KdlManipulator::Options with_body = Builtin("three_link_planar");
  const std::string body =
      "  <joint name=\"payload_joint\" type=\"fixed\"><parent link=\"tip\"/>"
      "<child link=\"payload_body\"/><origin xyz=\"0 0 0\"/></joint>\n"
      "  <link name=\"payload_body\"><inertial><origin xyz=\"0.1 0.05 0\"/><mass value=\"0.7\"/>"
      "<inertia ixx=\"0\" ixy=\"0\" ixz=\"0\" iyy=\"0\" iyz=\"0\" izz=\"0\"/></inertial></link>\n";
  with_body.urdf.insert(with_body.urdf.rfind("</robot>"), body);
  with_body.tip_link = "payload_body";
  with_body.payload_is_parameter = false;
  const KdlManipulator reference(with_body);
  ParameterVector p = arm.nominal_parameters();
  p[3] = 0.7;
  StateGenerator gen;
  for (int i = 0; i < 50; ++i) {
    const StateGenerator::State s = gen.Next(3);
    MassMatrix M, M_reference;
    PositionVector Q, Q_reference;
    arm.Dynamics(s.t, s.q, s.qdot, p, &M, &Q);
    reference.Dynamics(s.t, s.q, s.qdot, reference.nominal_parameters(), &M_reference,
                       &Q_reference);
    EXPECT_LE(RelativeError(M, M_reference), 1e-13);
    EXPECT_LE((Q - Q_reference).cwiseAbs().maxCoeff(),
              1e-13 * Q_reference.cwiseAbs().maxCoeff());
  }
}

TEST(KdlManipulatorTest, BuiltinUrdfsAndTheirArms) {
  EXPECT_EQ(BuiltinUrdfNames(),
            (std::vector<std::string>{"puma560", "three_link_planar", "two_link"}));
  EXPECT_FALSE(BuiltinUrdf("nope").has_value());
  EXPECT_FALSE(KdlManipulator::BuiltinOptions("nope").has_value());
  for (const std::string& name : BuiltinUrdfNames()) {
    const std::optional<std::string> text = BuiltinUrdf(name);
    ASSERT_TRUE(text.has_value());
    EXPECT_THAT(*text, HasSubstr("<robot name=\"" + name + "\">"));
    std::string error;
    EXPECT_TRUE(Builtin(name).IsValid(&error)) << name << ": " << error;
  }
  const KdlManipulator two(Builtin("two_link"));
  EXPECT_EQ(two.name(), "kdl_two_link");
  EXPECT_EQ(two.link_names(), (std::vector<std::string>{"link1", "link2", "tip"}));

  const KdlManipulator three(Builtin("three_link_planar"));
  EXPECT_EQ(three.num_positions(), 3);
  EXPECT_EQ(three.num_inputs(), 3);
  EXPECT_EQ(three.position_names(), (std::vector<std::string>{"q1", "q2", "q3"}));
  PositionVector q = PositionVector::Zero(3);
  EXPECT_LE((three.EndEffectorPosition(q) - Eigen::Vector3d(1.8, 0, 0)).norm(), 1e-15);

  const KdlManipulator puma(Builtin("puma560"));
  EXPECT_EQ(puma.num_positions(), 6);
  EXPECT_EQ(puma.position_names(),
            (std::vector<std::string>{"joint1", "joint2", "joint3", "joint4", "joint5", "joint6"}));
  // Link 1 has no mass in the source, so it carries no parameter.
  EXPECT_EQ(puma.parameter_names(), (std::vector<std::string>{"m_link2", "m_link3", "m_link4",
                                                              "m_link5", "m_link6", "m_payload"}));
  ParameterVector masses(6);
  masses << 17.4, 4.8, 0.82, 0.34, 0.09, 0.0;
  EXPECT_EQ(puma.nominal_parameters(), masses);
  EXPECT_EQ(puma.options().gravity, Eigen::Vector3d(0, 0, -9.81));
  InputMatrix B;
  puma.Actuation(0.0, PositionVector::Zero(6), &B);
  EXPECT_EQ(Eigen::MatrixXd(B), Eigen::MatrixXd::Identity(6, 6));
  EXPECT_TRUE(puma.actuation_is_constant());
}

// ---------------------------------------------------------------------------------------------
// 4. The PUMA 560 against the Robotics Toolbox.

// Standard DH forward kinematics of the toolbox's Puma560 (its DH table), written here from the
// definition F_i = F_{i−1} Rz(q_i) Tz(d_i) Tx(a_i) Rx(α_i).
Eigen::Vector3d PumaDhPosition(const PositionVector& q) {
  const double pi = std::numbers::pi;
  const double d[6] = {26.45 * 0.0254, 0, 0.15005, 0.4318, 0, 0};
  const double a[6] = {0, 0.4318, 0.0203, 0, 0, 0};
  const double alpha[6] = {pi / 2, 0, -pi / 2, pi / 2, -pi / 2, 0};
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity();
  for (int i = 0; i < 6; ++i) {
    const double ct = std::cos(q[i]), st = std::sin(q[i]);
    const double ca = std::cos(alpha[i]), sa = std::sin(alpha[i]);
    Eigen::Matrix4d A;
    A << ct, -st * ca, st * sa, a[i] * ct,  //
        st, ct * ca, -ct * sa, a[i] * st,   //
        0, sa, ca, d[i],                    //
        0, 0, 0, 1;
    F = F * A;
  }
  return F.block<3, 1>(0, 3);
}

TEST(KdlPuma560Test, ForwardKinematicsIsTheToolboxDhModel) {
  const KdlManipulator puma(Builtin("puma560"));
  StateGenerator gen;
  double worst = 0;
  for (int i = 0; i < 200; ++i) {
    const PositionVector q = gen.Positions(6, -std::numbers::pi, std::numbers::pi);
    worst = std::max(worst, (puma.EndEffectorPosition(q) - PumaDhPosition(q)).norm());
  }
  RecordProperty("worst_position_error_m", Sci(worst));
  EXPECT_LE(worst, 1e-12);
}

// roboticstoolbox-python tests/test_DHRobot.py (commit a9ed8d45): test_gravload, test_inertia and
// test_coriolis of DH.Puma560 at qn = [0, π/4, π, 0, π/4, 0], printed to 4 decimals. The
// toolbox's inertia adds each motor's armature inertia reflected through its gear, Jm G², to the
// diagonal; our model leaves the motors out, so that is added here. Gravity, C and the rigid
// body part of M do not depend on the motors.
TEST(KdlPuma560Test, MatchesTheToolboxReferenceValues) {
  const KdlManipulator puma(Builtin("puma560"));
  const double pi = std::numbers::pi;
  PositionVector qn(6), qd(6);
  qn << 0, pi / 4, pi, 0, pi / 4, 0;
  qd << 1, 2, 3, 1, 2, 3;
  MassMatrix M;
  PositionVector coriolis, gravity;
  puma.DynamicsTerms(qn, qd, puma.nominal_parameters(), &M, &coriolis, &gravity);

  Eigen::VectorXd gravload(6);
  gravload << -0.0000, 31.6399, 6.0351, 0.0000, 0.0283, 0;
  EXPECT_LE((Eigen::VectorXd(gravity) - gravload).cwiseAbs().maxCoeff(), 1e-4)
      << Eigen::VectorXd(gravity).transpose();

  Eigen::MatrixXd inertia(6, 6);
  inertia << 3.6594, -0.4044, 0.1006, -0.0025, 0.0000, -0.0000,  //
      -0.4044, 4.4137, 0.3509, 0.0000, 0.0024, 0.0000,            //
      0.1006, 0.3509, 0.9378, 0.0000, 0.0015, 0.0000,             //
      -0.0025, 0.0000, 0.0000, 0.1925, 0.0000, 0.0000,            //
      0.0000, 0.0024, 0.0015, 0.0000, 0.1713, 0.0000,             //
      -0.0000, 0.0000, 0.0000, 0.0000, 0.0000, 0.1941;
  const double Jm[6] = {200e-6, 200e-6, 200e-6, 33e-6, 33e-6, 33e-6};
  const double G[6] = {-62.6111, 107.815, -53.7063, 76.0364, 71.923, 76.686};
  Eigen::MatrixXd M_with_motors = M;
  for (int i = 0; i < 6; ++i) M_with_motors(i, i) += Jm[i] * G[i] * G[i];
  EXPECT_LE((M_with_motors - inertia).cwiseAbs().maxCoeff(), 1e-4) << M_with_motors;

  Eigen::MatrixXd C(6, 6);
  C << -0.1735, -2.0494, -0.1178, -0.0002, -0.0045, 0.0001,  //
      0.6274, 1.1572, 1.9287, -0.0015, -0.0003, -0.0000,      //
      -0.3608, -0.7734, -0.0018, -0.0009, -0.0064, -0.0000,   //
      0.0011, 0.0005, -0.0001, 0.0002, 0.0002, -0.0001,       //
      -0.0002, 0.0028, 0.0046, -0.0002, -0.0000, -0.0000,     //
      0.0001, 0.0000, 0.0000, 0.0000, 0.0000, 0;
  // Each printed entry is within 5e-5, so C q̇ within 5e-5 Σ|q̇_j| = 6e-4.
  const Eigen::VectorXd toolbox_coriolis = C * Eigen::VectorXd(qd);
  EXPECT_LE((Eigen::VectorXd(coriolis) - toolbox_coriolis).cwiseAbs().maxCoeff(), 6e-4)
      << Eigen::VectorXd(coriolis).transpose() << "\n" << toolbox_coriolis.transpose();
}

// ---------------------------------------------------------------------------------------------
// 5. Bad options.

// Options that must be refused, with what the message must contain.
struct BadOptionsCase {
  std::string name;
  std::function<void(KdlManipulator::Options*)> spoil;
  std::vector<std::string> message_parts;
};

TEST(KdlManipulatorTest, RefusesBadOptionsNamingFieldAndValue) {
  const double nan = std::nan("");
  const std::vector<BadOptionsCase> cases = {
      {"gravity", [&](auto* o) { o->gravity.y() = nan; }, {"kdl_manipulator.gravity", "nan"}},
      {"payload_mass", [](auto* o) { o->payload_mass = -1; },
       {"kdl_manipulator.payload_mass = -1", ">= 0"}},
      {"payload_offset", [&](auto* o) { o->payload_offset.x() = nan; },
       {"kdl_manipulator.payload_offset", "finite"}},
      {"empty_urdf", [](auto* o) { o->urdf.clear(); }, {"kdl_manipulator.urdf is empty"}},
      {"broken_urdf", [](auto* o) { o->urdf = "<robot name=\"x\"><link name=\"a\"/>"; },
       {"kdl_manipulator.urdf", "beginning \"<robot name=\"x\""}},
      {"base_link", [](auto* o) { o->base_link = "floor"; },
       {"kdl_manipulator.base_link = \"floor\"", "link1"}},
      {"tip_link", [](auto* o) { o->tip_link = "hand"; }, {"kdl_manipulator.tip_link = \"hand\""}},
      {"tip_above_base", [](auto* o) { o->base_link = "link2"; o->tip_link = "link1"; },
       {"kdl_manipulator.tip_link = \"link1\"", "below base_link = \"link2\""}},
      {"no_joint", [](auto* o) { o->base_link = "link2"; o->tip_link = "tip"; },
       {"0 movable joints", "expected 1 to 6"}},
      {"unknown_uncertain_link", [](auto* o) { o->uncertain_links = {"link1", "elbow"}; },
       {"kdl_manipulator.uncertain_links[1] = \"elbow\"", "link of the chain"}},
      {"massless_uncertain_link", [](auto* o) { o->uncertain_links = {"tip"}; },
       {"kdl_manipulator.uncertain_links[0] = \"tip\"", "mass 0 kg"}},
      {"duplicate_uncertain_link", [](auto* o) { o->uncertain_links = {"link2", "link2"}; },
       {"kdl_manipulator.uncertain_links[1] = \"link2\"", "once"}},
      {"name", [](auto* o) { o->name.clear(); }, {"kdl_manipulator.name"}},
  };
  for (const BadOptionsCase& c : cases) {
    KdlManipulator::Options o = Builtin("two_link");
    c.spoil(&o);
    std::string error;
    EXPECT_FALSE(o.IsValid(&error)) << c.name;
    for (const std::string& part : c.message_parts) {
      EXPECT_THAT(error, HasSubstr(part)) << c.name;
    }
    try {
      const KdlManipulator arm(o);
      ADD_FAILURE() << c.name << ": constructed";
    } catch (const std::invalid_argument& e) {
      EXPECT_EQ(std::string(e.what()), error) << c.name;
    }
  }
  // The PUMA's link 1 has no mass: it cannot carry a parameter.
  KdlManipulator::Options puma = Builtin("puma560");
  puma.uncertain_links = {"link1"};
  std::string error;
  EXPECT_FALSE(puma.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("uncertain_links[0] = \"link1\""));
}

// A straight chain of `joints` continuous joints with 1 kg links, and `extra_masses` massive
// links fixed after the last one.
std::string ChainUrdf(int joints, int extra_masses) {
  std::string urdf = "<robot name=\"long_chain\">\n  <link name=\"base_link\"/>\n";
  std::string parent = "base_link";
  auto massive_link = [](const std::string& name) {
    return fmt::format(
        "  <link name=\"{}\"><inertial><origin xyz=\"0.1 0 0\"/><mass value=\"1\"/><inertia "
        "ixx=\"0.01\" ixy=\"0\" ixz=\"0\" iyy=\"0.01\" iyz=\"0\" izz=\"0.01\"/></inertial>"
        "</link>\n",
        name);
  };
  for (int i = 1; i <= joints + extra_masses; ++i) {
    const std::string link = fmt::format("link{}", i);
    urdf += fmt::format(
        "  <joint name=\"j{}\" type=\"{}\"><parent link=\"{}\"/><child link=\"{}\"/>"
        "<origin xyz=\"0.2 0 0\"/><axis xyz=\"0 {} 1\"/></joint>\n",
        i, i <= joints ? "continuous" : "fixed", parent, link, i % 2);
    urdf += massive_link(link);
    parent = link;
  }
  return urdf + "</robot>\n";
}

TEST(KdlManipulatorTest, RefusesMoreThanSixJoints) {
  KdlManipulator::Options o;
  o.urdf = ChainUrdf(7, 0);
  o.base_link = "base_link";
  o.tip_link = "link7";
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("kdl_manipulator.tip_link = \"link7\" gives a chain of 7 movable "
                               "joints"));
  EXPECT_THAT(error, HasSubstr("expected 1 to 6 (kMaxPositions)"));
  EXPECT_THROW(KdlManipulator{o}, std::invalid_argument);
  // The first six of them are fine.
  o.tip_link = "link6";
  EXPECT_TRUE(o.IsValid(&error)) << error;
  EXPECT_EQ(KdlManipulator(o).num_positions(), 6);
}

TEST(KdlManipulatorTest, RefusesMoreThanEightParameters) {
  KdlManipulator::Options o;
  o.urdf = ChainUrdf(6, 3);
  o.base_link = "base_link";
  o.tip_link = "link9";
  for (int i = 1; i <= 8; ++i) o.uncertain_links.push_back(fmt::format("link{}", i));
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));  // 8 links and the payload
  EXPECT_THAT(error, HasSubstr("gives 8 link masses and the payload: expected at most 8"));
  o.payload_is_parameter = false;
  EXPECT_TRUE(o.IsValid(&error)) << error;
  EXPECT_EQ(KdlManipulator(o).num_parameters(), 8);
}

// ---------------------------------------------------------------------------------------------
// 6. Thread safety.

struct Call {
  PositionVector q, qdot;
  ParameterVector p;
  MassMatrix M;
  PositionVector Q;
};

TEST(KdlManipulatorTest, ConcurrentCallsEqualSerialOnesBitForBit) {
  const auto puma = ArmWithPayload("puma560");
  StateGenerator gen;
  std::vector<Call> calls(400);
  for (Call& c : calls) {
    const StateGenerator::State s = gen.Next(6);
    c.q = s.q;
    c.qdot = s.qdot;
    c.p = RandomParameters(*puma, &gen);  // a new p at every call: inertias re-written
    puma->Dynamics(0.0, c.q, c.qdot, c.p, &c.M, &c.Q);
  }
  std::vector<int> mismatches(3, 0);
  std::vector<std::thread> threads;
  for (int t = 0; t < 3; ++t) {
    threads.emplace_back([&, t] {
      for (int repeat = 0; repeat < 5; ++repeat) {
        for (std::size_t i = t; i < calls.size(); i += 1 + t) {  // different orders per thread
          MassMatrix M;
          PositionVector Q;
          puma->Dynamics(0.0, calls[i].q, calls[i].qdot, calls[i].p, &M, &Q);
          if (!(M == calls[i].M && Q == calls[i].Q)) ++mismatches[t];
        }
      }
    });
  }
  for (std::thread& thread : threads) thread.join();
  EXPECT_EQ(mismatches, (std::vector<int>{0, 0, 0}));
}

TEST(KdlManipulatorTest, WorkspacesFollowObjectsNotAddresses) {
  // More arms than a thread keeps workspaces for, used in turn, and arms destroyed and made
  // again (a new one may well get an old one's address): every call sees its own arm.
  StateGenerator gen;
  const std::vector<std::string> names = {"two_link", "three_link_planar", "puma560"};
  std::vector<std::shared_ptr<KdlManipulator>> arms;
  std::vector<MassMatrix> expected;
  std::vector<PositionVector> states;
  for (int i = 0; i < KdlManipulator::kWorkspacesPerThread + 3; ++i) {
    KdlManipulator::Options o = Builtin(names[i % 3]);
    o.payload_mass = 0.1 * i;  // each arm different
    arms.push_back(std::make_shared<KdlManipulator>(o));
    states.push_back(gen.Positions(arms.back()->num_positions(), -2.0, 2.0));
    expected.push_back(Mass(*arms.back(), states.back(), arms.back()->nominal_parameters()));
  }
  for (int round = 0; round < 3; ++round) {
    for (std::size_t i = 0; i < arms.size(); ++i) {
      EXPECT_EQ(Mass(*arms[i], states[i], arms[i]->nominal_parameters()), expected[i]) << i;
    }
  }
  std::set<std::uint64_t> ids;
  for (int i = 0; i < 20; ++i) {
    const std::string& name = names[i % 3];
    auto arm = std::make_unique<KdlManipulator>(Builtin(name));
    EXPECT_TRUE(ids.insert(arm->instance_id()).second);
    const int n = arm->num_positions();
    const PositionVector q = PositionVector::Zero(n);
    const MassMatrix M = Mass(*arm, q, arm->nominal_parameters());
    const KdlManipulator fresh(Builtin(name));
    EXPECT_EQ(M, Mass(fresh, q, fresh.nominal_parameters())) << name;
  }
}

TEST(KdlManipulatorTest, WrongSizesGiveNaNNotUndefinedBehaviour) {
  const KdlManipulator arm(Builtin("two_link"));
  MassMatrix M;
  PositionVector Q;
  arm.Dynamics(0.0, PositionVector::Zero(2), PositionVector::Zero(2), ParameterVector::Zero(1),
               &M, &Q);
  EXPECT_TRUE(M.array().isNaN().all());
  EXPECT_TRUE(Q.array().isNaN().all());
  EXPECT_THROW(arm.ChainWithParameters(ParameterVector::Zero(1)), std::invalid_argument);
}

}  // namespace
}  // namespace tunebench
