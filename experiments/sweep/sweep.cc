#include "experiments/sweep/sweep.h"

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <optional>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <toml++/toml.h>

#include "experiments/io/atomic_file.h"
#include "experiments/io/csv.h"
#include "experiments/io/progress.h"
#include "experiments/setup/setup.h"
#include "experiments/setup/threads.h"
#include "experiments/sweep/tuning_run.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

// A value as short TOML text for listings ("0.1", "[40.0, 0.1]", "\"ift\"").
std::string NodeText(const toml::node& node) {
  if (const auto* a = node.as_array()) {
    std::vector<std::string> items;
    for (const toml::node& item : *a) items.push_back(NodeText(item));
    return fmt::format("[{}]", fmt::join(items, ", "));
  }
  if (node.is_floating_point()) {
    std::string s = fmt::format("{}", *node.value<double>());
    if (s.find_first_of(".eEn") == std::string::npos) s += ".0";
    return s;
  }
  if (node.is_integer()) return fmt::format("{}", *node.value<std::int64_t>());
  if (node.is_boolean()) return *node.value<bool>() ? "true" : "false";
  if (node.is_string()) return fmt::format("\"{}\"", *node.value<std::string>());
  std::ostringstream s;
  node.visit([&s](const auto& n) { s << n; });
  return s.str();
}

// Sets a dotted key in a table, creating the tables on the way.
void SetPath(toml::table& root, const std::string& key, const toml::node& value) {
  toml::table* table = &root;
  std::size_t start = 0;
  for (std::size_t dot; (dot = key.find('.', start)) != std::string::npos; start = dot + 1) {
    const std::string part = key.substr(start, dot - start);
    if (!table->contains(part)) table->insert(part, toml::table{});
    toml::table* next = (*table)[part].as_table();
    if (next == nullptr) {
      throw ConfigError(fmt::format("study axis key '{}': '{}' is not a table", key, part));
    }
    table = next;
  }
  value.visit([&](const auto& v) { table->insert_or_assign(key.substr(start), v); });
}

// Copies every leaf of `from` over `into` (a deep merge).
void Merge(toml::table& into, const toml::table& from, const std::string& prefix = "") {
  for (const auto& [k, node] : from) {
    const std::string key = prefix.empty() ? std::string(k.str()) : prefix + "." + std::string(k.str());
    if (const auto* sub = node.as_table()) {
      Merge(into, *sub, key);
    } else {
      SetPath(into, key, node);
    }
  }
}

constexpr std::size_t kMaxStudyFileBytes = std::size_t{1} << 20;

toml::table ParseFile(const fs::path& path, const std::string& what) {
  std::string text, error;
  if (!ReadInputFile(path.string(), kMaxStudyFileBytes, &text, &error)) {
    throw ConfigError(fmt::format("{}: {} (expected a TOML file of at most 1 MiB)", what, error));
  }
  CheckTomlNesting(text, path.string());
  try {
    return toml::parse(text, path.string());
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}:{}: TOML syntax error: {}", path.string(),
                                  e.source().begin.line, e.source().begin.column, e.description()));
  }
}

std::string TomlTypeName(const toml::node& node) {
  switch (node.type()) {
    case toml::node_type::string: return "a string";
    case toml::node_type::integer: return "an integer";
    case toml::node_type::floating_point: return "a number";
    case toml::node_type::boolean: return "a boolean";
    case toml::node_type::array: return "an array";
    case toml::node_type::table: return "a table";
    default: return "a date/time";
  }
}

[[noreturn]] void WrongStudyType(const std::string& path, const std::string& key,
                                 const toml::node& node, const std::string& expected) {
  std::string shown = NodeText(node);
  if (shown.size() > 60) shown = shown.substr(0, 57) + "...";
  throw ConfigError(fmt::format("{}: study key '{}' = {} is {}: expected {}", path, key, shown,
                                TomlTypeName(node), expected));
}

struct Axis {
  std::vector<std::string> keys;
  std::vector<std::vector<const toml::node*>> values;  // values[i][j]: value i of key j
};

bool ValidConfigKey(const std::string& key) {
  if (key.empty() || key.front() == '.' || key.back() == '.') return false;
  return key.find("..") == std::string::npos;
}

// An [[axes]] entry holds key (or keys) and values, nothing else.
void CheckAxisFields(const toml::table& entry, std::size_t a, const std::string& path) {
  for (const auto& [k, v] : entry) {
    const std::string name(k.str());
    if (name != "key" && name != "keys" && name != "values") {
      throw ConfigError(fmt::format("{}: unknown study key 'axes[{}].{}': expected key or keys, and values",
                                    path, a, name));
    }
  }
}

