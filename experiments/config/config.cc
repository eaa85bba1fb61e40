#include "experiments/config/config.h"
#include "experiments/config/suggest.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <toml++/toml.h>

#include "experiments/io/atomic_file.h"
#include "lib/core/types.h"
#include "lib/sim/experiment.h"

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
  throw ConfigError(fmt::format("config key '{}' = {} is invalid: expected {}",
                                ShortenForMessage(key), ShortenForMessage(value), expected));
}

// Keys of the configs before components declared their own tables (one table per kind).
std::string MovedKey(const std::string& key) {
  static const std::pair<const char*, const char*> kMoved[] = {
      {"controller.kp", "controller.robust.kp"},
      {"controller.kd", "controller.robust.kd"},
      {"scenario.uncertainty.sin_amplitude", "scenario.uncertainty.sinusoid.sin_amplitude"},
      {"scenario.uncertainty.cos_amplitude", "scenario.uncertainty.sinusoid.cos_amplitude"},
      {"scenario.uncertainty.frequency", "scenario.uncertainty.sinusoid.frequency"},
      {"scenario.uncertainty.offsets", "scenario.uncertainty.constant.offsets"},
      {"scenario.uncertainty.bounds", "scenario.uncertainty.random.bounds"},
      {"scenario.uncertainty.seed", "scenario.uncertainty.random.seed"},
  };
  for (const auto& [old_key, new_key] : kMoved) {
    if (key == old_key) return new_key;
  }
  return "";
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

  template <class E>
  void Choice(std::string_view key, E* value, const std::vector<std::pair<std::string, E>>& choices,
              std::string_view) {
    const toml::node* node = Find(key);
    if (node == nullptr) return;
    std::vector<std::string> quoted;
    for (const auto& [name, e] : choices) quoted.push_back("\"" + name + "\"");
    const std::string expected = fmt::format("one of {}", fmt::join(quoted, ", "));
    const auto* s = node->as_string();
    if (s == nullptr) WrongType(key, *node, expected);
    for (const auto& [name, e] : choices) {
      if (s->get() == name) {
        *value = e;
        return;
      }
    }
    throw ConfigError(fmt::format("{}: config key '{}' = {} is invalid: expected {}", source_, key,
                                  NodeRepr(*node), expected));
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
        if (const std::string moved = MovedKey(path); !moved.empty()) {
          throw ConfigError(fmt::format(
              "{}: config key '{}' = {} has moved: it is now '{}' (each component's options live "
              "in its own table; docs/configuration.md)",
              source_, ShortenForMessage(path), NodeRepr(node), moved));
        }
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
        // The nearest sibling key or table to a typo ('tuner.budjet', '[controler]').
        std::vector<std::string> plain;
        for (const std::string& sibling : siblings) {
          plain.push_back(sibling.front() == '[' ? sibling.substr(1, sibling.size() - 2) : sibling);
        }
        const std::string nearest = NearestName(path, plain);
        throw ConfigError(fmt::format("{}: unknown config key '{}' = {}{}: expected one of {}",
                                      source_, ShortenForMessage(path), NodeRepr(node),
                                      nearest.empty() ? "" : fmt::format(" (did you mean '{}'?)", nearest),
                                      fmt::join(siblings, ", ")));
      }
    }
  }

  const toml::table& root_;
  std::string source_;
  std::set<std::string> known_;
  std::set<std::string> sections_;
};

