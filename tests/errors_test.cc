// Tests 8–9: model errors and divergence (docs/controller.md, docs/simulation.md).
//
// 8. A rank-deficient A, or a B violating Assumption 2, is an error: Scenario::IsValid is false
//    and the Experiment constructor throws, naming the cause; a rank loss that only happens
//    mid-run ends the trace with kModelError, naming time and state.
// 9. A diverging run stops with kDiverged and costs +∞, without an exception.
#include <cmath>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/model/two_link_manipulator.h"
#include "lib/sim/cost.h"
#include "lib/sim/experiment.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

using ::testing::HasSubstr;
using testing::Gains;
using testing::Input;

// h = 2 with rows [1 1] and [1 1+ε]: ε = 0 is exactly rank deficient; for small ε ≠ 0,
// σ_min/σ_max of A M̄^{-1/2} is of order ε, below the default rank_tolerance 1e-8 for ε ≤ 1e-10.
class NearlyDuplicateRowsConstraint final : public Constraint {
 public:
  explicit NearlyDuplicateRowsConstraint(double epsilon) : epsilon_(epsilon) {}
  std::string name() const override { return "duplicate_rows"; }
  int num_constraints() const override { return 2; }
  int num_positions() const override { return 2; }
  void Evaluate(double /*t*/, const PositionVector& q, const PositionVector& /*qdot*/,
                ConstraintValues* out) const override {
    out->f.resize(2);
    out->f << q[0] + q[1], q[0] + (1 + epsilon_) * q[1];
    out->A.resize(2, 2);
    out->A << 1.0, 1.0, 1.0, 1.0 + epsilon_;
    out->c = ConstraintVector::Zero(2);
    out->b = ConstraintVector::Zero(2);
  }

 private:
  double epsilon_;
};

// The manipulator with one input, B = [[1], [0]] (τ on joint 1 only). For A = [1 1],
// A M̄⁻¹ (I − B B⁺) = [0, (M̄⁻¹)₁₂ + (M̄⁻¹)₂₂] ≠ 0: Assumption 2 fails.
class JointOneOnlyTwoLink final : public MechanicalSystem {
 public:
  explicit JointOneOnlyTwoLink(bool constant) : constant_(constant) {}
  std::string name() const override { return "joint1_only"; }
  int num_positions() const override { return 2; }
  int num_inputs() const override { return 1; }
  int num_parameters() const override { return 2; }
  ParameterVector nominal_parameters() const override { return arm_.nominal_parameters(); }
  std::vector<std::string> parameter_names() const override { return arm_.parameter_names(); }
  std::vector<std::string> position_names() const override { return arm_.position_names(); }
  void Dynamics(double t, const PositionVector& q, const PositionVector& qdot,
                const ParameterVector& p, MassMatrix* M, PositionVector* Q) const override {
    arm_.Dynamics(t, q, qdot, p, M, Q);
  }
  void Actuation(double /*t*/, const PositionVector& /*q*/, InputMatrix* B) const override {
    B->resize(2, 1);
    (*B) << 1.0, 0.0;
  }
  bool actuation_is_constant() const override { return constant_; }

 private:
  TwoLinkManipulator arm_;
  bool constant_;
};

void ExpectInvalidScenario(const Scenario& s, const std::string& needle) {
  std::string error;
  EXPECT_FALSE(s.IsValid(&error)) << "scenario accepted; expected an error mentioning " << needle;
  EXPECT_THAT(error, HasSubstr(needle));
  try {
    const Experiment e(s, std::make_shared<RobustController>(s.system), SimulationOptions{});
    ADD_FAILURE() << "Experiment constructor did not throw (expected: " << needle << ")";
  } catch (const std::invalid_argument& ex) {
    EXPECT_THAT(std::string(ex.what()), HasSubstr(needle));
  }
}

TEST(ModelErrorTest, IdenticalConstraintRowsAreRankDeficient) {
  ExpectInvalidScenario(
      testing::WithConstraint(testing::NominalPaperScenario(),
                              std::make_shared<NearlyDuplicateRowsConstraint>(0.0)),
      "rank");
}

// σ_min/σ_max(A M̄^{-1/2}) ≈ 1e-12 < rank_tolerance = 1e-8: the documented criterion calls
// this rank deficient.
TEST(ModelErrorTest, NearlyIdenticalConstraintRowsBelowRankToleranceAreRankDeficient) {
  ExpectInvalidScenario(
      testing::WithConstraint(testing::NominalPaperScenario(),
                              std::make_shared<NearlyDuplicateRowsConstraint>(1e-12)),
      "rank");
}

// Rows that differ by 1e-3 are well within rank: accepted.
TEST(ModelErrorTest, DistinctConstraintRowsAreAccepted) {
  const Scenario s = testing::WithConstraint(testing::NominalPaperScenario(),
                                             std::make_shared<NearlyDuplicateRowsConstraint>(1e-3));
  std::string error;
  EXPECT_TRUE(s.IsValid(&error)) << error;
}

