// The configuration: defaults equal the paper's scenario, the written file reads back to the
// same configuration, and bad input names the key, the value and the expectation.
#include <algorithm>
#include <cmath>
#include <numbers>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "lib/sim/scenario.h"
#include "tests/golden/golden.h"
#include "tuners/ift/ift_tuner.h"
#include "lib/model/uncertainty.h"
#include "lib/control/robust_controller.h"

namespace tunebench {
namespace {

using ::testing::HasSubstr;

std::string ErrorOf(const std::string& toml) {
  try {
    ParseConfig(toml, "test.toml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

// The defaults are the paper's set-up (SPEC §1, §2, §4): not only the initial state and the
// period, but the arm and its nominal masses, the constraint θ1 + θ2 = 0 and the paper's mass
// uncertainty m1 = 1 + 0.1 sin(t/2), m2 = 0.5 + 0.05 cos(t/2). A default that silently dropped
// the uncertainty (or changed a mass or the task) fails here, whatever PaperScenario() says.
TEST(ConfigTest, DefaultsBuildThePaperScenario) {
  const Config config;
  const Scenario built = BuildScenario(config);
  const Scenario paper = PaperScenario();
  EXPECT_EQ(built.q0, paper.q0);
  EXPECT_EQ(built.qdot0, paper.qdot0);
  EXPECT_EQ(built.period, paper.period);
  EXPECT_EQ(built.q0, (PositionVector(2) << 0.15, -0.2).finished());
  EXPECT_EQ(built.qdot0, PositionVector::Zero(2));
  EXPECT_NEAR(built.period, 4 * std::numbers::pi, 1e-15);
  const SimulationOptions options = BuildSimulationOptions(config);
  EXPECT_EQ(options.sample_time, 1e-3);
  EXPECT_EQ(options.integrator, IntegratorKind::kRk4);
  EXPECT_EQ(options.mode, ControlMode::kDigital);
  EXPECT_FALSE(options.noise.enabled());

  // The arm: two links, nominal tip masses m̄ = [1, 0.5] (paper Table 1).
  ASSERT_NE(built.system, nullptr);
  EXPECT_EQ(built.system->name(), "two_link");
  EXPECT_EQ(built.system->num_positions(), 2);
  EXPECT_EQ(built.system->nominal_parameters(), (ParameterVector(2) << 1.0, 0.5).finished());

  // The task: h = 1, f = θ1 + θ2, A = [1 1], c = 0, b = 0, not itself periodic (misprint 8).
  ASSERT_NE(built.constraint, nullptr);
  EXPECT_EQ(built.constraint->name(), "link2_horizontal");
  EXPECT_EQ(built.constraint->num_constraints(), 1);
  EXPECT_EQ(built.constraint->period(), 0.0);
  ConstraintValues cv;
  const PositionVector q = (PositionVector(2) << 0.3, -0.1).finished();
  const PositionVector qdot = (PositionVector(2) << 0.7, 0.2).finished();
  built.constraint->Evaluate(1.7, q, qdot, &cv);
  EXPECT_DOUBLE_EQ(cv.f[0], 0.2);
  EXPECT_EQ(cv.A.rows(), 1);
  EXPECT_EQ(cv.A(0, 0), 1.0);
  EXPECT_EQ(cv.A(0, 1), 1.0);
  EXPECT_EQ(cv.c[0], 0.0);
  EXPECT_EQ(cv.b[0], 0.0);

  // The uncertainty: the paper's sinusoids over a whole period, not the nominal masses.
  ASSERT_NE(built.uncertainty, nullptr);
  EXPECT_EQ(config.scenario.uncertainty.kind, "paper");
  EXPECT_EQ(built.uncertainty->name(), "sinusoid");
  EXPECT_EQ(built.uncertainty->num_parameters(), 2);
  double largest_offset = 0;
  for (int i = 0; i <= 40; ++i) {
    const double t = i * built.period / 40;
    ParameterVector p;
    built.uncertainty->TrueParameters(t, built.system->nominal_parameters(), &p);
    ASSERT_EQ(p.size(), 2);
    EXPECT_NEAR(p[0], 1.0 + 0.1 * std::sin(t / 2), 1e-15) << "m1 at t = " << t;
    EXPECT_NEAR(p[1], 0.5 + 0.05 * std::cos(t / 2), 1e-15) << "m2 at t = " << t;
    largest_offset = std::max(largest_offset, std::abs(p[0] - 1.0));
  }
  EXPECT_NEAR(largest_offset, 0.1, 1e-12);  // the uncertainty is really there
}

TEST(ConfigTest, WrittenConfigReadsBackIdentically) {
  Config config;
  config.controller.options.Table<RobustController::Options>("robust").kp = 12.345678901234567;
  config.cost.lambda = LambdaSetting{false, 0.1};
  config.scenario.uncertainty.kind = "random";
  config.scenario.uncertainty.options.Table<RandomOffsetOptions>("random").bounds = {0.1, 0.05};
  config.scenario.uncertainty.options.Table<RandomOffsetOptions>("random").seed = 42;
  config.tuner.options.Table<IftTuner::Options>("ift").gauss_newton = false;
  const std::string text = ToToml(config);
  const Config back = ParseConfig(text, "roundtrip.toml");
  EXPECT_EQ(ToToml(back), text);
  EXPECT_EQ(back.controller.options.Table<RobustController::Options>("robust").kp, config.controller.options.Table<RobustController::Options>("robust").kp);
  EXPECT_FALSE(back.cost.lambda.calibrated);
  EXPECT_EQ(back.scenario.uncertainty.options.Table<RandomOffsetOptions>("random").seed, 42u);
}

// λ's value (tests/golden/values.json, 1e-9 relative) and the parts it was calibrated from, not
// only the circular J(ρ0) = 2.52 that any λ computed by the same formula would satisfy.
TEST(ConfigTest, CalibratedLambdaReproducesTheTarget) {
  const LambdaChoice choice = ResolveLambda(Config{});
  ASSERT_TRUE(choice.calibrated);
  EXPECT_NEAR(choice.tracking + choice.value * choice.effort, 2.52, 1e-12);
  const nlohmann::json& g = golden::Values().at("canonical");
  golden::ExpectRel(choice.value, g.at("lambda").at("value"), golden::RelTol(), "calibrated λ");
  const nlohmann::json& rho0 = g.at("points").at(0);  // the calibration gains [40, 0.1]
  ASSERT_EQ(rho0.at("gains").get<std::vector<double>>(), Config{}.cost.calibration_gains);
  golden::ExpectRel(choice.tracking, rho0.at("Sy"), golden::RelTol(), "Sy at the calibration gains");
  golden::ExpectRel(choice.effort, rho0.at("Sw"), golden::RelTol(), "Sw at the calibration gains");
}

TEST(ConfigTest, BadInputNamesKeyValueAndExpectation) {
  EXPECT_THAT(ErrorOf("[simulation]\nsampel_time = 0.001\n"),
              HasSubstr("unknown config key 'simulation.sampel_time'"));
  EXPECT_THAT(ErrorOf("[simulation]\nsample_time = \"fast\"\n"),
              HasSubstr("'simulation.sample_time' = \"fast\" is a string: expected a number"));
  EXPECT_THAT(ErrorOf("[simulation]\nsample_time = 0.0\n"),
              HasSubstr("'simulation.sample_time' = 0 is invalid: expected a finite number > 0"));
  EXPECT_THAT(ErrorOf("[scenario]\nperiod = -1.0\n"), HasSubstr("'scenario.period' = -1"));
  EXPECT_THAT(ErrorOf("[controller.robust]\nkp = -3\n"),
              HasSubstr("config key 'controller.robust.kp' = -3 is invalid: expected a finite number > 0"));
  EXPECT_THAT(ErrorOf("[controller.robust]\nkd = nan\n"), HasSubstr("'controller.robust.kd' = nan"));
  EXPECT_THAT(ErrorOf("[controller.arc]\nP = [1.0, 2.0]\n"),
              HasSubstr("config key 'controller.arc.P' has 2 entries: expected h × h"));
  EXPECT_THAT(ErrorOf("[scenario.swinging_link]\nfrequency = -1.0\n"),
              HasSubstr("config key 'scenario.swinging_link.frequency' = -1 is invalid"));
  EXPECT_THAT(ErrorOf("[scenario.uncertainty.random]\nbounds = [-0.1]\n"),
              HasSubstr("config key 'scenario.uncertainty.random.bounds' = [-0.1] is invalid"));
  // Keys of the configs before each component had its own table are named with their new place.
  EXPECT_THAT(ErrorOf("[controller]\nkp = 30.0\n"),
              HasSubstr("config key 'controller.kp' = 30.0 has moved: it is now 'controller.robust.kp'"));
  EXPECT_THAT(ErrorOf("[scenario.uncertainty]\noffsets = [0.1, 0.0]\n"),
              HasSubstr("it is now 'scenario.uncertainty.constant.offsets'"));
  EXPECT_THAT(ErrorOf("[scenario]\ninitial_q = []\n"),
              HasSubstr("'scenario.initial_q' = [] is invalid: expected one value per position"));
  EXPECT_THAT(ErrorOf("[scenario.uncertainty]\nkind = \"gaussian\"\n"),
              HasSubstr("one of \"paper\", \"none\""));
  EXPECT_THAT(ErrorOf("[noise]\nsigma_y = 0.1\n[simulation]\nmode = \"continuous\"\n"),
              HasSubstr("simulation.mode"));
  EXPECT_THAT(ErrorOf("[tuner.ift]\nstep_p = 3\n"), HasSubstr("config key 'tuner.ift.step_p' = 3 is invalid"));
  EXPECT_THAT(ErrorOf("[cost]\nlambda = \"auto\"\n"), HasSubstr("\"calibrated\""));
  EXPECT_THAT(ErrorOf("title = 1\n"), HasSubstr("unknown config key 'title'"));
  EXPECT_THAT(ErrorOf("[simulation\n"), HasSubstr("TOML syntax error"));
}

}  // namespace
}  // namespace tunebench