// Writes each visited key as TOML, with its documentation as a comment; or, canonical, only
// sorted "dotted.key = value" lines (what run ids hash: values, not wording or order).
class TomlWriter {
 public:
  explicit TomlWriter(bool canonical = false) : canonical_(canonical) {}
  void Section(std::string_view name, std::string_view doc) {
    if (canonical_) return;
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
  template <class E>
  void Choice(std::string_view key, const E* v, const std::vector<std::pair<std::string, E>>& choices,
              std::string_view doc) {
    Line(key, Quote(ChoiceName(*v, choices)), doc);
  }
  std::string str() const {
    if (!canonical_) return out_.str();
    std::vector<std::string> lines = canonical_lines_;
    std::sort(lines.begin(), lines.end());
    std::string text;
    for (const std::string& line : lines) text += line + "\n";
    return text;
  }

  static std::string Number(double x) {
    if (std::isnan(x)) return "nan";
    if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
    std::string s = fmt::format("{}", x);
    if (s.find_first_of(".eE") == std::string::npos) s += ".0";  // keep it a TOML float
    return s;
  }
  template <class E>
  static std::string ChoiceName(E v, const std::vector<std::pair<std::string, E>>& choices) {
    for (const auto& [name, e] : choices) {
      if (e == v) return name;
    }
    return "?";
  }
  // A TOML basic string: quotes and backslashes escaped, control characters (which TOML forbids
  // unescaped; found by tests/fuzz_parsers_test.cc) as \uXXXX, so ParseConfig reads it back.
  static std::string Quote(const std::string& s) {
    std::string q = "\"";
    for (char c : s) {
      const auto u = static_cast<unsigned char>(c);
      if (c == '"' || c == '\\') {
        q += '\\';
        q += c;
      } else if ((u < 0x20 && c != '\t') || u == 0x7f) {
        q += fmt::format("\\u{:04X}", u);
      } else {
        q += c;
      }
    }
    return q + "\"";
  }
  void Line(std::string_view key, const std::string& value, std::string_view doc) {
    if (canonical_) {
      canonical_lines_.push_back(std::string(key) + " = " + value);
      return;
    }
    const std::string name(key.substr(section_.size() + 1));
    out_ << name << " = " << value << "  # " << doc << "\n";
  }

 private:
  bool canonical_;
  std::vector<std::string> canonical_lines_;
  std::ostringstream out_;
  std::string section_;
};

// The writer takes const pointers; VisitConfig hands out mutable ones.
template <class Writer>
struct ConstAdapter {
  Writer& writer;
  void Section(std::string_view n, std::string_view d) { writer.Section(n, d); }
  template <class T>
  void Field(std::string_view key, T* v, std::string_view doc) {
    writer.Field(key, static_cast<const T*>(v), doc);
  }
  template <class E>
  void Choice(std::string_view key, E* v, const std::vector<std::pair<std::string, E>>& choices,
              std::string_view doc) {
    writer.Choice(key, static_cast<const E*>(v), choices, doc);
  }
};


void RequireOneOf(const std::string& key, const std::string& value,
                  const std::vector<std::string>& allowed) {
  for (const auto& a : allowed) {
    if (value == a) return;
  }
  std::vector<std::string> quoted;
  for (const auto& a : allowed) quoted.push_back("\"" + a + "\"");
  const std::string nearest = NearestName(value, allowed);
  Fail(key, "\"" + value + "\"",
       "one of " + fmt::format("{}", fmt::join(quoted, ", ")) +
           (nearest.empty() ? "" : fmt::format(" — did you mean \"{}\"?", nearest)));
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

std::string ShortenForMessage(std::string_view text, std::size_t max_chars) {
  if (text.size() <= max_chars) return std::string(text);
  std::size_t cut = max_chars;
  while (cut > 0 && (static_cast<unsigned char>(text[cut]) & 0xC0) == 0x80) --cut;  // UTF-8
  return fmt::format("{}... ({} bytes in all)", text.substr(0, cut), text.size());
}

void CheckTomlNesting(std::string_view text, const std::string& source) {
  int brackets = 0, dots = 0, line = 1;
  const std::size_t n = text.size();
  auto fail = [&](int level) {
    throw ConfigError(fmt::format(
        "{}:{}: the TOML input is nested {} levels deep (dotted keys, table headers, arrays and "
        "inline tables counted together): expected at most {}",
        source, line, level, kMaxTomlNesting));
  };
  for (std::size_t i = 0; i < n; ++i) {
    const char c = text[i];
    if (c == '#') {
      while (i < n && text[i] != '\n') ++i;
      --i;  // the newline is counted below
      continue;
    }
    if (c == '"' || c == '\'') {
      const bool triple = i + 2 < n && text[i + 1] == c && text[i + 2] == c;
      const bool basic = c == '"';
      i += triple ? 3 : 1;
      for (; i < n; ++i) {
        if (text[i] == '\n') {
          ++line;
          if (!triple) break;  // an unterminated string: toml++ reports it
        }
        if (basic && text[i] == '\\') {
          ++i;
          if (i < n && text[i] == '\n') ++line;
          continue;
        }
        if (text[i] == c && (!triple || (i + 2 < n && text[i + 1] == c && text[i + 2] == c))) {
          if (triple) {
            i += 2;
            while (i + 1 < n && text[i + 1] == c) ++i;  // """a"""" ends with a quote in it
          }
          break;
        }
      }
      continue;
    }
    switch (c) {
      case '\n': ++line; dots = 0; break;
      case '[': case '{': ++brackets; dots = 0; break;
      case ']': case '}': brackets = std::max(0, brackets - 1); dots = 0; break;
      case '=': case ',': dots = 0; break;
      case '.': ++dots; break;
      default: break;
    }
    if (brackets + dots > kMaxTomlNesting) fail(brackets + dots);
  }
}

Config ParseConfig(const std::string& toml_text, const std::string& source) {
  CheckTomlNesting(toml_text, source);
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
  std::string text, error;
  if (!ReadInputFile(path, kMaxConfigFileBytes, &text, &error)) {
    throw ConfigError(fmt::format("config file: {} (expected a TOML file of at most 1 MiB)", error));
  }
  return ParseConfig(text, path);
}

std::string ToToml(const Config& config) {
  TomlWriter writer;
  ConstAdapter<TomlWriter> adapter{writer};
  VisitConfig(adapter, const_cast<Config&>(config));  // the adapter only reads
  return "# tunebench configuration (every key, with its default or effective value)\n" +
         writer.str();
}

std::string CanonicalValues(const Config& config) {
  TomlWriter writer(/*canonical=*/true);
  ConstAdapter<TomlWriter> adapter{writer};
  VisitConfig(adapter, const_cast<Config&>(config), /*active_only=*/true);  // the adapter only reads
  return writer.str();
}

std::string QualifiedError(const std::string& section, const std::string& message) {
  std::string m = message;
  for (const std::string& prefix : {section + ".", section.substr(section.rfind('.') + 1) + "."}) {
    if (m.rfind(prefix, 0) == 0) {
      m = m.substr(prefix.size());
      break;
    }
  }
  const std::size_t end = m.find_first_not_of(
      "abcdefghijklmnopqrstuvwxyzABCDEFGHIJKLMNOPQRSTUVWXYZ0123456789_");
  if (end != std::string::npos && end > 0 && m[end] == ' ') {
    return fmt::format("config key '{}.{}'{}", section, m.substr(0, end), m.substr(end));
  }
  return fmt::format("config table [{}]: {}", section, m);
}

namespace {

// A family's kind is registered and every one of its tables is valid by its own declaration.
template <class R>
void ValidateFamily(const std::string& kind_key, const std::string& kind, const std::string& section,
                    const Tables<R>& tables) {
  if (tables.registry().Find(kind) == nullptr) {
    std::vector<std::string> names = tables.registry().names();
    RequireOneOf(kind_key, kind, names);
  }
  for (const auto* entry : tables.registry().tables()) {
    std::string error;
    if (!tables.Get(entry->table).IsValid(&error)) {
      throw ConfigError(QualifiedError(section + "." + entry->table, error));
    }
  }
}

void ValidateScenario(const Config& c) {
  const auto& s = c.scenario;
  ValidateFamily("scenario.system", s.system, "scenario", s.system_options);
  ValidateFamily("scenario.constraint", s.constraint, "scenario", s.constraint_options);
  ValidateFamily("scenario.uncertainty.kind", s.uncertainty.kind, "scenario.uncertainty",
                 s.uncertainty.options);
  // The sizes against the system are checked when it is built (CheckSetup).
  for (const auto& [key, v] : {std::pair{"scenario.initial_q", &s.initial_q},
                               std::pair{"scenario.initial_qdot", &s.initial_qdot}}) {
    if (v->empty() || v->size() > static_cast<std::size_t>(kMaxPositions)) {
      Fail(key, fmt::format("[{}]", fmt::join(*v, ", ")),
           fmt::format("one value per position of the system (1 to {})", kMaxPositions));
    }
    RequireFiniteVector(key, *v, v->size());
  }
  RequirePositive("scenario.period", s.period);
}

void ValidateSimulation(const Config& c) {
  const auto& s = c.scenario;
  const auto& sim = c.simulation;
  RequirePositive("simulation.sample_time", sim.sample_time);
  RequireOneOf("simulation.mode", sim.mode, {"digital", "continuous"});
  RequireOneOf("simulation.integrator", sim.integrator, {"rk4", "dopri5"});
  RequirePositive("simulation.absolute_tolerance", sim.absolute_tolerance);
  RequirePositive("simulation.relative_tolerance", sim.relative_tolerance);
  RequirePositive("simulation.velocity_bound", sim.velocity_bound);
  // N before any cast to int: a period of 1e9 s must be an error, not an overflow.
  if (const double ratio = s.period / sim.sample_time; !(ratio <= kMaxSamplesPerExperiment * (1 + 1e-12))) {
    throw ConfigError(fmt::format(
        "config keys 'scenario.period' = {} and 'simulation.sample_time' = {} give N = {:.4g} "
        "samples per experiment: expected N = floor(period / sample_time) <= {:.0f}",
        Repr(s.period), Repr(sim.sample_time), ratio, kMaxSamplesPerExperiment));
  }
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

}

void ValidateController(const Config& c) {
  ValidateFamily("controller.kind", c.controller.kind, "controller", c.controller.options);
  for (double g : c.controller.gains) RequirePositive("controller.gains", g);
}

void ValidateTuner(const Config& c) {
  const auto& t = c.tuner;
  for (double g : t.initial_gains) {
    if (!std::isfinite(g)) Fail("tuner.initial_gains", Repr(g), "finite numbers");
  }
  if (t.max_iterations < TuneOptions::kTunerDefault || t.max_iterations > kMaxIterations) {
    Fail("tuner.max_iterations", std::to_string(t.max_iterations),
         fmt::format("an integer in [0, {}], or -1 for the tuner's default", kMaxIterations));
  }
  if (t.budget < 1 || t.budget > kMaxTunerBudget) {
    Fail("tuner.budget", std::to_string(t.budget),
         fmt::format("an integer in [1, {}] (experiments)", kMaxTunerBudget));
  }
  RequireNonNegative("tuner.step_tolerance", t.step_tolerance);
  for (const auto& [key, values] : {std::pair{"tuner.gains.lower", &t.gains.lower},
                                    std::pair{"tuner.gains.upper", &t.gains.upper},
                                    std::pair{"tuner.gains.start_lower", &t.gains.start_lower},
                                    std::pair{"tuner.gains.start_upper", &t.gains.start_upper}}) {
    for (double g : *values) {
      if (!std::isfinite(g)) Fail(key, Repr(g), "finite numbers");
    }
  }
  for (const std::string& scale : t.gains.scale) {
    RequireOneOf("tuner.gains.scale", scale, {"log", "linear"});
  }
  // Every tuner's table by its own IsValid; the chosen tuner is made once, which also checks
  // what its registry name fixes (pagmo's population minimum depends on the algorithm).
  ValidateFamily("tuner.kind", t.kind, "tuner", t.options);
  try {
    Tuners().Get(t.kind).make(t.options.Get(t.options.TableOf(t.kind)));
  } catch (const std::invalid_argument& e) {
    throw ConfigError(QualifiedError("tuner." + t.options.TableOf(t.kind), e.what()));
  }
}

void ValidateCompare(const Config& c) {
  const auto& cmp = c.compare;
  if (cmp.repetitions < 1 || cmp.repetitions > kMaxCompareRepetitions) {
    Fail("compare.repetitions", std::to_string(cmp.repetitions),
         fmt::format("an integer in [1, {}]", kMaxCompareRepetitions));
  }
  if (cmp.budget < 1 || cmp.budget > kMaxCompareBudget) {
    Fail("compare.budget", std::to_string(cmp.budget),
         fmt::format("an integer in [1, {}] (experiments)", kMaxCompareBudget));
  }
  if (cmp.grid_points < 3 || cmp.grid_points > kMaxGridPoints) {
    Fail("compare.grid_points", std::to_string(cmp.grid_points),
         fmt::format("an integer in [3, {}] (points per axis)", kMaxGridPoints));
  }
  RequireNonNegative("compare.noise_fraction", cmp.noise_fraction);
  if (cmp.targets.empty()) Fail("compare.targets", "[]", "at least one target");
  for (double g : cmp.targets) RequirePositive("compare.targets", g);
  if (cmp.budgets.empty()) Fail("compare.budgets", "[]", "at least one budget");
  for (double b : cmp.budgets) {
    if (!(b >= 1 && b <= kMaxCompareBudgetsEntry && b == std::floor(b))) {
      Fail("compare.budgets", Repr(b), "integers in [1, 1e9]");
    }
  }

}

void ValidateCost(const Config& c) {
  if (!c.cost.lambda.calibrated) {
    RequireNonNegative("cost.lambda", c.cost.lambda.value);
    // J = tracking + λ·effort must stay finite at valid gains (λ = 1e308 makes it +inf).
    if (c.cost.lambda.value > kMaxLambda) {
      Fail("cost.lambda", Repr(c.cost.lambda.value), "a number in [0, 1e12], or \"calibrated\"");
    }
  }
  RequirePositive("cost.calibration_target", c.cost.calibration_target);
  if (c.cost.calibration_target > kMaxLambda) {
    Fail("cost.calibration_target", Repr(c.cost.calibration_target), "a number in (0, 1e12]");
  }
  RequireFiniteVector("cost.calibration_gains", c.cost.calibration_gains, 2);
  for (double g : c.cost.calibration_gains) RequirePositive("cost.calibration_gains", g);
}

}  // namespace

void Validate(const Config& c) {
  ValidateScenario(c);
  ValidateSimulation(c);
  ValidateController(c);
  ValidateTuner(c);
  ValidateCompare(c);
  ValidateCost(c);
}

}  // namespace tunebench
