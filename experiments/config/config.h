// The configuration of an experiment, as read from and written to TOML.
//
// Plain data with in-class defaults equal to the paper's scenario (SPEC §4), and one visitor
// (VisitConfig) that lists every key once: the reader, the writer and the documentation of the
// default file (`tunebench simulate --print-config`) all walk it, so they cannot disagree.
#pragma once

#include <cstdint>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <vector>

#include "lib/control/controller.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "tuners/problem.h"

namespace tunebench {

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
    std::vector<double> initial_gains = {40.0, 0.1};  // ρ0 (SPEC §9)
    int max_iterations = 8;
    int budget = 1000;
    double step_tolerance = 0.0;
    std::uint64_t seed = 0;
    std::vector<double> box_kp = {1.0, 1000.0};
    std::vector<double> box_kd = {0.01, 100.0};
    struct Ift {
      // 10^-0.5: the best of `tunebench reproduce --calibrate`'s scan against the paper's
      // reported iteration-8 point (see the reproduction REPORT.md).
      double step_a = 0.31622776601683794;
      int step_p = 2;
      bool gauss_newton = true;
      double regularization = 0.0;
      double injection_scale = 1.0;
      std::string gradient = "corrected";
      std::string third_experiment = "auto";
    } ift;
    struct Nlopt {  // tuner.kind = "nlopt-<algorithm>"
      bool log_gains = true;
      double initial_step = 0.1;
      double xtol_rel = 1e-6;
      double ftol_rel = 0.0;
    } nlopt;
    struct Ceres {  // tuner.kind = "ceres-lm" | "ceres-dogleg"
      double relative_step = 1e-7;  // from the measured gradient check (tuners/ceres/ceres_tuner.h)
      bool central_differences = false;
      bool log_gains = true;
      double function_tolerance = 1e-6;
      double gradient_tolerance = 1e-10;
      double parameter_tolerance = 1e-8;
    } ceres;
    struct Spsa {
      double a = 0.0;           // <= 0: automatic, first step ≈ first_step
      double first_step = 0.5;  // log units; 0.5 converged far faster than 0.1 in the tests
      double c = 0.1;
      double A = -1.0;          // < 0: 0.1 × budget/2
      double alpha = 0.602;
      double gamma = 0.101;
      double max_log_step = 1.0;
      bool measure_J = false;
    } spsa;
    struct RandomSearch {
      bool include_initial = true;
    } random;
  } tuner;

  struct Compare {  // `tunebench compare`: tuners × repetitions on one budget
    std::vector<std::string> tuners;  // empty: every registered tuner
    int repetitions = 15;
    int budget = 300;
    std::vector<double> start_box_kp = {20.0, 80.0};  // ρ0 log-uniform in this box
    std::vector<double> start_box_kd = {0.05, 0.2};
    std::uint64_t seed = 0;
    double noise_fraction = 0.05;  // --noise: σ = this × RMS(y) at the paper's ρ0
    std::vector<double> targets = {1e-1, 1e-2, 1e-3};
    std::vector<double> budgets = {10, 30, 100, 300};
    int grid_points = 60;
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
    double kp = 40.0;
    double kd = 0.1;
    struct Arc {  // ../shared/ARC.md defaults for the two-link example
      std::vector<double> P;  // h × h row-major; empty = identity
      double kappa = 5.0, k1 = 1.0, k2 = 0.1, alpha0 = 0.1, epsilon = 0.1;
    } arc;
  } controller;

  struct Cost {
    LambdaSetting lambda;
    double calibration_target = 2.52;  // the paper's J(ρ0) (SPEC §9)
    std::vector<double> calibration_gains = {40.0, 0.1};
  } cost;
};

