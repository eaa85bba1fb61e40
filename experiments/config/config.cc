#include "experiments/config/config.h"

#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include "lib/control/arc_controller.h"
#include "lib/control/robust_controller.h"
#include "lib/model/two_link_constraints.h"
#include "lib/model/two_link_manipulator.h"
#include "lib/model/uncertainty.h"
#include "lib/sim/cost.h"

namespace tunebench {
namespace {

std::string Repr(double v) { return fmt::format("{}", v); }

std::string NodeRepr(const toml::node& node) {
  std::ostringstream s;
  node.visit([&s](const auto& n) {
    if constexpr (toml::is_string<decltype(n)>) {
      s << '"' << n.get() << '"';
    } else {
      s << n;
    }
  });
  std::string text = s.str();
  if (text.size() > 60) text = text.substr(0, 57) + "...";
  return text;
}

std::string TypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string: return "string";
    case toml::node_type::integer: return "integer";
    case toml::node_type::floating_point: return "number";
    case toml::node_type::boolean: return "boolean";
    case toml::node_type::array: return "array";
    case toml::node_type::table: return "table";
    default: return "date/time";
  }
}

[[noreturn]] void Fail(const std::string& key, const std::string& value,
                       const std::string& expected) {
  throw ConfigError(
      fmt::format("config key '{}' = {} is invalid: expected {}", key, value, expected));
}

// Reads each visited key from a parsed TOML table, then rejects every key it did not visit.
class TomlReader {
 public:
  TomlReader(const toml::table& root, std::string source) : root_(root), source_(std::move(source)) {}

  void Section(std::string_view name, std::string_view) { sections_.insert(std::string(name)); }

  void Field(std::string_view key, double* value, std::string_view) {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    if (const auto v = node->value<double>(); v && !node->is_boolean()) {
      *value = *v;
    } else {
      WrongType(key, *node, "a number");
    }
  }
  void Field(std::string_view key, std::string* value, std::string_view) {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    if (const auto* s = node->as_string()) {
      *value = s->get();
    } else {
      WrongType(key, *node, "a string");
    }
  }
  void Field(std::string_view key, bool* value, std::string_view) {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    const auto* b = node->as_boolean();
    if (b == nullptr) WrongType(key, *node, "true or false");
    *value = b->get();
  }
  void Field(std::string_view key, int* value, std::string_view) {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    const auto* i = node->as_integer();
    if (i == nullptr) WrongType(key, *node, "an integer");
    if (i->get() < -1000000000LL || i->get() > 1000000000LL) {
      Fail(std::string(key), NodeRepr(*node), "an integer of magnitude <= 1e9");
    }
    *value = static_cast<int>(i->get());
  }
  void Field(std::string_view key, std::uint64_t* value, std::string_view) {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    const auto* i = node->as_integer();
    if (i == nullptr) WrongType(key, *node, "an integer >= 0");
    if (i->get() < 0) Fail(std::string(key), NodeRepr(*node), "an integer >= 0");
    *value = static_cast<std::uint64_t>(i->get());
  }
  void Field(std::string_view key, std::vector<double>* value, std::string_view) {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    const auto* array = node->as_array();
    if (array == nullptr) WrongType(key, *node, "an array of numbers");
    value->clear();
    for (const toml::node& element : *array) {
      const auto v = element.value<double>();
      if (!v || element.is_boolean()) WrongType(key, *node, "an array of numbers");
      value->push_back(*v);
    }
  }
  void Field(std::string_view key, std::vector<std::string>* value, std::string_view) {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    const auto* array = node->as_array();
    if (array == nullptr) WrongType(key, *node, "an array of strings");
    value->clear();
    for (const toml::node& element : *array) {
      const auto* s = element.as_string();
      if (s == nullptr) WrongType(key, *node, "an array of strings");
      value->push_back(s->get());
    }
  }
  void Field(std::string_view key, LambdaSetting* value, std::string_view) {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    if (const auto* s = node->as_string()) {
      if (s->get() != "calibrated") Fail(std::string(key), NodeRepr(*node), "a number >= 0 or \"calibrated\"");
      *value = LambdaSetting{true, 0.0};
    } else if (const auto v = node->value<double>(); v && !node->is_boolean()) {
      *value = LambdaSetting{false, *v};
    } else {
      WrongType(key, *node, "a number >= 0 or \"calibrated\"");
    }
  }

