// Trust nothing it did not write (issue 23), one section per class:
//
// 1. Code only from the installation: plotting scripts (and the modules they import) are never
//    taken from the working folder.
// 2. Writes stay inside: a symbolic link at an output file or at any folder below the one the
//    user named is refused, naming it (tune, sweep, merge, the atomic writer itself).
// 3. Read-back files are verified: FIFOs, devices, folders and links in place of a file are
//    refused without blocking, sizes are checked before reading; the truth cache's values are
//    rerun; a manifest's result block is inside its checksum.
// 4. Bounded everything: one thread cap; tuner options that drive memory have limits; TOML
//    nesting is limited before toml++ parses.
// 5. Failures are failures: messages quote at most ~200 characters of a value; SIGTERM removes
//    the temporaries of writes in flight.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "experiments/config/config.h"
#include "experiments/io/atomic_file.h"
#include "experiments/io/figures.h"
#include "experiments/io/manifest.h"
#include "experiments/setup/threads.h"
#include "experiments/suite/problems.h"
#include "experiments/suite/truth.h"
#include "experiments/sweep/sweep.h"
#include "experiments/sweep/tuning_run.h"
#include "tuners/bo/bo_tuner.h"
#include "tuners/ceres/ceres_tuner.h"
#include "tuners/pagmo/pagmo_tuner.h"
#include "tests/scratch_files.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

// Every scratch folder of this file is "trust"'s (tests/scratch_files.h).
struct TempDir : scratch::TempDir {
  TempDir() : scratch::TempDir("trust") {}
};
using scratch::Read;
using scratch::Write;

template <class E, class F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "(no error)";
}

bool AnyContaining(const fs::path& dir, const std::string& needle) {
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (e.path().filename().string().find(needle) != std::string::npos) return true;
  }
  return false;
}

std::string TinyStudy() {
  return "name = \"tiny\"\n[config.scenario]\nperiod = 0.5\n[config.tuner]\nkind = \"random\"\n"
         "budget = 3\n[[axes]]\nkey = \"tuner.random.include_initial\"\nvalues = [true, false]\n";
}

SweepOptions Quiet(const fs::path& out) {
  SweepOptions o;
  o.out_dir = out.string();
  o.threads = 1;
  o.progress = false;
  return o;
}

// Runs f in the folder `dir`, then returns to the previous working folder.
template <class F>
void InFolder(const fs::path& dir, F&& f) {
  const fs::path before = fs::current_path();
  fs::current_path(dir);
  try {
    f();
  } catch (...) {
    fs::current_path(before);
    throw;
  }
  fs::current_path(before);
}

// ------------------------------------------------ 1. code only from the installation

TEST(PlottingScriptsTest, AreFoundOnlyInTheInstallationOrTheSourceTree) {
  for (const std::string& folder : PlottingScriptFolders()) {
    EXPECT_TRUE(fs::path(folder).is_absolute()) << folder;
  }
  EXPECT_EQ(FindPlottingScript("plot_compare.py"),
            (fs::path(TUNEBENCH_SOURCE_DIR) / "notebooks-data" / "plot_compare.py").lexically_normal().string());
  EXPECT_EQ(FindPlottingScript("../plot_compare.py"), "");
  EXPECT_EQ(FindPlottingScript("/etc/passwd"), "");
}

TEST(PlottingScriptsTest, AScriptPlantedInTheWorkingFolderNeverRuns) {
  TempDir dir;
  const fs::path marker = dir / "RAN";
  const std::string payload =
      fmt::format("open({}, 'w').write('planted code ran')\n", nlohmann::json(marker.string()).dump());
  fs::create_directories(dir / "notebooks-data");
  Write(dir / "notebooks-data" / "planted.py", payload);
  // Modules the real scripts import, planted beside them and in the working folder itself.
  for (const char* module : {"plotting.py", "pandas.py", "matplotlib.py", "numpy.py"}) {
    Write(dir / "notebooks-data" / module, payload);
    Write(dir / module, payload);
  }
  Write(dir / "sitecustomize.py", payload);
  fs::create_directories(dir / "out");
  InFolder(dir.path(), [&] {
    const std::string planted = DrawFigures("planted.py", "out");
    EXPECT_THAT(planted, HasSubstr("not found"));
    EXPECT_THAT(planted, HasSubstr(TUNEBENCH_SOURCE_DIR));
    if (!PlottingPython().empty()) {
      // The real script runs (and fails: the folder holds no results), importing nothing planted.
      DrawFigures("plot_compare.py", "out");
    }
  });
  EXPECT_FALSE(fs::exists(marker)) << Read(marker);
}

