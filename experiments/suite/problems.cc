#include "experiments/suite/problems.h"

#include <cmath>
#include <numbers>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "experiments/setup/setup.h"
#include "lib/core/random.h"

namespace tunebench {
namespace {

constexpr double kNoiseLow = 0.01, kNoiseHigh = 0.05;  // fractions of RMS(y) at ρ0

std::uint64_t NameSeed(const std::string& name) { return Fnv1a64(name); }

std::vector<BenchmarkProblem> MakeProblems() {
  const std::vector<BenchmarkProblem> bases = {
      {"paper", "paper", "the paper's robust controller [kp, kd] on θ1 + θ2 = 0 (instance 1 is the paper's set-up)", 2, 0},
      {"swinging-link", "swinging-link", "robust controller with one PD pair per constraint on the time-varying h = 2 task", 4, 0},
      {"arc", "arc", "Chen's adaptive robust controller [κ, k1, k2, ε] on θ1 + θ2 = 0 (non-smooth, a diverging region)", 4, 0},
      {"arc-swinging-6", "arc-swinging-6", "ARC with P's diagonal [κ, k1, k2, ε, p_1, p_2] on the h = 2 swinging-link task", 6, 0},
  };
  std::vector<BenchmarkProblem> all = bases;
  for (const auto& [suffix, fraction] : {std::pair{"-noise-low", kNoiseLow}, std::pair{"-noise-high", kNoiseHigh}}) {
    for (const BenchmarkProblem& b : bases) {
      all.push_back({b.name + suffix, b.name,
                     fmt::format("{}, measurement noise σ = {:g} % of RMS(y) at ρ0", b.description,
                                 100 * fraction),
                     b.dimension, fraction});
    }
  }
  return all;
}

// The problem's structure on instance 1: controller, task, gain layout.
Config StructureOf(const std::string& base) {
  Config c;
  if (base == "swinging-link" || base == "arc-swinging-6") {
    c.scenario.constraint = "swinging_link";
  }
  if (base == "swinging-link") c.controller.robust.layout = "per_constraint";
  if (base == "arc" || base == "arc-swinging-6") c.controller.kind = "arc";
  if (base == "arc-swinging-6") c.controller.arc.tune_P = true;
  return c;
}

// Instance i >= 2: what a tuner cannot know in advance, drawn from stream (problem, i).
void Randomise(Config* c, const std::string& base, int instance) {
  Random rng(StreamSeed(NameSeed(base), static_cast<std::uint64_t>(instance)));
  // The mass uncertainty: the paper's amplitudes × U(0.5, 1.5), random phase, frequency × U(0.8, 1.25).
  auto& u = c->scenario.uncertainty;
  u.kind = "sinusoid";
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
  c->scenario.swinging_link.amplitude *= rng.Uniform(0.6, 1.4);
  c->scenario.swinging_link.frequency *= std::exp(rng.Uniform(std::log(0.8), std::log(1.25)));
}

// A seeded shift of the gain box (and its start box and ρ0) by 10^U(−0.5, 0.5) per gain.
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
  g.start_lower.clear();
  g.start_upper.clear();
  c->tuner.initial_gains.clear();
  for (int i = 0; i < s.gains.size(); ++i) {
    const double shift = std::pow(10.0, rng.Uniform(-0.5, 0.5));
    g.lower.push_back(s.gains.box.lower[i] * shift);
    g.upper.push_back(s.gains.box.upper[i] * shift);
    g.start_lower.push_back(s.gains.start.lower[i] * shift);
    g.start_upper.push_back(s.gains.start.upper[i] * shift);
    c->tuner.initial_gains.push_back(s.gains.initial[i] * shift);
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
  throw ConfigError(fmt::format("problem '{}' is unknown: expected one of {} (`tunebench problems`)",
                                name, fmt::join(names, ", ")));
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
  if (problem.noise_fraction > 0) {
    const StudySetup clean = BuildSetup(c);
    const Trace t = clean.RunClean();
    if (!t.status.ok()) {
      throw ConfigError(fmt::format("problem '{}' instance {}: the experiment at ρ0 that sets the "
                                    "noise level did not complete ({})",
                                    problem.name, instance, t.status.message));
    }
    const double sigma = problem.noise_fraction * std::sqrt(t.y.squaredNorm() / t.y.size());
    c.noise.sigma_y = c.noise.sigma_ydot = sigma;
  }
  return c;
}

SuiteSelection FindSuite(const std::string& name) {
  SuiteSelection s;
  if (name == "default") {
    for (const BenchmarkProblem& p : BenchmarkProblems()) s.problems.push_back(p.name);
    s.instances = {1, 2, 3};
    s.repetitions = 2;
    s.budget = 100;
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
    throw ConfigError(fmt::format("suite '{}' is unknown: expected one of {}", name,
                                  fmt::join(SuiteNames(), ", ")));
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