// The config keys an axis varies: one `key`, or the zipped `keys`.
std::vector<std::string> AxisKeys(const toml::table& entry, std::size_t a, const std::string& path) {
  std::vector<std::string> out;
  const toml::node* key = entry.get("key");
  const toml::node* keys = entry.get("keys");
  if (key != nullptr && keys != nullptr) {
    throw ConfigError(fmt::format("{}: axes[{}] has both 'key' and 'keys': expected one of them", path, a));
  }
  if (key != nullptr) {
    const auto* s = key->as_string();
    if (s == nullptr) WrongStudyType(path, fmt::format("axes[{}].key", a), *key, "a string (a config key)");
    out.push_back(s->get());
  } else if (keys != nullptr) {
    const auto* array = keys->as_array();
    if (array == nullptr || array->empty()) {
      WrongStudyType(path, fmt::format("axes[{}].keys", a), *keys, "a non-empty array of strings");
    }
    for (const auto& k : *array) {
      const auto* s = k.as_string();
      if (s == nullptr) WrongStudyType(path, fmt::format("axes[{}].keys", a), *keys, "an array of strings");
      out.push_back(s->get());
    }
  } else {
    throw ConfigError(fmt::format("{}: axes[{}] needs 'key' or 'keys'", path, a));
  }
  return out;
}

// Every key must be a config key and vary on one axis only; `key_axis` remembers which.
void ClaimAxisKeys(const std::vector<std::string>& keys, std::size_t a, const std::string& path,
                   std::map<std::string, std::size_t>* key_axis) {
  for (const std::string& k : keys) {
    if (!ValidConfigKey(k)) {
      throw ConfigError(fmt::format("{}: axes[{}]: '{}' is not a config key (expected e.g. \"tuner.ift.step_a\")", path, a, k));
    }
    if (const auto it = key_axis->find(k); it != key_axis->end()) {
      throw ConfigError(fmt::format("{}: config key '{}' is in axes[{}] and axes[{}]: expected each key on one axis",
                                    path, k, it->second, a));
    }
    (*key_axis)[k] = a;
  }
}

// The axis' values, each as one value per key (a zipped axis' entries are arrays of them).
std::vector<std::vector<const toml::node*>> AxisValues(const toml::table& entry, std::size_t a,
                                                       std::size_t num_keys, const std::string& path) {
  const toml::node* values_node = entry.get("values");
  const auto* values = values_node != nullptr ? values_node->as_array() : nullptr;
  if (values == nullptr || values->empty()) {
    throw ConfigError(fmt::format("{}: axes[{}].values: expected a non-empty array", path, a));
  }
  std::vector<std::vector<const toml::node*>> out;
  for (const auto& v : *values) {
    std::vector<const toml::node*> tuple;
    if (num_keys == 1) {
      tuple.push_back(&v);
    } else {
      const auto* items = v.as_array();
      if (items == nullptr || items->size() != num_keys) {
        throw ConfigError(fmt::format("{}: axes[{}].values: each entry of a zipped axis must "
                                      "be an array of {} values, got {}",
                                      path, a, num_keys, NodeText(v)));
      }
      for (const auto& item : *items) tuple.push_back(&item);
    }
    for (const toml::node* item : tuple) {
      if (item->is_table()) {
        throw ConfigError(fmt::format("{}: axes[{}].values: a table is not a config value", path, a));
      }
    }
    out.push_back(tuple);
  }
  return out;
}

std::vector<Axis> ParseAxes(const toml::table& study, const std::string& path) {
  std::vector<Axis> axes;
  const toml::node* node = study.get("axes");
  if (node == nullptr) return axes;
  const auto* list = node->as_array();
  if (list == nullptr) {
    WrongStudyType(path, "axes", *node, "an array of tables: write each axis as [[axes]], not [axes]");
  }
  std::map<std::string, std::size_t> key_axis;
  for (std::size_t a = 0; a < list->size(); ++a) {
    const auto* t = (*list)[a].as_table();
    if (t == nullptr) WrongStudyType(path, fmt::format("axes[{}]", a), (*list)[a], "a table with key (or keys) and values");
    CheckAxisFields(*t, a, path);
    Axis axis;
    axis.keys = AxisKeys(*t, a, path);
    ClaimAxisKeys(axis.keys, a, path, &key_axis);
    axis.values = AxisValues(*t, a, axis.keys.size(), path);
    axes.push_back(std::move(axis));
  }
  return axes;
}

// Cartesian product of the axes (last fastest), then repetitions; every run's configuration
// is parsed, validated and checked against its controller (CheckSetup) before anything runs.
std::vector<SweepRun> ExpandRuns(const toml::table& base, const std::vector<Axis>& axes,
                                 std::int64_t repetitions, std::int64_t seed,
                                 const std::string& path, std::size_t total) {
  std::vector<SweepRun> runs;
  runs.reserve(total);
  std::map<std::string, int> seen;
  for (std::size_t i = 0; i < total; ++i) {
    toml::table table = base;
    SweepRun run;
    run.index = static_cast<int>(i);
    std::size_t rest = i;
    const std::int64_t r = static_cast<std::int64_t>(rest % static_cast<std::size_t>(repetitions));
    rest /= static_cast<std::size_t>(repetitions);
    std::vector<std::size_t> pick(axes.size());
    for (std::size_t a = axes.size(); a-- > 0;) {
      pick[a] = rest % axes[a].values.size();
      rest /= axes[a].values.size();
    }
    for (std::size_t a = 0; a < axes.size(); ++a) {
      for (std::size_t j = 0; j < axes[a].keys.size(); ++j) {
        const toml::node& v = *axes[a].values[pick[a]][j];
        SetPath(table, axes[a].keys[j], v);
        run.axes.emplace_back(axes[a].keys[j], NodeText(v));
      }
    }
    if (repetitions > 1) {
      SetPath(table, "noise.seed", toml::value<std::int64_t>(seed + r));
      SetPath(table, "tuner.seed", toml::value<std::int64_t>(seed + r));
      run.axes.emplace_back("repetition", std::to_string(r));
    }
    std::ostringstream text;
    text << table;
    const std::string source = fmt::format("{} run {}", path, i);
    run.config = ParseConfig(text.str(), source);
    try {
      CheckSetup(run.config);
    } catch (const ConfigError& e) {
      throw ConfigError(source + ": " + e.what());
    }
    run.run_id = RunId(run.config);
    if (const auto it = seen.find(run.run_id); it != seen.end()) {
      throw ConfigError(fmt::format("{}: runs {} and {} have the same effective configuration "
                                    "(run id {}): an axis does not change anything",
                                    path, it->second, i, run.run_id));
    }
    seen[run.run_id] = static_cast<int>(i);
    runs.push_back(std::move(run));
  }
  return runs;
}