// -------------------------------------------------------------- 2. writes stay inside

TEST(NoFollowTest, ALinkAtTheOutputFileIsRefusedNamingItAndItsTargetIsUntouched) {
  TempDir dir;
  fs::create_directories(dir / "outside");
  Write(dir / "outside" / "victim", "precious\n");
  fs::create_directories(dir / "out");
  fs::create_symlink(dir / "outside" / "victim", dir / "out" / "config.toml");
  const fs::path link = dir / "out" / "config.toml";
  const std::string error = ErrorOf<OutputError>([&] { WriteFileAtomically(link, "x\n"); });
  EXPECT_THAT(error, HasSubstr(link.string()));
  EXPECT_THAT(error, HasSubstr("symbolic link"));
  EXPECT_THAT(ErrorOf<OutputError>([&] { CheckOutputDir((dir / "out").string(), {"config.toml"}); }),
              HasSubstr("symbolic link"));
  EXPECT_THAT(ErrorOf<OutputError>([&] { CheckOutputFile(link.string()); }), HasSubstr("symbolic link"));
  // A dangling link (to a file that does not exist yet) is refused too.
  fs::create_symlink(dir / "outside" / "new", dir / "out" / "trace.csv");
  EXPECT_THAT(ErrorOf<OutputError>([&] { WriteFileAtomically(dir / "out" / "trace.csv", "x"); }),
              HasSubstr("trace.csv"));
  EXPECT_EQ(Read(dir / "outside" / "victim"), "precious\n");
  EXPECT_FALSE(fs::exists(dir / "outside" / "new"));
  EXPECT_FALSE(AnyContaining(dir.path(), ".tmp."));
}

TEST(NoFollowTest, ALinkAtAnyFolderBelowTheNamedOneIsRefused) {
  TempDir dir;
  fs::create_directories(dir / "outside");
  fs::create_directories(dir / "out" / "runs");
  fs::create_symlink(dir / "outside", dir / "out" / "runs" / "abc");
  const std::string error =
      ErrorOf<OutputError>([&] { WriteFileBelow(dir / "out", "runs/abc/manifest.json", "x"); });
  EXPECT_THAT(error, HasSubstr((dir / "out" / "runs" / "abc").string()));
  EXPECT_THAT(error, HasSubstr("symbolic link"));
  EXPECT_TRUE(fs::is_empty(dir / "outside"));
  EXPECT_THAT(ErrorOf<OutputError>([&] { WriteFileBelow(dir / "out", "../escape", "x"); }),
              HasSubstr(".."));
  // The folder the user named may itself be a link: that is the user's choice.
  fs::create_symlink(dir / "outside", dir / "named");
  WriteFileBelow(dir / "named", "sub/file.csv", "ok\n");
  EXPECT_EQ(Read(dir / "outside" / "sub" / "file.csv"), "ok\n");
}

TEST(NoFollowTest, TuneRefusesAPlantedConfigLink) {
  TempDir dir;
  fs::create_directories(dir / "run");
  Write(dir / "victim", "precious\n");
  fs::create_symlink(dir / "victim", dir / "run" / "config.toml");
  Config config;
  config.scenario.period = 0.5;
  config.tuner.kind = "random";
  config.tuner.budget = 2;
  EXPECT_THAT(ErrorOf<OutputError>([&] { RunTuning(config, (dir / "run").string()); }),
              HasSubstr("config.toml"));
  EXPECT_EQ(Read(dir / "victim"), "precious\n");
}

