// A damaged-file fuzzer over the files a real (small, fast) run reads back: the run manifests,
// data files and study_runs.csv of a sweep, and the truth cache. Each is mutated — truncated,
// bytes flipped, JSON values changed in type, numbers forged — and what reads it back must
// either refuse it (a damaged run, a DamagedFileError: exit 3) or give the correct result
// (the pristine merged tables, the true J* and ρ*): never a crash, a hang or a silent wrong
// number. The mutations are seeded: a failure names the seed and the mutation, and reproduces.
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "experiments/config/config.h"
#include "experiments/io/atomic_file.h"
#include "experiments/suite/problems.h"
#include "experiments/suite/truth.h"
#include "experiments/sweep/sweep.h"
#include "experiments/sweep/tuning_run.h"
#include "tests/scratch_files.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

// Every scratch folder of this file is "fuzz"'s (tests/scratch_files.h).
struct TempDir : scratch::TempDir {
  TempDir() : scratch::TempDir("fuzz") {}
};
using scratch::Read;
using scratch::Write;

// One mutation of a file's text: its name (for failure messages) and the new text.
struct Mutation {
  std::string name;
  std::string text;
};

// Every leaf of a JSON value, as JSON pointers.
void Leaves(const nlohmann::json& j, const nlohmann::json::json_pointer& at,
            std::vector<nlohmann::json::json_pointer>* out) {
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) Leaves(v, at / k, out);
  } else if (j.is_array() && !j.empty()) {
    for (std::size_t i = 0; i < j.size(); ++i) Leaves(j[i], at / i, out);
  } else {
    out->push_back(at);
  }
}

class Mutator {
 public:
  explicit Mutator(std::uint32_t seed) : rng_(seed) {}

  Mutation Next(const std::string& text) {
    const bool json = !text.empty() && (text.front() == '{' || text.front() == '[');
    switch (Pick(json ? 6 : 3)) {
      case 0: {
        const std::size_t at = Pick(text.size());
        return {fmt::format("truncated to {} of {} bytes", at, text.size()), text.substr(0, at)};
      }
      case 1: {
        std::string t = text;
        const std::size_t at = Pick(t.size());
        const char was = t[at];
        t[at] = static_cast<char>(t[at] ^ static_cast<char>(1 + Pick(255)));
        return {fmt::format("byte {} flipped ({:#04x} → {:#04x})", at, static_cast<unsigned char>(was),
                            static_cast<unsigned char>(t[at])),
                t};
      }
      case 2: {
        std::string t = text;
        const std::size_t at = Pick(t.size());
        const std::size_t n = std::min<std::size_t>(1 + Pick(16), t.size() - at);
        t.erase(at, n);
        return {fmt::format("{} bytes deleted at {}", n, at), t};
      }
      default: return JsonMutation(text);
    }
  }

 private:
  std::size_t Pick(std::size_t n) {
    return n == 0 ? 0 : std::uniform_int_distribution<std::size_t>(0, n - 1)(rng_);
  }

  Mutation JsonMutation(const std::string& text) {
    nlohmann::json j = nlohmann::json::parse(text);
    std::vector<nlohmann::json::json_pointer> leaves;
    Leaves(j, nlohmann::json::json_pointer(), &leaves);
    const nlohmann::json::json_pointer at = leaves[Pick(leaves.size())];
    nlohmann::json& v = j[at];
    const std::string was = v.dump().substr(0, 40);
    static const std::vector<nlohmann::json> kOthers = {
        nullptr, "text", -5, 0, 1e-9, 1e300, true, nlohmann::json::array(), nlohmann::json::object(),
        nlohmann::json::array({1, 2})};
    if (v.is_number() && Pick(2) == 0) {
      const double x = v.get<double>();
      const double forged[] = {x * (1 + 1e-12), -x, x / 2, x + 1, 0.0};
      v = forged[Pick(5)];
    } else {
      v = kOthers[Pick(kOthers.size())];
    }
    return {fmt::format("{} = {} (was {})", at.to_string(), v.dump().substr(0, 40), was), j.dump(2)};
  }

  std::mt19937 rng_;
};

std::string TinyStudy() {
  return "name = \"fuzz\"\n[config.scenario]\nperiod = 0.5\n[config.tuner]\nkind = \"random\"\n"
         "budget = 3\n[[axes]]\nkey = \"tuner.random.include_initial\"\nvalues = [true, false]\n";
}

SweepOptions Quiet(const fs::path& out) {
  SweepOptions o;
  o.out_dir = out.string();
  o.threads = 1;
  o.progress = false;
  return o;
}