  // Every key in the file must be one that was visited.
  void RejectUnknownKeys() const { Walk(root_, ""); }

 private:
  const toml::node* Find(std::string_view key) {
    known_.insert(std::string(key));
    return root_.at_path(key).node();
  }

  [[noreturn]] void WrongType(std::string_view key, const toml::node& node,
                              const std::string& expected) const {
    throw ConfigError(fmt::format("{}: config key '{}' = {} is a {}: expected {}", source_, key,
                                  NodeRepr(node), TypeName(node), expected));
  }

  void Walk(const toml::table& table, const std::string& prefix) const {
    for (const auto& [k, node] : table) {
      const std::string path = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
      if (node.is_table() && sections_.count(path)) {
        Walk(*node.as_table(), path);
      } else if (!known_.count(path)) {
        std::vector<std::string> siblings;
        for (const std::string& key : known_) {
          if (key.rfind(prefix.empty() ? "" : prefix + ".", 0) == 0 &&
              key.find('.', prefix.empty() ? 0 : prefix.size() + 1) == std::string::npos) {
            siblings.push_back(key);
          }
        }
        for (const std::string& section : sections_) {
          if (section.rfind(prefix.empty() ? "" : prefix + ".", 0) == 0 &&
              section.find('.', prefix.empty() ? 0 : prefix.size() + 1) == std::string::npos) {
            siblings.push_back("[" + section + "]");
          }
        }
        throw ConfigError(fmt::format("{}: unknown config key '{}' = {}: expected one of {}",
                                      source_, path, NodeRepr(node),
                                      fmt::join(siblings, ", ")));
      }
    }
  }

  const toml::table& root_;
  std::string source_;
  std::set<std::string> known_;
  std::set<std::string> sections_;
};

// Writes each visited key as TOML, with its documentation as a comment.
class TomlWriter {
 public:
  void Section(std::string_view name, std::string_view doc) {
    out_ << "\n[" << name << "]\n# " << doc << "\n";
    section_ = std::string(name);
  }
  void Field(std::string_view key, const double* v, std::string_view doc) {
    Line(key, Number(*v), doc);
  }
  void Field(std::string_view key, const std::string* v, std::string_view doc) {
    Line(key, Quote(*v), doc);
  }
  void Field(std::string_view key, const bool* v, std::string_view doc) {
    Line(key, *v ? "true" : "false", doc);
  }
  void Field(std::string_view key, const int* v, std::string_view doc) {
    Line(key, fmt::format("{}", *v), doc);
  }
  void Field(std::string_view key, const std::uint64_t* v, std::string_view doc) {
    Line(key, fmt::format("{}", *v), doc);
  }
  void Field(std::string_view key, const std::vector<double>* v, std::string_view doc) {
    std::vector<std::string> items;
    for (double x : *v) items.push_back(Number(x));
    Line(key, fmt::format("[{}]", fmt::join(items, ", ")), doc);
  }
  void Field(std::string_view key, const std::vector<std::string>* v, std::string_view doc) {
    std::vector<std::string> items;
    for (const std::string& x : *v) items.push_back(Quote(x));
    Line(key, fmt::format("[{}]", fmt::join(items, ", ")), doc);
  }
  void Field(std::string_view key, const LambdaSetting* v, std::string_view doc) {
    Line(key, v->calibrated ? std::string("\"calibrated\"") : Number(v->value), doc);
  }
  std::string str() const { return out_.str(); }

 private:
  static std::string Number(double x) {
    if (std::isnan(x)) return "nan";
    if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
    std::string s = fmt::format("{}", x);
    if (s.find_first_of(".eE") == std::string::npos) s += ".0";  // keep it a TOML float
    return s;
  }
  static std::string Quote(const std::string& s) {
    std::string q = "\"";
    for (char c : s) {
      if (c == '"' || c == '\\') q += '\\';
      q += c;
    }
    return q + "\"";
  }
  void Line(std::string_view key, const std::string& value, std::string_view doc) {
    const std::string name(key.substr(section_.size() + 1));
    out_ << name << " = " << value << "  # " << doc << "\n";
  }
  std::ostringstream out_;
  std::string section_;
};

