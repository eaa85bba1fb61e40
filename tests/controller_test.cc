// Test 1: the nominal-model identities of the Udwadia–Kalaba / robust controller (docs/controller.md).
//
// With the nominal dynamics, q̈ = M̄⁻¹(Q̄ + B τ) and τ = μ1 + K w must give A q̈ − b = w, and
// A M̄⁻¹ B K = I. K is also checked against its definition B⁺ M̄^{1/2} (A M̄^{-1/2})⁺, computed
// here with a matrix square root and a pseudo-inverse (the lib avoids both).
#include <cmath>
#include <functional>
#include <memory>
#include <ostream>
#include <string>

#include <Eigen/Dense>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/control/udwadia_kalaba.h"
#include "lib/model/two_link_constraints.h"
#include "lib/model/two_link_manipulator.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

using testing::ControllerInputData;
using testing::StateGenerator;

constexpr int kStates = 150;
constexpr double kTol = 1e-10;

Eigen::MatrixXd Dense(const auto& m) { return Eigen::MatrixXd(m); }

Eigen::MatrixXd PseudoInverse(const Eigen::MatrixXd& X) {
  return Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(X).pseudoInverse();
}

struct Case {
  std::string name;
  std::function<std::shared_ptr<const MechanicalSystem>()> system;
  std::function<std::shared_ptr<const Constraint>()> constraint;
};
void PrintTo(const Case& c, std::ostream* os) { *os << c.name; }

class NominalIdentityTest : public ::testing::TestWithParam<Case> {};

TEST_P(NominalIdentityTest, ConstraintDynamicsAndKIdentityAtRandomStates) {
  const auto system = GetParam().system();
  const auto constraint = GetParam().constraint();
  const int n = system->num_positions();
  const int h = constraint->num_constraints();
  const UdwadiaKalaba uk(system);
  const RobustController robust(system);
  const NominalController nominal(system);
  const ParameterVector p_nominal = system->nominal_parameters();

  StateGenerator gen;
  double worst_constraint = 0.0, worst_identity = 0.0, worst_definition = 0.0;
  for (int trial = 0; trial < kStates; ++trial) {
    const StateGenerator::State s = gen.Next(n);
    ControllerInputData in;
    in.t = s.t;
    in.q = s.q;
    in.qdot = s.qdot;
    constraint->Evaluate(s.t, s.q, s.qdot, &in.constraint);
    // Measurements off the true β by a random amount and a random reference: the identity
    // A q̈ − b = w holds for any w.
    in.y = in.constraint.f + gen.ConstraintSpace(h, -0.1, 0.1);
    in.ydot = in.constraint.A * s.qdot - in.constraint.c + gen.ConstraintSpace(h, -0.5, 0.5);
    in.r = gen.ConstraintSpace(h, -0.2, 0.2);
    in.rdot = gen.ConstraintSpace(h, -1.0, 1.0);
    const double kp = gen.LogUniform(1.0, 1000.0), kd = gen.LogUniform(0.01, 100.0);
    in.gains = testing::Gains(kp, kd);

    // The nominal dynamics, inverted here independently of the lib.
    MassMatrix Mb;
    PositionVector Qb;
    system->Dynamics(s.t, s.q, s.qdot, p_nominal, &Mb, &Qb);
    InputMatrix Bm;
    system->Actuation(s.t, s.q, &Bm);
    const Eigen::MatrixXd M = Dense(Mb), B = Dense(Bm), A = Dense(in.constraint.A);
    const Eigen::VectorXd Q = Qb, b = in.constraint.b;
    const Eigen::MatrixXd M_inv = M.ldlt().solve(Eigen::MatrixXd::Identity(n, n));

    // (a) UdwadiaKalaba::Compute: A M̄⁻¹ B K = I and K = B⁺ M̄^{1/2} (A M̄^{-1/2})⁺.
    UdwadiaKalabaTerms terms;
    std::string error;
    ASSERT_TRUE(uk.Compute(s.t, s.q, s.qdot, in.constraint, &terms, &error)) << error;
    const Eigen::MatrixXd K = Dense(terms.K);
    ASSERT_EQ(K.rows(), system->num_inputs());
    ASSERT_EQ(K.cols(), h);
    const Eigen::MatrixXd identity = A * M_inv * B * K;
    const double e_identity = (identity - Eigen::MatrixXd::Identity(h, h)).cwiseAbs().maxCoeff();
    EXPECT_LE(e_identity, kTol) << "A M̄⁻¹ B K ≠ I at trial " << trial << ":\n" << identity;
    worst_identity = std::max(worst_identity, e_identity);

    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(M);
    const Eigen::MatrixXd M_half = eig.operatorSqrt();
    const Eigen::MatrixXd M_inv_half = eig.operatorInverseSqrt();
    const Eigen::MatrixXd K_def = PseudoInverse(B) * M_half * PseudoInverse(A * M_inv_half);
    const double e_def = (K - K_def).norm() / K_def.norm();
    EXPECT_LE(e_def, kTol) << "K differs from B⁺ M̄^{1/2} (A M̄^{-1/2})⁺ at trial " << trial;
    worst_definition = std::max(worst_definition, e_def);

    // μ1 = K (b − A M̄⁻¹ Q̄), from the independent pieces.
    const Eigen::VectorXd rhs = b - A * M_inv * Q;
    const Eigen::VectorXd mu1_ref = K_def * rhs;
    EXPECT_LE((Eigen::VectorXd(terms.mu1) - mu1_ref).norm(),
              kTol * (K_def.norm() * (b.norm() + (A * M_inv * Q).norm()) + 1e-300))
        << "trial " << trial;

    // (b) RobustController: w = kP (r − y) + kD (ṙ − ẏ), τ = μ1 + μ2, μ2 = K w, and with the
    // nominal dynamics A q̈ − b = w.
    ControllerOutput out;
    ASSERT_TRUE(robust.Compute(in.View(), &out, &error)) << error;
    const Eigen::VectorXd w_ref = kp * (Eigen::VectorXd(in.r) - Eigen::VectorXd(in.y)) +
                                  kd * (Eigen::VectorXd(in.rdot) - Eigen::VectorXd(in.ydot));
    ASSERT_EQ(out.w.size(), h);
    EXPECT_LE((Eigen::VectorXd(out.w) - w_ref).norm(), 1e-14 * (1.0 + w_ref.norm()));
    const Eigen::VectorXd tau = out.tau;
    EXPECT_LE((tau - Eigen::VectorXd(out.mu1) - Eigen::VectorXd(out.mu2)).norm(),
              1e-14 * (1.0 + tau.norm()));
    EXPECT_LE((Eigen::VectorXd(out.mu2) - K_def * w_ref).norm(),
              kTol * (1.0 + K_def.norm() * w_ref.norm()));

    const Eigen::VectorXd force = Q + B * tau;
    const Eigen::VectorXd qddot = M_inv * force;
    const Eigen::VectorXd residual = A * qddot - b - w_ref;
    const double scale = A.norm() * M_inv.norm() * (Q.norm() + B.norm() * tau.norm()) +
                         b.norm() + w_ref.norm();
    const double e_constraint = residual.norm() / scale;
    EXPECT_LE(e_constraint, kTol) << "A q̈ − b ≠ w at trial " << trial << ": residual "
                                  << residual.transpose() << ", scale " << scale;
    worst_constraint = std::max(worst_constraint, e_constraint);

    // (c) NominalController: τ = μ1, w = 0, so A q̈ = b.
    ControllerOutput nominal_out;
    ASSERT_TRUE(nominal.Compute(in.View(), &nominal_out, &error)) << error;
    EXPECT_EQ(Eigen::VectorXd(nominal_out.w), Eigen::VectorXd::Zero(h));
    const Eigen::VectorXd qddot_nominal = M_inv * (Q + B * Eigen::VectorXd(nominal_out.tau));
    const double scale_nominal =
        A.norm() * M_inv.norm() * (Q.norm() + B.norm() * nominal_out.tau.norm()) + b.norm();
    EXPECT_LE((A * qddot_nominal - b).norm(), kTol * scale_nominal) << "trial " << trial;
  }
  RecordProperty("worst_constraint_residual", testing::Sci(worst_constraint));
  RecordProperty("worst_identity_residual", testing::Sci(worst_identity));
  RecordProperty("worst_K_definition_error", testing::Sci(worst_definition));
}

