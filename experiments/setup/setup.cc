#include "experiments/setup/setup.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "lib/control/robust_controller.h"
#include "lib/sim/cost.h"

namespace tunebench {
namespace {

std::string Repr(double v) { return fmt::format("{}", v); }
std::string List(const std::vector<double>& v) { return fmt::format("[{}]", fmt::join(v, ", ")); }
std::string List(const std::vector<std::string>& v) {
  std::vector<std::string> quoted;
  for (const auto& s : v) quoted.push_back("\"" + s + "\"");
  return fmt::format("[{}]", fmt::join(quoted, ", "));
}

[[noreturn]] void Fail(const std::string& key, const std::string& value,
                       const std::string& expected) {
  throw ConfigError(
      fmt::format("config key '{}' = {} is invalid: expected {}", key, value, expected));
}

// Experiments at the tuned gains: the untuned ones are filled in from the gain space.
class GainSpaceRunner final : public ExperimentRunner {
 public:
  GainSpaceRunner(std::shared_ptr<const Experiment> e, GainSpace gains)
      : e_(std::move(e)), gains_(std::move(gains)) {}
  int num_samples() const override { return e_->num_samples(); }
  int num_outputs() const override { return e_->num_constraints(); }
  double sample_time() const override { return e_->options().sample_time; }
  bool noisy() const override { return e_->options().noise.enabled(); }
  double output_noise_sigma() const override { return e_->options().noise.sigma_y; }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    ExperimentInput full = input;
    full.gains = gains_.Full(input.gains);
    e_->Run(full, trace);
  }

