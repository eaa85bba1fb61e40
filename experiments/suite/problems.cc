#include "experiments/config/suggest.h"
#include "experiments/suite/problems.h"

#include <cmath>
#include <numbers>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "experiments/setup/setup.h"
#include "lib/core/random.h"
#include "lib/components/serial_arms.h"
#include "lib/control/arc_controller.h"
#include "lib/control/robust_controller.h"
#include "lib/model/two_link_constraints.h"
#include "lib/model/uncertainty.h"

namespace tunebench {
namespace {

constexpr double kNoiseLow = 0.01, kNoiseHigh = 0.05;  // fractions of RMS(y) at instance 1's ρ0

// RMS(y) of each base problem's instance 1 at its ρ0 [rad]: the one scale the noise levels are
// chosen from (SuiteInstancesTest.NoiseLevelsAreFixedPerProblemInPhysicalUnits recomputes it).
double NominalRms(const std::string& base) {
  if (base == "paper") return 0.0837;
  if (base == "swinging-link") return 0.0686;
  if (base == "arc") return 0.0463;
  if (base == "three-link-joints") return 0.126;
  if (base == "three-link-circle") return 0.038;  // [m]: a task-space constraint
  if (base == "puma560-joints") return 0.0736;
  return 0.353;  // arc-swinging-5-bound
}

// σ = fraction × RMS, two significant digits: one fixed number per problem.
double RoundedSigma(double fraction, double rms) {
  const double v = fraction * rms;
  const double scale = std::pow(10.0, std::floor(std::log10(v)) - 1);
  return std::round(v / scale) * scale;
}

std::uint64_t NameSeed(const std::string& name) { return Fnv1a64(name); }

std::vector<BenchmarkProblem> MakeProblems() {
  const std::vector<BenchmarkProblem> bases = {
      {"paper", "paper", "the paper's robust controller [kp, kd] on θ1 + θ2 = 0 (instance 1 is the paper's set-up)", 2, 0},
      {"swinging-link", "swinging-link", "robust controller with one PD pair per constraint on the time-varying h = 2 task", 4, 0},
      {"arc", "arc", "Chen's adaptive robust controller [κ, k2, ε] on θ1 + θ2 = 0, adaptation gain k1 = 0.001 fixed (non-smooth)", 3, 0},
      {"arc-swinging-5-bound", "arc-swinging-5-bound", "ARC with P's diagonal [κ, k1, ε, p_1, p_2] on the h = 2 swinging-link task, k2 = 0.1 fixed; κ's optimum reaches its lower bound in 2 of instances 1–15 and in up to a third of other draws (it also tests bound handling)", 5, 0, 0, true},
  };
  // Serial arms from URDF through KDL (docs/model.md#serial-manipulators-from-urdf-kdl), added
  // after the two-link problems so that no problem's id changes.
  const std::vector<BenchmarkProblem> serial = {
      {"three-link-joints", "three-link-joints", "three-link planar arm (URDF/KDL), its three joints on sinusoids, one PD pair per joint [kp_1, kd_1, …, kp_3, kd_3]; some kp_j's optimum reaches its lower bound (instance 3 of 1–5, and 6, 7), so it also tests bound handling", 6, 0, 0, true},
      {"three-link-circle", "three-link-circle", "three-link planar arm (URDF/KDL), the end effector on a circle in the x–y plane (task-space constraint, h = 2), one PD pair per coordinate, [kp_1, kp_2, kd_2] tuned (kd_1 = 0.001 fixed: its optimum is 0); kp_2's optimum reaches a bound in 2 of instances 1–5, so it also tests bound handling", 3, 0, 0, true},
      {"puma560-joints", "puma560-joints", "PUMA 560 (URDF/KDL, Armstrong et al. 1986), its six joints on sinusoids, one PD pair per joint (12 gains)", 12, 0},
  };
  std::vector<BenchmarkProblem> all;
  for (const auto* generation : {&bases, &serial}) {
    all.insert(all.end(), generation->begin(), generation->end());
    for (const auto& [suffix, fraction] : {std::pair{"-noise-low", kNoiseLow}, std::pair{"-noise-high", kNoiseHigh}}) {
      for (const BenchmarkProblem& b : *generation) {
        const double sigma = RoundedSigma(fraction, NominalRms(b.name));
        const char* unit = b.name == "three-link-circle" ? "m" : "rad";  // y's unit
        all.push_back({b.name + suffix, b.name,
                       fmt::format("{}, measurement noise σ = {:g} {} on y and {:g} {}/s on ẏ "
                                   "(≈ {:g} % of RMS(y) at instance 1's ρ0)",
                                   b.description, sigma, unit, sigma, unit, 100 * fraction),
                       b.dimension, fraction, sigma, b.optimum_on_bound});
      }
    }
  }
  return all;
}

// The problem's structure on instance 1: controller, task, gain layout, and a gain box wide
// enough that every instance's optimum lies inside it (issue 20: over instances 1–15 each
// coordinate of ρ* is at least 5 % of the log-width from both bounds in >= 80 % of them;
// `tunebench problems --positions` lists it). `paper` keeps the paper's box.
bool IsSerialArm(const std::string& base) { return base.rfind("three-link", 0) == 0 || base.rfind("puma560", 0) == 0; }

// The serial arms: URDF through KDL, the robust controller with one PD pair per constraint, a
// period of π (sinusoids at 2 rad/s) sampled every 2 ms (a KDL experiment costs ~10 µs a sample;
// docs/tuners.md#benchmark-suite), every link mass and a 0.5 kg payload uncertain.
Config SerialStructureOf(const std::string& base) {
  Config c;
  c.scenario.system = "urdf";
  auto& arm = c.scenario.system_options.Table<UrdfArmOptions>("urdf");
  arm.payload_mass = 0.5;
  c.scenario.period = std::numbers::pi;
  c.simulation.sample_time = 2e-3;
  c.controller.options.Table<RobustController::Options>("robust").layout =
      RobustController::Layout::kPerConstraint;
  if (base == "three-link-circle") {
    arm.model = "three_link_planar";
    c.scenario.constraint = "task_path";
    auto& path = c.scenario.constraint_options.Table<TaskPathOptions>("task_path");
    path.centre = {0.8, -0.9, 0.0};  // below the shoulder, the arm hanging (docs/model.md)
    path.radius_u = path.radius_v = 0.15;
    path.frequency = 2.0;
    c.scenario.initial_q = {-1.50, 1.04, 0.82};  // the end effector 2.8 cm from r(0)
    c.scenario.initial_qdot = {0.0, 0.0, 0.0};
  } else {
    c.scenario.constraint = "joint_trajectory";
    auto& task = c.scenario.constraint_options.Table<JointTrajectoryTaskOptions>("joint_trajectory");
    const bool puma = base == "puma560-joints";
    arm.model = puma ? "puma560" : "three_link_planar";
    task.offset = puma ? std::vector<double>{0.0, 0.78, 3.14, 0.0, 0.78, 0.0}
                       : std::vector<double>{-1.2, 0.3, 0.2};
    task.amplitude = puma ? std::vector<double>{0.3, 0.2, 0.2, 0.3, 0.3, 0.3}
                          : std::vector<double>{0.4, 0.3, 0.3};
    task.frequency = {2.0};
    c.scenario.initial_q = task.offset;
    for (std::size_t i = 0; i < c.scenario.initial_q.size(); ++i) {
      c.scenario.initial_q[i] += (i % 2 == 0 ? 0.05 : -0.05);  // an initial error on every joint
    }
    c.scenario.initial_qdot.assign(task.offset.size(), 0.0);
  }
  // Wide boxes: the best PD pairs of these arms reach down to kp ~ 1 and kd ~ 0.01, the robust
  // controller's default lower bounds (issue 21: probed with BOBYQA on instance 1).
  const int h = base == "three-link-circle" ? 2 : (base == "puma560-joints" ? 6 : 3);
  for (int j = 0; j < h; ++j) {
    c.tuner.gains.lower.insert(c.tuner.gains.lower.end(), {0.01, 1e-4});
    c.tuner.gains.upper.insert(c.tuner.gains.upper.end(), {3e4, 3e3});
  }
  if (base == "three-link-circle") {
    // J falls monotonically as kd_1 (the x coordinate's damping) → 0: fixed near that optimum,
    // not tuned (docs/tuners.md#interior-optima), as ARC's k1 is on the θ1 + θ2 = 0 task.
    c.controller.gains = {40.0, 1e-3, 40.0, 0.1};
    c.tuner.gains.names = {"kp_1", "kp_2", "kd_2"};
    c.tuner.gains.lower = {0.01, 0.01, 1e-4};
    c.tuner.gains.upper = {3e4, 3e4, 3e3};
  }
  // The paper's kind of uncertainty: each mass 10 % (payload 20 %) sinusoidally off nominal.
  const StudySetup nominal = [&] {
    Config free = c;
    free.scenario.uncertainty.kind = "none";
    free.cost.lambda = {false, 0.0};
    return BuildSetup(free);
  }();
  const ParameterVector p = nominal.scenario.system->nominal_parameters();
  c.scenario.uncertainty.kind = "sinusoid";
  auto& u = c.scenario.uncertainty.options.Table<SinusoidalUncertainty::Options>("sinusoid");
  for (Eigen::Index i = 0; i < p.size(); ++i) {
    const double a = (i + 1 == p.size() ? 0.2 : 0.1) * p[i];
    u.sin_amplitude.push_back(i % 2 == 0 ? a : 0.0);
    u.cos_amplitude.push_back(i % 2 == 0 ? 0.0 : a);
    u.frequency.push_back(0.5);
  }
  return c;
}

Config StructureOf(const std::string& base) {
  if (IsSerialArm(base)) return SerialStructureOf(base);
  Config c;
  auto box = [&c](std::vector<double> lower, std::vector<double> upper) {
    c.tuner.gains.lower = std::move(lower);
    c.tuner.gains.upper = std::move(upper);
  };
  if (base == "swinging-link" || base == "arc-swinging-5-bound") {
    c.scenario.constraint = "swinging_link";
  }
  if (base == "swinging-link") {
    c.controller.options.Table<RobustController::Options>("robust").layout = RobustController::Layout::kPerConstraint;
    box({0.1, 0.01, 0.1, 0.01}, {3e4, 3e4, 3e4, 3e4});  // [kp_1, kd_1, kp_2, kd_2]
  }
  // ARC: ε's box reaches 10^-3 (10^-4 on the swinging task), below where the adaptive ARC
  // diverged at 1 ms. A gain whose best value is 0 is fixed, not tuned (docs/tuners.md#interior-
  // optima): k1 on the θ1 + θ2 = 0 task (J falls monotonically as k1 → 0: on its lower bound in
  // 13 of 15 instances), fixed near that optimum; k2 on the swinging-link task (on its lower
  // bound in 6 of 15), kept at its configured 0.1.
  if (base == "arc" || base == "arc-swinging-5-bound") c.controller.kind = "arc";
  if (base == "arc") {
    c.controller.options.Table<ArcController::Options>("arc").k1 = 1e-3;
    c.tuner.gains.names = {"kappa", "k2", "epsilon"};
    box({0.05, 1e-3, 1e-3}, {500, 10, 10});
  }
  if (base == "arc-swinging-5-bound") {
    c.controller.options.Table<ArcController::Options>("arc").tune_P = true;
    c.tuner.gains.names = {"kappa", "k1", "epsilon", "p_1", "p_2"};
    box({1e-3, 0.01, 1e-4, 0.01, 0.01}, {500, 1000, 10, 100, 100});  // [κ, k1, ε, p_1, p_2]
  }
  return c;
}

// Instance i >= 2: what a tuner cannot know in advance, drawn from stream (problem, i).
// A serial arm's instance: each mass's sinusoid amplitude × U(0.5, 1.5) with a random phase and
// frequency × U(0.8, 1.25), the initial state ± 0.05 rad, the task's amplitudes (or radius) ×
// U(0.6, 1.4) and its frequency × U(0.8, 1.25).
void RandomiseSerialArm(Config* c, Random& rng) {
  auto& u = c->scenario.uncertainty.options.Table<SinusoidalUncertainty::Options>("sinusoid");
  for (std::size_t i = 0; i < u.frequency.size(); ++i) {
    const double a = std::hypot(u.sin_amplitude[i], u.cos_amplitude[i]) * rng.Uniform(0.5, 1.5);
    const double phase = rng.Uniform(0.0, 2 * std::numbers::pi);
    u.sin_amplitude[i] = a * std::cos(phase);
    u.cos_amplitude[i] = a * std::sin(phase);
    u.frequency[i] *= std::exp(rng.Uniform(std::log(0.8), std::log(1.25)));
  }
  for (double& q : c->scenario.initial_q) q += rng.Uniform(-0.05, 0.05);
  const double scale = rng.Uniform(0.6, 1.4);
  const double speed = std::exp(rng.Uniform(std::log(0.8), std::log(1.25)));
  if (c->scenario.constraint == "task_path") {
    auto& path = c->scenario.constraint_options.Table<TaskPathOptions>("task_path");
    path.radius_u *= scale;
    path.radius_v *= scale;
    path.frequency *= speed;
  } else {
    auto& task = c->scenario.constraint_options.Table<JointTrajectoryTaskOptions>("joint_trajectory");
    for (double& a : task.amplitude) a *= scale;
    for (double& w : task.frequency) w *= speed;
  }
}

void Randomise(Config* c, const std::string& base, int instance) {
  Random rng(StreamSeed(NameSeed(base), static_cast<std::uint64_t>(instance)));
  if (IsSerialArm(base)) return RandomiseSerialArm(c, rng);
  // The mass uncertainty: the paper's amplitudes × U(0.5, 1.5), random phase, frequency × U(0.8, 1.25).
  c->scenario.uncertainty.kind = "sinusoid";
  auto& u = c->scenario.uncertainty.options.Table<SinusoidalUncertainty::Options>("sinusoid");
  u.sin_amplitude.clear();
  u.cos_amplitude.clear();
  u.frequency.clear();
  for (double amplitude : {0.1, 0.05}) {
    const double a = amplitude * rng.Uniform(0.5, 1.5), phase = rng.Uniform(0.0, 2 * std::numbers::pi);
    u.sin_amplitude.push_back(a * std::cos(phase));
    u.cos_amplitude.push_back(a * std::sin(phase));
    u.frequency.push_back(0.5 * std::exp(rng.Uniform(std::log(0.8), std::log(1.25))));
  }
  // The initial state, and the task's amplitude and frequency.
  for (double& q : c->scenario.initial_q) q += rng.Uniform(-0.05, 0.05);
  auto& task = c->scenario.constraint_options.Table<SwingingLinkConstraint::Options>("swinging_link");
  task.amplitude *= rng.Uniform(0.6, 1.4);
  task.frequency *= std::exp(rng.Uniform(std::log(0.8), std::log(1.25)));
}

// A seeded shift of the gain box by 10^U(−0.5, 0.5) per gain, so the optimum's place in the box
// differs between instances. The start box and ρ0 stay the controller's: starts remain where
// the controller is sane (shifting them too put every start of some ARC instances into the
// diverging region), and the boxes are wide enough to hold them after any shift.
void ShiftGainBox(Config* c, const std::string& base, int instance) {
  const StudySetup s = [&] {
    Config lambda_free = *c;
    lambda_free.cost.lambda = {false, 0.0};
    return BuildSetup(lambda_free);
  }();
  Random rng(StreamSeed(NameSeed(base) ^ 0x9e3779b97f4a7c15ULL, static_cast<std::uint64_t>(instance)));
  auto& g = c->tuner.gains;
  g.lower.clear();
  g.upper.clear();
  for (int i = 0; i < s.gains.size(); ++i) {
    const double shift = std::pow(10.0, rng.Uniform(-0.5, 0.5));
    g.lower.push_back(s.gains.box.lower[i] * shift);
    g.upper.push_back(s.gains.box.upper[i] * shift);
  }
}

}  // namespace

const std::vector<BenchmarkProblem>& BenchmarkProblems() {
  static const std::vector<BenchmarkProblem> problems = MakeProblems();
  return problems;
}

const BenchmarkProblem& FindProblem(const std::string& name) {
  std::vector<std::string> names;
  for (const BenchmarkProblem& p : BenchmarkProblems()) {
    if (p.name == name) return p;
    names.push_back(p.name);
  }
  throw ConfigError(fmt::format("problem '{}' is unknown: expected one of {} (`tunebench problems`){}",
                                name, fmt::join(names, ", "), DidYouMean(name, names)));
}

int ProblemId(const std::string& name) {
  const auto& all = BenchmarkProblems();
  for (std::size_t i = 0; i < all.size(); ++i) {
    if (all[i].name == name) return static_cast<int>(i) + 1;
  }
  return 0;
}

Config BaseInstanceConfig(const BenchmarkProblem& problem, int instance) {
  if (instance < 1 || instance > 1000) {
    throw ConfigError(fmt::format("instance {} of problem '{}' is invalid: expected 1 … 1000",
                                  instance, problem.name));
  }
  Config c = StructureOf(problem.base);
  if (instance > 1) {
    Randomise(&c, problem.base, instance);
    ShiftGainBox(&c, problem.base, instance);
  }
  return c;
}

double ProblemLambda(const BenchmarkProblem& problem) {
  return ResolveLambda(BaseInstanceConfig(problem, 1)).value;
}

Config InstanceConfig(const BenchmarkProblem& problem, int instance, double lambda) {
  Config c = BaseInstanceConfig(problem, instance);
  c.cost.lambda = {false, lambda >= 0 ? lambda : ProblemLambda(problem)};
  c.noise.sigma_y = c.noise.sigma_ydot = problem.noise_sigma;
  return c;
}

SuiteSelection FindSuite(const std::string& name) {
  SuiteSelection s;
  if (name == "default") {
    for (const BenchmarkProblem& p : BenchmarkProblems()) s.problems.push_back(p.name);
    s.instances = {1, 2, 3, 4, 5};
    s.repetitions = 2;
    s.budget_per_gain = 50;
    s.budget = 300;
  } else if (name == "quick") {
    for (const BenchmarkProblem& p : BenchmarkProblems()) {
      if (p.noise_fraction == 0) s.problems.push_back(p.name);
    }
    s.instances = {1};
    s.repetitions = 2;
    s.budget = 50;
  } else if (name == "paper") {
    s.problems = {"paper", "paper-noise-low", "paper-noise-high"};
    s.instances = {1, 2, 3, 4, 5};
    s.repetitions = 5;
    s.budget = 200;
  } else {
    throw ConfigError(fmt::format("suite '{}' is unknown: expected one of {}{}", name,
                                  fmt::join(SuiteNames(), ", "), DidYouMean(name, SuiteNames())));
  }
  return s;
}

std::vector<std::string> SuiteNames() { return {"default", "quick", "paper"}; }

std::vector<int> ParseInstances(const std::string& text) {
  auto fail = [&] {
    throw ConfigError(fmt::format("--instances = \"{}\" is invalid: expected instances 1 … 1000 "
                                  "as a list and/or ranges, e.g. \"1-5\" or \"1,3,7\"",
                                  text));
  };
  std::vector<int> out;
  std::stringstream items(text);
  for (std::string item; std::getline(items, item, ',');) {
    const auto dash = item.find('-');
    auto number = [&](const std::string& s) {
      if (s.empty() || s.size() > 4 || s.find_first_not_of("0123456789") != std::string::npos) fail();
      const int v = std::stoi(s);
      if (v < 1 || v > 1000) fail();
      return v;
    };
    const int lo = number(item.substr(0, dash));
    const int hi = dash == std::string::npos ? lo : number(item.substr(dash + 1));
    if (hi < lo) fail();
    for (int i = lo; i <= hi; ++i) {
      if (std::find(out.begin(), out.end(), i) == out.end()) out.push_back(i);
    }
  }
  if (out.empty()) fail();
  return out;
}

}  // namespace tunebench