// A study name becomes a folder name (notebooks-data/results/sweeps/<name>).
bool ValidStudyName(const std::string& name) {
  if (name.empty() || name.size() > 100 || name == "." || name == "..") return false;
  for (unsigned char c : name) {
    if (c == '/' || c == '\\' || c < 0x20 || c == 0x7f) return false;
  }
  return true;
}

void CheckStudyKeys(const toml::table& study, const std::string& path) {
  const std::set<std::string> known = {"name", "base", "repetitions", "seed", "config", "axes"};
  for (const auto& [k, node] : study) {
    if (!known.count(std::string(k.str()))) {
      throw ConfigError(fmt::format("{}: unknown study key '{}': expected one of name, base, "
                                    "repetitions, seed, [config], [[axes]]",
                                    path, k.str()));
    }
  }
}

// `name`, by default the file's stem: it becomes the study's folder name.
std::string StudyName(const toml::table& study, const std::string& path) {
  std::string name = fs::path(path).stem().string();
  if (const toml::node* n = study.get("name")) {
    const auto* s = n->as_string();
    if (s == nullptr) WrongStudyType(path, "name", *n, "a string (the study's folder name)");
    name = s->get();
  }
  if (!ValidStudyName(name)) {
    throw ConfigError(fmt::format("{}: study key 'name' = \"{}\" is invalid: expected 1 to 100 "
                                  "characters without '/', '\\' or control characters, not . or ..",
                                  path, name));
  }
  return name;
}

// The configuration every run starts from: the `base` file with the study's [config] over it.
toml::table StudyBase(const toml::table& study, const std::string& path) {
  toml::table base;
  if (const toml::node* n = study.get("base")) {
    const auto* b = n->as_string();
    if (b == nullptr) WrongStudyType(path, "base", *n, "a string (a config file, relative to the study file)");
    if (!b->get().empty()) base = ParseFile(fs::path(path).parent_path() / b->get(), "study key 'base'");
  }
  if (const toml::node* n = study.get("config")) {
    const auto* overrides = n->as_table();
    if (overrides == nullptr) WrongStudyType(path, "config", *n, "a table ([config] or [config.<section>])");
    Merge(base, *overrides);
  }
  return base;
}

std::int64_t StudyRepetitions(const toml::table& study, const std::string& path) {
  std::int64_t repetitions = 1;
  if (const toml::node* n = study.get("repetitions")) {
    const auto* i = n->as_integer();
    if (i == nullptr) WrongStudyType(path, "repetitions", *n, "an integer >= 1");
    repetitions = i->get();
  }
  if (repetitions < 1 || static_cast<std::uint64_t>(repetitions) > kMaxStudyRuns) {
    throw ConfigError(fmt::format("{}: study key 'repetitions' = {} is invalid: expected an integer in [1, {}]",
                                  path, repetitions, kMaxStudyRuns));
  }
  return repetitions;
}

std::int64_t StudySeed(const toml::table& study, const std::string& path) {
  std::int64_t seed = 0;
  if (const toml::node* n = study.get("seed")) {
    const auto* i = n->as_integer();
    if (i == nullptr) WrongStudyType(path, "seed", *n, "an integer >= 0");
    seed = i->get();
  }
  constexpr std::int64_t kMaxSeed = std::int64_t{1} << 62;
  if (seed < 0 || seed > kMaxSeed) {
    throw ConfigError(fmt::format("{}: study key 'seed' = {} is invalid: expected an integer in [0, 2^62]",
                                  path, seed));
  }
  return seed;
}