 private:
  std::shared_ptr<const Experiment> e_;
  GainSpace gains_;
};

// A registered component from its family's registry: its errors (std::invalid_argument naming
// an option of its table) become config errors naming the full key.
template <class R, class... Context>
auto MakeComponent(const std::string& kind_key, const std::string& section, const std::string& kind,
                   const Tables<R>& tables, const Context&... context) {
  if (tables.registry().Find(kind) == nullptr) {
    std::vector<std::string> names;
    for (const std::string& n : tables.registry().names()) names.push_back("\"" + n + "\"");
    Fail(kind_key, "\"" + kind + "\"", fmt::format("one of {}", fmt::join(names, ", ")));
  }
  const std::string table = tables.TableOf(kind);
  try {
    return tables.registry().Get(kind).make(tables.Get(table), context...);
  } catch (const ConfigError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw ConfigError(QualifiedError(section + "." + table, e.what()));
  }
}

// q(0) or q̇(0): one value per position of the built system.
PositionVector InitialState(const std::string& key, const std::vector<double>& values,
                            const MechanicalSystem& system) {
  if (static_cast<int>(values.size()) != system.num_positions()) {
    Fail(key, List(values),
         fmt::format("{} values, one per position of system '{}' {}", system.num_positions(),
                     system.name(), List(system.position_names())));
  }
  return Eigen::Map<const Eigen::VectorXd>(values.data(), static_cast<Eigen::Index>(values.size()));
}

Scenario BuildValidatedScenario(const Config& config) {
  const auto& s = config.scenario;
  Scenario scenario;
  scenario.name = s.constraint;
  scenario.system = MakeComponent("scenario.system", "scenario", s.system, s.system_options);
  scenario.constraint = MakeComponent("scenario.constraint", "scenario", s.constraint,
                                      s.constraint_options, scenario.system);
  scenario.uncertainty = MakeComponent("scenario.uncertainty.kind", "scenario.uncertainty",
                                       s.uncertainty.kind, s.uncertainty.options, scenario.system);
  if (scenario.constraint->num_positions() != scenario.system->num_positions()) {
    Fail("scenario.constraint", "\"" + s.constraint + "\"",
         fmt::format("a constraint for system '{}' with {} positions (it is written for {})",
                     s.system, scenario.system->num_positions(),
                     scenario.constraint->num_positions()));
  }
  scenario.q0 = InitialState("scenario.initial_q", s.initial_q, *scenario.system);
  scenario.qdot0 = InitialState("scenario.initial_qdot", s.initial_qdot, *scenario.system);
  scenario.period = s.period;
  std::string error;
  if (!scenario.IsValid(&error)) throw ConfigError(error);
  return scenario;
}

std::shared_ptr<const Controller> BuildValidatedController(const Config& config,
                                                           const Scenario& scenario) {
  return MakeComponent("controller.kind", "controller", config.controller.kind, config.controller.options,
                       ControllerContext{scenario.system, scenario.constraint});
}

SimulationOptions BuildValidatedSimulationOptions(const Config& config) {
  SimulationOptions o;
  o.sample_time = config.simulation.sample_time;
  o.mode = config.simulation.mode == "digital" ? ControlMode::kDigital : ControlMode::kContinuous;
  o.integrator = config.simulation.integrator == "rk4" ? IntegratorKind::kRk4 : IntegratorKind::kDopri5;
  o.absolute_tolerance = config.simulation.absolute_tolerance;
  o.relative_tolerance = config.simulation.relative_tolerance;
  o.velocity_bound = config.simulation.velocity_bound;
  o.noise.sigma_y = config.noise.sigma_y;
  o.noise.sigma_ydot = config.noise.sigma_ydot;
  o.noise.seed = config.noise.seed;
  std::string error;
  if (!o.IsValid(&error)) throw ConfigError(error);
  return o;
}

// One of tuner.gains' per-gain lists: empty takes the controller's, else one entry per gain.
template <class T>
std::vector<T> PerGain(const std::string& key, const std::vector<T>& given,
                       const std::vector<T>& declared, const std::vector<std::string>& names) {
  if (given.empty()) return declared;
  if (given.size() != declared.size()) {
    Fail(key, List(given),
         fmt::format("{} values, one per tuned gain {}", declared.size(), List(names)));
  }
  return given;
}

// The tuned subset, by tuner.gains.names: indices into the controller's gains.
std::vector<int> TunedIndices(const Config& config, const std::vector<GainSpec>& specs) {
  std::vector<std::string> all;
  for (const GainSpec& s : specs) all.push_back(s.name);
  std::vector<int> index;
  if (config.tuner.gains.names.empty()) {
    for (int i = 0; i < static_cast<int>(specs.size()); ++i) index.push_back(i);
    return index;
  }
  for (const std::string& name : config.tuner.gains.names) {
    const auto it = std::find(all.begin(), all.end(), name);
    if (it == all.end()) {
      Fail("tuner.gains.names", List(config.tuner.gains.names),
           fmt::format("names of controller '{}' gains, a subset of {}", config.controller.kind,
                       List(all)));
    }
    const int i = static_cast<int>(it - all.begin());
    if (std::find(index.begin(), index.end(), i) != index.end()) {
      Fail("tuner.gains.names", List(config.tuner.gains.names), "each name once");
    }
    index.push_back(i);
  }
  std::sort(index.begin(), index.end());  // the controller's order, whatever the list's
  return index;
}

// The gains of the configured controller: controller.gains, or each spec's value.
GainVector ConfiguredGains(const Config& config, const std::vector<GainSpec>& specs) {
  GainVector all(static_cast<Eigen::Index>(specs.size()));
  const auto& given = config.controller.gains;
  if (!given.empty() && given.size() != specs.size()) {
    std::vector<std::string> names;
    for (const GainSpec& s : specs) names.push_back(s.name);
    Fail("controller.gains", List(given),
         fmt::format("{} values for controller '{}': {}", specs.size(), config.controller.kind,
                     List(names)));
  }
  for (std::size_t i = 0; i < specs.size(); ++i) {
    all[static_cast<Eigen::Index>(i)] = given.empty() ? specs[i].value : given[i];
  }
  return all;
}

void CheckBox(const GainBox& box, const std::string& lower_key, const std::string& upper_key) {
  for (int i = 0; i < box.size(); ++i) {
    const bool log = box.is_log(i);
    if (!(box.lower[i] < box.upper[i] && (!log || box.lower[i] > 0))) {
      Fail(lower_key + " / " + upper_key,
           fmt::format("[{}, {}] for gain '{}'", Repr(box.lower[i]), Repr(box.upper[i]),
                       box.name(i)),
           fmt::format("{}lower < upper{}", log ? "0 < " : "",
                       log ? " (a log-scale gain; set tuner.gains.scale to \"linear\" for "
                             "bounds <= 0)"
                           : ""));
    }
  }
}

}  // namespace

GainVector GainSpace::Full(const GainVector& tuned) const {
  GainVector full = all_gains;
  for (int i = 0; i < tuned.size() && i < size(); ++i) full[index[static_cast<std::size_t>(i)]] = tuned[i];
  return full;
}

Scenario BuildScenario(const Config& config) {
  Validate(config);
  return BuildValidatedScenario(config);
}

SimulationOptions BuildSimulationOptions(const Config& config) {
  Validate(config);
  return BuildValidatedSimulationOptions(config);
}

std::shared_ptr<const Controller> BuildController(const Config& config, const Scenario& scenario) {
  Validate(config);
  return BuildValidatedController(config, scenario);
}

std::unique_ptr<Tuner> MakeTuner(const std::string& name, const Config& config,
                                 const std::string& key) {
  return MakeComponent(key, "tuner", name, config.tuner.options);
}

