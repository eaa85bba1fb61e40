// The configuration of an experiment, as read from and written to TOML.
//
// Plain data with in-class defaults equal to the paper's scenario (docs/model.md), and one visitor
// (VisitConfig) that lists every key once: the reader, the writer and the documentation of the
// default file (`tunebench simulate --print-config`) all walk it, so they cannot disagree.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "tuners/bo/bo_tuner.h"
#include "tuners/ceres/ceres_tuner.h"
#include "tuners/ift/ift_tuner.h"
#include "tuners/nlopt/nlopt_tuner.h"
#include "tuners/pagmo/pagmo_tuner.h"
#include "tuners/random_search/random_search_tuner.h"
#include "tuners/spsa/spsa_tuner.h"

namespace tunebench {

// Upper limits of every size that drives memory or time, checked by Validate (and LoadConfig)
// with a message naming the key, the value and the limit. Each is far above any sensible use.
//   config file                        <= 1 MiB
//   N = floor(scenario.period / simulation.sample_time)   <= 1e7 samples per experiment
//   tuner.budget                       <= 1e6 experiments per tuning run
//   tuner.max_iterations               <= 1e6
//   compare.budget                     <= 1e6 experiments per run
//   compare.repetitions                <= 1e4
//   compare.grid_points                <= 2000 per axis (grid_points² experiments)
//   compare.budgets                    integers in [1, 1e9]
//   cost.lambda, cost.calibration_target   <= 1e12 (so J stays finite at valid gains)
inline constexpr std::size_t kMaxConfigFileBytes = std::size_t{1} << 20;
inline constexpr double kMaxSamplesPerExperiment = 1e7;
inline constexpr int kMaxTunerBudget = 1000000;
inline constexpr int kMaxIterations = 1000000;
inline constexpr int kMaxCompareBudget = 1000000;
inline constexpr int kMaxCompareRepetitions = 10000;
inline constexpr int kMaxGridPoints = 2000;
inline constexpr double kMaxCompareBudgetsEntry = 1e9;
inline constexpr double kMaxLambda = 1e12;

// Bad user input: the message names the key, the value and what was expected.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// cost.lambda: a number >= 0, or "calibrated".
struct LambdaSetting {
  bool calibrated = true;
  double value = 0.0;  // used when !calibrated
};

struct Config {
  struct Tuner {
    std::string kind = "ift";
    std::vector<double> initial_gains;  // ρ0; [] = the controller's configured gains
    int max_iterations = TuneOptions::kTunerDefault;  // < 0: the tuner's own (ift: 8)
    int budget = 1000;
    double step_tolerance = 0.0;
    std::uint64_t seed = 0;
    // The gain space: which of the controller's gains are tuned, in what box, on what scale, and
    // where random starts are drawn. Every [] takes the controller's declaration.
    struct Gains {
      std::vector<std::string> names;
      std::vector<double> lower, upper;
      std::vector<std::string> scale;  // "log" | "linear" per gain
      std::vector<double> start_lower, start_upper;
    } gains;
    // Each tuner's options, declared once in its Options struct (VisitFields).
    IftTuner::Options ift;
    NloptTuner::Options nlopt;  // algorithm: from tuner.kind
    CeresTuner::Options ceres;  // method: from tuner.kind
    SpsaTuner::Options spsa;
    RandomSearchTuner::Options random;
    PagmoTuner::Options pagmo;  // algorithm: from tuner.kind
    BoTuner::Options bo;
  } tuner;

  struct Compare {  // `tunebench compare`: tuners × repetitions on one budget
    std::vector<std::string> tuners;  // empty: every registered tuner
    int repetitions = 15;
    int budget = 300;
    std::uint64_t seed = 0;
    double noise_fraction = 0.05;  // --noise: σ = this × RMS(y) at ρ0
    std::vector<double> targets = {1e-1, 1e-2, 1e-3};
    std::vector<double> budgets = {10, 30, 100, 300};
    int grid_points = 40;
  } compare;