// The writer takes const pointers; VisitConfig hands out mutable ones.
struct ConstWriterAdapter {
  TomlWriter& writer;
  void Section(std::string_view n, std::string_view d) { writer.Section(n, d); }
  template <class T>
  void Field(std::string_view key, T* v, std::string_view doc) {
    writer.Field(key, static_cast<const T*>(v), doc);
  }
};

void RequireOneOf(const std::string& key, const std::string& value,
                  const std::vector<std::string>& allowed) {
  for (const auto& a : allowed) {
    if (value == a) return;
  }
  std::vector<std::string> quoted;
  for (const auto& a : allowed) quoted.push_back("\"" + a + "\"");
  Fail(key, "\"" + value + "\"", "one of " + fmt::format("{}", fmt::join(quoted, ", ")));
}

void RequirePositive(const std::string& key, double v) {
  if (!(std::isfinite(v) && v > 0)) Fail(key, Repr(v), "a finite number > 0");
}
void RequireNonNegative(const std::string& key, double v) {
  if (!(std::isfinite(v) && v >= 0)) Fail(key, Repr(v), "a finite number >= 0");
}
void RequireFiniteVector(const std::string& key, const std::vector<double>& v, std::size_t size) {
  if (v.size() != size) {
    Fail(key, fmt::format("[{}]", fmt::join(v, ", ")), fmt::format("an array of {} numbers", size));
  }
  for (double x : v) {
    if (!std::isfinite(x)) Fail(key, fmt::format("[{}]", fmt::join(v, ", ")), "finite numbers");
  }
}

}  // namespace

Config ParseConfig(const std::string& toml_text, const std::string& source) {
  toml::table root;
  try {
    root = toml::parse(toml_text, source);
  } catch (const toml::parse_error& e) {
    const auto& where = e.source().begin;
    throw ConfigError(fmt::format("{}:{}:{}: TOML syntax error: {}", source, where.line,
                                  where.column, e.description()));
  }
  Config config;
  TomlReader reader(root, source);
  VisitConfig(reader, config);
  reader.RejectUnknownKeys();
  try {
    Validate(config);
  } catch (const ConfigError& e) {
    throw ConfigError(source + ": " + e.what());
  }
  return config;
}

Config LoadConfig(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(fmt::format("cannot read config file '{}'", path));
  std::stringstream buffer;
  buffer << in.rdbuf();
  return ParseConfig(buffer.str(), path);
}

std::string ToToml(const Config& config) {
  TomlWriter writer;
  ConstWriterAdapter adapter{writer};
  VisitConfig(adapter, const_cast<Config&>(config));  // the adapter only reads
  return "# tunebench configuration (every key, with its default or effective value)\n" +
         writer.str();
}