TEST(ModelErrorTest, AssumptionTwoViolationIsReportedForConstantB) {
  Scenario s = testing::NominalPaperScenario();
  s.system = std::make_shared<JointOneOnlyTwoLink>(/*constant=*/true);
  ExpectInvalidScenario(s, "Assumption 2");
}

TEST(ModelErrorTest, AssumptionTwoViolationIsReportedForStateDependentB) {
  Scenario s = testing::NominalPaperScenario();
  s.system = std::make_shared<JointOneOnlyTwoLink>(/*constant=*/false);
  ExpectInvalidScenario(s, "Assumption 2");
}

// h = 1: A = [1 1] while θ1 > 0 and A = 0 once the arm has swung below the horizontal. The
// degeneracy depends on q, so it is met mid-run, at a time nobody chose.
class LostWhenBelowHorizontalConstraint final : public Constraint {
 public:
  std::string name() const override { return "lost_below_horizontal"; }
  int num_constraints() const override { return 1; }
  int num_positions() const override { return 2; }
  void Evaluate(double /*t*/, const PositionVector& q, const PositionVector& /*qdot*/,
                ConstraintValues* out) const override {
    const double on = q[0] > 0 ? 1.0 : 0.0;
    out->f.resize(1);
    out->f << on * (q[0] + q[1]);
    out->A.resize(1, 2);
    out->A << on, on;
    out->c = ConstraintVector::Zero(1);
    out->b = ConstraintVector::Zero(1);
  }
};

// h = 2: the swinging-link rows until t0, then the second row vanishes.
class SecondRowVanishesConstraint final : public Constraint {
 public:
  explicit SecondRowVanishesConstraint(double t0) : t0_(t0) {}
  std::string name() const override { return "second_row_vanishes"; }
  int num_constraints() const override { return 2; }
  int num_positions() const override { return 2; }
  void Evaluate(double t, const PositionVector& q, const PositionVector& /*qdot*/,
                ConstraintValues* out) const override {
    const double on = t < t0_ ? 1.0 : 0.0;
    out->f.resize(2);
    out->f << q[0], on * (q[0] + q[1]);
    out->A.resize(2, 2);
    out->A << 1.0, 0.0, on, on;
    out->c = ConstraintVector::Zero(2);
    out->b = ConstraintVector::Zero(2);
  }

 private:
  double t0_;
};

void ExpectModelErrorMidRun(const Trace& trace) {
  const ExperimentStatus& st = trace.status;
  SCOPED_TRACE("status.message: " + st.message);
  ASSERT_EQ(st.outcome, ExperimentOutcome::kModelError) << st.message;
  EXPECT_GT(st.time, 0.0);
  EXPECT_LT(st.time, 4 * std::numbers::pi);
  EXPECT_THAT(st.message, HasSubstr("rank"));
  EXPECT_THAT(st.message, HasSubstr(fmt::format("t = {}", st.time)));
  EXPECT_THAT(st.message, HasSubstr("q = ["));
  EXPECT_THAT(st.message, HasSubstr("qdot = ["));
  // The run stopped at the failing sample: rows up to it are data, the rest NaN.
  const int k = trace.num_recorded;
  EXPECT_GT(k, 0);
  EXPECT_LT(k, trace.num_samples);
  // The reported time is a sample time, and the reported state is the state at that time: either
  // the sample that failed (not recorded) or, when the failure is attributed to the last recorded
  // sample, exactly that recorded state.
  const double last_recorded_t = trace.t[k - 1];
  if (std::abs(st.time - last_recorded_t) < 1e-12) {
    ASSERT_EQ(st.q.size(), 2);
    EXPECT_NEAR((Eigen::Vector2d(st.q) - testing::ToVector2(trace.q, k - 1)).norm(), 0.0, 1e-12)
        << "status.time is t_" << k - 1 << " but status.q is not the state recorded there";
    EXPECT_NEAR((Eigen::Vector2d(st.qdot) - testing::ToVector2(trace.qdot, k - 1)).norm(), 0.0,
                1e-12)
        << "status.time is t_" << k - 1 << " but status.qdot is not the state recorded there";
  } else {
    EXPECT_NEAR(st.time, k * trace.sample_time, 1e-12);
  }
  EXPECT_TRUE(trace.y.topRows(k).allFinite());
  EXPECT_TRUE(std::isnan(trace.y(k, 0)));
  EXPECT_TRUE(std::isnan(trace.t[trace.num_samples - 1]));
  ASSERT_EQ(st.q.size(), 2);
  ASSERT_EQ(st.qdot.size(), 2);
  EXPECT_TRUE(st.q.allFinite());
  // And the cost of such a run is +∞.
  EXPECT_EQ(ComputeCost(trace, 0.1), std::numeric_limits<double>::infinity());
}