INSTANTIATE_TEST_SUITE_P(
    ShippedConstraints, NominalIdentityTest,
    ::testing::Values(
        Case{"link2_horizontal_h1", [] { return std::make_shared<TwoLinkManipulator>(); },
             [] { return std::make_shared<LinkTwoHorizontalConstraint>(); }},
        Case{"swinging_link_h2", [] { return std::make_shared<TwoLinkManipulator>(); },
             [] { return std::make_shared<SwingingLinkConstraint>(); }},
        Case{"swinging_link_h2_a03_w17", [] { return std::make_shared<TwoLinkManipulator>(); },
             [] { return std::make_shared<SwingingLinkConstraint>(0.3, 1.7); }},
        // m = 1 < n = 2 with a state-dependent B (exercises B⁺ and the Assumption 2 check).
        Case{"single_input_link2_horizontal", [] { return std::make_shared<testing::SingleInputTwoLink>(); },
             [] { return std::make_shared<LinkTwoHorizontalConstraint>(); }}),
    [](const ::testing::TestParamInfo<Case>& info) { return info.param.name; });

TEST(UdwadiaKalabaOptionsTest, RejectsToleranceOutsideUnitInterval) {
  UdwadiaKalaba::Options options;
  std::string error;
  EXPECT_TRUE(options.IsValid(&error));
  options.rank_tolerance = 0.0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, ::testing::HasSubstr("rank_tolerance"));
  options = {};
  options.assumption2_tolerance = 2.0;
  EXPECT_FALSE(options.IsValid(&error));
  EXPECT_THAT(error, ::testing::HasSubstr("assumption2_tolerance"));
  EXPECT_THROW(UdwadiaKalaba(std::make_shared<TwoLinkManipulator>(), options),
               std::invalid_argument);
  EXPECT_THROW(UdwadiaKalaba(nullptr), std::invalid_argument);
}

}  // namespace
}  // namespace tunebench