void Validate(const Config& c) {
  const auto& s = c.scenario;
  RequireOneOf("scenario.system", s.system, {"two_link"});
  RequireOneOf("scenario.constraint", s.constraint, {"link2_horizontal", "swinging_link"});
  const std::size_t n = 2;
  RequireFiniteVector("scenario.initial_q", s.initial_q, n);
  RequireFiniteVector("scenario.initial_qdot", s.initial_qdot, n);
  RequirePositive("scenario.period", s.period);
  RequirePositive("scenario.two_link.l1", s.two_link.l1);
  RequirePositive("scenario.two_link.l2", s.two_link.l2);
  RequirePositive("scenario.two_link.g", s.two_link.g);
  RequirePositive("scenario.two_link.m1", s.two_link.m1);
  RequirePositive("scenario.two_link.m2", s.two_link.m2);
  if (!std::isfinite(s.swinging_link.amplitude)) {
    Fail("scenario.swinging_link.amplitude", Repr(s.swinging_link.amplitude), "a finite number");
  }
  RequirePositive("scenario.swinging_link.frequency", s.swinging_link.frequency);
  const auto& u = s.uncertainty;
  RequireOneOf("scenario.uncertainty.kind", u.kind, {"paper", "none", "sinusoid", "constant", "random"});
  if (u.kind == "sinusoid") {
    RequireFiniteVector("scenario.uncertainty.sin_amplitude", u.sin_amplitude, n);
    RequireFiniteVector("scenario.uncertainty.cos_amplitude", u.cos_amplitude, n);
    RequireFiniteVector("scenario.uncertainty.frequency", u.frequency, n);
  } else if (u.kind == "constant") {
    RequireFiniteVector("scenario.uncertainty.offsets", u.offsets, n);
  } else if (u.kind == "random") {
    RequireFiniteVector("scenario.uncertainty.bounds", u.bounds, n);
    for (double b : u.bounds) RequireNonNegative("scenario.uncertainty.bounds", b);
  }

  const auto& sim = c.simulation;
  RequirePositive("simulation.sample_time", sim.sample_time);
  RequireOneOf("simulation.mode", sim.mode, {"digital", "continuous"});
  RequireOneOf("simulation.integrator", sim.integrator, {"rk4", "dopri5"});
  RequirePositive("simulation.absolute_tolerance", sim.absolute_tolerance);
  RequirePositive("simulation.relative_tolerance", sim.relative_tolerance);
  RequirePositive("simulation.velocity_bound", sim.velocity_bound);
  if (NumSamples(s.period, sim.sample_time) < 1) {
    Fail("simulation.sample_time", Repr(sim.sample_time),
         fmt::format("a value <= scenario.period = {}", Repr(s.period)));
  }
  RequireNonNegative("noise.sigma_y", c.noise.sigma_y);
  RequireNonNegative("noise.sigma_ydot", c.noise.sigma_ydot);
  if ((c.noise.sigma_y > 0 || c.noise.sigma_ydot > 0) && sim.mode != "digital") {
    Fail("simulation.mode", "\"" + sim.mode + "\"",
         "\"digital\" when noise.sigma_y or noise.sigma_ydot > 0 (noise is sampled)");
  }

  RequireOneOf("controller.kind", c.controller.kind, {"robust", "nominal", "arc"});
  RequirePositive("controller.kp", c.controller.kp);
  RequirePositive("controller.kd", c.controller.kd);
  const auto& arc = c.controller.arc;
  RequirePositive("controller.arc.kappa", arc.kappa);
  RequirePositive("controller.arc.k1", arc.k1);
  RequirePositive("controller.arc.k2", arc.k2);
  RequirePositive("controller.arc.alpha0", arc.alpha0);
  RequirePositive("controller.arc.epsilon", arc.epsilon);
  {
    const std::size_t h = s.constraint == "swinging_link" ? 2 : 1;
    if (!arc.P.empty()) RequireFiniteVector("controller.arc.P", arc.P, h * h);
  }

  const auto& t = c.tuner;
  RequireFiniteVector("tuner.initial_gains", t.initial_gains, 2);
  if (t.max_iterations < 0) Fail("tuner.max_iterations", std::to_string(t.max_iterations), "an integer >= 0");
  if (t.budget < 1) Fail("tuner.budget", std::to_string(t.budget), "an integer >= 1");
  RequireNonNegative("tuner.step_tolerance", t.step_tolerance);
  for (const auto& [key, box] : {std::pair{"tuner.box_kp", &t.box_kp}, std::pair{"tuner.box_kd", &t.box_kd}}) {
    RequireFiniteVector(key, *box, 2);
    if (!((*box)[0] > 0 && (*box)[0] < (*box)[1])) {
      Fail(key, fmt::format("[{}]", fmt::join(*box, ", ")), "[lower, upper] with 0 < lower < upper");
    }
  }
  const std::vector<double>* bounds[2] = {&t.box_kp, &t.box_kd};
  for (int i = 0; i < 2; ++i) {
    const double g = t.initial_gains[static_cast<std::size_t>(i)];
    if (!(g >= (*bounds[i])[0] && g <= (*bounds[i])[1])) {
      Fail("tuner.initial_gains", fmt::format("[{}]", fmt::join(t.initial_gains, ", ")),
           fmt::format("gains inside tuner.box_kp / tuner.box_kd (entry {} is outside [{}, {}])", i,
                       (*bounds[i])[0], (*bounds[i])[1]));
    }
  }
  RequirePositive("tuner.ift.step_a", t.ift.step_a);
  if (t.ift.step_p < 0 || t.ift.step_p > 2) Fail("tuner.ift.step_p", std::to_string(t.ift.step_p), "0, 1 or 2");
  RequireNonNegative("tuner.ift.regularization", t.ift.regularization);
  RequirePositive("tuner.ift.injection_scale", t.ift.injection_scale);
  RequireOneOf("tuner.ift.gradient", t.ift.gradient, {"corrected", "paper"});
  RequireOneOf("tuner.ift.third_experiment", t.ift.third_experiment, {"auto", "always", "never"});

  const auto& cmp = c.compare;
  if (cmp.repetitions < 1) Fail("compare.repetitions", std::to_string(cmp.repetitions), "an integer >= 1");
  if (cmp.budget < 1) Fail("compare.budget", std::to_string(cmp.budget), "an integer >= 1");
  if (cmp.grid_points < 3) Fail("compare.grid_points", std::to_string(cmp.grid_points), "an integer >= 3");
  for (const auto& [key, box] : {std::pair{"compare.start_box_kp", &cmp.start_box_kp},
                                 std::pair{"compare.start_box_kd", &cmp.start_box_kd}}) {
    RequireFiniteVector(key, *box, 2);
    if (!((*box)[0] > 0 && (*box)[0] <= (*box)[1])) {
      Fail(key, fmt::format("[{}]", fmt::join(*box, ", ")), "[lower, upper] with 0 < lower <= upper");
    }
  }
  if (!(cmp.start_box_kp[0] >= t.box_kp[0] && cmp.start_box_kp[1] <= t.box_kp[1] &&
        cmp.start_box_kd[0] >= t.box_kd[0] && cmp.start_box_kd[1] <= t.box_kd[1])) {
    Fail("compare.start_box_kp", fmt::format("[{}]", fmt::join(cmp.start_box_kp, ", ")),
         "start boxes inside tuner.box_kp / tuner.box_kd");
  }
  RequireNonNegative("compare.noise_fraction", cmp.noise_fraction);
  if (cmp.targets.empty()) Fail("compare.targets", "[]", "at least one target");
  for (double g : cmp.targets) RequirePositive("compare.targets", g);
  if (cmp.budgets.empty()) Fail("compare.budgets", "[]", "at least one budget");
  for (double b : cmp.budgets) {
    if (!(b >= 1 && b == std::floor(b))) Fail("compare.budgets", Repr(b), "integers >= 1");
  }

  if (!c.cost.lambda.calibrated) RequireNonNegative("cost.lambda", c.cost.lambda.value);
  RequirePositive("cost.calibration_target", c.cost.calibration_target);
  RequireFiniteVector("cost.calibration_gains", c.cost.calibration_gains, 2);
  for (double g : c.cost.calibration_gains) RequirePositive("cost.calibration_gains", g);
}