// The number of runs, known before anything is built: repetitions × |values| of every axis,
// saturating, so that a 10^19-run study is refused at once.
std::size_t StudySize(std::int64_t repetitions, const std::vector<Axis>& axes, const std::string& path,
                      const std::string& name) {
  std::uint64_t total = static_cast<std::uint64_t>(repetitions);
  bool overflow = false;
  std::vector<std::string> factors = {std::to_string(repetitions)};
  for (const Axis& axis : axes) {
    const std::uint64_t n = axis.values.size();
    factors.push_back(std::to_string(n));
    if (total > std::numeric_limits<std::uint64_t>::max() / n) {
      overflow = true;
    } else {
      total *= n;
    }
  }
  if (overflow || total > kMaxStudyRuns) {
    throw ConfigError(fmt::format(
        "{}: study '{}' has {} runs (repetitions × values per axis = {}): expected at most {} "
        "runs per study; split it into several studies",
        path, name, overflow ? std::string("more than 1.8e19") : std::to_string(total),
        fmt::join(factors, " × "), kMaxStudyRuns));
  }
  return static_cast<std::size_t>(total);
}

}  // namespace

Study LoadStudy(const std::string& path) {
  const toml::table study = ParseFile(path, "study file");
  CheckStudyKeys(study, path);
  Study out;
  out.source = path;
  out.name = StudyName(study, path);
  const toml::table base = StudyBase(study, path);
  const std::int64_t repetitions = StudyRepetitions(study, path);
  const std::int64_t seed = StudySeed(study, path);
  const std::vector<Axis> axes = ParseAxes(study, path);
  const std::size_t total = StudySize(repetitions, axes, path, out.name);
  out.runs = ExpandRuns(base, axes, repetitions, seed, path, total);
  return out;
}

std::vector<const SweepRun*> ShardRuns(const Study& study, int shard, int num_shards) {
  if (num_shards < 1 || shard < 0 || shard >= num_shards) {
    throw ConfigError(fmt::format("--shard {}/{} is invalid: expected K/N with 0 <= K < N", shard,
                                  num_shards));
  }
  std::vector<const SweepRun*> out;
  for (const SweepRun& run : study.runs) {
    if (run.index % num_shards == shard) out.push_back(&run);
  }
  return out;
}

namespace {

// A whole decimal integer, nothing else: no sign, no spaces, no fraction.
std::optional<std::int64_t> StrictCount(std::string_view text) {
  if (text.empty() || text.size() > 18) return std::nullopt;
  std::int64_t value = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || value < 0) return std::nullopt;
  if (text.front() == '+' || text.front() == '-') return std::nullopt;
  return value;
}

}  // namespace

Shard ParseShard(const std::string& text) {
  const std::string expected = fmt::format(
      "expected K/N with integers 0 <= K < N <= {}, e.g. 0/8", kMaxShards);
  const auto slash = text.find('/');
  if (slash == std::string::npos) {
    throw ConfigError(fmt::format("--shard = \"{}\" is invalid: {}", text, expected));
  }
  const auto k = StrictCount(std::string_view(text).substr(0, slash));
  const auto n = StrictCount(std::string_view(text).substr(slash + 1));
  if (!k || !n || *n < 1 || *n > kMaxShards || *k >= *n) {
    throw ConfigError(fmt::format("--shard = \"{}\" is invalid: {}", text, expected));
  }
  return Shard{static_cast<int>(*k), static_cast<int>(*n)};
}

std::optional<Shard> ShardFromSlurm(const std::function<const char*(const char*)>& getenv) {
  const char* id = getenv("SLURM_ARRAY_TASK_ID");
  const char* count = getenv("SLURM_ARRAY_TASK_COUNT");
  if (id == nullptr && count == nullptr) return std::nullopt;
  if (id == nullptr || count == nullptr) {
    throw ConfigError(fmt::format(
        "SLURM_ARRAY_TASK_ID is {} but SLURM_ARRAY_TASK_COUNT is {}: expected both (a Slurm job "
        "array) or neither; or pass --shard K/N",
        id ? "set" : "not set", count ? "set" : "not set"));
  }
  auto read = [&](const char* name, const char* value, std::int64_t fallback) -> std::int64_t {
    if (value == nullptr) return fallback;
    const auto v = StrictCount(value);
    if (!v) {
      throw ConfigError(fmt::format("environment variable {} = \"{}\" is invalid: expected a "
                                    "non-negative integer (set by Slurm); or pass --shard K/N",
                                    name, value));
    }
    return *v;
  };
  const std::int64_t task = read("SLURM_ARRAY_TASK_ID", id, 0);
  const std::int64_t n = read("SLURM_ARRAY_TASK_COUNT", count, 0);
  const std::int64_t min = read("SLURM_ARRAY_TASK_MIN", getenv("SLURM_ARRAY_TASK_MIN"), 0);
  const std::int64_t step = read("SLURM_ARRAY_TASK_STEP", getenv("SLURM_ARRAY_TASK_STEP"), 1);
  if (n < 1 || n > kMaxShards || step < 1 || task < min || (task - min) % step != 0 ||
      (task - min) / step >= n) {
    throw ConfigError(fmt::format(
        "cannot derive this task's shard from SLURM_ARRAY_TASK_ID = {}, SLURM_ARRAY_TASK_MIN = {}, "
        "SLURM_ARRAY_TASK_STEP = {}, SLURM_ARRAY_TASK_COUNT = {}: expected an array that is a "
        "range (--array=A-B or A-B:S, at most {} tasks), so that (ID - MIN) / STEP is in "
        "[0, COUNT); or pass --shard K/N",
        task, min, step, n, kMaxShards));
  }
  return Shard{static_cast<int>((task - min) / step), static_cast<int>(n)};
}