// One entry per key: dotted key, pointer to the field, and its documentation.
template <class Visitor>
void VisitConfig(Visitor& v, Config& c) {
  auto& s = c.scenario;
  v.Section("scenario", "The plant, the task and one experiment's period (SPEC §1, §2, §4).");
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
  v.Section("scenario.uncertainty", "True parameters p(t) against the nominal p̄ (SPEC §1).");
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

  auto& sim = c.simulation;
  v.Section("simulation", "How an experiment is simulated (SPEC §4).");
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

  v.Section("controller", "The controller under test (SPEC §3).");
  v.Field("controller.kind", &c.controller.kind,
          "\"robust\" (τ = μ1 + K w, gains kp, kd), \"nominal\" (τ = μ1) or \"arc\" (Chen's "
          "adaptive robust controller, [controller.arc])");
  v.Field("controller.kp", &c.controller.kp, "kP > 0 (robust)");
  v.Field("controller.kd", &c.controller.kd, "kD > 0 (robust)");
  auto& arc = c.controller.arc;
  v.Section("controller.arc", "Chen's ARC, a reconstruction (ARC.md): parameters.");
  v.Field("controller.arc.P", &arc.P, "P (h × h, row-major, symmetric positive definite); [] = I");
  v.Field("controller.arc.kappa", &arc.kappa, "κ > 0");
  v.Field("controller.arc.k1", &arc.k1, "adaptation gain k1 > 0");
  v.Field("controller.arc.k2", &arc.k2, "leakage k2 > 0");
  v.Field("controller.arc.alpha0", &arc.alpha0, "α̂(0) > 0");
  v.Field("controller.arc.epsilon", &arc.epsilon,
          "boundary layer ε > 0 (≤ 0.01 is unstable when sampled at T = 1e-3)");

  v.Section("cost", "J = 1/(2N) Σ (‖ỹ_k‖² + λ‖w_k‖²) (SPEC §5).");
  v.Field("cost.lambda", &c.cost.lambda,
          "a number >= 0, or \"calibrated\": the λ with J(calibration_gains) = "
          "calibration_target (J is affine in λ)");
  v.Field("cost.calibration_target", &c.cost.calibration_target,
          "J at calibration_gains that the calibrated λ reproduces (the paper's 2.52)");
  v.Field("cost.calibration_gains", &c.cost.calibration_gains, "[kP, kD] of the calibration");

  auto& cmp = c.compare;
  v.Section("compare", "`tunebench compare`: tuners × repetitions × budget (SPEC §7).");
  v.Field("compare.tuners", &cmp.tuners, "tuner names; [] = every registered tuner");
  v.Field("compare.repetitions", &cmp.repetitions, "repetitions per tuner, >= 1");
  v.Field("compare.budget", &cmp.budget, "experiments per run, >= 1");
  v.Field("compare.start_box_kp", &cmp.start_box_kp, "ρ0's kP is log-uniform in [lo, hi]");
  v.Field("compare.start_box_kd", &cmp.start_box_kd, "ρ0's kD is log-uniform in [lo, hi]");
  v.Field("compare.seed", &cmp.seed, "repetition r uses streams of (seed, r)");
  v.Field("compare.noise_fraction", &cmp.noise_fraction,
          "with --noise: σ1 = σ2 = noise_fraction × RMS(y) at tuner.initial_gains");
  v.Field("compare.targets", &cmp.targets, "normalised-gap targets of the fixed-target view");
  v.Field("compare.budgets", &cmp.budgets, "budgets of the fixed-budget view");
  v.Field("compare.grid_points", &cmp.grid_points, "ground-truth grid points per axis, >= 3");

  auto& t = c.tuner;
  v.Section("tuner", "The tuner and what it may spend (SPEC §6–7).");
  v.Field("tuner.kind", &t.kind, "tuner name from the registry: `tunebench tuners` lists them");
  v.Field("tuner.initial_gains", &t.initial_gains, "ρ0 = [kP, kD]");
  v.Field("tuner.max_iterations", &t.max_iterations, "iterations (gain updates), >= 0");
  v.Field("tuner.budget", &t.budget, "experiments the tuner may run, >= 1");
  v.Field("tuner.step_tolerance", &t.step_tolerance,
          "stop when ‖Δρ‖ <= tol (‖ρ‖ + tol); 0 disables");
  v.Field("tuner.seed", &t.seed, "seed of stochastic tuners");
  v.Field("tuner.box_kp", &t.box_kp, "[lower, upper] of kP");
  v.Field("tuner.box_kd", &t.box_kd, "[lower, upper] of kD");
  v.Section("tuner.ift", "IFT Gauss–Newton: ρ ← Π(ρ − γ_k R⁻¹ est∇J), γ_k = step_a / k^step_p.");
  v.Field("tuner.ift.step_a", &t.ift.step_a, "a > 0");
  v.Field("tuner.ift.step_p", &t.ift.step_p, "p ∈ {0, 1, 2}; 2 is the paper's");
  v.Field("tuner.ift.gauss_newton", &t.ift.gauss_newton, "true: R from (44); false: R = I");
  v.Field("tuner.ift.regularization", &t.ift.regularization, "δ >= 0: use R + δI");
  v.Field("tuner.ift.injection_scale", &t.ift.injection_scale,
          "s > 0: experiment 2 injects r = −s·y¹ (1 is the paper's)");
  v.Field("tuner.ift.gradient", &t.ift.gradient,
          "\"corrected\" (SPEC §6) or \"paper\" (the printed (40)–(41), for ablation)");
  v.Field("tuner.ift.third_experiment", &t.ift.third_experiment,
          "\"auto\" (exactly when noisy), \"always\" or \"never\" (biased under noise)");
  v.Section("tuner.nlopt", "NLopt derivative-free tuners (tuner.kind = \"nlopt-ln_bobyqa\", ...).");
  v.Field("tuner.nlopt.log_gains", &t.nlopt.log_gains, "optimise over log ρ in the log box");
  v.Field("tuner.nlopt.initial_step", &t.nlopt.initial_step, "fraction of the box width, (0, 1]");
  v.Field("tuner.nlopt.xtol_rel", &t.nlopt.xtol_rel, "relative x tolerance >= 0");
  v.Field("tuner.nlopt.ftol_rel", &t.nlopt.ftol_rel, "relative f tolerance >= 0");
  v.Section("tuner.ceres", "Ceres least squares on the 2N residuals (\"ceres-lm\", \"ceres-dogleg\").");
  v.Field("tuner.ceres.relative_step", &t.ceres.relative_step,
          "difference step as a fraction of ρ (1e-7: the measured best forward step)");
  v.Field("tuner.ceres.central_differences", &t.ceres.central_differences,
          "1 + 4 experiments per Jacobian instead of 1 + 2 (use relative_step ≈ 1e-6)");
  v.Field("tuner.ceres.log_gains", &t.ceres.log_gains, "solve in log ρ");
  v.Field("tuner.ceres.function_tolerance", &t.ceres.function_tolerance, "Ceres |ΔJ|/J tolerance");
  v.Field("tuner.ceres.gradient_tolerance", &t.ceres.gradient_tolerance, "Ceres gradient tolerance");
  v.Field("tuner.ceres.parameter_tolerance", &t.ceres.parameter_tolerance, "Ceres step tolerance");
  v.Section("tuner.spsa", "SPSA in log gains, Spall's gains a_k = a/(k+1+A)^alpha, c_k = c/(k+1)^gamma.");
  v.Field("tuner.spsa.a", &t.spsa.a, "a; <= 0 chooses it so the first step is about first_step");
  v.Field("tuner.spsa.first_step", &t.spsa.first_step, "first step in log units, > 0");
  v.Field("tuner.spsa.c", &t.spsa.c, "perturbation size c in log units, > 0");
  v.Field("tuner.spsa.A", &t.spsa.A, "stability constant A; < 0: 0.1 × budget/2");
  v.Field("tuner.spsa.alpha", &t.spsa.alpha, "α ∈ (0, 1]");
  v.Field("tuner.spsa.gamma", &t.spsa.gamma, "γ ∈ [0, 1)");
  v.Field("tuner.spsa.max_log_step", &t.spsa.max_log_step, "cap on each step coordinate, > 0");
  v.Field("tuner.spsa.measure_J", &t.spsa.measure_J, "also measure J at each iterate (1 more experiment)");
  v.Section("tuner.random", "Log-uniform random search in the box: the floor.");
  v.Field("tuner.random.include_initial", &t.random.include_initial, "the first sample is ρ0");
}

