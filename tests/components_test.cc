// Adding a component is its own code plus one registration line (README "Adding a tuner, a
// controller or a plant"). Each test here does exactly what a recipe says — a class, an Options
// struct that declares its fields, one Add call — in this file, and then tunes the result
// through what `tunebench tune` and `tunebench compare` run (RunTuning, RunCompareStudy), with
// its options read from TOML like any built-in component's.
#include <cmath>
#include <filesystem>
#include <memory>
#include <set>
#include <string>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "experiments/studies/compare_tuners.h"
#include "experiments/sweep/tuning_run.h"
#include "lib/components/components.h"
#include "lib/control/robust_controller.h"
#include "tuners/registry.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() /
                       fmt::format("tunebench-components-{}-{}", name, ::getpid());
  fs::remove_all(dir);
  return dir;
}

CompareOptions Quiet(const fs::path& dir) {
  CompareOptions o;
  o.out_dir = (dir / "out").string();
  o.truth_dir = (dir / "truth").string();
  o.threads = 2;
  o.figures = false;
  return o;
}

// A short experiment keeps each study here to a second or two.
Config Short(Config c) {
  c.scenario.period = 2.0;
  c.cost.lambda = {false, 0.01};
  c.compare.repetitions = 2;
  c.compare.budget = 12;
  c.compare.grid_points = 8;
  return c;
}

// ------------------------------------------------------------------ a controller

// The robust controller with one gain: the natural frequency ω of a critically damped error,
// kP = ω², kD = 2ω (a one-dimensional tuning problem on the same law).
class CriticallyDampedController final : public Controller {
 public:
  struct Options {
    double omega = 6.0;  // [1/s]
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("omega", &omega, "natural frequency ω > 0 of the error dynamics [1/s]");
    }
    bool IsValid(std::string* error) const {
      if (std::isfinite(omega) && omega > 0) return true;
      *error = fmt::format("omega = {} is invalid: expected a finite number > 0", omega);
      return false;
    }
  };
  CriticallyDampedController(std::shared_ptr<const MechanicalSystem> system, const Options& o)
      : robust_(std::move(system)), options_(o) {}
  std::string name() const override { return "critically-damped"; }
  std::vector<GainSpec> gain_specs() const override {
    return {GainSpec{"omega", "1/s", "natural frequency", options_.omega, 0.5, 50.0, 2.0, 12.0, true}};
  }
  bool Compute(const ControllerInput& in, ControllerOutput* out, std::string* error) const override {
    GainVector pd(2);
    pd << in.gains[0] * in.gains[0], 2.0 * in.gains[0];
    const ControllerInput inner{in.t, in.q, in.qdot, in.constraint, in.y, in.ydot, in.r, in.rdot, pd, in.state};
    return robust_.Compute(inner, out, error);
  }

 private:
  RobustController robust_;
  Options options_;
};

void RegisterToyController() {
  static const bool once = [] {
    Controllers().Add<CriticallyDampedController::Options>(  // the one registration line
        "critically-damped", "robust law with kP = ω², kD = 2ω (tests)", "critically_damped",
        [](const CriticallyDampedController::Options& o, const ControllerContext& c) {
          return std::make_shared<const CriticallyDampedController>(c.system, o);
        });
    return true;
  }();
  ASSERT_TRUE(once);
}