namespace {
// The shard's runs that are not complete yet (resume). A damaged run is reported and counted
// in report->redone; a run with no manifest yet simply never started.
std::vector<const SweepRun*> RunsToDo(const std::vector<const SweepRun*>& mine, const fs::path& out,
                                      SweepReport* report) {
  std::vector<const SweepRun*> todo;
  for (const SweepRun* run : mine) {
    const RunInspection state = InspectRun((out / "runs" / run->run_id).string(), run->run_id);
    if (state.state == RunInspection::State::kComplete) {
      ++report->skipped;
    } else {
      if (state.state == RunInspection::State::kDamaged &&
          state.problem.rfind("manifest.json: missing", 0) != 0) {
        std::cerr << "tunebench sweep: run " << run->index << " (" << run->run_id
                  << ") is damaged and is run again: " << state.problem << "\n";
        ++report->redone;
      }
      todo.push_back(run);
    }
  }
  return todo;
}

// What the shard's parallel runs share: their counts and the terminal.
struct SweepProgress {
  std::atomic<int> done{0}, failed{0}, elsewhere{0};
  std::mutex print;
  std::size_t total = 0;
  ProgressCallback shown;  // empty: nothing shown (SweepOptions::progress off)
};

// A run that cannot even start (say, an ill-posed scenario) is recorded and the sweep goes on;
// its manifest is not "complete", so a later sweep tries it again.
void RecordFailedRun(const SweepRun& run, const fs::path& out, const std::string& error, std::mutex& print) {
  nlohmann::json m;
  m["run_id"] = run.run_id;
  m["status"] = "failed";
  m["error"] = error;
  std::string also;
  try {
    WriteFileBelow(out, fs::path("runs") / run.run_id / "manifest.json", m.dump(2) + "\n");
  } catch (const std::exception& e2) {
    also = fmt::format(" (and its failure could not be recorded: {})", e2.what());
  }
  std::lock_guard<std::mutex> lock(print);
  std::cerr << "tunebench sweep: run " << run.index << " (" << run.run_id << ") failed: " << error
            << also << "\n";
}

void ShowProgress(SweepProgress* progress) {
  const int n = ++progress->done;
  if (progress->shown) progress->shown(n, static_cast<int>(progress->total));
}

void SweepOneRun(const SweepRun& run, const fs::path& out, SweepProgress* progress) {
  const fs::path dir = out / "runs" / run.run_id;
  try {
    // Another sweep (an overlapping shard) may be running this run: wait for it, then look again.
    const FileLock run_lock(out / ".locks" / ("run-" + run.run_id + ".lock"), /*wait=*/true,
                            "run " + run.run_id);
    if (IsCompleteRun(dir.string())) {
      ++progress->elsewhere;
    } else {
      const TuningRunResult r = RunTuning(run.config, dir.string(), "sweep", run.axes,
                                          /*batch_threads=*/1, out.string());
      if (r.reason == "failure") ++progress->failed;
    }
  } catch (const std::exception& e) {
    ++progress->failed;
    RecordFailedRun(run, out, e.what(), progress->print);
  }
  ShowProgress(progress);
}

// The study's run list (the same in every shard, so concurrent shards write the same bytes).
void WriteStudyRunList(const Study& study, const fs::path& out) {
  std::ostringstream index;
  index << "index,run_id,axes\n";
  for (const SweepRun& run : study.runs) {
    std::string axes;
    for (const auto& [k, v] : run.axes) axes += (axes.empty() ? "" : "; ") + k + " = " + v;
    std::replace(axes.begin(), axes.end(), '"', '\'');
    std::replace(axes.begin(), axes.end(), '\n', ' ');
    std::replace(axes.begin(), axes.end(), '\r', ' ');
    index << fmt::format("{},{},\"{}\"\n", run.index, run.run_id, axes);
  }
  WriteFileAtomically(out / "study_runs.csv", index.str());
}
}  // namespace

SweepReport RunSweep(const Study& study, const SweepOptions& options) {
  const fs::path out = options.out_dir.empty() ? fs::path(".") : fs::path(options.out_dir);
  const std::vector<const SweepRun*> mine = ShardRuns(study, options.shard, options.num_shards);
  CheckOutputDir(out.string(), {"study_runs.csv"});
  if (fs::exists(out)) CheckOutputDir((out / "runs").string());
  // One sweep per shard and folder at a time; runs are locked one by one (SweepOneRun).
  const FileLock shard_lock(
      out / ".locks" / fmt::format("shard-{}-of-{}.lock", options.shard, options.num_shards),
      options.wait,
      fmt::format("shard {}/{} of the sweep folder '{}'", options.shard, options.num_shards,
                  out.string()));
  SweepReport report;
  report.selected = static_cast<int>(mine.size());
  const std::vector<const SweepRun*> todo = RunsToDo(mine, out, &report);
  const int threads = ResolveThreads(options.threads, "sweep");
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<std::size_t>(threads));
  SweepProgress progress;
  progress.total = todo.size();
  if (options.progress) progress.shown = ReportProgress("runs", static_cast<int>(todo.size()));
  tbb::parallel_for(std::size_t{0}, todo.size(),
                    [&](std::size_t i) { SweepOneRun(*todo[i], out, &progress); });
  report.ran = progress.done - progress.elsewhere;
  report.skipped += progress.elsewhere;
  report.failed = progress.failed;
  WriteStudyRunList(study, out);
  return report;
}