// Reads TOML text (`source` names it in messages). Keys not given keep their defaults. Unknown
// keys, wrong types and invalid values throw ConfigError naming the key, value and expectation.
Config ParseConfig(const std::string& toml_text, const std::string& source);
Config LoadConfig(const std::string& path);
// The whole configuration as TOML, every key with its documentation; ParseConfig reads it back
// to the same Config (numbers are written in shortest round-trip form).
std::string ToToml(const Config& config);

// Validates every value of `config` (ranges, names, sizes); throws ConfigError.
void Validate(const Config& config);

// Builders: the config's pieces as library objects. Each validates what it reads.
Scenario BuildScenario(const Config& config);
SimulationOptions BuildSimulationOptions(const Config& config);
std::shared_ptr<const Controller> BuildController(const Config& config, const Scenario& scenario);
std::shared_ptr<const Controller> BuildArcController(const Config& config, const Scenario& scenario);
GainVector BuildGains(const Config& config, const Controller& controller);
// tuner.box_kp × tuner.box_kd and tuner.initial_gains.
GainBox BuildGainBox(const Config& config);
GainVector BuildInitialGains(const Config& config);

// λ of the criterion: the configured number, or the calibrated value (one experiment at
// cost.calibration_gains with the configured scenario and simulation, robust controller).
struct LambdaChoice {
  double value = 0.0;
  bool calibrated = false;
  double tracking = 0.0, effort = 0.0;  // parts of J at the calibration gains (when calibrated)
  std::string how;                      // one sentence for reports
};
LambdaChoice ResolveLambda(const Config& config);

}  // namespace tunebench