TEST(ComponentsTest, AControllerRegisteredInATestIsConfiguredTunedAndCompared) {
  RegisterToyController();
  Config config = ParseConfig(
      "[controller]\nkind = \"critically-damped\"\n[controller.critically_damped]\nomega = 5.0\n"
      "[tuner]\nkind = \"nlopt-ln_bobyqa\"\nbudget = 15\n",
      "toy.toml");
  EXPECT_EQ(config.controller.options.Table<CriticallyDampedController::Options>("critically_damped").omega, 5.0);
  EXPECT_THAT(ToToml(config), HasSubstr("[controller.critically_damped]"));
  EXPECT_THAT(CanonicalValues(config), HasSubstr("controller.critically_damped.omega = 5.0"));
  // Its own validation, with the full key in the message.
  try {
    ParseConfig("[controller.critically_damped]\nomega = -1.0\n", "bad.toml");
    ADD_FAILURE() << "omega = -1 accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("config key 'controller.critically_damped.omega' = -1 is invalid"));
  }
  config = Short(config);
  const fs::path dir = TempDir("controller");
  const TuningRunResult run = RunTuning(config, (dir / "run").string());
  EXPECT_EQ(run.gain_names, std::vector<std::string>{"omega"});
  EXPECT_GT(run.experiments, 1);
  EXPECT_TRUE(std::isfinite(run.best_J));
  EXPECT_LT(run.best_J, BuildSetup(config).CleanJ(BuildSetup(config).gains.initial));

  config.compare.tuners = {"nlopt-ln_bobyqa", "random"};
  const CompareResult r = RunCompareStudy(config, Quiet(dir));
  ASSERT_EQ(r.runs.size(), 4u);
  for (const CompareRun& c : r.runs) EXPECT_EQ(c.experiments, 12) << c.tuner;
  EXPECT_EQ(r.instances.at(0).dimension, 1);
  fs::remove_all(dir);
}

// ------------------------------------------------------------------ a tuner

// Compass search in log gains: the step halves when no neighbour improves.
class CompassTuner final : public Tuner {
 public:
  struct Options {
    double initial_step = 0.5;  // in log units
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("initial_step", &initial_step, "first step in log units, > 0");
    }
    bool IsValid(std::string* error) const {
      if (std::isfinite(initial_step) && initial_step > 0) return true;
      *error = fmt::format("initial_step = {} is invalid: expected a finite number > 0", initial_step);
      return false;
    }
  };
  explicit CompassTuner(const Options& o) : options_(o) {}
  std::string name() const override { return "compass"; }

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
              TuneSummary* summary) override {
    const GainBox& box = problem.box();
    Trace trace;
    GainVector best = rho0;
    if (!problem.Run(best, &trace)) return Stop(summary, StopReason::kBudget);
    double best_J = problem.Cost(trace), step = options_.initial_step;
    for (int iteration = 1;; ++iteration) {
      bool improved = false;
      for (int i = 0; i < box.size() && !improved; ++i) {
        for (double sign : {1.0, -1.0}) {
          GainVector x = box.ToSearch(best, true);
          x[i] += sign * step;
          const GainVector rho = box.Project(box.FromSearch(x, true));
          if (!problem.Run(rho, &trace)) return Stop(summary, StopReason::kBudget);
          if (problem.Cost(trace) < best_J) {
            best_J = problem.Cost(trace);
            best = rho;
            improved = true;
            break;
          }
        }
      }
      if (!improved) step /= 2;
      IterationInfo info;
      info.iteration = iteration;
      info.experiments = problem.experiments_used();
      info.rho = best;
      info.J = best_J;
      if (StopIfAsked(options, info, summary, "iteration", iteration)) return;
    }
  }

 private:
  static void Stop(TuneSummary* summary, StopReason reason) {
    summary->reason = reason;
    summary->message = ToString(reason);
  }
  Options options_;
};

void RegisterToyTuner() {
  static const bool once = [] {
    Tuners().Add<CompassTuner::Options>(  // the one registration line
        "compass", "compass search in log gains (tests)", "compass",
        [](const CompassTuner::Options& o) { return std::make_unique<CompassTuner>(o); });
    return true;
  }();
  ASSERT_TRUE(once);
}

TEST(ComponentsTest, ATunerRegisteredInATestIsConfiguredTunedAndCompared) {
  RegisterToyTuner();
  Config config = ParseConfig("[tuner]\nkind = \"compass\"\nbudget = 20\n[tuner.compass]\ninitial_step = 0.25\n",
                              "compass.toml");
  EXPECT_EQ(config.tuner.options.Table<CompassTuner::Options>("compass").initial_step, 0.25);
  try {
    ParseConfig("[tuner]\nkind = \"compass\"\n[tuner.compass]\ninitial_step = 0.0\n", "bad.toml");
    ADD_FAILURE() << "initial_step = 0 accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("config key 'tuner.compass.initial_step' = 0 is invalid"));
  }
  config = Short(config);
  const fs::path dir = TempDir("tuner");
  const TuningRunResult run = RunTuning(config, (dir / "run").string());
  EXPECT_EQ(run.tuner, "compass");
  EXPECT_EQ(run.experiments, 20);
  EXPECT_LT(run.best_J, BuildSetup(config).CleanJ(BuildSetup(config).gains.initial));

  config.compare.tuners = {"compass", "random"};
  const CompareResult r = RunCompareStudy(config, Quiet(dir));
  ASSERT_EQ(r.runs.size(), 4u);
  EXPECT_EQ(r.tuners, (std::vector<std::string>{"compass", "random"}));
  fs::remove_all(dir);
}

