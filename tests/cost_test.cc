// Test 10: the tuning criterion (docs/cost.md) against a direct loop over the trace.
//
//   J(ρ) = 1/(2N) Σ_k ( ‖ỹ_k‖² + λ ‖w_k‖² ),  ỹ = y (y_d = 0);   e = [ỹ_k/√N …, √λ w_k/√N …]
#include <cmath>
#include <limits>
#include <memory>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/sim/cost.h"
#include "lib/sim/experiment.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

using testing::Gains;
using testing::Input;

constexpr double kInf = std::numeric_limits<double>::infinity();

Trace PaperTrace() {
  const Scenario s = PaperScenario();
  const Experiment e(s, std::make_shared<RobustController>(s.system), SimulationOptions{});
  return e.Run(Input(Gains(40, 0.1)));
}

// h = 2, with a non-zero reference so that w has structure in both columns.
Trace SwingingTrace() {
  const Scenario s = testing::NominalSwingingScenario();
  SimulationOptions o;
  o.sample_time = 2e-3;
  const Experiment e(s, std::make_shared<RobustController>(s.system), o);
  Eigen::MatrixXd reference(e.num_samples(), 2);
  for (int k = 0; k < e.num_samples(); ++k) {
    reference(k, 0) = 0.01 * std::sin(0.003 * k);
    reference(k, 1) = -0.02 * std::cos(0.001 * k);
  }
  return e.Run(Input(Gains(25, 2), 0, &reference));
}

struct Direct {
  double tracking = 0.0, effort = 0.0;
};
Direct DirectLoop(const Trace& trace) {
  Direct d;
  const int N = trace.num_samples;
  for (int k = 0; k < N; ++k) {
    for (int j = 0; j < trace.y.cols(); ++j) {
      const double y_tilde = trace.y(k, j) - 0.0;  // y_d = 0
      d.tracking += y_tilde * y_tilde;
      d.effort += trace.w(k, j) * trace.w(k, j);
    }
  }
  d.tracking /= 2.0 * N;
  d.effort /= 2.0 * N;
  return d;
}

void CheckCost(const Trace& trace) {
  ASSERT_TRUE(trace.status.ok()) << trace.status.message;
  const int N = trace.num_samples;
  const int h = static_cast<int>(trace.y.cols());
  const Direct d = DirectLoop(trace);
  ASSERT_GT(d.tracking, 0.0);
  ASSERT_GT(d.effort, 0.0);
  const CostParts parts = ComputeCostParts(trace);
  EXPECT_NEAR(parts.tracking, d.tracking, 1e-12 * d.tracking);
  EXPECT_NEAR(parts.effort, d.effort, 1e-12 * d.effort);

  for (double lambda : {0.0, 0.01, 3.7}) {
    const double J = ComputeCost(trace, lambda);
    const double J_direct = d.tracking + lambda * d.effort;
    EXPECT_NEAR(J, J_direct, 1e-12 * J_direct) << "λ = " << lambda;
    EXPECT_NEAR(parts.Total(lambda), J_direct, 1e-12 * J_direct);

    Eigen::VectorXd e;
    ComputeResiduals(trace, lambda, &e);
    ASSERT_EQ(e.size(), 2 * N * h);
    EXPECT_NEAR(0.5 * e.squaredNorm(), J, 1e-12 * J) << "½‖e‖² ≠ J at λ = " << lambda;
    // Layout: sample-major within each half.
    const double s = 1.0 / std::sqrt(static_cast<double>(N));
    for (int k : {0, 1, N / 2, N - 1}) {
      for (int j = 0; j < h; ++j) {
        EXPECT_NEAR(e[k * h + j], trace.y(k, j) * s, 1e-15);
        EXPECT_NEAR(e[N * h + k * h + j], std::sqrt(lambda) * trace.w(k, j) * s, 1e-13);
      }
    }
  }
  // Affine in λ: J(λ) = J(0) + λ (J(1) − J(0)), and the midpoint rule holds.
  const double J0 = ComputeCost(trace, 0.0), J1 = ComputeCost(trace, 1.0);
  for (double lambda : {0.25, 2.0, 10.0}) {
    EXPECT_NEAR(ComputeCost(trace, lambda), J0 + lambda * (J1 - J0), 1e-12 * (J0 + lambda * J1));
  }
  EXPECT_NEAR(ComputeCost(trace, 0.5 * (0.1 + 7.0)),
              0.5 * (ComputeCost(trace, 0.1) + ComputeCost(trace, 7.0)), 1e-12 * J1 * 7.0);
}

TEST(CostTest, PaperTraceMatchesDirectLoop) { CheckCost(PaperTrace()); }

TEST(CostTest, TwoConstraintTraceWithReferenceMatchesDirectLoop) { CheckCost(SwingingTrace()); }

TEST(CostTest, FailedTraceCostsInfinity) {
  for (ExperimentOutcome outcome : {ExperimentOutcome::kDiverged, ExperimentOutcome::kModelError}) {
    Trace trace = PaperTrace();
    ASSERT_TRUE(trace.status.ok());
    trace.status.outcome = outcome;  // the recorded rows are all finite; only the status says no
    EXPECT_EQ(ComputeCost(trace, 0.1), kInf);
    EXPECT_EQ(ComputeCost(trace, 0.0), kInf);
    const CostParts parts = ComputeCostParts(trace);
    EXPECT_EQ(parts.tracking, kInf);
    EXPECT_EQ(parts.effort, kInf);
    Eigen::VectorXd e;
    ComputeResiduals(trace, 0.1, &e);
    ASSERT_EQ(e.size(), 2 * trace.num_samples);
    EXPECT_TRUE((e.array() == kInf).all());
  }
}

}  // namespace
}  // namespace tunebench