TEST(NoFollowTest, SweepNeverWritesThroughALinkedRunFolderAndMergeNeverThroughALinkedTable) {
  TempDir dir;
  Write(dir / "study.toml", TinyStudy());
  const Study study = LoadStudy((dir / "study.toml").string());
  fs::create_directories(dir / "outside");
  fs::create_directories(dir / "out" / "runs");
  fs::create_symlink(dir / "outside", dir / "out" / "runs" / study.runs[0].run_id);
  const SweepReport r = RunSweep(study, Quiet(dir / "out"));
  EXPECT_EQ(r.failed, 1);
  EXPECT_TRUE(fs::is_empty(dir / "outside"));
  // merge neither reads the linked run nor writes runs.csv through a planted link.
  Write(dir / "victim", "precious\n");
  fs::create_symlink(dir / "victim", dir / "out" / "runs.csv");
  EXPECT_THROW(MergeRunFolders({(dir / "out").string()}, (dir / "out").string(), {true}), OutputError);
  EXPECT_EQ(Read(dir / "victim"), "precious\n");
  // A planted study_runs.csv link stops the sweep before any run.
  fs::remove(dir / "out" / "runs" / study.runs[0].run_id);
  fs::remove(dir / "out" / "study_runs.csv");
  fs::create_symlink(dir / "victim", dir / "out" / "study_runs.csv");
  EXPECT_THAT(ErrorOf<OutputError>([&] { RunSweep(study, Quiet(dir / "out")); }),
              HasSubstr("study_runs.csv"));
  EXPECT_EQ(Read(dir / "victim"), "precious\n");
}

// --------------------------------------------------------- 3. read-back files verified

TEST(ReadRegularFileTest, RefusesFifosFoldersLinksAndLargeFilesWithoutBlocking) {
  TempDir dir;
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
  fs::create_directory(dir / "folder");
  Write(dir / "file", "12345");
  fs::create_symlink(dir / "file", dir / "link");
  const auto start = std::chrono::steady_clock::now();
  for (const char* name : {"fifo", "folder", "link"}) {
    const std::string error =
        ErrorOf<DamagedFileError>([&] { ReadRegularFile(dir / name, 100, "test cache"); });
    EXPECT_THAT(error, HasSubstr("test cache '" + (dir / name).string() + "'")) << name;
  }
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));  // no hang
  EXPECT_THAT(ErrorOf<DamagedFileError>([&] { ReadRegularFile("/dev/zero", 100, "x"); }),
              HasSubstr("character device"));
  EXPECT_THAT(ErrorOf<DamagedFileError>([&] { ReadRegularFile(dir / "file", 4, "x"); }),
              HasSubstr("more than the limit of 4 bytes"));
  EXPECT_EQ(ReadRegularFile(dir / "file", 5, "x"), "12345");
}

Config TruthConfig() {
  Config c = InstanceConfig(FindProblem("paper"), 1);
  c.compare.grid_points = 5;
  return c;
}

TEST(TruthCacheTest, ForgedValuesAreRerunAndRecomputedNeverReported) {
  TempDir dir;
  const Config c = TruthConfig();
  std::string note;
  const GroundTruth truth = CachedGroundTruth(c, dir.path().string(), 2, false, &note);
  const fs::path file = dir / (truth.key + ".json");
  const std::string pristine = Read(file);
  ASSERT_TRUE(CachedGroundTruth(c, dir.path().string(), 2, false, &note).from_cache);
  const std::vector<std::pair<std::string, nlohmann::json>> forgeries = {
      {"J_star", 0.0001},
      {"rho_star", nlohmann::json::array({-5, 1e9})},
      {"rho_star", nlohmann::json::array()},
      {"names", nlohmann::json::array({"kd", "kp"})},
      {"experiments", -3},
      {"J_star", "small"},
  };
  for (const auto& [key, value] : forgeries) {
    SCOPED_TRACE(key + " = " + value.dump());
    nlohmann::json j = nlohmann::json::parse(pristine);
    j[key] = value;
    Write(file, j.dump(2));
    note.clear();
    const GroundTruth again = CachedGroundTruth(c, dir.path().string(), 2, false, &note);
    EXPECT_FALSE(again.from_cache);
    EXPECT_THAT(note, HasSubstr(file.string()));
    EXPECT_THAT(note, HasSubstr("could not be used"));
    EXPECT_EQ(again.J_star, truth.J_star);
    EXPECT_EQ(again.rho_star, truth.rho_star);
    EXPECT_EQ(again.names, truth.names);
  }
}