std::unique_ptr<Tuner> MakeTunerFor(const std::string& name, const Config& config,
                                    const GainBox& box, const std::string& key) {
  auto tuner = MakeTuner(name, config, key);
  if (box.size() == 0) {
    throw ConfigError(fmt::format(
        "controller.kind = \"{}\" has no gains to tune (tunebench simulate --controller {} "
        "--print-gains): tune a controller with gains, e.g. \"robust\" or \"arc\"",
        config.controller.kind, config.controller.kind));
  }
  std::string error;
  if (!tuner->Accepts(box, &error)) {
    throw ConfigError(fmt::format("tuner '{}' cannot tune this problem: {}", name, error));
  }
  return tuner;
}

GainSpace BuildGainSpace(const Config& config, const Controller& controller) {
  const std::vector<GainSpec> specs = controller.gain_specs();
  const auto& g = config.tuner.gains;
  GainSpace space;
  space.all_gains = ConfiguredGains(config, specs);
  space.index = TunedIndices(config, specs);
  std::vector<double> lower, upper, start_lower, start_upper, initial;
  std::vector<std::string> scale;
  for (int i : space.index) {
    const GainSpec& s = specs[static_cast<std::size_t>(i)];
    space.names.push_back(s.name);
    space.units.push_back(s.unit);
    lower.push_back(s.lower);
    upper.push_back(s.upper);
    start_lower.push_back(s.start_lower);
    start_upper.push_back(s.start_upper);
    scale.push_back(s.log_scale ? "log" : "linear");
    initial.push_back(space.all_gains[i]);
  }
  const auto& n = space.names;
  lower = PerGain("tuner.gains.lower", g.lower, lower, n);
  upper = PerGain("tuner.gains.upper", g.upper, upper, n);
  scale = PerGain("tuner.gains.scale", g.scale, scale, n);
  start_lower = PerGain("tuner.gains.start_lower", g.start_lower, start_lower, n);
  start_upper = PerGain("tuner.gains.start_upper", g.start_upper, start_upper, n);
  initial = PerGain("tuner.initial_gains", config.tuner.initial_gains, initial, n);
  auto to_vector = [](const std::vector<double>& v) {
    return GainVector(Eigen::Map<const Eigen::VectorXd>(v.data(), static_cast<Eigen::Index>(v.size())));
  };
  for (GainBox* box : {&space.box, &space.start}) {
    box->names = space.names;
    for (const std::string& s : scale) box->log_scale.push_back(s == "log");
  }
  space.box.lower = to_vector(lower);
  space.box.upper = to_vector(upper);
  space.start.lower = to_vector(start_lower);
  space.start.upper = to_vector(start_upper);
  space.initial = to_vector(initial);
  CheckBox(space.box, "tuner.gains.lower", "tuner.gains.upper");
  for (int i = 0; i < space.size(); ++i) {
    if (!(space.start.lower[i] <= space.start.upper[i] && space.start.lower[i] >= space.box.lower[i] &&
          space.start.upper[i] <= space.box.upper[i] && (!space.start.is_log(i) || space.start.lower[i] > 0))) {
      Fail("tuner.gains.start_lower / start_upper",
           fmt::format("[{}, {}] for gain '{}'", Repr(space.start.lower[i]),
                       Repr(space.start.upper[i]), n[static_cast<std::size_t>(i)]),
           fmt::format("a start box inside the gain box [{}, {}]", Repr(space.box.lower[i]),
                       Repr(space.box.upper[i])));
    }
  }
  // Every point of the box must be gains the controller accepts (a linear box reaching kp <= 0
  // would otherwise pass here and fail every experiment). Validity is per gain and an interval,
  // so the two corners decide.
  for (const auto& [corner, key] : {std::pair{&space.box.lower, "tuner.gains.lower"},
                                    std::pair{&space.box.upper, "tuner.gains.upper"}}) {
    std::string why;
    if (!controller.ValidateGains(space.Full(*corner), &why)) {
      Fail(key, List(std::vector<double>(corner->data(), corner->data() + corner->size())),
           fmt::format("a gain box of gains controller '{}' accepts: {}", controller.name(), why));
    }
  }
  // ρ0 from the controller's configured gains may lie outside the box (simulate at any gains);
  // tuning from it then fails in Tuner::Tune. A ρ0 given for tuning must lie inside.
  if (!config.tuner.initial_gains.empty() && !space.box.Contains(space.initial)) {
    Fail("tuner.initial_gains", List(initial),
         fmt::format("gains inside the gain box {} – {} of {}", List(lower), List(upper), List(n)));
  }
  std::string error;
  if (!controller.ValidateGains(space.all_gains, &error)) {
    throw ConfigError("config key 'controller.gains' is invalid: " + error);
  }
  return space;
}