  struct Scenario {
    std::string system = "two_link";
    std::string constraint = "link2_horizontal";
    std::vector<double> initial_q = {0.15, -0.2};
    std::vector<double> initial_qdot = {0.0, 0.0};
    double period = 4.0 * std::numbers::pi;
    struct TwoLink {
      double l1 = 1.0, l2 = 2.0, g = 9.8, m1 = 1.0, m2 = 0.5;
    } two_link;
    struct SwingingLink {
      double amplitude = 0.5, frequency = 0.5;
    } swinging_link;
    struct Uncertainty {
      std::string kind = "paper";
      std::vector<double> sin_amplitude, cos_amplitude, frequency;  // kind = "sinusoid"
      std::vector<double> offsets;                                  // kind = "constant"
      std::vector<double> bounds;                                   // kind = "random"
      std::uint64_t seed = 0;                                       // kind = "random"
    } uncertainty;
  } scenario;

  struct Simulation {
    double sample_time = 1e-3;
    std::string mode = "digital";
    std::string integrator = "rk4";
    double absolute_tolerance = 1e-10;
    double relative_tolerance = 1e-10;
    double velocity_bound = 1e3;
  } simulation;

  struct Noise {
    double sigma_y = 0.0;
    double sigma_ydot = 0.0;
    std::uint64_t seed = 0;
  } noise;

  struct Controller {
    std::string kind = "robust";
    std::vector<double> gains;  // the gains it runs with untuned; [] = each gain's value below
    double kp = 40.0;
    double kd = 0.1;
    struct Robust {
      std::string layout = "shared";  // "shared" [kp, kd] | "per_constraint" [kp_1, kd_1, …]
    } robust;
    struct Arc {  // the ARC reconstruction's defaults for the two-link example (docs/arc.md)
      std::vector<double> P;  // h × h row-major; empty = identity
      double kappa = 5.0, k1 = 1.0, k2 = 0.1, alpha0 = 0.1, epsilon = 0.1;
      double box_factor = 10.0;
      bool tune_P = false;
    } arc;
  } controller;

