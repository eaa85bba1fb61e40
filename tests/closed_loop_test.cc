// Tests 4–6: the closed loop against closed forms (docs/controller.md, docs/simulation.md).
//
// 4. On the nominal plant in continuous mode the constraint error obeys
//    β̈1 + kD β̇1 + kP β1 = 0 exactly: compare y = β1 with the closed-form solution.
// 5. Theorem 1: V = kP ‖β1‖² + ‖β2‖² is non-increasing, and dV/dt = −2 kD ‖β2‖².
// 6. The default digital loop (classic RK4, one step per sample) agrees with dopri5 at tight
//    tolerances on the canonical experiment.
#include <algorithm>
#include <cmath>
#include <functional>
#include <memory>
#include <ostream>
#include <numbers>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <Eigen/Dense>
#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/sim/experiment.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

// β(t), β̇(t) of β̈ + kD β̇ + kP β = 0 with β(0) = b0, β̇(0) = v0 (under- or overdamped).
struct Damped {
  double kp, kd;
  void At(double t, double b0, double v0, double* beta, double* beta_dot) const {
    const double zeta = 0.5 * kd;
    const double disc = zeta * zeta - kp;
    if (disc < 0) {
      const double wd = std::sqrt(-disc);
      const double e = std::exp(-zeta * t), c = std::cos(wd * t), s = std::sin(wd * t);
      *beta = e * (b0 * c + (v0 + zeta * b0) / wd * s);
      *beta_dot = e * (v0 * c - (zeta * v0 + kp * b0) / wd * s);
    } else {
      const double root = std::sqrt(disc);
      const double r1 = -zeta + root, r2 = -zeta - root;
      const double c1 = (v0 - r2 * b0) / (r1 - r2), c2 = (r1 * b0 - v0) / (r1 - r2);
      *beta = c1 * std::exp(r1 * t) + c2 * std::exp(r2 * t);
      *beta_dot = c1 * r1 * std::exp(r1 * t) + c2 * r2 * std::exp(r2 * t);
    }
  }
};

struct NominalCase {
  std::string name;
  std::function<Scenario()> scenario;
  // β1(0) and β2(0) from the formulas of docs/simulation.md at q(0) = [0.15, −0.2], q̇(0) = 0.
  std::vector<double> beta1_0, beta2_0;
};
void PrintTo(const NominalCase& c, std::ostream* os) { *os << c.name; }

std::vector<NominalCase> NominalCases() {
  return {
      // θ1 + θ2 = 0: β1(0) = −0.05, β2(0) = 0.
      {"paper_h1", [] { return testing::NominalPaperScenario(); }, {-0.05}, {0.0}},
      // θ1 − 0.5 sin(t/2) = 0 and θ1 + θ2 = 0: β1(0) = [0.15, −0.05], β2(0) = [−a ω, 0].
      {"swinging_h2", [] { return testing::NominalSwingingScenario(); }, {0.15, -0.05},
       {-0.25, 0.0}},
      // Under-actuated (m = 1) with a state-dependent B satisfying Assumption 2.
      {"single_input_h1",
       [] {
         Scenario s = testing::NominalPaperScenario();
         s.system = std::make_shared<testing::SingleInputTwoLink>();
         return s;
       },
       {-0.05},
       {0.0}},
  };
}

struct GainCase {
  std::string name;
  double kp, kd;
};
void PrintTo(const GainCase& c, std::ostream* os) { *os << c.name; }
const GainCase kUnderdamped{"underdamped", 40.0, 1.2};
const GainCase kOverdamped{"overdamped", 4.0, 10.0};

using ClosedLoopParam = std::tuple<NominalCase, GainCase>;

std::string ParamName(const ::testing::TestParamInfo<ClosedLoopParam>& info) {
  return std::get<0>(info.param).name + "_" + std::get<1>(info.param).name;
}

class NominalClosedLoopTest : public ::testing::TestWithParam<ClosedLoopParam> {
 protected:
  Trace RunNominal() const {
    const Scenario s = std::get<0>(GetParam()).scenario();
    const GainCase& g = std::get<1>(GetParam());
    const Experiment e(s, std::make_shared<RobustController>(s.system),
                       testing::ContinuousDopri5(1e-12));
    Trace trace = e.Run(testing::Input(testing::Gains(g.kp, g.kd)));
    EXPECT_TRUE(trace.status.ok()) << trace.status.message;
    EXPECT_EQ(trace.num_samples, NumSamples(s.period, 1e-3));
    return trace;
  }
};