Scenario BuildScenario(const Config& config) {
  Validate(config);
  const auto& s = config.scenario;
  Scenario scenario;
  scenario.name = s.constraint;
  TwoLinkManipulator::Options arm;
  arm.l1 = s.two_link.l1;
  arm.l2 = s.two_link.l2;
  arm.g = s.two_link.g;
  arm.m1_nominal = s.two_link.m1;
  arm.m2_nominal = s.two_link.m2;
  scenario.system = std::make_shared<TwoLinkManipulator>(arm);
  if (s.constraint == "link2_horizontal") {
    scenario.constraint = std::make_shared<LinkTwoHorizontalConstraint>();
  } else {
    scenario.constraint = std::make_shared<SwingingLinkConstraint>(s.swinging_link.amplitude,
                                                                   s.swinging_link.frequency);
  }
  const auto& u = s.uncertainty;
  if (u.kind == "paper") {
    scenario.uncertainty = SinusoidalUncertainty::Paper();
  } else if (u.kind == "none") {
    scenario.uncertainty = std::make_shared<NoUncertainty>();
  } else if (u.kind == "sinusoid") {
    std::vector<SinusoidalUncertainty::Term> terms;
    for (std::size_t i = 0; i < u.frequency.size(); ++i) {
      terms.push_back({u.sin_amplitude[i], u.cos_amplitude[i], u.frequency[i]});
    }
    scenario.uncertainty = std::make_shared<SinusoidalUncertainty>(std::move(terms));
  } else if (u.kind == "constant") {
    scenario.uncertainty = std::make_shared<ConstantOffsetUncertainty>(u.offsets);
  } else {
    scenario.uncertainty = MakeRandomOffsetUncertainty(u.bounds, u.seed);
  }
  scenario.q0 = Eigen::Map<const Eigen::VectorXd>(s.initial_q.data(), 2);
  scenario.qdot0 = Eigen::Map<const Eigen::VectorXd>(s.initial_qdot.data(), 2);
  scenario.period = s.period;
  std::string error;
  if (!scenario.IsValid(&error)) throw ConfigError(error);
  return scenario;
}

