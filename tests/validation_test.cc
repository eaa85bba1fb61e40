// Test 12: input validation. Bad gains, references, options and scenarios are rejected with a
// message that names what was wrong.
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <ostream>
#include <numbers>
#include <stdexcept>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/sim/experiment.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

using ::testing::HasSubstr;
using testing::Gains;
using testing::Input;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kInf = std::numeric_limits<double>::infinity();

// Runs `f`, expects std::invalid_argument, returns its message.
template <class F>
std::string InvalidArgumentMessage(F f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "wrong exception type: " << e.what();
    return "";
  }
  ADD_FAILURE() << "no std::invalid_argument thrown";
  return "";
}

class ExperimentInputValidationTest : public ::testing::Test {
 protected:
  ExperimentInputValidationTest()
      : scenario_(PaperScenario()),
        experiment_(scenario_, std::make_shared<RobustController>(scenario_.system),
                    Coarse()) {}
  static SimulationOptions Coarse() {
    SimulationOptions o;
    o.sample_time = 1e-2;  // the runs that do start are short
    return o;
  }
  std::string RunMessage(const ExperimentInput& in) const {
    return InvalidArgumentMessage([&] { experiment_.Run(in); });
  }
  Scenario scenario_;
  Experiment experiment_;
};

TEST_F(ExperimentInputValidationTest, WrongNumberOfGains) {
  GainVector one(1);
  one << 40;
  EXPECT_THAT(RunMessage(Input(one)), HasSubstr("gains"));
  GainVector three(3);
  three << 40, 0.1, 1;
  EXPECT_THAT(RunMessage(Input(three)), HasSubstr("gains"));
  EXPECT_THAT(RunMessage(Input(GainVector(0))), HasSubstr("gains"));
}

TEST_F(ExperimentInputValidationTest, NonPositiveOrNonFiniteGainIsNamed) {
  EXPECT_THAT(RunMessage(Input(Gains(0.0, 0.1))), HasSubstr("kp"));
  EXPECT_THAT(RunMessage(Input(Gains(-1.0, 0.1))), HasSubstr("kp"));
  EXPECT_THAT(RunMessage(Input(Gains(kNaN, 0.1))), HasSubstr("kp"));
  EXPECT_THAT(RunMessage(Input(Gains(kInf, 0.1))), HasSubstr("kp"));
  EXPECT_THAT(RunMessage(Input(Gains(40.0, 0.0))), HasSubstr("kd"));
  EXPECT_THAT(RunMessage(Input(Gains(40.0, -0.1))), HasSubstr("kd"));
  EXPECT_THAT(RunMessage(Input(Gains(40.0, kNaN))), HasSubstr("kd"));
  // The controller's own check says the same.
  std::string error;
  const RobustController c(scenario_.system);
  EXPECT_TRUE(c.ValidateGains(Gains(40, 0.1), &error)) << error;
  EXPECT_FALSE(c.ValidateGains(Gains(40, kNaN), &error));
  EXPECT_THAT(error, HasSubstr("kd"));
}

TEST_F(ExperimentInputValidationTest, ReferenceOfWrongSize) {
  const int N = experiment_.num_samples();
  ASSERT_EQ(N, 1256);  // floor(4π / 0.01)
  const Eigen::MatrixXd short_rows = Eigen::MatrixXd::Zero(N - 1, 1);
  const Eigen::MatrixXd wide = Eigen::MatrixXd::Zero(N, 2);
  EXPECT_THAT(RunMessage(Input(Gains(40, 0.1), 0, &short_rows)), HasSubstr("reference"));
  EXPECT_THAT(RunMessage(Input(Gains(40, 0.1), 0, &wide)), HasSubstr("reference"));
  const Eigen::MatrixXd right = Eigen::MatrixXd::Zero(N, 1);
  EXPECT_NO_THROW(experiment_.Run(Input(Gains(40, 0.1), 0, &right)));
}

// A zero reference is the same as no reference.
TEST_F(ExperimentInputValidationTest, ZeroReferenceEqualsNoReference) {
  const Eigen::MatrixXd zero = Eigen::MatrixXd::Zero(experiment_.num_samples(), 1);
  EXPECT_TRUE(testing::BitIdentical(experiment_.Run(Input(Gains(40, 0.1))),
                                    experiment_.Run(Input(Gains(40, 0.1), 0, &zero))));
}

struct OptionCase {
  std::string name;
  std::function<void(SimulationOptions*)> mutate;
  std::string key;  // the message must name it
};
void PrintTo(const OptionCase& c, std::ostream* os) { *os << c.name; }

class SimulationOptionsValidationTest : public ::testing::TestWithParam<OptionCase> {};

TEST_P(SimulationOptionsValidationTest, RejectedWithKeyInMessage) {
  SimulationOptions o;
  GetParam().mutate(&o);
  std::string error;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_THAT(error, HasSubstr(GetParam().key));
  const Scenario s = PaperScenario();
  const std::string thrown = InvalidArgumentMessage(
      [&] { Experiment e(s, std::make_shared<RobustController>(s.system), o); });
  EXPECT_THAT(thrown, HasSubstr(GetParam().key));
}

