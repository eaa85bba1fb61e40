#include "experiments/sweep/sweep.h"

#include <unistd.h>

#include <algorithm>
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
#include "experiments/setup/setup.h"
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

toml::table ParseFile(const fs::path& path) {
  try {
    return toml::parse_file(path.string());
  } catch (const toml::parse_error& e) {
    throw ConfigError(fmt::format("{}:{}:{}: TOML syntax error: {}", path.string(),
                                  e.source().begin.line, e.source().begin.column, e.description()));
  }
}

struct Axis {
  std::vector<std::string> keys;
  std::vector<std::vector<const toml::node*>> values;  // values[i][j]: value i of key j
};

std::vector<Axis> ParseAxes(const toml::table& study, const std::string& path) {
  std::vector<Axis> axes;
  if (const auto* list = study["axes"].as_array()) {
    for (std::size_t a = 0; a < list->size(); ++a) {
      const auto* t = (*list)[a].as_table();
      if (t == nullptr) throw ConfigError(fmt::format("{}: axes[{}] is not a table", path, a));
      Axis axis;
      if (const auto key = (*t)["key"].value<std::string>()) {
        axis.keys.push_back(*key);
      } else if (const auto* keys = (*t)["keys"].as_array()) {
        for (const auto& k : *keys) {
          const auto s = k.value<std::string>();
          if (!s) throw ConfigError(fmt::format("{}: axes[{}].keys: expected strings", path, a));
          axis.keys.push_back(*s);
        }
      } else {
        throw ConfigError(fmt::format("{}: axes[{}] needs 'key' or 'keys'", path, a));
      }
      const auto* values = (*t)["values"].as_array();
      if (values == nullptr || values->empty()) {
        throw ConfigError(fmt::format("{}: axes[{}].values: expected a non-empty array", path, a));
      }
      for (const auto& v : *values) {
        std::vector<const toml::node*> tuple;
        if (axis.keys.size() == 1) {
          tuple.push_back(&v);
        } else {
          const auto* items = v.as_array();
          if (items == nullptr || items->size() != axis.keys.size()) {
            throw ConfigError(fmt::format("{}: axes[{}].values: each entry of a zipped axis must "
                                          "be an array of {} values, got {}",
                                          path, a, axis.keys.size(), NodeText(v)));
          }
          for (const auto& item : *items) tuple.push_back(&item);
        }
        axis.values.push_back(tuple);
      }
      axes.push_back(std::move(axis));
    }
  }
  return axes;
}

// Cartesian product of the axes (last fastest), then repetitions; every run's configuration
// is parsed, validated and checked against its controller (CheckSetup) before anything runs.
std::vector<SweepRun> ExpandRuns(const toml::table& base, const std::vector<Axis>& axes,
                                 std::int64_t repetitions, std::int64_t seed,
                                 const std::string& path) {
  std::vector<SweepRun> runs;
  std::size_t total = static_cast<std::size_t>(repetitions);
  for (const Axis& axis : axes) total *= axis.values.size();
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

bool StdoutIsTerminal() { return ::isatty(STDOUT_FILENO) == 1; }

}  // namespace