SimulationOptions BuildSimulationOptions(const Config& config) {
  Validate(config);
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

std::shared_ptr<const Controller> BuildController(const Config& config, const Scenario& scenario) {
  Validate(config);
  // To add a controller: implement lib/control/Controller and add its name here and in Validate.
  if (config.controller.kind == "robust") return std::make_shared<RobustController>(scenario.system);
  if (config.controller.kind == "arc") return BuildArcController(config, scenario);
  return std::make_shared<NominalController>(scenario.system);
}

std::shared_ptr<const Controller> BuildArcController(const Config& config,
                                                     const Scenario& scenario) {
  const auto& c = config.controller.arc;
  ArcController::Options o;
  o.kappa = c.kappa;
  o.k1 = c.k1;
  o.k2 = c.k2;
  o.alpha0 = c.alpha0;
  o.epsilon = c.epsilon;
  const int h = scenario.constraint->num_constraints();
  if (!c.P.empty()) {
    o.P = Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        c.P.data(), h, h);
  }
  std::string error;
  if (!o.IsValid(h, &error)) throw ConfigError("config key " + error);
  return std::make_shared<ArcController>(scenario.system, h, o);
}

GainVector BuildGains(const Config& config, const Controller& controller) {
  GainVector gains(controller.num_gains());
  if (controller.num_gains() == 2) gains << config.controller.kp, config.controller.kd;
  return gains;
}

GainBox BuildGainBox(const Config& config) {
  Validate(config);
  GainBox box;
  box.lower.resize(2);
  box.upper.resize(2);
  box.lower << config.tuner.box_kp[0], config.tuner.box_kd[0];
  box.upper << config.tuner.box_kp[1], config.tuner.box_kd[1];
  return box;
}

GainVector BuildInitialGains(const Config& config) {
  Validate(config);
  GainVector rho0;
  rho0.resize(2);
  rho0 << config.tuner.initial_gains[0], config.tuner.initial_gains[1];
  return rho0;
}

LambdaChoice ResolveLambda(const Config& config) {
  LambdaChoice choice;
  if (!config.cost.lambda.calibrated) {
    choice.value = config.cost.lambda.value;
    choice.how = fmt::format("cost.lambda = {} (given)", Repr(choice.value));
    return choice;
  }
  const Scenario scenario = BuildScenario(config);
  Experiment experiment(scenario, std::make_shared<RobustController>(scenario.system),
                        BuildSimulationOptions(config));
  ExperimentInput input;
  input.gains.resize(2);
  input.gains << config.cost.calibration_gains[0], config.cost.calibration_gains[1];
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
  choice.how = fmt::format(
      "calibrated: λ = (J_target − J_track)/J_effort = ({} − {:.6g})/{:.6g} so that "
      "J([{}, {}]) = {}",
      Repr(target), parts.tracking, parts.effort, Repr(input.gains[0]), Repr(input.gains[1]),
      Repr(target));
  return choice;
}

}  // namespace tunebench
