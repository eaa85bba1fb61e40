// Test 3: the two-link manipulator (docs/model.md) against an independent model written from the
// geometry (tests/test_util.h: ReferenceTwoLink), and energy conservation of the free arm.
#include <cmath>
#include <memory>
#include <numbers>
#include <string>

#include <Eigen/Dense>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "lib/model/two_link_manipulator.h"
#include "lib/model/uncertainty.h"
#include "lib/sim/experiment.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

using testing::ReferenceTwoLink;
using testing::StateGenerator;

struct Dyn {
  Eigen::Matrix2d M;
  Eigen::Vector2d Q;
};

Dyn Evaluate(const TwoLinkManipulator& arm, const Eigen::Vector2d& q, const Eigen::Vector2d& qdot,
             double m1, double m2) {
  ParameterVector p(2);
  p << m1, m2;
  MassMatrix M;
  PositionVector Q;
  arm.Dynamics(0.0, PositionVector(q), PositionVector(qdot), p, &M, &Q);
  EXPECT_EQ(M.rows(), 2);
  EXPECT_EQ(M.cols(), 2);
  EXPECT_EQ(Q.size(), 2);
  return {Eigen::Matrix2d(M), Eigen::Vector2d(Q)};
}

TEST(TwoLinkManipulatorTest, MassMatrixIsSymmetricPositiveDefiniteAndMatchesKineticEnergy) {
  const TwoLinkManipulator arm;
  const ReferenceTwoLink ref;
  StateGenerator gen;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector2d q(gen.Uniform(-std::numbers::pi, std::numbers::pi),
                            gen.Uniform(-std::numbers::pi, std::numbers::pi));
    const double m1 = gen.Uniform(0.2, 3.0), m2 = gen.Uniform(0.2, 3.0);
    const Dyn d = Evaluate(arm, q, Eigen::Vector2d::Zero(), m1, m2);
    EXPECT_EQ(d.M(0, 1), d.M(1, 0)) << "M not symmetric at trial " << trial;
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eig(d.M);
    EXPECT_GT(eig.eigenvalues()[0], 0.0) << "M not positive definite at q = " << q.transpose();
    const Eigen::Matrix2d M_ref = ref.MassMatrix(q, m1, m2);
    EXPECT_LE((d.M - M_ref).cwiseAbs().maxCoeff(), 1e-12 * M_ref.norm())
        << "M differs from Σ m_i J_iᵀ J_i at q = " << q.transpose() << "\n"
        << d.M << "\nvs\n"
        << M_ref;
  }
}

// Q = −∂V/∂q − (Ṁ q̇ − ½ ∂/∂q (q̇ᵀ M q̇)) from Lagrange's equations with the reference M and V;
// the derivatives of the reference model by central finite differences.
TEST(TwoLinkManipulatorTest, GeneralisedForceFollowsFromLagrangeEquations) {
  const TwoLinkManipulator arm;
  const ReferenceTwoLink ref;
  StateGenerator gen;
  constexpr double kStep = 1e-6;
  for (int trial = 0; trial < 200; ++trial) {
    const Eigen::Vector2d q(gen.Uniform(-std::numbers::pi, std::numbers::pi),
                            gen.Uniform(-std::numbers::pi, std::numbers::pi));
    const Eigen::Vector2d qdot(gen.Uniform(-3, 3), gen.Uniform(-3, 3));
    const double m1 = gen.Uniform(0.2, 3.0), m2 = gen.Uniform(0.2, 3.0);
    Eigen::Vector2d dV, dT;             // ∂V/∂q, ∂T/∂q at fixed q̇
    Eigen::Matrix2d M_dot = Eigen::Matrix2d::Zero();  // Ṁ = Σ_j ∂M/∂q_j q̇_j
    for (int j = 0; j < 2; ++j) {
      Eigen::Vector2d qp = q, qm = q;
      qp[j] += kStep;
      qm[j] -= kStep;
      dV[j] = (ref.Potential(qp, m1, m2) - ref.Potential(qm, m1, m2)) / (2 * kStep);
      dT[j] = (ref.Kinetic(qp, qdot, m1, m2) - ref.Kinetic(qm, qdot, m1, m2)) / (2 * kStep);
      M_dot += (ref.MassMatrix(qp, m1, m2) - ref.MassMatrix(qm, m1, m2)) / (2 * kStep) * qdot[j];
    }
    const Eigen::Vector2d Q_ref = -dV - (M_dot * qdot - dT);
    const Dyn d = Evaluate(arm, q, qdot, m1, m2);
    const double scale = ref.g * (m1 + m2) * (ref.l1 + ref.l2) +
                         m2 * ref.l1 * ref.l2 * qdot.squaredNorm();
    EXPECT_LE((d.Q - Q_ref).cwiseAbs().maxCoeff(), 1e-8 * scale)
        << "Q at q = " << q.transpose() << ", qdot = " << qdot.transpose() << ": " << d.Q.transpose()
        << " vs " << Q_ref.transpose();
    // At rest Q is gravity alone: −∂V/∂q.
    const Dyn rest = Evaluate(arm, q, Eigen::Vector2d::Zero(), m1, m2);
    EXPECT_LE((rest.Q + dV).cwiseAbs().maxCoeff(), 1e-8 * scale);
  }
}