namespace {

// An axis value as a table cell: strings without their TOML quotes, everything else as written.
std::string AxisCell(const std::string& toml_text) {
  if (toml_text.size() >= 2 && toml_text.front() == '"' && toml_text.back() == '"') {
    return toml_text.substr(1, toml_text.size() - 2);
  }
  return toml_text;
}

// The first line of a run's data file (its header), read without loading the file.
std::string FirstLine(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  std::string first;
  if (!in || !std::getline(in, first)) return "";
  return first;
}

// Appends a run's data file without its header to `out`; the file must still match the
// checksum its manifest records (it was checked before anything was written).
void CopyRows(const fs::path& file, const std::string& want_hex, std::ostream& out) {
  std::ifstream in(file, std::ios::binary);
  std::string line;
  if (!in || !std::getline(in, line)) {
    throw std::runtime_error(fmt::format("merge: '{}' vanished while merging; merge again", file.string()));
  }
  std::string all = line + "\n";
  while (std::getline(in, line)) {
    all += line;
    all += '\n';
    out << line << '\n';
  }
  if (Fnv1a64Hex(all) != want_hex) {
    throw std::runtime_error(fmt::format("merge: '{}' changed while merging; merge again", file.string()));
  }
}

std::string JsonCell(const nlohmann::json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return v.get<std::string>();
  if (v.is_number_float()) return fmt::format("{}", v.get<double>());
  return v.dump();
}

// runs.csv: one row per run, one column per axis key and per gain (pandas reads it as is).
std::string RunsTable(const std::map<std::string, nlohmann::json>& manifests) {
  std::vector<std::string> axis_keys, gains;
  auto add = [](std::vector<std::string>* v, const std::string& k) {
    if (std::find(v->begin(), v->end(), k) == v->end()) v->push_back(k);
  };
  for (const auto& [id, m] : manifests) {
    if (m.contains("axes") && m["axes"].is_object()) {
      for (const auto& [k, v] : m["axes"].items()) {
        if (k != "repetition") add(&axis_keys, k);
      }
    }
    if (m.contains("gain_names") && m["gain_names"].is_array()) {  // the controller's order
      for (const auto& name : m["gain_names"]) {
        if (name.is_string()) add(&gains, name.get<std::string>());
      }
    }
  }
  std::ostringstream out;
  out << "run_id,repetition,status,tuner";
  for (const auto& k : axis_keys) out << "," << CsvField(k);
  out << ",reason,experiments,iterations,final_J,best_J";
  for (const auto& g : gains) out << "," << CsvField("best_" + g);
  out << "\n";
  for (const auto& [id, m] : manifests) {
    const auto& res = m["result"];
    const nlohmann::json axes = m.value("axes", nlohmann::json::object());
    out << id << "," << (axes.contains("repetition") ? AxisCell(axes["repetition"].get<std::string>()) : "0")
        << "," << m.value("status", "") << "," << CsvField(m.value("tuner", ""));
    for (const auto& k : axis_keys) {
      out << "," << (axes.contains(k) ? CsvField(AxisCell(axes[k].get<std::string>())) : "");
    }
    out << "," << res.value("reason", "") << "," << JsonCell(res.value("experiments", nlohmann::json()))
        << "," << JsonCell(res.value("iterations", nlohmann::json())) << ","
        << JsonCell(res.value("final_J", nlohmann::json())) << ","
        << JsonCell(res.value("best_J", nlohmann::json()));
    const nlohmann::json best = res.value("best_gains", nlohmann::json::object());
    for (const auto& g : gains) out << "," << (best.contains(g) ? JsonCell(best[g]) : "");
    out << "\n";
  }
  return out.str();
}

// A complete run folder found by merge, with its manifest.
struct FoundRun {
  fs::path path;
  nlohmann::json manifest;
};

// What merge finds under the folders' runs/.
struct MergeInput {
  std::map<std::string, FoundRun> runs;  // complete runs, sorted by run id
  std::set<std::string> present;         // every run folder found, whatever its state
};

// The entries of DIR/runs, sorted.
std::vector<fs::path> RunFolderEntries(const std::string& dir) {
  const fs::path root = fs::path(dir) / "runs";
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw ConfigError(fmt::format("merge: '{}' has no runs/ folder", dir));
  std::vector<fs::path> entries;
  for (fs::directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    entries.push_back(it->path());
  }
  if (ec) throw ConfigError(fmt::format("merge: cannot list '{}': {}", root.string(), ec.message()));
  std::sort(entries.begin(), entries.end());
  return entries;
}

// Every run folder under each DIR/runs: the complete ones to merge; failed and damaged ones
// into the report.
MergeInput FindRuns(const std::vector<std::string>& dirs, MergeReport* report) {
  MergeInput in;
  for (const std::string& dir : dirs) {
    for (const fs::path& entry : RunFolderEntries(dir)) {
      const std::string id = entry.filename().string();
      std::error_code ignored;
      if (id.empty() || id.front() == '.' || !fs::is_directory(entry, ignored)) continue;  // not a run
      in.present.insert(id);
      const RunInspection state = InspectRun(entry.string(), id);
      if (state.state == RunInspection::State::kFailed) {
        report->failed.push_back(fmt::format("run {}: {}", id, state.problem));
        continue;
      }
      if (state.state == RunInspection::State::kDamaged) {
        report->damaged.push_back(fmt::format("run {} ({}): {}", id, entry.string(), state.problem));
        continue;
      }
      if (const auto it = in.runs.find(id); it != in.runs.end()) {
        if (it->second.manifest["files"] != state.manifest["files"]) {
          report->damaged.push_back(fmt::format("run {}: '{}' and '{}' hold different data for the same run",
                                                id, it->second.path.string(), entry.string()));
        }
        continue;  // the same run in two folders (overlapping shards): once
      }
      in.runs.emplace(id, FoundRun{entry, state.manifest});
    }
  }
  return in;
}

// The run ids listed in the folders' study_runs.csv (written by every sweep of the study); an
// unreadable or malformed list goes into the report.
std::set<std::string> ListedRunIds(const std::vector<std::string>& dirs, MergeReport* report) {
  std::set<std::string> listed;
  for (const std::string& dir : dirs) {
    const fs::path index = fs::path(dir) / "study_runs.csv";
    std::error_code ec;
    if (!fs::exists(fs::symlink_status(index, ec))) continue;
    std::string text;
    try {
      text = ReadRegularFile(index, std::size_t{64} << 20, "study run list");
    } catch (const DamagedFileError& e) {
      report->damaged.push_back(std::string("study_runs.csv: ") + e.what());
      continue;
    }
    std::istringstream lines(text);
    std::string line;
    std::getline(lines, line);  // header
    for (int n = 2; std::getline(lines, line); ++n) {
      const auto a = line.find(',');
      const auto b = a == std::string::npos ? a : line.find(',', a + 1);
      const std::string id = b == std::string::npos ? "" : line.substr(a + 1, b - a - 1);
      if (id.size() != 16 || id.find_first_not_of("0123456789abcdef") != std::string::npos) {
        report->damaged.push_back(fmt::format("study_runs.csv ({}): line {} is not index,run_id,axes",
                                              index.string(), n));
        break;
      }
      listed.insert(id);
    }
  }
  return listed;
}

// Runs of the study that have no folder at all never ran, or are still to run: the merged
// tables would be silently incomplete.
void ReportMissingRuns(const std::vector<std::string>& dirs, const MergeInput& in, MergeReport* report) {
  for (const std::string& id : ListedRunIds(dirs, report)) {
    if (!in.present.count(id)) {
      report->damaged.push_back(fmt::format(
          "run {}: listed in study_runs.csv but has no folder under runs/ (it never ran, or is "
          "still to run)", id));
    }
  }
}

struct MergedHeaders {
  std::string experiments, iterations;
};

// Every run's columns must agree (one gain space per merge).
MergedHeaders CommonHeaders(const std::map<std::string, FoundRun>& runs) {
  MergedHeaders headers;
  for (const auto& [id, found] : runs) {
    for (auto [file, header] : {std::pair{"experiments.csv", &headers.experiments},
                                std::pair{"iterations.csv", &headers.iterations}}) {
      const std::string first = FirstLine(found.path / file);
      if (header->empty()) *header = first;
      if (first != *header) {
        throw ConfigError(fmt::format("merge: cannot use '{}': its columns ({}) differ from the other "
                                      "runs' ({}); merge runs of one gain space together",
                                      (found.path / file).string(), first, *header));
      }
    }
  }
  return headers;
}

// Damaged or incomplete folders stop the merge before anything is written, unless skip_damaged.
void RefuseDamaged(const MergeReport& report, const MergeOptions& options) {
  if (report.damaged.empty() || options.skip_damaged) return;
  std::string list;
  for (const std::string& d : report.damaged) list += "\n  " + d;
  throw DamagedRunsError(
      fmt::format("merge: {} damaged or incomplete run folder{} (nothing written; sweep the study "
                  "again to redo {}, or merge with --skip-damaged):{}",
                  report.damaged.size(), report.damaged.size() == 1 ? "" : "s",
                  report.damaged.size() == 1 ? "it" : "them", list),
      report.damaged);
}

// out_dir/{experiments,iterations,runs}.csv from the runs, in run-id order.
void WriteMergedTables(const std::map<std::string, FoundRun>& runs, const MergedHeaders& headers,
                       const fs::path& out) {
  for (auto [file, header] : {std::pair{"experiments.csv", &headers.experiments},
                              std::pair{"iterations.csv", &headers.iterations}}) {
    WriteFileAtomically(out / file, [&, file = file, header = header](std::ostream& s) {
      s << *header << "\n";
      for (const auto& [id, found] : runs) {
        CopyRows(found.path / file, found.manifest["files"][file]["fnv1a64"].get<std::string>(), s);
      }
    });
  }
  std::map<std::string, nlohmann::json> manifests;
  for (const auto& [id, found] : runs) manifests[id] = found.manifest;
  WriteFileAtomically(out / "runs.csv", RunsTable(manifests));
}

}  // namespace