// ------------------------------------------------------------------ a plant and its task

// A pendulum: one link of length l with its mass m at the tip, θ from the horizontal.
class Pendulum final : public MechanicalSystem {
 public:
  struct Options {
    double length = 0.8, mass = 1.5, g = 9.8;
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("length", &length, "l > 0 [m]");
      v.Field("mass", &mass, "nominal tip mass > 0 [kg]");
      v.Field("g", &g, "gravitational acceleration [m/s²]");
    }
    bool IsValid(std::string* error) const {
      if (length > 0 && mass > 0 && std::isfinite(g)) return true;
      *error = fmt::format("length = {} is invalid: expected length and mass > 0", length);
      return false;
    }
  };
  explicit Pendulum(const Options& o) : o_(o) {}
  std::string name() const override { return "pendulum"; }
  int num_positions() const override { return 1; }
  int num_inputs() const override { return 1; }
  int num_parameters() const override { return 1; }
  ParameterVector nominal_parameters() const override { return ParameterVector::Constant(1, o_.mass); }
  std::vector<std::string> parameter_names() const override { return {"m"}; }
  std::vector<std::string> position_names() const override { return {"theta"}; }
  void Dynamics(double, const PositionVector& q, const PositionVector&, const ParameterVector& p,
                MassMatrix* M, PositionVector* Q) const override {
    *M = MassMatrix::Constant(1, 1, p[0] * o_.length * o_.length);
    *Q = PositionVector::Constant(1, -p[0] * o_.g * o_.length * std::cos(q[0]));
  }
  void Actuation(double, const PositionVector&, InputMatrix* B) const override {
    *B = InputMatrix::Identity(1, 1);
  }
  bool actuation_is_constant() const override { return true; }

 private:
  Options o_;
};

// θ − a sin(ω t) = 0.
class SwingConstraint final : public Constraint {
 public:
  struct Options {
    double amplitude = 0.3, frequency = 1.5;
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("amplitude", &amplitude, "a [rad]");
      v.Field("frequency", &frequency, "ω [rad/s]");
    }
    bool IsValid(std::string*) const { return true; }
  };
  explicit SwingConstraint(const Options& o) : o_(o) {}
  std::string name() const override { return "swing"; }
  int num_constraints() const override { return 1; }
  int num_positions() const override { return 1; }
  void Evaluate(double t, const PositionVector& q, const PositionVector&, ConstraintValues* out) const override {
    const double a = o_.amplitude, w = o_.frequency;
    out->f = ConstraintVector::Constant(1, q[0] - a * std::sin(w * t));
    out->A = ConstraintJacobian::Ones(1, 1);
    out->c = ConstraintVector::Constant(1, a * w * std::cos(w * t));
    out->b = ConstraintVector::Constant(1, -a * w * w * std::sin(w * t));
  }

 private:
  Options o_;
};

void RegisterToyPlant() {
  static const bool once = [] {
    Systems().Add<Pendulum::Options>("pendulum", "a one-link pendulum (tests)", "pendulum",  // one line
                                     [](const Pendulum::Options& o) { return std::make_shared<const Pendulum>(o); });
    Constraints().Add<SwingConstraint::Options>(
        "swing", "θ = a sin(ω t) (tests)", "swing",
        [](const SwingConstraint::Options& o, const std::shared_ptr<const MechanicalSystem>&) {
          return std::make_shared<const SwingConstraint>(o);
        });
    return true;
  }();
  ASSERT_TRUE(once);
}