// Merges `dir` into `dir/merged`: the merged tables when merge accepted everything, "" when it
// refused (a damaged run, a ConfigError naming the file).
std::string MergedOrRefused(const fs::path& dir, const char* table) {
  fs::remove_all(dir / "merged");
  try {
    MergeRunFolders({dir.string()}, (dir / "merged").string());
  } catch (const DamagedRunsError&) {
    return "";
  } catch (const ConfigError&) {
    return "";
  }
  return Read(dir / "merged" / table);
}

TEST(DamagedFilesFuzzTest, SweepFilesAreRefusedOrMergedCorrectly) {
  TempDir dir;
  Write(dir / "study.toml", TinyStudy());
  const Study study = LoadStudy((dir / "study.toml").string());
  const fs::path pristine = dir / "pristine";
  ASSERT_EQ(RunSweep(study, Quiet(pristine)).ran, 2);
  ASSERT_EQ(MergeRuns({pristine.string()}, (pristine / "merged").string()), 2);
  const std::string runs_csv = Read(pristine / "merged" / "runs.csv");
  const std::string experiments_csv = Read(pristine / "merged" / "experiments.csv");
  const std::string victim = study.runs[1].run_id;
  const nlohmann::json result =
      nlohmann::json::parse(Read(pristine / "runs" / victim / "manifest.json"))["result"];

  struct Target {
    fs::path file;  // relative to the sweep folder
    int mutations;
  };
  const std::vector<Target> targets = {
      {fs::path("runs") / victim / "manifest.json", 60},
      {fs::path("runs") / victim / "experiments.csv", 15},
      {fs::path("runs") / victim / "iterations.csv", 10},
      {fs::path("runs") / victim / "config.toml", 10},
      {"study_runs.csv", 15},
  };
  const fs::path copy = dir / "copy";
  Mutator mutator(20240623);
  int refused = 0, accepted = 0;
  for (const Target& target : targets) {
    const std::string original = Read(pristine / target.file);
    for (int i = 0; i < target.mutations; ++i) {
      const Mutation m = mutator.Next(original);
      SCOPED_TRACE(target.file.string() + ": " + m.name);
      fs::remove_all(copy);
      fs::create_directories(copy);
      fs::copy(pristine, copy, fs::copy_options::recursive);
      Write(copy / target.file, m.text);
      const RunInspection inspected = InspectRun((copy / "runs" / victim).string(), victim);
      if (inspected.state == RunInspection::State::kComplete) {
        EXPECT_EQ(inspected.manifest["result"], result);  // accepted only when right
      }
      const std::string runs = MergedOrRefused(copy, "runs.csv");
      if (runs.empty()) {
        ++refused;
        continue;
      }
      ++accepted;
      EXPECT_EQ(runs, runs_csv);
      EXPECT_EQ(Read(copy / "merged" / "experiments.csv"), experiments_csv);
    }
  }
  EXPECT_GT(refused, 0);
  // Resuming a damaged folder redoes exactly what is damaged; the merge is then the pristine one.
  fs::remove_all(copy);
  fs::create_directories(copy);
  fs::copy(pristine, copy, fs::copy_options::recursive);
  Write(copy / "runs" / victim / "manifest.json",
        mutator.Next(Read(pristine / "runs" / victim / "manifest.json")).text + " ");
  RunSweep(study, Quiet(copy));
  EXPECT_EQ(MergedOrRefused(copy, "runs.csv"), runs_csv);
}

TEST(DamagedFilesFuzzTest, TheTruthCacheIsRefusedOrGivesTheTrueOptimum) {
  TempDir dir;
  Config c = InstanceConfig(FindProblem("paper"), 1);
  c.compare.grid_points = 4;
  std::string note;
  const GroundTruth truth = CachedGroundTruth(c, dir.path().string(), 2, false, &note);
  const fs::path file = dir / (truth.key + ".json");
  const std::string original = Read(file);
  Mutator mutator(7);
  for (int i = 0; i < 20; ++i) {
    const Mutation m = mutator.Next(original);
    SCOPED_TRACE(m.name);
    Write(file, m.text);
    try {
      const GroundTruth t = CachedGroundTruth(c, dir.path().string(), 2, false, &note);
      EXPECT_EQ(t.J_star, truth.J_star);
      EXPECT_EQ(t.rho_star, truth.rho_star);
      EXPECT_EQ(t.names, truth.names);
    } catch (const DamagedFileError& e) {
      EXPECT_THAT(e.what(), ::testing::HasSubstr(file.string()));
    }
  }
}

}  // namespace
}  // namespace tunebench