LambdaChoice ResolveLambda(const Config& config) {
  LambdaChoice choice;
  if (!config.cost.lambda.calibrated) {
    choice.value = config.cost.lambda.value;
    choice.how = fmt::format("cost.lambda = {} (given)", Repr(choice.value));
    return choice;
  }
  // The criterion belongs to the scenario: calibrated on the paper's controller, noise-free,
  // whatever controller is tuned and whatever noise the experiments carry.
  // (docs/cost.md: λ is defined by the paper's [kP, kD] law, so it names that controller.)
  Config calibration = config;
  calibration.noise.sigma_y = calibration.noise.sigma_ydot = 0;
  calibration.controller.kind = "robust";
  calibration.controller.options.Table<RobustController::Options>("robust").layout =
      RobustController::Layout::kShared;
  calibration.controller.gains = config.cost.calibration_gains;
  const Scenario scenario = BuildValidatedScenario(calibration);
  const Experiment experiment(scenario, BuildValidatedController(calibration, scenario),
                              BuildValidatedSimulationOptions(calibration));
  ExperimentInput input;
  input.gains = Eigen::Map<const Eigen::VectorXd>(config.cost.calibration_gains.data(), 2);
  const Trace trace = experiment.Run(input);
  if (!trace.status.ok()) {
    throw ConfigError(fmt::format(
        "cost.lambda = \"calibrated\" failed: the calibration experiment at cost.calibration_gains "
        "= [{}, {}] did not complete ({})",
        Repr(input.gains[0]), Repr(input.gains[1]), trace.status.message));
  }
  const CostParts parts = ComputeCostParts(trace);
  const double target = config.cost.calibration_target;
  choice.value = (target - parts.tracking) / parts.effort;
  choice.calibrated = true;
  choice.tracking = parts.tracking;
  choice.effort = parts.effort;
  if (!(choice.value >= 0) || !std::isfinite(choice.value)) {
    Fail("cost.calibration_target", Repr(target),
         fmt::format("a value >= the tracking part {} of J at the calibration gains, so that "
                     "λ = (target − tracking)/effort >= 0",
                     Repr(parts.tracking)));
  }
  if (choice.value > kMaxLambda) {  // a tiny effort part: J would be dominated by rounding
    Fail("cost.calibration_target", Repr(target),
         fmt::format("a target that calibrates λ <= {:g}; it gives λ = {} (effort part {} at the "
                     "calibration gains)",
                     kMaxLambda, Repr(choice.value), Repr(parts.effort)));
  }
  choice.how = fmt::format(
      "calibrated: λ = (J_target − J_track)/J_effort = ({} − {:.6g})/{:.6g} so that "
      "J([{}, {}]) = {} (robust controller, noise-free)",
      Repr(target), parts.tracking, parts.effort, Repr(input.gains[0]), Repr(input.gains[1]),
      Repr(target));
  return choice;
}

void CheckSetup(const Config& config) {
  Validate(config);
  const Scenario scenario = BuildValidatedScenario(config);
  const auto controller = BuildValidatedController(config, scenario);
  BuildGainSpace(config, *controller);
}

StudySetup BuildSetup(const Config& config) {
  StudySetup s;
  s.config = config;
  Validate(config);  // once: the pieces below take the validated config
  s.scenario = BuildValidatedScenario(config);
  s.controller = BuildValidatedController(config, s.scenario);
  s.gains = BuildGainSpace(config, *s.controller);
  s.simulation = BuildValidatedSimulationOptions(config);
  SimulationOptions clean = s.simulation;
  clean.noise = NoiseOptions{};
  s.experiment = std::make_shared<const Experiment>(s.scenario, s.controller, s.simulation);
  s.clean_experiment = s.noisy() ? std::make_shared<const Experiment>(s.scenario, s.controller, clean)
                                 : s.experiment;
  s.runner = std::make_shared<GainSpaceRunner>(s.experiment, s.gains);
  s.clean_runner = s.noisy() ? std::make_shared<GainSpaceRunner>(s.clean_experiment, s.gains)
                             : s.runner;
  s.lambda = ResolveLambda(config);
  return s;
}

Problem StudySetup::MakeProblem(int budget) const { return Problem(runner, lambda.value, gains.box, budget); }

std::shared_ptr<const ExperimentRunner> StudySetup::RunnerWithNoiseSeed(std::uint64_t seed) const {
  if (!noisy()) return runner;
  SimulationOptions o = simulation;
  o.noise.seed = seed;
  return std::make_shared<GainSpaceRunner>(
      std::make_shared<const Experiment>(scenario, controller, o), gains);
}

Trace StudySetup::RunClean(const GainVector& tuned) const {
  ExperimentInput input;
  input.gains = tuned.size() == 0 ? gains.initial : tuned;
  Trace trace;
  clean_runner->Run(input, &trace);
  return trace;
}

double StudySetup::CleanJ(const GainVector& tuned) const {
  const Trace trace = RunClean(tuned);
  return trace.status.ok() ? ComputeCost(trace, lambda.value)
                           : std::numeric_limits<double>::infinity();
}

}  // namespace tunebench
