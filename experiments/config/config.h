// The configuration of an experiment, as read from and written to TOML.
//
// A fixed core (the experiment's period and initial state, the simulation, the noise, the cost,
// the tuner's budget and gain space, compare's protocol) with in-class defaults equal to the
// paper's scenario (docs/model.md), and one `kind` per component family — system, constraint,
// uncertainty, controller, tuner — with one options table per registered kind. The tables come
// from the components' own declarations (lib/components/components.h, tuners/registry.h):
// nothing here names a component or repeats a default. One visitor (VisitConfig) lists every
// key once: the reader, the writer, the documentation of the default file (`tunebench simulate
// --print-config`), validation messages and run ids all walk it, so they cannot disagree.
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

#include "lib/components/components.h"
#include "lib/core/options.h"
#include "tuners/registry.h"
#include "tuners/tuner.h"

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

// At most `max_chars` bytes of `text` for a message (never cutting a UTF-8 character): longer
// text is cut and ends with "... (N bytes in all)", so a 900 KB value is never echoed whole.
std::string ShortenForMessage(std::string_view text, std::size_t max_chars = 200);

// The deepest nesting a TOML input may have — dotted key parts, table headers' parts, arrays and
// inline tables, counted together — checked before toml++ sees the text (its parser recurses per
// level: 50 000 levels in a 100 KB file would overflow the stack).
inline constexpr int kMaxTomlNesting = 64;
// Throws ConfigError ("<source>:<line>: ... nested N levels deep ...: expected at most 64")
// when `text` nests deeper than kMaxTomlNesting. Strings and comments are skipped.
void CheckTomlNesting(std::string_view text, const std::string& source);

// cost.lambda: a number >= 0, or "calibrated".
struct LambdaSetting {
  bool calibrated = true;
  double value = 0.0;  // used when !calibrated
};

// The first registered entry of `table` (its defaults); std::logic_error when none declares it.
template <class R>
const AnyOptions& TableDefaults(const R& registry, const std::string& table) {
  for (const auto& e : registry.entries()) {
    if (e.table == table) return e.defaults;
  }
  throw std::logic_error(registry.family() + " table '" + table + "' is not registered");
}

// The options tables of one component family in a config: every registered table, filled from
// the registry's defaults on first access (so a component registered after a Config was made —
// a test's toy controller — still has its table).
template <class R>
class Tables {
 public:
  // Every table registered so far, at its defaults: a Config read or written from several
  // threads then never inserts (only a table registered later is added on first access).
  explicit Tables(R& (*registry)()) : registry_(registry) {
    for (const auto* entry : registry_().tables()) tables_.Ensure(entry->table, entry->defaults);
  }

  const R& registry() const { return registry_(); }
  // A table typed by its declared options: config.controller.options.Table<ArcController::Options>("arc").
  template <class O>
  O& Table(const std::string& table) {
    return Ensure(table).template As<O>();
  }
  template <class O>
  const O& Table(const std::string& table) const {
    return Get(table).template As<O>();
  }
  // The table kind `kind` reads ("" when the kind is not registered: Validate says so).
  std::string TableOf(const std::string& kind) const {
    const auto* e = registry().Find(kind);
    return e == nullptr ? std::string() : e->table;
  }
  AnyOptions& Ensure(const std::string& table) {
    return tables_.Ensure(table, TableDefaults(registry(), table));
  }
  const AnyOptions& Get(const std::string& table) const {
    const AnyOptions* o = tables_.Find(table);
    return o != nullptr ? *o : TableDefaults(registry(), table);
  }

 private:
  R& (*registry_)();
  OptionTables tables_;
};

struct Config {
  struct Tuner {
    std::string kind = "ift";                  // a registered tuner
    Tables<TunerRegistry> options{&Tuners};    // [tuner.<table>]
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
    std::string system = "two_link";                       // a registered system
    Tables<SystemRegistry> system_options{&Systems};       // [scenario.<table>]
    std::string constraint = "link2_horizontal";           // a registered constraint
    Tables<ConstraintRegistry> constraint_options{&Constraints};  // [scenario.<table>]
    std::vector<double> initial_q = {0.15, -0.2};  // one per position of the system
    std::vector<double> initial_qdot = {0.0, 0.0};
    double period = 4.0 * std::numbers::pi;
    struct Uncertainty {
      std::string kind = "paper";                          // a registered uncertainty model
      Tables<UncertaintyRegistry> options{&Uncertainties};  // [scenario.uncertainty.<table>]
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
    std::string kind = "robust";                       // a registered controller
    Tables<ControllerRegistry> options{&Controllers};  // [controller.<table>]
    std::vector<double> gains;  // the gains it runs with untuned; [] = each gain's declared value
  } controller;