TEST(TruthCacheTest, AFifoALinkOrAHugeFileInPlaceOfTheCacheIsAnErrorNamingIt) {
  TempDir dir;
  const Config c = TruthConfig();
  const std::string key = TruthKey(c);
  const fs::path file = dir / (key + ".json");
  ASSERT_EQ(::mkfifo(file.c_str(), 0600), 0);
  std::string note;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_THAT(ErrorOf<DamagedFileError>([&] { CachedGroundTruth(c, dir.path().string(), 2, false, &note); }),
              HasSubstr(file.string()));
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));  // no hang
  fs::remove(file);
  Write(dir / "elsewhere", "{}");
  fs::create_symlink(dir / "elsewhere", file);
  EXPECT_THAT(ErrorOf<DamagedFileError>([&] { CachedGroundTruth(c, dir.path().string(), 2, false, &note); }),
              HasSubstr("symbolic link"));
  fs::remove(file);
  {
    std::ofstream(file) << "{";
  }
  fs::resize_file(file, std::uintmax_t{150} << 20);  // sparse: 150 MB, no disk used
  EXPECT_THAT(ErrorOf<DamagedFileError>([&] { CachedGroundTruth(c, dir.path().string(), 2, false, &note); }),
              HasSubstr("more than the limit"));
}

TEST(ManifestSealTest, AForgedResultIsADamagedRunForMergeRerunAndResume) {
  TempDir dir;
  Write(dir / "study.toml", TinyStudy());
  const Study study = LoadStudy((dir / "study.toml").string());
  ASSERT_EQ(RunSweep(study, Quiet(dir / "out")).ran, 2);
  const fs::path run = dir / "out" / "runs" / study.runs[0].run_id;
  nlohmann::json m = nlohmann::json::parse(Read(run / "manifest.json"));
  EXPECT_EQ(ManifestSealProblem(m), "");
  m["result"]["best_J"] = 1e-9;
  Write(run / "manifest.json", m.dump(2));
  const RunInspection inspected = InspectRun(run.string());
  EXPECT_EQ(inspected.state, RunInspection::State::kDamaged);
  EXPECT_THAT(inspected.problem, HasSubstr("checksum"));
  EXPECT_THROW(MergeRunFolders({(dir / "out").string()}, (dir / "merged").string()), DamagedRunsError);
  EXPECT_FALSE(fs::exists(dir / "merged"));
  std::string report;
  EXPECT_THROW(RerunAndCompare(run.string(), &report), DamagedRunsError);
  const SweepReport resumed = RunSweep(study, Quiet(dir / "out"));
  EXPECT_EQ(resumed.ran, 1);
  EXPECT_EQ(resumed.redone, 1);
  EXPECT_EQ(InspectRun(run.string()).state, RunInspection::State::kComplete);
  EXPECT_TRUE(RerunAndCompare(run.string(), &report)) << report;
  EXPECT_THAT(report, HasSubstr("manifest result"));
}

// ------------------------------------------------------------ 4. bounded everything

TEST(ThreadCapTest, OneRuleCapsEveryRequestAtTheCoreCount) {
  const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  EXPECT_EQ(ResolveThreads(100000, "test"), cores);
  EXPECT_EQ(ResolveThreads(0, "test"), cores);
  EXPECT_EQ(ResolveThreads(1, "test"), 1);
}

TEST(TunerLimitsTest, OptionsThatDriveMemoryOrTimeHaveCheckedLimits) {
  std::string error;
  {
    BoTuner::Options o;
    o.initial_points = 1000000000;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_THAT(error, HasSubstr("tuner.bo.initial_points = 1000000000 is invalid"));
    o = {};
    o.candidates = 1000000000;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_THAT(error, HasSubstr("tuner.bo.candidates"));
    o = {};
    o.hyper_starts = 1000000000;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_THAT(error, HasSubstr("tuner.bo.hyper_starts"));
    o = {};
    o.acquisition_starts = 1000000000;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_TRUE(BoTuner::Options{}.IsValid(&error));
  }
  {
    PagmoTuner::Options o;
    o.population_size = 1000000000;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_THAT(error, HasSubstr("tuner.pagmo.population_size = 1000000000 is invalid"));
    o = {};
    o.max_restarts = 1000000000;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_TRUE(PagmoTuner::Options{}.IsValid(&error));
  }
  {
    CeresTuner::Options o;
    o.num_threads = 100000;
    EXPECT_FALSE(o.IsValid(&error));
    EXPECT_THAT(error, HasSubstr("tuner.ceres.num_threads"));
  }
}

std::string Deep(const std::string& part, int levels, const std::string& sep = ".") {
  std::string s;
  s.reserve(static_cast<std::size_t>(levels) * (part.size() + sep.size()));
  for (int i = 0; i < levels; ++i) {
    if (i > 0) s += sep;
    s += part;
  }
  return s;
}