TEST(ModelErrorTest, StateDependentRankLossMidRunIsAModelError) {
  const Scenario s = testing::WithConstraint(testing::NominalPaperScenario(),
                                             std::make_shared<LostWhenBelowHorizontalConstraint>());
  std::string error;
  ASSERT_TRUE(s.IsValid(&error)) << error;  // fine at the initial state
  const Experiment e(s, std::make_shared<RobustController>(s.system), SimulationOptions{});
  Trace trace;
  ASSERT_NO_THROW(e.Run(Input(Gains(40, 0.1)), &trace));
  ExpectModelErrorMidRun(trace);
  // The state reported is the one where A vanished (θ1 ≤ 0); the last recorded sample had θ1 > 0.
  EXPECT_LE(trace.status.q[0], 0.0);
  EXPECT_GT(trace.q(trace.num_recorded - 1, 0), 0.0);
}

Scenario SecondRowVanishesScenario() {
  // First sample at or after t0 = 0.2505 s: t = 0.251 s.
  return testing::WithConstraint(testing::NominalPaperScenario(),
                                 std::make_shared<SecondRowVanishesConstraint>(0.2505));
}

TEST(ModelErrorTest, TimeDependentRankLossMidRunIsAModelErrorDigital) {
  const Scenario s = SecondRowVanishesScenario();
  const Experiment e(s, std::make_shared<RobustController>(s.system), SimulationOptions{});
  Trace trace;
  ASSERT_NO_THROW(e.Run(Input(Gains(40, 1.0)), &trace));
  ExpectModelErrorMidRun(trace);
  EXPECT_NEAR(trace.status.time, 0.251, 1e-12);
  EXPECT_EQ(trace.num_recorded, 251);
}

// Continuous mode: the law fails inside the integration step from t = 0.250 to 0.251. The
// report must still name a time and the state at that time.
TEST(ModelErrorTest, TimeDependentRankLossMidRunIsAModelErrorContinuous) {
  const Scenario s = SecondRowVanishesScenario();
  const Experiment e(s, std::make_shared<RobustController>(s.system),
                     testing::ContinuousDopri5(1e-9));
  Trace trace;
  ASSERT_NO_THROW(e.Run(Input(Gains(40, 1.0)), &trace));
  ExpectModelErrorMidRun(trace);
  EXPECT_GE(trace.status.time, 0.250 - 1e-12);
  EXPECT_LE(trace.status.time, 0.251 + 1e-12);
  EXPECT_EQ(trace.num_recorded, 251);
  RecordProperty("status_message", trace.status.message);
}

// Test 9.
TEST(DivergenceTest, HugeGainWithCoarseSamplingDivergesAndCostsInfinity) {
  const Scenario s = PaperScenario();
  SimulationOptions options;
  options.sample_time = 1e-2;
  const Experiment e(s, std::make_shared<RobustController>(s.system), options);
  Trace trace;
  ASSERT_NO_THROW(e.Run(Input(Gains(1e9, 0.1)), &trace));
  const ExperimentStatus& st = trace.status;
  EXPECT_EQ(st.outcome, ExperimentOutcome::kDiverged) << st.message;
  EXPECT_FALSE(st.ok());
  EXPECT_GT(st.time, 0.0);
  EXPECT_LT(st.time, s.period);
  EXPECT_THAT(st.message, HasSubstr("diverged at t ="));
  EXPECT_LT(trace.num_recorded, trace.num_samples);

  const double J = ComputeCost(trace, 0.1);
  EXPECT_FALSE(std::isnan(J));
  EXPECT_EQ(J, std::numeric_limits<double>::infinity());
  const CostParts parts = ComputeCostParts(trace);
  EXPECT_EQ(parts.tracking, std::numeric_limits<double>::infinity());
  EXPECT_EQ(parts.effort, std::numeric_limits<double>::infinity());
  EXPECT_EQ(ComputeCost(trace, 0.0), std::numeric_limits<double>::infinity());
}


// The velocity bound is a divergence criterion of its own (docs/simulation.md: |q̇| > bound stops the run),
// not only non-finite states: with a bound of 0.5 rad/s the canonical swing trips it.
TEST(DivergenceTest, VelocityAboveBoundEndsTheRun) {
  const Scenario s = PaperScenario();
  SimulationOptions options;
  options.velocity_bound = 0.5;
  const Experiment e(s, std::make_shared<RobustController>(s.system), options);
  Trace trace;
  ASSERT_NO_THROW(e.Run(Input(Gains(40, 0.1)), &trace));
  const ExperimentStatus& st = trace.status;
  ASSERT_EQ(st.outcome, ExperimentOutcome::kDiverged) << st.message;
  EXPECT_THAT(st.message, HasSubstr("diverged at t ="));
  EXPECT_THAT(st.message, HasSubstr("velocity_bound"));
  const int k = trace.num_recorded;
  ASSERT_GT(k, 0);
  ASSERT_LT(k, trace.num_samples);
  // Every recorded sample is within the bound; the reported state, at t_k, is not.
  EXPECT_LE(trace.qdot.topRows(k).cwiseAbs().maxCoeff(), 0.5);
  EXPECT_GT(Eigen::VectorXd(st.qdot).cwiseAbs().maxCoeff(), 0.5);
  EXPECT_NEAR(st.time, k * trace.sample_time, 1e-12);
  EXPECT_EQ(ComputeCost(trace, 0.1), std::numeric_limits<double>::infinity());
}

}  // namespace
}  // namespace tunebench