MergeReport MergeRunFolders(const std::vector<std::string>& dirs, const std::string& out_dir,
                            const MergeOptions& options) {
  MergeReport report;
  const MergeInput in = FindRuns(dirs, &report);
  ReportMissingRuns(dirs, in, &report);
  const MergedHeaders headers = CommonHeaders(in.runs);
  RefuseDamaged(report, options);
  if (in.runs.empty()) {
    throw ConfigError(fmt::format("merge: no complete run under {}/runs", fmt::join(dirs, "/runs, ")));
  }
  WriteMergedTables(in.runs, headers, out_dir);
  report.merged = static_cast<int>(in.runs.size());
  return report;
}

int MergeRuns(const std::vector<std::string>& dirs, const std::string& out_dir) {
  return MergeRunFolders(dirs, out_dir).merged;
}

bool RerunAndCompare(const std::string& run_dir, std::string* report) {
  const fs::path dir = run_dir;
  // A folder no run was ever written to (none of a run's files), or another command's result,
  // is not a damaged run: say what it is.
  {
    std::error_code ec;
    bool any = fs::exists(dir / "manifest.json", ec);
    for (const std::string& file : kRunDataFiles) any = any || fs::exists(dir / file, ec);
    if (!any) {
      throw ConfigError(fmt::format("rerun: '{}' is not a run folder: it holds none of a run's "
                                    "files (manifest.json, {}); rerun takes a folder written by "
                                    "`tunebench tune` or a sweep's runs/<id>",
                                    ShortenForMessage(run_dir), fmt::join(kRunDataFiles, ", ")));
    }
    try {
      const nlohmann::json m = nlohmann::json::parse(ReadRegularFile(dir / "manifest.json", 1u << 20, "run manifest"));
      const std::string command = m.is_object() ? m.value("command", "") : "";
      if (!command.empty() && command != "tune" && command != "sweep") {
        throw ConfigError(fmt::format("rerun: '{}' is not a run folder: its manifest.json is of "
                                      "`tunebench {}`; rerun takes a folder written by `tunebench "
                                      "tune` or a sweep's runs/<id>",
                                      ShortenForMessage(run_dir), ShortenForMessage(command)));
      }
    } catch (const ConfigError&) {
      throw;
    } catch (const std::exception&) {
      // Unreadable or not JSON: InspectRun below names what is wrong with it.
    }
  }
  const RunInspection stored = InspectRun(run_dir);
  if (stored.state == RunInspection::State::kDamaged) {
    throw DamagedRunsError(fmt::format("rerun: the stored run '{}' is damaged: {}", run_dir, stored.problem),
                           {stored.problem});
  }
  if (stored.state == RunInspection::State::kFailed) {
    *report = fmt::format("  the stored run failed ({}): nothing to compare\n", stored.problem);
    return false;
  }
  const Config config = LoadConfig((dir / "config.toml").string());
  std::error_code tmp_error;
  const fs::path tmp_root = fs::temp_directory_path(tmp_error);
  if (tmp_error) {
    const char* tmpdir = std::getenv("TMPDIR");
    throw ConfigError(fmt::format(
        "rerun: no folder for temporary files: TMPDIR = '{}' ({}); expected a writable folder, or "
        "TMPDIR unset", tmpdir != nullptr ? ShortenForMessage(tmpdir) : std::string(), tmp_error.message()));
  }
  std::string tmp_name = (tmp_root / "tunebench-rerun-XXXXXX").string();
  if (::mkdtemp(tmp_name.data()) == nullptr) {
    throw std::runtime_error(fmt::format("rerun: cannot create a temporary folder '{}': {}", tmp_name,
                                         std::strerror(errno)));
  }
  const fs::path tmp = tmp_name;
  bool identical = true;
  std::ostringstream s;
  try {
    RunTuning(config, tmp.string(), "rerun");
    for (const std::string& file : kRunDataFiles) {
      auto read = [](const fs::path& p) { return ReadRegularFile(p, std::size_t{1} << 30, "run file"); };
      const std::string a = read(dir / file), b = read(tmp / file);
      const bool same = !a.empty() && a == b;
      identical = identical && same;
      s << fmt::format("  {:16s} {} ({} bytes)\n", file, same ? "identical" : "DIFFERS", a.size());
    }
    // The result the stored manifest records (what merge puts in runs.csv) must be the rerun's.
    const nlohmann::json again = nlohmann::json::parse(
        ReadRegularFile(tmp / "manifest.json", std::size_t{4} << 20, "run manifest"));
    const bool same_result = again.contains("result") && again["result"] == stored.manifest["result"];
    identical = identical && same_result;
    s << fmt::format("  {:16s} {}\n", "manifest result", same_result ? "identical" : "DIFFERS");
  } catch (...) {
    std::error_code ignored;
    fs::remove_all(tmp, ignored);
    throw;
  }
  std::error_code ignored;
  fs::remove_all(tmp, ignored);
  *report = s.str();
  return identical;
}

}  // namespace tunebench