TEST(NestingTest, DeepInputWithinTheSizeLimitIsAnErrorNotACrash) {
  const int deep = 50000;  // 100 KB: far below the 1 MiB limit
  const std::vector<std::pair<std::string, std::string>> inputs = {
      {"a dotted key", Deep("a", deep) + " = 1\n"},
      {"a table header", "[" + Deep("a", deep) + "]\nx = 1\n"},
      {"a key under [scenario]", "[scenario]\n" + Deep("a", deep) + " = 1\n"},
      {"nested arrays", "x = " + std::string(deep, '[') + std::string(deep, ']') + "\n"},
      {"nested inline tables", "x = " + Deep("{a = ", deep, "") + "1" + std::string(deep, '}') + "\n"},
  };
  for (const auto& [what, text] : inputs) {
    SCOPED_TRACE(what);
    const std::string error = ErrorOf<ConfigError>([&] { ParseConfig(text, "deep.toml"); });
    EXPECT_THAT(error, HasSubstr("deep.toml:"));
    EXPECT_THAT(error, HasSubstr("expected at most 64"));
  }
  // Dots in strings and comments are not nesting; 64 levels is still parsed (and rejected as an
  // unknown key, not as nesting).
  EXPECT_THAT(ErrorOf<ConfigError>([&] {
                ParseConfig("# " + Deep("a", 1000) + "\ntuner.kind = \"" + Deep("x", 1000) + "\"\n", "t.toml");
              }),
              Not(HasSubstr("levels deep")));
  EXPECT_THAT(ErrorOf<ConfigError>([&] { ParseConfig(Deep("a", 60) + " = 1\n", "t.toml"); }),
              HasSubstr("unknown config key"));
  // A study file goes through the same guard.
  TempDir dir;
  Write(dir / "deep.toml", "name = \"deep\"\n[config]\n" + Deep("a", deep) + " = 1\n");
  EXPECT_THAT(ErrorOf<ConfigError>([&] { LoadStudy((dir / "deep.toml").string()); }),
              HasSubstr("expected at most 64"));
}

// ------------------------------------------------------------- 5. failures are failures

TEST(MessagesTest, AHugeValueIsQuotedShort) {
  const std::string huge(900000, 'x');
  for (const std::string& text : {"tuner.kind = \"" + huge + "\"\n", huge + " = 1\n",
                                  "[simulation]\nintegrator = \"" + huge + "\"\n"}) {
    const std::string error = ErrorOf<ConfigError>([&] { ParseConfig(text, "huge.toml"); });
    EXPECT_NE(error, "(no error)");
    EXPECT_LT(error.size(), 2000u) << error.substr(0, 300);
  }
  EXPECT_EQ(ShortenForMessage("short"), "short");
  EXPECT_THAT(ShortenForMessage(huge), HasSubstr("(900000 bytes in all)"));
  // A UTF-8 character is never cut in half.
  const std::string snowmen = [] {
    std::string s;
    for (int i = 0; i < 100; ++i) s += "\xe2\x98\x83";
    return s;
  }();
  const std::string cut = ShortenForMessage(snowmen, 200);
  EXPECT_EQ(cut.substr(0, cut.find("...")).size() % 3, 0u);
}

TEST(SignalCleanupTest, SigtermRemovesTheTemporaryOfAWriteInFlight) {
  TempDir dir;
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(ready[0]);
    InstallSignalCleanup();
    WriteFileAtomically(dir / "big.csv", [&](std::ostream& out) {
      out << "half a file";
      out.flush();
      const char c = 'r';
      [[maybe_unused]] const ssize_t n = ::write(ready[1], &c, 1);
      for (;;) ::pause();
    });
    ::_exit(0);
  }
  ::close(ready[1]);
  char c = 0;
  ASSERT_EQ(::read(ready[0], &c, 1), 1);
  ::close(ready[0]);
  EXPECT_TRUE(AnyContaining(dir.path(), ".tmp."));
  ::kill(child, SIGTERM);
  int status = 0;
  ASSERT_EQ(::waitpid(child, &status, 0), child);
  EXPECT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGTERM);
  EXPECT_FALSE(AnyContaining(dir.path(), ".tmp."));
  EXPECT_FALSE(fs::exists(dir / "big.csv"));  // nothing half-written
}

}  // namespace
}  // namespace tunebench