  struct Cost {
    LambdaSetting lambda;
    double calibration_target = 2.52;  // the paper's J(ρ0) (docs/cost.md)
    std::vector<double> calibration_gains = {40.0, 0.1};
  } cost;
};

// The tables of one family, each registered table under `section` ("controller" →
// [controller.robust], [controller.arc], ...). With `active_only` only the chosen kind's table
// (what run ids and instance keys hash: an unused table changes nothing).
template <class Visitor, class R>
void VisitTables(Visitor& v, const std::string& section, const std::string& kind,
                 Tables<R>& tables, bool active_only) {
  const std::string active = tables.TableOf(kind);
  for (const auto* entry : tables.registry().tables()) {
    if (active_only && entry->table != active) continue;
    std::vector<std::string> users;
    for (const auto& e : tables.registry().entries()) {
      if (e.table == entry->table) users.push_back(e.name);
    }
    std::string doc = entry->description;
    if (users.size() > 1) {
      doc = "options of " + users.front();
      for (std::size_t i = 1; i < users.size(); ++i) doc += ", " + users[i];
    }
    const std::string name = section + "." + entry->table;
    v.Section(name, doc);
    PrefixedOptionVisitor<Visitor> prefixed(v, name);
    tables.Ensure(entry->table).Visit(prefixed);
  }
}

// The keys, one visitor per section. Each entry: dotted key, pointer to the field, and its
// documentation; components' options come from their own VisitFields.
template <class Visitor>
void VisitScenario(Visitor& v, Config& c, bool active_only) {
  auto& s = c.scenario;
  v.Section("scenario", "The plant, the task and one experiment's period (docs/model.md, docs/model.md#servo-constraints, docs/simulation.md).");
  v.Field("scenario.system", &s.system, "mechanical system: `tunebench components` lists them");
  v.Field("scenario.constraint", &s.constraint, "servo constraint (the task): `tunebench components`");
  v.Field("scenario.initial_q", &s.initial_q, "q(0) [rad], one per position of the system");
  v.Field("scenario.initial_qdot", &s.initial_qdot, "q̇(0) [rad/s], one per position");
  v.Field("scenario.period", &s.period, "Tp [s]: one experiment covers [0, Tp); default 4π");
  v.Section("scenario.uncertainty", "True parameters p(t) against the nominal p̄ (docs/model.md).");
  v.Field("scenario.uncertainty.kind", &s.uncertainty.kind,
          "uncertainty model: `tunebench components` lists them");
  VisitTables(v, "scenario", s.system, s.system_options, active_only);
  VisitTables(v, "scenario", s.constraint, s.constraint_options, active_only);
  VisitTables(v, "scenario.uncertainty", s.uncertainty.kind, s.uncertainty.options, active_only);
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
void VisitController(Visitor& v, Config& c, bool active_only) {
  v.Section("controller", "The controller under test (docs/controller.md).");
  v.Field("controller.kind", &c.controller.kind, "controller: `tunebench components` lists them");
  v.Field("controller.gains", &c.controller.gains,
          "the controller's gains in its order (`tunebench simulate --print-gains`); [] = each "
          "gain's configured value in the controller's table");
  VisitTables(v, "controller", c.controller.kind, c.controller.options, active_only);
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
void VisitTuner(Visitor& v, Config& c, bool active_only) {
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
  VisitTables(v, "tuner", t.kind, t.options, active_only);
}

// Every key once: the reader, the writer, the canonical form and the documentation all walk it.
// `active_only`: only the chosen kinds' tables (the canonical form of run ids).
template <class Visitor>
void VisitConfig(Visitor& v, Config& c, bool active_only = false) {
  VisitScenario(v, c, active_only);
  VisitSimulation(v, c);
  VisitController(v, c, active_only);
  VisitCost(v, c);
  VisitCompare(v, c);
  VisitTuner(v, c, active_only);
}

// Reads TOML text (`source` names it in messages). Keys not given keep their defaults. Unknown
// keys, wrong types and invalid values throw ConfigError naming the key, value and expectation.
Config ParseConfig(const std::string& toml_text, const std::string& source);
Config LoadConfig(const std::string& path);
// The whole configuration as TOML, every key with its documentation; ParseConfig reads it back
// to the same Config (numbers are written in shortest round-trip form).
std::string ToToml(const Config& config);

// Validates every value of `config` that needs no model: the core's ranges, every family's kind
// (registered) and every table (its own IsValid, message prefixed with the table's section);
// throws ConfigError. What depends on the built objects (sizes against the system, the gain
// space) is checked by experiments/setup's CheckSetup before anything runs.
void Validate(const Config& config);

// The effective values in a canonical form: one "key = value" line per key of the core and of
// the chosen kinds' tables, sorted, numbers in shortest round-trip form, no documentation. What
// run ids hash.

// A component's error message ("amplitude = nan is invalid: ...", or one that already starts
// with the table: "tuner.nlopt.initial_step = 0 ...") as a config error naming the full key.
std::string QualifiedError(const std::string& section, const std::string& message);
std::string CanonicalValues(const Config& config);

}  // namespace tunebench