  struct Cost {
    LambdaSetting lambda;
    double calibration_target = 2.52;  // the paper's J(ρ0) (docs/cost.md)
    std::vector<double> calibration_gains = {40.0, 0.1};
  } cost;
};

// Hands a tuner's VisitFields(v) keys under a section ("step_a" → "tuner.ift.step_a").
template <class Visitor>
struct PrefixedVisitor {
  Visitor& v;
  std::string prefix;
  template <class T>
  void Field(std::string_view key, T* value, std::string_view doc) {
    v.Field(prefix + "." + std::string(key), value, doc);
  }
  template <class E>
  void Choice(std::string_view key, E* value, const std::vector<std::pair<std::string, E>>& choices,
              std::string_view doc) {
    v.Choice(prefix + "." + std::string(key), value, choices, doc);
  }
};

template <class Visitor, class Options>
void VisitTunerOptions(Visitor& v, const std::string& section, std::string_view doc,
                       Options& options) {
  v.Section(section, doc);
  PrefixedVisitor<Visitor> prefixed{v, section};
  options.VisitFields(prefixed);
}

// The keys, one visitor per section. Each entry: dotted key, pointer to the field, and its
// documentation; tuners' options come from their own VisitFields.
template <class Visitor>
void VisitScenario(Visitor& v, Config& c) {
  auto& s = c.scenario;
  v.Section("scenario", "The plant, the task and one experiment's period (docs/model.md, docs/model.md#servo-constraints, docs/simulation.md).");
  v.Field("scenario.system", &s.system, "mechanical system: \"two_link\"");
  v.Field("scenario.constraint", &s.constraint,
          "servo constraint: \"link2_horizontal\" (θ1 + θ2 = 0) or \"swinging_link\" (h = 2)");
  v.Field("scenario.initial_q", &s.initial_q, "q(0) [rad]");
  v.Field("scenario.initial_qdot", &s.initial_qdot, "q̇(0) [rad/s]");
  v.Field("scenario.period", &s.period, "Tp [s]: one experiment covers [0, Tp); default 4π");
  v.Section("scenario.two_link", "Two-link manipulator (paper Table 1): nominal masses.");
  v.Field("scenario.two_link.l1", &s.two_link.l1, "length of link 1 [m]");
  v.Field("scenario.two_link.l2", &s.two_link.l2, "length of link 2 [m]");
  v.Field("scenario.two_link.g", &s.two_link.g, "gravitational acceleration [m/s²]");
  v.Field("scenario.two_link.m1", &s.two_link.m1, "nominal tip mass of link 1 [kg]");
  v.Field("scenario.two_link.m2", &s.two_link.m2, "nominal tip mass of link 2 [kg]");
  v.Section("scenario.swinging_link", "θ1 − amplitude·sin(frequency·t) = 0 and θ1 + θ2 = 0.");
  v.Field("scenario.swinging_link.amplitude", &s.swinging_link.amplitude, "[rad]");
  v.Field("scenario.swinging_link.frequency", &s.swinging_link.frequency, "[rad/s]");
  v.Section("scenario.uncertainty", "True parameters p(t) against the nominal p̄ (docs/model.md).");
  v.Field("scenario.uncertainty.kind", &s.uncertainty.kind,
          "\"paper\" (Δm1 = 0.1 sin(t/2), Δm2 = 0.05 cos(t/2)), \"none\", \"sinusoid\", "
          "\"constant\" or \"random\"");
  v.Field("scenario.uncertainty.sin_amplitude", &s.uncertainty.sin_amplitude,
          "sinusoid: Δp_i = sin_amplitude_i sin(frequency_i t) + cos_amplitude_i cos(frequency_i t)");
  v.Field("scenario.uncertainty.cos_amplitude", &s.uncertainty.cos_amplitude, "sinusoid");
  v.Field("scenario.uncertainty.frequency", &s.uncertainty.frequency, "sinusoid [rad/s]");
  v.Field("scenario.uncertainty.offsets", &s.uncertainty.offsets, "constant: Δp_i");
  v.Field("scenario.uncertainty.bounds", &s.uncertainty.bounds,
          "random: Δp_i uniform in [−bounds_i, bounds_i], drawn once from seed");
  v.Field("scenario.uncertainty.seed", &s.uncertainty.seed, "random: seed of the draw");
}

template <class Visitor>
void VisitSimulation(Visitor& v, Config& c) {
  auto& sim = c.simulation;
  v.Section("simulation", "How an experiment is simulated (docs/simulation.md).");
  v.Field("simulation.sample_time", &sim.sample_time, "T [s]; N = floor(period / T)");
  v.Field("simulation.mode", &sim.mode,
          "\"digital\" (ZOH: τ_k held over [t_k, t_k+1)) or \"continuous\" (law inside the ODE)");
  v.Field("simulation.integrator", &sim.integrator,
          "\"rk4\" (one classic RK4 step per sample) or \"dopri5\" (adaptive, per sample)");
  v.Field("simulation.absolute_tolerance", &sim.absolute_tolerance, "dopri5 only");
  v.Field("simulation.relative_tolerance", &sim.relative_tolerance, "dopri5 only");
  v.Field("simulation.velocity_bound", &sim.velocity_bound,
          "|q̇_i| above this ends the run as diverged [rad/s]");

  v.Section("noise", "Measurement noise on β1 and β2; experiment i draws stream (seed, i).");
  v.Field("noise.sigma_y", &c.noise.sigma_y, "σ1: standard deviation on β1 [rad]");
  v.Field("noise.sigma_ydot", &c.noise.sigma_ydot, "σ2: standard deviation on β2 [rad/s]");
  v.Field("noise.seed", &c.noise.seed, "seed of all noise streams");
}

template <class Visitor>
void VisitController(Visitor& v, Config& c) {
  v.Section("controller", "The controller under test (docs/controller.md).");
  v.Field("controller.kind", &c.controller.kind,
          "\"robust\" (τ = μ1 + K w, gains kp, kd), \"nominal\" (τ = μ1) or \"arc\" (Chen's "
          "adaptive robust controller, gains kappa, k1, k2, epsilon)");
  v.Field("controller.gains", &c.controller.gains,
          "the controller's gains in its order (`tunebench simulate --print-gains`); [] = each "
          "gain's configured value (kp, kd or controller.arc.*)");
  v.Field("controller.kp", &c.controller.kp, "kP > 0 (robust; every constraint's kp_j)");
  v.Field("controller.kd", &c.controller.kd, "kD > 0 (robust; every constraint's kd_j)");
  v.Section("controller.robust", "The robust controller's gain layout.");
  v.Field("controller.robust.layout", &c.controller.robust.layout,
          "\"shared\" (ρ = [kp, kd], the paper's) or \"per_constraint\" (ρ = [kp_1, kd_1, …, "
          "kp_h, kd_h])");
  auto& arc = c.controller.arc;
  v.Section("controller.arc", "Chen's ARC, a reconstruction (docs/arc.md): parameters.");
  v.Field("controller.arc.P", &arc.P, "P (h × h, row-major, symmetric positive definite); [] = I");
  v.Field("controller.arc.kappa", &arc.kappa, "κ > 0 (gain)");
  v.Field("controller.arc.k1", &arc.k1, "adaptation gain k1 > 0 (gain)");
  v.Field("controller.arc.k2", &arc.k2, "leakage k2 > 0 (gain)");
  v.Field("controller.arc.alpha0", &arc.alpha0, "α̂(0) > 0 (fixed)");
  v.Field("controller.arc.epsilon", &arc.epsilon,
          "boundary layer ε > 0 (gain; ≤ 0.01 is unstable when sampled at T = 1e-3)");
  v.Field("controller.arc.box_factor", &arc.box_factor,
          "default tuning box of each gain: [value / f, value × f], f > 1");
  v.Field("controller.arc.tune_P", &arc.tune_P,
          "also tune P's diagonal: gains p_1 … p_h (P then diagonal, its diagonal the default)");
}

template <class Visitor>
void VisitCost(Visitor& v, Config& c) {
  v.Section("cost", "J = 1/(2N) Σ (‖ỹ_k‖² + λ‖w_k‖²) (docs/cost.md).");
  v.Field("cost.lambda", &c.cost.lambda,
          "a number >= 0, or \"calibrated\": the λ with J(calibration_gains) = "
          "calibration_target (J is affine in λ)");
  v.Field("cost.calibration_target", &c.cost.calibration_target,
          "J at calibration_gains that the calibrated λ reproduces (the paper's 2.52)");
  v.Field("cost.calibration_gains", &c.cost.calibration_gains, "[kP, kD] of the calibration");
}

template <class Visitor>
void VisitCompare(Visitor& v, Config& c) {
  auto& cmp = c.compare;
  v.Section("compare", "`tunebench compare`: tuners × repetitions × budget.");
  v.Field("compare.tuners", &cmp.tuners, "tuner names; [] = every registered tuner");
  v.Field("compare.repetitions", &cmp.repetitions, "repetitions per tuner, >= 1");
  v.Field("compare.budget", &cmp.budget, "experiments per run, >= 1");
  v.Field("compare.seed", &cmp.seed,
          "repetition r starts log-uniformly in tuner.gains' start box from stream (seed, r)");
  v.Field("compare.noise_fraction", &cmp.noise_fraction,
          "with --noise: σ1 = σ2 = noise_fraction × RMS(y) at ρ0");
  v.Field("compare.targets", &cmp.targets, "normalised-gap targets of the fixed-target view");
  v.Field("compare.budgets", &cmp.budgets, "budgets of the fixed-budget view");
  v.Field("compare.grid_points", &cmp.grid_points,
          "ground-truth grid points per axis of a two-gain problem, >= 3 (n gains: multi-start)");
}

template <class Visitor>
void VisitTuner(Visitor& v, Config& c) {
  auto& t = c.tuner;
  v.Section("tuner", "The tuner and what it may spend (docs/ift.md).");
  v.Field("tuner.kind", &t.kind, "tuner name from the registry: `tunebench tuners` lists them");
  v.Field("tuner.initial_gains", &t.initial_gains,
          "ρ0, one value per tuned gain; [] = the controller's configured gains");
  v.Field("tuner.max_iterations", &t.max_iterations,
          "iterations (gain updates), >= 0; -1 = the tuner's default (ift: 8; the others stop "
          "on the budget)");
  v.Field("tuner.budget", &t.budget, "experiments the tuner may run, >= 1");
  v.Field("tuner.step_tolerance", &t.step_tolerance,
          "stop when ‖Δρ‖ <= tol (‖ρ‖ + tol); 0 disables");
  v.Field("tuner.seed", &t.seed, "seed of stochastic tuners");
  v.Section("tuner.gains", "The gain space; every [] takes the controller's declaration "
                           "(`tunebench simulate --print-gains`).");
  v.Field("tuner.gains.names", &t.gains.names,
          "the gains to tune, a subset of the controller's (the others keep their configured "
          "values); [] = all");
  v.Field("tuner.gains.lower", &t.gains.lower, "lower bounds, one per tuned gain");
  v.Field("tuner.gains.upper", &t.gains.upper, "upper bounds, one per tuned gain");
  v.Field("tuner.gains.scale", &t.gains.scale,
          "\"log\" (searched as log ρ; needs lower > 0) or \"linear\", one per tuned gain");
  v.Field("tuner.gains.start_lower", &t.gains.start_lower,
          "lower corner of the box random starts are drawn from (log-uniformly)");
  v.Field("tuner.gains.start_upper", &t.gains.start_upper, "upper corner of the start box");
  VisitTunerOptions(v, "tuner.ift", "IFT Gauss–Newton: ρ ← Π(ρ − γ_k R⁻¹ est∇J), γ_k = step_a / "
                    "k^step_p (docs/ift.md).", t.ift);
  VisitTunerOptions(v, "tuner.nlopt", "NLopt derivative-free tuners (tuner.kind = "
                    "\"nlopt-ln_bobyqa\", ...).", t.nlopt);
  VisitTunerOptions(v, "tuner.ceres", "Ceres least squares on the 2N residuals (\"ceres-lm\", "
                    "\"ceres-dogleg\").", t.ceres);
  VisitTunerOptions(v, "tuner.spsa", "SPSA in log gains, Spall's gains a_k = a/(k+1+A)^alpha, "
                    "c_k = c/(k+1)^gamma.", t.spsa);
  VisitTunerOptions(v, "tuner.random", "Log-uniform random search in the box: the floor.", t.random);
  VisitTunerOptions(v, "tuner.pagmo", "pagmo2 population tuners in log gains (\"pagmo-cmaes\" with "
                    "IPOP restarts, \"pagmo-xnes\", \"pagmo-sade\", \"pagmo-pso\"); one generation "
                    "per iteration.", t.pagmo);
  VisitTunerOptions(v, "tuner.bo", "Bayesian optimisation (\"bo\"): GP (Matérn 5/2, ARD) on log J "
                    "over log gains, EI or LCB.", t.bo);
}

// Every key once: the reader, the writer, the canonical form and the documentation all walk it.
template <class Visitor>
void VisitConfig(Visitor& v, Config& c) {
  VisitScenario(v, c);
  VisitSimulation(v, c);
  VisitController(v, c);
  VisitCost(v, c);
  VisitCompare(v, c);
  VisitTuner(v, c);
}

// Reads TOML text (`source` names it in messages). Keys not given keep their defaults. Unknown
// keys, wrong types and invalid values throw ConfigError naming the key, value and expectation.
Config ParseConfig(const std::string& toml_text, const std::string& source);
Config LoadConfig(const std::string& path);
// The whole configuration as TOML, every key with its documentation; ParseConfig reads it back
// to the same Config (numbers are written in shortest round-trip form).
std::string ToToml(const Config& config);

// Validates every value of `config` that needs no model (ranges, names, sizes, every tuner's
// options); throws ConfigError. What depends on the controller (the gain space) is checked by
// experiments/setup's CheckSetup before anything runs.
void Validate(const Config& config);

// The effective values in a canonical form: one "key = value" line per key, sorted, numbers
// in shortest round-trip form, no documentation. What run ids hash.
std::string CanonicalValues(const Config& config);

}  // namespace tunebench
