// The configuration: defaults equal the paper's scenario, the written file reads back to the
// same configuration, and bad input names the key, the value and the expectation.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "lib/sim/scenario.h"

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

TEST(ConfigTest, DefaultsBuildThePaperScenario) {
  const Config config;
  const Scenario built = BuildScenario(config);
  const Scenario paper = PaperScenario();
  EXPECT_EQ(built.q0, paper.q0);
  EXPECT_EQ(built.qdot0, paper.qdot0);
  EXPECT_EQ(built.period, paper.period);
  const SimulationOptions options = BuildSimulationOptions(config);
  EXPECT_EQ(options.sample_time, 1e-3);
  EXPECT_EQ(options.integrator, IntegratorKind::kRk4);
  EXPECT_EQ(options.mode, ControlMode::kDigital);
}

TEST(ConfigTest, WrittenConfigReadsBackIdentically) {
  Config config;
  config.controller.kp = 12.345678901234567;
  config.cost.lambda = LambdaSetting{false, 0.1};
  config.scenario.uncertainty.kind = "random";
  config.scenario.uncertainty.bounds = {0.1, 0.05};
  config.scenario.uncertainty.seed = 42;
  config.tuner.ift.gauss_newton = false;
  const std::string text = ToToml(config);
  const Config back = ParseConfig(text, "roundtrip.toml");
  EXPECT_EQ(ToToml(back), text);
  EXPECT_EQ(back.controller.kp, config.controller.kp);
  EXPECT_FALSE(back.cost.lambda.calibrated);
  EXPECT_EQ(back.scenario.uncertainty.seed, 42u);
}

TEST(ConfigTest, CalibratedLambdaReproducesTheTarget) {
  const LambdaChoice choice = ResolveLambda(Config{});
  ASSERT_TRUE(choice.calibrated);
  EXPECT_NEAR(choice.tracking + choice.value * choice.effort, 2.52, 1e-12);
  EXPECT_GT(choice.value, 0.0);
}

TEST(ConfigTest, BadInputNamesKeyValueAndExpectation) {
  EXPECT_THAT(ErrorOf("[simulation]\nsampel_time = 0.001\n"),
              HasSubstr("unknown config key 'simulation.sampel_time'"));
  EXPECT_THAT(ErrorOf("[simulation]\nsample_time = \"fast\"\n"),
              HasSubstr("'simulation.sample_time' = \"fast\" is a string: expected a number"));
  EXPECT_THAT(ErrorOf("[simulation]\nsample_time = 0.0\n"),
              HasSubstr("'simulation.sample_time' = 0 is invalid: expected a finite number > 0"));
  EXPECT_THAT(ErrorOf("[scenario]\nperiod = -1.0\n"), HasSubstr("'scenario.period' = -1"));
  EXPECT_THAT(ErrorOf("[controller]\nkp = -3\n"), HasSubstr("'controller.kp' = -3"));
  EXPECT_THAT(ErrorOf("[controller]\nkd = nan\n"), HasSubstr("'controller.kd' = nan"));
  EXPECT_THAT(ErrorOf("[scenario]\ninitial_q = [0.1]\n"),
              HasSubstr("'scenario.initial_q' = [0.1] is invalid: expected an array of 2 numbers"));
  EXPECT_THAT(ErrorOf("[scenario.uncertainty]\nkind = \"gaussian\"\n"),
              HasSubstr("one of \"paper\", \"none\""));
  EXPECT_THAT(ErrorOf("[noise]\nsigma_y = 0.1\n[simulation]\nmode = \"continuous\"\n"),
              HasSubstr("simulation.mode"));
  EXPECT_THAT(ErrorOf("[tuner.ift]\nstep_p = 3\n"), HasSubstr("tuner.ift.step_p = 3 is invalid"));
  EXPECT_THAT(ErrorOf("[cost]\nlambda = \"auto\"\n"), HasSubstr("\"calibrated\""));
  EXPECT_THAT(ErrorOf("title = 1\n"), HasSubstr("unknown config key 'title'"));
  EXPECT_THAT(ErrorOf("[simulation\n"), HasSubstr("TOML syntax error"));
}

}  // namespace
}  // namespace tunebench