// Test 4.
TEST_P(NominalClosedLoopTest, ConstraintErrorMatchesClosedForm) {
  const NominalCase& c = std::get<0>(GetParam());
  const GainCase& g = std::get<1>(GetParam());
  const Trace trace = RunNominal();
  ASSERT_TRUE(trace.status.ok());
  const int h = static_cast<int>(c.beta1_0.size());
  ASSERT_EQ(trace.y.cols(), h);
  const Damped law{g.kp, g.kd};
  double worst_y = 0.0, worst_ydot = 0.0;
  for (int k = 0; k < trace.num_samples; ++k) {
    EXPECT_NEAR(trace.t[k], k * 1e-3, 1e-12);
    for (int j = 0; j < h; ++j) {
      double beta, beta_dot;
      law.At(trace.t[k], c.beta1_0[j], c.beta2_0[j], &beta, &beta_dot);
      worst_y = std::max(worst_y, std::abs(trace.y(k, j) - beta));
      worst_ydot = std::max(worst_ydot, std::abs(trace.ydot(k, j) - beta_dot));
    }
  }
  EXPECT_LE(worst_y, 1e-6) << "max |β1 − closed form| over the period";
  EXPECT_LE(worst_ydot, 1e-6) << "max |β2 − closed form| over the period";
  RecordProperty("max_abs_error_y", testing::Sci(worst_y));
  RecordProperty("max_abs_error_ydot", testing::Sci(worst_ydot));
}

// Test 5.
TEST_P(NominalClosedLoopTest, LyapunovFunctionDecreasesAtRateTwoKdBeta2Squared) {
  const GainCase& g = std::get<1>(GetParam());
  const Trace trace = RunNominal();
  ASSERT_TRUE(trace.status.ok());
  const double T = trace.sample_time;
  std::vector<double> V(trace.num_samples);
  for (int k = 0; k < trace.num_samples; ++k) {
    V[k] = g.kp * trace.y.row(k).squaredNorm() + trace.ydot.row(k).squaredNorm();
  }
  const double slack = 1e-9 * V[0];
  int increases = 0;
  for (int k = 0; k + 1 < trace.num_samples; ++k) {
    if (V[k + 1] > V[k] + slack) {
      if (++increases <= 5) {
        ADD_FAILURE() << "V increased from " << V[k] << " to " << V[k + 1] << " at t = "
                      << trace.t[k + 1];
      }
    }
  }
  EXPECT_EQ(increases, 0);
  EXPECT_LT(V.back(), 1e-2 * V[0]) << "V should decay over the period";
  double worst_increase = 0.0;
  for (int k = 0; k + 1 < trace.num_samples; ++k) {
    worst_increase = std::max(worst_increase, (V[k + 1] - V[k]) / V[0]);
  }
  RecordProperty("max_relative_increase_of_V", testing::Sci(worst_increase));

  // dV/dt = 2 kP β1·β2 + 2 β2·β̇2 = −2 kD ‖β2‖² on the nominal loop. Central differences have a
  // truncation error T²/6 |V'''|, and V''' ≤ (2 (√kP + kD))³ V for these modes.
  const double rate = 2.0 * (std::sqrt(g.kp) + g.kd);
  double worst_rate = 0.0;
  for (int k : {20, 100, 400, 1000, 2500}) {
    const double fd = (V[k + 1] - V[k - 1]) / (2 * T);
    const double exact = -2.0 * g.kd * trace.ydot.row(k).squaredNorm();
    const double tol = T * T / 6.0 * rate * rate * rate * V[k] * 2.0 + 1e-9 * V[0] / T;
    EXPECT_NEAR(fd, exact, tol) << "dV/dt at t = " << trace.t[k] << " (V = " << V[k] << ")";
    worst_rate = std::max(worst_rate, std::abs(fd - exact) / tol);
  }
  RecordProperty("max_dVdt_error_over_tolerance", testing::Sci(worst_rate));
}

INSTANTIATE_TEST_SUITE_P(NominalPlant, NominalClosedLoopTest,
                         ::testing::Combine(::testing::ValuesIn(NominalCases()),
                                            ::testing::Values(kUnderdamped, kOverdamped)),
                         ParamName);

// Test 6: default RK4 (one step per sample) against dopri5 at 1e-12, digital ZOH, the paper's
// scenario with its mass sinusoids.
class Rk4AccuracyTest : public ::testing::TestWithParam<std::pair<double, double>> {};