INSTANTIATE_TEST_SUITE_P(
    BadOptions, SimulationOptionsValidationTest,
    ::testing::Values(
        OptionCase{"sample_time_zero", [](SimulationOptions* o) { o->sample_time = 0.0; },
                   "sample_time"},
        OptionCase{"sample_time_negative", [](SimulationOptions* o) { o->sample_time = -1e-3; },
                   "sample_time"},
        OptionCase{"sample_time_nan", [](SimulationOptions* o) { o->sample_time = kNaN; },
                   "sample_time"},
        OptionCase{"sample_time_inf", [](SimulationOptions* o) { o->sample_time = kInf; },
                   "sample_time"},
        OptionCase{"sigma_y_negative", [](SimulationOptions* o) { o->noise.sigma_y = -1e-3; },
                   "sigma_y"},
        OptionCase{"sigma_y_nan", [](SimulationOptions* o) { o->noise.sigma_y = kNaN; },
                   "sigma_y"},
        OptionCase{"sigma_ydot_negative",
                   [](SimulationOptions* o) { o->noise.sigma_ydot = -1e-3; }, "sigma_ydot"},
        OptionCase{"noise_in_continuous_mode",
                   [](SimulationOptions* o) {
                     o->mode = ControlMode::kContinuous;
                     o->noise.sigma_y = 1e-3;
                   },
                   "mode"},
        OptionCase{"velocity_bound_zero", [](SimulationOptions* o) { o->velocity_bound = 0.0; },
                   "velocity_bound"},
        OptionCase{"absolute_tolerance_negative",
                   [](SimulationOptions* o) { o->absolute_tolerance = -1.0; },
                   "absolute_tolerance"},
        OptionCase{"relative_tolerance_nan",
                   [](SimulationOptions* o) { o->relative_tolerance = kNaN; },
                   "relative_tolerance"}),
    [](const ::testing::TestParamInfo<OptionCase>& info) { return info.param.name; });

TEST(SimulationOptionsTest, DefaultsAndNoiseInDigitalModeAreValid) {
  std::string error;
  EXPECT_TRUE(SimulationOptions{}.IsValid(&error)) << error;
  SimulationOptions o;
  o.noise.sigma_ydot = 1e-3;
  EXPECT_TRUE(o.IsValid(&error)) << error;
  EXPECT_TRUE(testing::ContinuousDopri5().IsValid(&error)) << error;
  // docs/simulation.md defaults.
  EXPECT_EQ(SimulationOptions{}.sample_time, 1e-3);
  EXPECT_EQ(SimulationOptions{}.mode, ControlMode::kDigital);
  EXPECT_EQ(SimulationOptions{}.integrator, IntegratorKind::kRk4);
  EXPECT_EQ(SimulationOptions{}.velocity_bound, 1e3);
  EXPECT_FALSE(SimulationOptions{}.noise.enabled());
}

TEST(SimulationOptionsTest, NumSamplesIsFloorOfPeriodOverSampleTime) {
  EXPECT_EQ(NumSamples(4 * std::numbers::pi, 1e-3), 12566);  // docs/simulation.md
  EXPECT_EQ(NumSamples(1.0, 0.1), 10);                       // 1/0.1 = 9.999…
  EXPECT_EQ(NumSamples(1.0, 0.3), 3);
  EXPECT_EQ(NumSamples(0.5, 1.0), 0);
}

TEST(ScenarioValidationTest, PaperScenarioIsValidAndMatchesSpec) {
  const Scenario s = PaperScenario();
  std::string error;
  EXPECT_TRUE(s.IsValid(&error)) << error;
  EXPECT_NEAR(s.period, 4 * std::numbers::pi, 1e-15);
  EXPECT_EQ(s.q0[0], 0.15);
  EXPECT_EQ(s.q0[1], -0.2);
  EXPECT_EQ(s.qdot0.norm(), 0.0);
  // The paper's uncertainty: m1 = 1 + 0.1 sin(t/2), m2 = 0.5 + 0.05 cos(t/2).
  ParameterVector p;
  s.uncertainty->TrueParameters(1.3, s.system->nominal_parameters(), &p);
  EXPECT_NEAR(p[0], 1.0 + 0.1 * std::sin(0.65), 1e-15);
  EXPECT_NEAR(p[1], 0.5 + 0.05 * std::cos(0.65), 1e-15);
}

TEST(ScenarioValidationTest, BadFieldsAreNamed) {
  std::string error;
  Scenario s = PaperScenario();
  s.period = 0.0;
  EXPECT_FALSE(s.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("period"));
  s = PaperScenario();
  s.period = kNaN;
  EXPECT_FALSE(s.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("period"));
  s = PaperScenario();
  s.q0.resize(3);
  s.q0 << 0.1, 0.2, 0.3;
  EXPECT_FALSE(s.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("initial_q"));
  s = PaperScenario();
  s.qdot0[1] = kNaN;
  EXPECT_FALSE(s.IsValid(&error));
  EXPECT_THAT(error, HasSubstr("initial_q"));
  s = PaperScenario();
  s.constraint = nullptr;
  EXPECT_FALSE(s.IsValid(&error));
  s = PaperScenario();
  EXPECT_THROW(Experiment(s, nullptr, SimulationOptions{}), std::invalid_argument);
  // A sample time longer than the period gives no sample.
  SimulationOptions o;
  o.sample_time = 20.0;
  EXPECT_THROW(Experiment(s, std::make_shared<RobustController>(s.system), o),
               std::invalid_argument);
}

}  // namespace
}  // namespace tunebench