TEST(ComponentsTest, APlantAndTaskRegisteredInATestAreConfiguredTunedAndCompared) {
  RegisterToyPlant();
  const std::string toml =
      "[scenario]\nsystem = \"pendulum\"\nconstraint = \"swing\"\ninitial_q = [0.05]\n"
      "initial_qdot = [0.0]\n[scenario.pendulum]\nmass = 2.0\n"
      "[scenario.uncertainty]\nkind = \"sinusoid\"\n[scenario.uncertainty.sinusoid]\n"
      "sin_amplitude = [0.2]\ncos_amplitude = [0.0]\nfrequency = [0.5]\n"
      "[cost]\ncalibration_gains = [40.0, 0.1]\n[tuner]\nkind = \"nlopt-ln_bobyqa\"\nbudget = 15\n";
  Config config = ParseConfig(toml, "pendulum.toml");
  const StudySetup setup = BuildSetup(Short(config));
  EXPECT_EQ(setup.scenario.system->num_positions(), 1);
  EXPECT_EQ(setup.scenario.system->nominal_parameters()[0], 2.0);
  // Sizes are checked against the built plant, naming the key.
  Config wrong = config;
  wrong.scenario.initial_q = {0.05, 0.0};
  EXPECT_THROW(
      {
        try {
          CheckSetup(wrong);
        } catch (const ConfigError& e) {
          EXPECT_THAT(e.what(), HasSubstr("'scenario.initial_q' = [0.05, 0] is invalid: expected 1 values, "
                                          "one per position of system 'pendulum'"));
          throw;
        }
      },
      ConfigError);
  wrong = config;
  wrong.scenario.uncertainty.options.Table<SinusoidalUncertainty::Options>("sinusoid").frequency = {0.5, 0.5};
  wrong.scenario.uncertainty.options.Table<SinusoidalUncertainty::Options>("sinusoid").sin_amplitude = {0.2, 0};
  wrong.scenario.uncertainty.options.Table<SinusoidalUncertainty::Options>("sinusoid").cos_amplitude = {0, 0};
  try {
    CheckSetup(wrong);
    ADD_FAILURE() << "two uncertainty terms for one parameter accepted";
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("config key 'scenario.uncertainty.sinusoid.frequency' has 2 entries: "
                                    "expected 1, one per parameter [\"m\"] of system 'pendulum'"));
  }

  config = Short(config);
  const fs::path dir = TempDir("plant");
  const TuningRunResult run = RunTuning(config, (dir / "run").string());
  EXPECT_EQ(run.gain_names, (std::vector<std::string>{"kp", "kd"}));
  EXPECT_LT(run.best_J, setup.CleanJ(setup.gains.initial));
  config.compare.tuners = {"nlopt-ln_bobyqa", "random"};
  const CompareResult r = RunCompareStudy(config, Quiet(dir));
  ASSERT_EQ(r.runs.size(), 4u);
  EXPECT_EQ(r.instances.at(0).dimension, 2);
  fs::remove_all(dir);
}

// Every family's table names are distinct within their section and from the section's keys,
// so a registered component can never shadow a core key or another component's table.
TEST(ComponentsTest, TableNamesNeverCollide) {
  std::set<std::string> scenario = {"system", "constraint", "initial_q", "initial_qdot", "period", "uncertainty"};
  for (const auto* e : Systems().tables()) EXPECT_TRUE(scenario.insert(e->table).second) << e->table;
  for (const auto* e : Constraints().tables()) EXPECT_TRUE(scenario.insert(e->table).second) << e->table;
  std::set<std::string> uncertainty = {"kind"};
  for (const auto* e : Uncertainties().tables()) EXPECT_TRUE(uncertainty.insert(e->table).second) << e->table;
  std::set<std::string> controller = {"kind", "gains"};
  for (const auto* e : Controllers().tables()) EXPECT_TRUE(controller.insert(e->table).second) << e->table;
  std::set<std::string> tuner = {"kind", "initial_gains", "max_iterations", "budget", "step_tolerance", "seed", "gains"};
  for (const auto* e : Tuners().tables()) EXPECT_TRUE(tuner.insert(e->table).second) << e->table;
  EXPECT_THROW(Tuners().Add<NoOptions>("ift", "again", "ift2", [](const NoOptions&) -> std::unique_ptr<Tuner> {
                 return nullptr;
               }),
               std::invalid_argument);
}

}  // namespace
}  // namespace tunebench