TEST(TwoLinkManipulatorTest, NominalParametersAndActuation) {
  const TwoLinkManipulator arm;
  EXPECT_EQ(arm.num_positions(), 2);
  EXPECT_EQ(arm.num_inputs(), 2);
  const ParameterVector p = arm.nominal_parameters();
  ASSERT_EQ(p.size(), 2);
  EXPECT_EQ(p[0], 1.0);
  EXPECT_EQ(p[1], 0.5);
  InputMatrix B;
  arm.Actuation(0.3, PositionVector::Zero(2), &B);
  EXPECT_EQ(Eigen::MatrixXd(B), Eigen::MatrixXd::Identity(2, 2));
  EXPECT_TRUE(arm.actuation_is_constant());
}

TEST(TwoLinkManipulatorTest, RejectsInvalidOptions) {
  TwoLinkManipulator::Options o;
  o.l2 = -1.0;
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, ::testing::HasSubstr("l2"));
  EXPECT_THROW(TwoLinkManipulator{o}, std::invalid_argument);
  o = {};
  o.m1_nominal = std::nan("");
  EXPECT_THROW(TwoLinkManipulator{o}, std::invalid_argument);
}

// With τ = 0 and constant true masses, E = T + V is a first integral. A tight dopri5 keeps it to
// well below 1e-8 of the energy scale g (m1 l1 + m2 (l1 + l2)) over a whole period of a large,
// chaotic swing.
void ExpectEnergyConserved(std::shared_ptr<const UncertaintyModel> uncertainty, double m1,
                           double m2) {
  Scenario s = testing::NominalPaperScenario();
  s.uncertainty = std::move(uncertainty);
  const Experiment e(s, std::make_shared<testing::ZeroTorqueController>(2),
                     testing::DigitalDopri5(1e-12));
  const Trace trace = e.Run(testing::Input(GainVector(0)));
  ASSERT_TRUE(trace.status.ok()) << trace.status.message;
  const ReferenceTwoLink ref;
  const double E0 = ref.Energy(testing::ToVector2(trace.q, 0), testing::ToVector2(trace.qdot, 0),
                               m1, m2);
  const double scale = ref.g * (m1 * ref.l1 + m2 * (ref.l1 + ref.l2));
  double drift = 0.0, peak_speed = 0.0;
  for (int k = 0; k < trace.num_samples; ++k) {
    const double E = ref.Energy(testing::ToVector2(trace.q, k), testing::ToVector2(trace.qdot, k),
                                m1, m2);
    drift = std::max(drift, std::abs(E - E0));
    peak_speed = std::max(peak_speed, trace.qdot.row(k).cwiseAbs().maxCoeff());
  }
  EXPECT_GT(peak_speed, 1.0) << "the free arm should swing";  // the test is not vacuous
  EXPECT_LE(drift, 1e-8 * scale) << "energy drift " << drift << " (scale " << scale << ")";
  ::testing::Test::RecordProperty("max_relative_energy_drift", testing::Sci(drift / scale));
  EXPECT_EQ(trace.tau.cwiseAbs().maxCoeff(), 0.0);
}

TEST(TwoLinkManipulatorTest, FreeArmConservesEnergyNominalMasses) {
  ExpectEnergyConserved(std::make_shared<NoUncertainty>(), 1.0, 0.5);
}

// The true parameters reach the integrated dynamics: the energy with the *offset* masses is the
// conserved one.
TEST(TwoLinkManipulatorTest, FreeArmConservesEnergyOffsetMasses) {
  ExpectEnergyConserved(std::make_shared<ConstantOffsetUncertainty>(std::vector<double>{0.3, -0.2}),
                        1.3, 0.3);
}

}  // namespace
}  // namespace tunebench
