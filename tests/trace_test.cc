// The recorded signals of a trace are consistent with docs/controller.md, docs/simulation.md sample by sample:
//   t_k = k T,  y = β1(t_k, q_k),  ẏ = β2(t_k, q_k, q̇_k)       (noise-free)
//   ṙ_k = (r_k − r_{k−1}) / T with r_{−1} = r_0,  w = kP (r − y) + kD (ṙ − ẏ)
//   μ1 = K (b − A M̄⁻¹ Q̄),  μ2 = K w,  τ = μ1 + μ2  at the recorded state.
#include <cmath>
#include <memory>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/control/udwadia_kalaba.h"
#include "lib/sim/experiment.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

void CheckRecordedSignals(const Scenario& s, double kp, double kd, bool with_reference) {
  const Experiment e(s, std::make_shared<RobustController>(s.system), SimulationOptions{});
  const int N = e.num_samples(), h = e.num_constraints();
  Eigen::MatrixXd reference(N, h);
  for (int k = 0; k < N; ++k) {
    for (int j = 0; j < h; ++j) reference(k, j) = 0.02 * std::sin(0.004 * k + j) * (k % 7 == 0);
  }
  const Trace trace =
      e.Run(testing::Input(testing::Gains(kp, kd), 0, with_reference ? &reference : nullptr));
  ASSERT_TRUE(trace.status.ok()) << trace.status.message;
  ASSERT_EQ(trace.num_recorded, N);
  EXPECT_NEAR(trace.status.time, N * 1e-3, 1e-12);

  const UdwadiaKalaba uk(s.system);
  const double T = trace.sample_time;
  double worst_w = 0, worst_mu = 0, worst_beta = 0;
  for (int k = 0; k < N; ++k) {
    ASSERT_NEAR(trace.t[k], k * T, 1e-12);
    const PositionVector q = trace.q.row(k).transpose(), qdot = trace.qdot.row(k).transpose();
    ConstraintValues cv;
    s.constraint->Evaluate(trace.t[k], q, qdot, &cv);
    const Eigen::VectorXd y = trace.y.row(k).transpose(), ydot = trace.ydot.row(k).transpose();
    worst_beta = std::max({worst_beta, (y - Eigen::VectorXd(cv.f)).cwiseAbs().maxCoeff(),
                           (ydot - Eigen::VectorXd(cv.beta2(qdot))).cwiseAbs().maxCoeff()});

    const Eigen::VectorXd r = trace.r.row(k).transpose();
    const Eigen::VectorXd r_expected =
        with_reference ? Eigen::VectorXd(reference.row(k).transpose()) : Eigen::VectorXd::Zero(h);
    ASSERT_EQ(r, r_expected) << "k = " << k;
    const Eigen::VectorXd r_prev =
        with_reference ? Eigen::VectorXd(reference.row(k > 0 ? k - 1 : 0).transpose())
                       : Eigen::VectorXd::Zero(h);
    const Eigen::VectorXd rdot = (r - r_prev) / T;
    const Eigen::VectorXd w_expected = kp * (r - y) + kd * (rdot - ydot);
    const Eigen::VectorXd w = trace.w.row(k).transpose();
    worst_w = std::max(worst_w, (w - w_expected).cwiseAbs().maxCoeff() / (1 + w_expected.norm()));

    UdwadiaKalabaTerms terms;
    std::string error;
    ASSERT_TRUE(uk.Compute(trace.t[k], q, qdot, cv, &terms, &error)) << error;
    const Eigen::MatrixXd K = terms.K;
    const Eigen::VectorXd mu1 = trace.mu1.row(k).transpose(), mu2 = trace.mu2.row(k).transpose();
    const Eigen::VectorXd tau = trace.tau.row(k).transpose();
    const double scale = 1 + tau.norm() + mu1.norm() + mu2.norm();
    worst_mu = std::max({worst_mu, (mu1 - Eigen::VectorXd(terms.mu1)).norm() / scale,
                         (mu2 - K * w).norm() / scale, (tau - mu1 - mu2).norm() / scale});
  }
  EXPECT_LE(worst_beta, 1e-14) << "y, ẏ are not β1, β2 of the recorded state";
  EXPECT_LE(worst_w, 1e-12) << "w ≠ kP (r − y) + kD (ṙ − ẏ) with the backward-difference ṙ";
  EXPECT_LE(worst_mu, 1e-12) << "μ1, μ2, τ inconsistent with K at the recorded state";
}

TEST(TraceTest, PaperScenarioSignalsAreConsistent) {
  CheckRecordedSignals(PaperScenario(), 40, 0.1, /*with_reference=*/false);
}

TEST(TraceTest, PaperScenarioWithReferenceSignalsAreConsistent) {
  CheckRecordedSignals(PaperScenario(), 40.32, 1.2, /*with_reference=*/true);
}

TEST(TraceTest, SwingingScenarioWithReferenceSignalsAreConsistent) {
  Scenario s = testing::NominalSwingingScenario();
  s.uncertainty = SinusoidalUncertainty::Paper();
  CheckRecordedSignals(s, 25, 2, /*with_reference=*/true);
}

// IFT's experiment 2 feeds r = −y¹ back in: the reference reaches w with the right sign.
TEST(TraceTest, ReferenceShiftsTheFeedbackSignal) {
  const Scenario s = PaperScenario();
  const Experiment e(s, std::make_shared<RobustController>(s.system), SimulationOptions{});
  const Trace first = e.Run(testing::Input(testing::Gains(40, 0.1)));
  ASSERT_TRUE(first.status.ok());
  const Eigen::MatrixXd r = -first.y;
  const Trace second = e.Run(testing::Input(testing::Gains(40, 0.1), 0, &r));
  ASSERT_TRUE(second.status.ok());
  // At k = 0 the states coincide, ṙ_0 = 0, so w differs by exactly kP r_0.
  EXPECT_NEAR(second.w(0, 0) - first.w(0, 0), 40 * r(0, 0), 1e-12);
  EXPECT_EQ(second.r, r);
  EXPECT_FALSE(second.y == first.y);
}

}  // namespace
}  // namespace tunebench