TEST_P(Rk4AccuracyTest, DefaultRk4AgreesWithDopri5) {
  const auto [kp, kd] = GetParam();
  const Scenario s = PaperScenario();
  const auto controller = std::make_shared<RobustController>(s.system);
  const Experiment rk4(s, controller, SimulationOptions{});
  const Experiment dopri5(s, controller, testing::DigitalDopri5(1e-12));
  ASSERT_EQ(rk4.options().integrator, IntegratorKind::kRk4);
  ASSERT_EQ(rk4.options().mode, ControlMode::kDigital);
  const Trace a = rk4.Run(testing::Input(testing::Gains(kp, kd)));
  const Trace b = dopri5.Run(testing::Input(testing::Gains(kp, kd)));
  ASSERT_TRUE(a.status.ok()) << a.status.message;
  ASSERT_TRUE(b.status.ok()) << b.status.message;
  ASSERT_EQ(a.num_samples, 12566);
  ASSERT_EQ(b.num_samples, 12566);
  const double dy = testing::MaxAbsDiff(a.y, b.y);
  const double dq = testing::MaxAbsDiff(a.q, b.q);
  EXPECT_LE(dy, 1e-8) << "max |y_rk4 − y_dopri5|";
  RecordProperty("max_abs_diff_y", testing::Sci(dy));
  RecordProperty("max_abs_diff_q", testing::Sci(dq));
}

INSTANTIATE_TEST_SUITE_P(Canonical, Rk4AccuracyTest,
                         ::testing::Values(std::make_pair(40.0, 0.1), std::make_pair(40.32, 1.2)),
                         [](const auto& info) { return info.index == 0 ? std::string("rho0")
                                                                       : std::string("rho8"); });


// The digital loop's contract, step by step: x_{k+1} is one classic RK4 step of the *true*
// dynamics (the paper's masses m1 = 1 + 0.1 sin(t/2), m2 = 0.5 + 0.05 cos(t/2), evaluated at the
// stage times t_k, t_k + T/2, t_k + T) under the held torque τ_k. The step is written here.
TEST(DigitalLoopTest, EachSampleIsOneClassicRk4StepOfTheTrueDynamicsUnderHeldTorque) {
  const Scenario s = PaperScenario();
  const Experiment e(s, std::make_shared<RobustController>(s.system), SimulationOptions{});
  const Trace trace = e.Run(testing::Input(testing::Gains(40, 0.1)));
  ASSERT_TRUE(trace.status.ok()) << trace.status.message;
  const double T = trace.sample_time;
  using State = Eigen::Vector4d;
  auto rhs = [&](double t, const State& x, const Eigen::Vector2d& tau) {
    ParameterVector p(2);
    p << 1.0 + 0.1 * std::sin(t / 2), 0.5 + 0.05 * std::cos(t / 2);
    MassMatrix M;
    PositionVector Q;
    s.system->Dynamics(t, PositionVector(x.head<2>()), PositionVector(x.tail<2>()), p, &M, &Q);
    State dx;
    dx << x.tail<2>(), Eigen::Matrix2d(M).inverse() * (Eigen::Vector2d(Q) + tau);
    return dx;
  };
  double worst = 0.0;
  for (int k : {0, 1, 2, 100, 1001, 5000, 9999, trace.num_samples - 2}) {
    const double t = trace.t[k];
    State x;
    x << trace.q(k, 0), trace.q(k, 1), trace.qdot(k, 0), trace.qdot(k, 1);
    const Eigen::Vector2d tau(trace.tau(k, 0), trace.tau(k, 1));
    const State k1 = rhs(t, x, tau);
    const State k2 = rhs(t + T / 2, x + T / 2 * k1, tau);
    const State k3 = rhs(t + T / 2, x + T / 2 * k2, tau);
    const State k4 = rhs(t + T, x + T * k3, tau);
    const State next = x + T / 6 * (k1 + 2 * k2 + 2 * k3 + k4);
    State recorded;
    recorded << trace.q(k + 1, 0), trace.q(k + 1, 1), trace.qdot(k + 1, 0), trace.qdot(k + 1, 1);
    const double err = (next - recorded).cwiseAbs().maxCoeff();
    EXPECT_LE(err, 1e-13 * (1 + x.cwiseAbs().maxCoeff())) << "sample " << k;
    worst = std::max(worst, err);
  }
  RecordProperty("max_abs_step_error", testing::Sci(worst));
}

}  // namespace
}  // namespace tunebench