Study LoadStudy(const std::string& path) {
  const toml::table study = ParseFile(path);
  const std::set<std::string> known = {"name", "base", "repetitions", "seed", "config", "axes"};
  for (const auto& [k, node] : study) {
    if (!known.count(std::string(k.str()))) {
      throw ConfigError(fmt::format("{}: unknown study key '{}': expected one of name, base, "
                                    "repetitions, seed, [config], [[axes]]",
                                    path, k.str()));
    }
  }
  Study out;
  out.source = path;
  out.name = study["name"].value_or(fs::path(path).stem().string());
  toml::table base;
  if (const auto b = study["base"].value<std::string>(); b && !b->empty()) {
    base = ParseFile(fs::path(path).parent_path() / *b);
  }
  if (const auto* overrides = study["config"].as_table()) Merge(base, *overrides);
  const std::int64_t repetitions = study["repetitions"].value_or(std::int64_t{1});
  const std::int64_t seed = study["seed"].value_or(std::int64_t{0});
  if (repetitions < 1) {
    throw ConfigError(fmt::format("{}: study key 'repetitions' = {} is invalid: expected an integer >= 1",
                                  path, repetitions));
  }

  const std::vector<Axis> axes = ParseAxes(study, path);

  out.runs = ExpandRuns(base, axes, repetitions, seed, path);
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

SweepReport RunSweep(const Study& study, const SweepOptions& options) {
  const fs::path out = options.out_dir;
  const std::vector<const SweepRun*> mine = ShardRuns(study, options.shard, options.num_shards);
  SweepReport report;
  report.selected = static_cast<int>(mine.size());
  std::vector<const SweepRun*> todo;
  for (const SweepRun* run : mine) {
    if (IsCompleteRun((out / "runs" / run->run_id).string())) {
      ++report.skipped;
    } else {
      todo.push_back(run);
    }
  }
  const int threads = options.threads > 0 ? options.threads
                                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  tbb::global_control limit(tbb::global_control::max_allowed_parallelism,
                            static_cast<std::size_t>(threads));
  std::atomic<int> done{0}, failed{0};
  std::mutex print;
  const bool show = options.progress && StdoutIsTerminal();
  const auto start = std::chrono::steady_clock::now();
  tbb::parallel_for(std::size_t{0}, todo.size(), [&](std::size_t i) {
    const SweepRun& run = *todo[i];
    const fs::path dir = out / "runs" / run.run_id;
    try {
      const TuningRunResult r = RunTuning(run.config, dir.string(), "sweep", run.axes);
      if (r.reason == "failure") ++failed;
    } catch (const std::exception& e) {
      // A run that cannot even start (say, an ill-posed scenario) is recorded and the sweep goes
      // on; its manifest is not "complete", so a later sweep tries it again.
      ++failed;
      nlohmann::json m;
      m["run_id"] = run.run_id;
      m["status"] = "failed";
      m["error"] = e.what();
      WriteFileAtomically(dir / "manifest.json", m.dump(2) + "\n");
      std::lock_guard<std::mutex> lock(print);
      std::cerr << "tunebench sweep: run " << run.index << " (" << run.run_id << ") failed: " << e.what() << "\n";
    }
    const int n = ++done;
    if (show) {
      std::lock_guard<std::mutex> lock(print);
      const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
      const double rate = n / std::max(elapsed, 1e-9);
      std::cout << fmt::format("\r  {}/{} runs, {:.2f} runs/s, {:.0f} s left   ", n, todo.size(),
                               rate, (todo.size() - n) / rate)
                << std::flush;
    }
  });
  if (show) std::cout << "\n";
  report.ran = done;
  report.failed = failed;
  // The study's run list (the same in every shard, so concurrent shards write the same bytes).
  std::ostringstream index;
  index << "index,run_id,axes\n";
  for (const SweepRun& run : study.runs) {
    std::string axes;
    for (const auto& [k, v] : run.axes) axes += (axes.empty() ? "" : "; ") + k + " = " + v;
    std::replace(axes.begin(), axes.end(), '"', '\'');
    index << fmt::format("{},{},\"{}\"\n", run.index, run.run_id, axes);
  }
  WriteFileAtomically(out / "study_runs.csv", index.str());
  return report;
}

namespace {

// A CSV field: quoted when it holds a comma, a quote or a line break.
std::string CsvField(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string q = "\"";
  for (char c : text) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// An axis value as a table cell: strings without their TOML quotes, everything else as written.
std::string AxisCell(const std::string& toml_text) {
  if (toml_text.size() >= 2 && toml_text.front() == '"' && toml_text.back() == '"') {
    return toml_text.substr(1, toml_text.size() - 2);
  }
  return toml_text;
}

// One run's data file without its header; the header must equal `*header` (set by the first).
std::string DataRows(const fs::path& file, std::string* header) {
  std::ifstream in(file);
  std::string first, line, text;
  if (!in || !std::getline(in, first) || first.empty()) {
    throw ConfigError(fmt::format("merge: cannot use '{}': missing, empty or unreadable", file.string()));
  }
  if (header->empty()) *header = first;
  if (first != *header) {
    throw ConfigError(fmt::format("merge: cannot use '{}': its columns ({}) differ from the other "
                                  "runs' ({}); merge runs of one gain space together",
                                  file.string(), first, *header));
  }
  while (std::getline(in, line)) text += line + "\n";
  return text;
}

nlohmann::json ReadManifest(const fs::path& file) {
  std::ifstream in(file);
  try {
    nlohmann::json m = nlohmann::json::parse(in);
    if (!m.is_object() || !m.contains("result") || !m["result"].is_object()) {
      throw std::runtime_error("no result object");
    }
    return m;
  } catch (const std::exception& e) {
    throw ConfigError(fmt::format("merge: cannot use '{}': {}", file.string(), e.what()));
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
  for (const auto& g : gains) out << ",best_" << g;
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

}  // namespace

int MergeRuns(const std::vector<std::string>& dirs, const std::string& out_dir) {
  std::map<std::string, fs::path> runs;  // sorted by run id
  for (const std::string& dir : dirs) {
    const fs::path root = fs::path(dir) / "runs";
    if (!fs::is_directory(root)) throw ConfigError(fmt::format("merge: '{}' has no runs/ folder", dir));
    for (const auto& entry : fs::directory_iterator(root)) {
      if (entry.is_directory() && IsCompleteRun(entry.path().string())) {
        runs.emplace(entry.path().filename().string(), entry.path());
      }
    }
  }
  if (runs.empty()) {
    throw ConfigError(fmt::format("merge: no complete run under {}/runs", fmt::join(dirs, "/runs, ")));
  }
  std::map<std::string, nlohmann::json> manifests;
  std::string experiments, iterations, experiments_header, iterations_header;
  for (const auto& [id, path] : runs) {
    manifests[id] = ReadManifest(path / "manifest.json");
    experiments += DataRows(path / "experiments.csv", &experiments_header);
    iterations += DataRows(path / "iterations.csv", &iterations_header);
  }
  const fs::path out = out_dir;
  WriteFileAtomically(out / "experiments.csv", experiments_header + "\n" + experiments);
  WriteFileAtomically(out / "iterations.csv", iterations_header + "\n" + iterations);
  WriteFileAtomically(out / "runs.csv", RunsTable(manifests));
  return static_cast<int>(runs.size());
}

bool RerunAndCompare(const std::string& run_dir, std::string* report) {
  const fs::path dir = run_dir;
  const Config config = LoadConfig((dir / "config.toml").string());
  const fs::path tmp = fs::temp_directory_path() /
                       fmt::format("tunebench-rerun-{}-{}", ::getpid(), RunId(config));
  fs::remove_all(tmp);
  RunTuning(config, tmp.string(), "rerun");
  bool identical = true;
  std::ostringstream s;
  for (const char* file : {"config.toml", "experiments.csv", "iterations.csv"}) {
    auto read = [](const fs::path& p) {
      std::ifstream in(p, std::ios::binary);
      return std::string(std::istreambuf_iterator<char>(in), {});
    };
    const std::string a = read(dir / file), b = read(tmp / file);
    const bool same = !a.empty() && a == b;
    identical = identical && same;
    s << fmt::format("  {:16s} {} ({} bytes)\n", file, same ? "identical" : "DIFFERS", a.size());
  }
  fs::remove_all(tmp);
  *report = s.str();
  return identical;
}

}  // namespace tunebench
