// Hardening: what tunebench does with hostile or damaged input, one section per class.
//
// 1. No shell: programs (the plotting scripts) get their arguments verbatim; quotes, spaces,
//    $(), semicolons and non-ASCII names are just names; exit status and signals are reported.
// 2. Only regular files are written, atomically: a FIFO, a folder or a link to one is an error
//    naming the path and is left alone; output folders are checked before any work; orphaned
//    temporaries are removed; a sweep folder's shard is locked.
// 3. Bounded inputs: every size that drives memory or time has a limit checked at validation
//    (samples per experiment, budgets, grid, repetitions, config and study file size, runs per
//    study — counted before the study is expanded); NumSamples never overflows its cast.
// 4. Messages: --shard and the Slurm array variables are parsed strictly; study files reject
//    wrong types; λ that makes J non-finite is refused.
// 5. merge never crashes or passes silently on damaged runs (truncated, garbage, deleted data
//    files, a folder in place of a file, manifests with missing fields or wrong types); resume
//    runs them again and the merged result is then identical; rerun refuses a damaged run.
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <climits>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <numbers>
#include <sstream>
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
#include "experiments/sweep/sweep.h"
#include "experiments/sweep/tuning_run.h"
#include "lib/sim/experiment.h"
#include "tests/scratch_files.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

// Every scratch folder of this file is "hardening"'s (tests/scratch_files.h).
struct TempDir : scratch::TempDir {
  TempDir() : scratch::TempDir("hardening") {}
};
using scratch::Read;
using scratch::Write;
bool IsFifo(const fs::path& p) {
  struct stat st {};
  return ::lstat(p.c_str(), &st) == 0 && S_ISFIFO(st.st_mode);
}
std::vector<std::string> Entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir)) names.push_back(e.path().filename().string());
  return names;
}
bool AnyNamed(const fs::path& dir, const std::string& name) {
  for (const std::string& n : Entries(dir)) {
    if (n == name) return true;
  }
  return false;
}
bool AnyContaining(const fs::path& dir, const std::string& needle) {
  for (const std::string& n : Entries(dir)) {
    if (n.find(needle) != std::string::npos) return true;
  }
  return false;
}

template <class E, class F>
std::string ErrorOf(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "(no error)";
}

const std::vector<std::string> kHostileNames = {
    "x'; touch INJECTED; echo '", "with space", "$(touch INJECTED)", "`touch INJECTED`",
    "semi;colon && touch INJECTED", "naïve ünïcödé ☃", "quote\"d", "-starts-with-dash",
    "back\\slash", "new\nline"};

// ---------------------------------------------------------------------- 1. no shell

TEST(NoShellTest, ArgumentsReachTheProgramVerbatim) {
  TempDir dir;
  for (const std::string& name : kHostileNames) {
    const fs::path target = dir / name;
    const ProgramStatus status = RunProgram({"touch", target.string()});
    EXPECT_TRUE(status.ok()) << name << ": " << status.Describe();
    EXPECT_TRUE(fs::exists(target)) << name;
  }
  EXPECT_FALSE(AnyNamed(dir.path(), "INJECTED"));
  EXPECT_FALSE(fs::exists("INJECTED"));
}

TEST(NoShellTest, ExitStatusAndSignalsAreReported) {
  const ProgramStatus failed = RunProgram({"false"});
  EXPECT_TRUE(failed.started);
  EXPECT_EQ(failed.exit_code, 1);
  EXPECT_EQ(failed.Describe(), "exit 1");
  const ProgramStatus killed = RunProgram({"/bin/sh", "-c", "kill -9 $$"});
  EXPECT_EQ(killed.signal, 9);
  EXPECT_THAT(killed.Describe(), HasSubstr("signal 9"));
  const ProgramStatus missing = RunProgram({"/nonexistent/tunebench-no-such-program"});
  EXPECT_FALSE(missing.ok());
  EXPECT_FALSE(RunProgram({}).ok());
}

TEST(NoShellTest, ShellQuoteReadsBackToTheSameWords) {
  const std::vector<std::string> words = {"python3", "x'; touch INJECTED; echo '", "a b", "plain"};
  const std::string line = ShellQuote(words);
  // The shell (a fixed script, not user input) splits it back into the same words.
  TempDir dir;
  const ProgramStatus s = RunProgram(
      {"/bin/sh", "-c", "for w in " + line + "; do printf '%s\\n' \"$w\"; done > \"$0\"",
       (dir / "words.txt").string()});
  ASSERT_TRUE(s.ok()) << s.Describe();
  EXPECT_EQ(Read(dir / "words.txt"), "python3\nx'; touch INJECTED; echo '\na b\nplain\n");
  EXPECT_FALSE(AnyNamed(dir.path(), "INJECTED"));
}

// The plotting script gets the output folder as one argv entry, verbatim (made absolute: the
// script runs in its own folder). The scripts are the installation's: RunPlottingScript is what
// DrawFigures does once it has found one, here on scripts of a temporary folder.
TEST(NoShellTest, DrawFiguresPassesTheFolderAsOneArgument) {
  if (PlottingPython().empty()) {
    GTEST_SKIP() << "matplotlib/pandas not installed: DrawFigures does not run a script";
  }
  TempDir dir;
  fs::create_directories(dir / "scripts");
  Write(dir / "scripts" / "record_argv.py",
        "import sys\n"
        "with open(sys.argv[1] + '/argv.txt', 'w', encoding='utf-8', errors='surrogateescape') as f:\n"
        "    f.write('|'.join(sys.argv[1:]))\n");
  Write(dir / "scripts" / "fail.py", "import sys\nsys.exit(3)\n");
  for (const std::string& name : kHostileNames) {
    const fs::path folder = dir / "o" / name;
    fs::create_directories(folder);
    EXPECT_EQ(RunPlottingScript((dir / "scripts" / "record_argv.py").string(), folder.string()), "drawn") << name;
    EXPECT_EQ(Read(folder / "argv.txt"), folder.string()) << name;  // one argument, verbatim
  }
  const std::string failed =
      RunPlottingScript((dir / "scripts" / "fail.py").string(), (dir / "o" / kHostileNames[0]).string());
  EXPECT_THAT(failed, HasSubstr("exit 3"));
  EXPECT_THAT(failed, HasSubstr("'\\''"));  // the rerun command is quoted for a shell
  EXPECT_FALSE(AnyNamed(dir.path(), "INJECTED"));
}

// A script planted in the working folder's notebooks-data/ is never run (tests/trust_test.cc
// also plants the modules the real scripts import).
TEST(NoShellTest, AScriptPlantedInTheWorkingFoldersNotebooksDataDoesNotRun) {
  TempDir dir;
  const fs::path cwd = fs::current_path();
  fs::current_path(dir.path());
  fs::create_directories("notebooks-data");
  fs::create_directories("out");
  Write("notebooks-data/plot_planted.py", "open('RAN', 'w').write('x')\n");
  const std::string result = DrawFigures("plot_planted.py", "out");
  fs::current_path(cwd);
  EXPECT_THAT(result, HasSubstr("not found"));
  EXPECT_FALSE(fs::exists(dir / "RAN"));
}

// ------------------------------------------------------------- 2. only regular files

TEST(AtomicFileTest, RefusesFifosFoldersAndLinksToThemAndLeavesThemAlone) {
  TempDir dir;
  ASSERT_EQ(::mkfifo((dir / "fifo").c_str(), 0600), 0);
  fs::create_directory(dir / "folder");
  fs::create_symlink(dir / "fifo", dir / "link_to_fifo");
  fs::create_symlink(dir / "folder", dir / "link_to_folder");
  fs::create_symlink(dir / "nothing", dir / "dangling");
  for (const std::string name : {"fifo", "folder", "link_to_fifo", "link_to_folder", "dangling"}) {
    const fs::path target = dir / name;
    const std::string error = ErrorOf<OutputError>([&] { WriteFileAtomically(target, "data\n"); });
    EXPECT_THAT(error, HasSubstr(target.string())) << name;
    EXPECT_THAT(error, HasSubstr(name == std::string("dangling") ? "symbolic link" : "not"))
        << error;
  }
  EXPECT_TRUE(IsFifo(dir / "fifo"));
  EXPECT_TRUE(fs::is_directory(dir / "folder"));
  EXPECT_TRUE(fs::is_empty(dir / "folder"));
  EXPECT_TRUE(fs::is_symlink(dir / "link_to_fifo"));
  EXPECT_FALSE(AnyContaining(dir.path(), ".tmp."));
  // A path through a regular file is an error too.
  Write(dir / "file", "x");
  EXPECT_THAT(ErrorOf<OutputError>([&] { WriteFileAtomically(dir / "file" / "sub.csv", "x"); }),
              HasSubstr("file"));
}

// A link to a regular file is refused too (it would carry the write outside the folder); the
// link and its target are left alone (tests/trust_test.cc: links below the named folder).
TEST(AtomicFileTest, RefusesALinkToARegularFile) {
  TempDir dir;
  Write(dir / "real.csv", "old\n");
  fs::create_symlink("real.csv", dir / "link.csv");
  const std::string error = ErrorOf<OutputError>([&] { WriteFileAtomically(dir / "link.csv", "new\n"); });
  EXPECT_THAT(error, HasSubstr((dir / "link.csv").string()));
  EXPECT_THAT(error, HasSubstr("symbolic link"));
  EXPECT_TRUE(fs::is_symlink(dir / "link.csv"));
  EXPECT_EQ(Read(dir / "real.csv"), "old\n");
  EXPECT_FALSE(AnyContaining(dir.path(), ".tmp."));
}

TEST(AtomicFileTest, RemovesOrphanedTemporariesOfDeadProcesses) {
  TempDir dir;
  const pid_t child = ::fork();
  if (child == 0) ::_exit(0);
  ASSERT_GT(child, 0);
  ::waitpid(child, nullptr, 0);  // now a pid that no process has
  char host[256] = {0};
  ::gethostname(host, sizeof host - 1);
  const std::string dead = fmt::format("x.csv.tmp.{}.{}.0", host, child);
  const std::string alive = fmt::format("x.csv.tmp.{}.{}.0", host, ::getppid());
  Write(dir / dead, "half a fi");
  Write(dir / alive, "in flight");
  WriteFileAtomically(dir / "x.csv", "whole\n");
  EXPECT_EQ(Read(dir / "x.csv"), "whole\n");
  EXPECT_FALSE(fs::exists(dir / dead));
  EXPECT_TRUE(fs::exists(dir / alive));  // another live process's write is not touched
}

TEST(CheckOutputDirTest, NamesThePathAndTheReasonAndCreatesNothing) {
  TempDir dir;
  EXPECT_NO_THROW(CheckOutputDir(dir.path().string()));
  EXPECT_NO_THROW(CheckOutputDir((dir / "a" / "b").string()));
  EXPECT_FALSE(fs::exists(dir / "a"));  // checked, not created
  EXPECT_TRUE(fs::is_empty(dir.path()));  // the write probe leaves nothing
  Write(dir / "file", "x");
  EXPECT_THAT(ErrorOf<OutputError>([&] { CheckOutputDir((dir / "file").string()); }),
              HasSubstr("is a regular file, not a folder"));
  EXPECT_THAT(ErrorOf<OutputError>([&] { CheckOutputDir((dir / "file" / "sub").string()); }),
              HasSubstr((dir / "file").string()));
  ASSERT_EQ(::mkfifo((dir / "runs.csv").c_str(), 0600), 0);
  EXPECT_THAT(ErrorOf<OutputError>([&] { CheckOutputDir(dir.path().string(), {"runs.csv"}); }),
              HasSubstr("FIFO"));
  EXPECT_THAT(ErrorOf<OutputError>([&] { CheckOutputDir(dir.path().string() + "/", {"runs.csv"}); }),
              HasSubstr("FIFO"));
  EXPECT_THAT(ErrorOf<OutputError>([&] { CheckOutputFile((dir / "runs.csv").string()); }),
              HasSubstr((dir / "runs.csv").string()));
  fs::create_directory(dir / "folder");
  EXPECT_THAT(ErrorOf<OutputError>([&] { CheckOutputFile((dir / "folder").string()); }),
              HasSubstr("is a folder"));
  EXPECT_NO_THROW(CheckOutputFile((dir / "new" / "trace.csv").string()));
  if (::geteuid() != 0) {  // root writes anywhere: permissions can only be tested as a user
    fs::create_directory(dir / "ro");
    fs::permissions(dir / "ro", fs::perms::owner_read | fs::perms::owner_exec);
    EXPECT_THAT(ErrorOf<OutputError>([&] { CheckOutputDir((dir / "ro" / "out").string()); }),
                HasSubstr("not writable"));
    fs::permissions(dir / "ro", fs::perms::owner_all);
  }
}

TEST(FileLockTest, ASecondHolderFailsAtOnceNamingTheFirstOrWaits) {
  TempDir dir;
  const fs::path lock = dir / ".locks" / "shard-0-of-1.lock";
  auto first = std::make_unique<FileLock>(lock, false, "shard 0/1 of the sweep folder 'x'");
  const auto start = std::chrono::steady_clock::now();
  const std::string error =
      ErrorOf<OutputError>([&] { FileLock second(lock, false, "shard 0/1 of the sweep folder 'x'"); });
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
  EXPECT_THAT(error, HasSubstr("shard 0/1 of the sweep folder 'x' is in use"));
  EXPECT_THAT(error, HasSubstr(fmt::format("pid {}", ::getpid())));
  EXPECT_THAT(error, HasSubstr("--wait"));
  std::atomic<bool> got{false};
  std::thread waiter([&] {
    FileLock second(lock, true, "shard 0/1");
    got = true;
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  EXPECT_FALSE(got);
  first.reset();
  waiter.join();
  EXPECT_TRUE(got);
}

// A small, fast study: 2 runs of random search, 3 experiments each, on a short period.
std::string TinyStudy(const std::string& name = "tiny") {
  return "name = \"" + name +
         "\"\n[config.scenario]\nperiod = 0.5\n[config.tuner]\nkind = \"random\"\nbudget = 3\n"
         "[[axes]]\nkey = \"tuner.random.include_initial\"\nvalues = [true, false]\n";
}

SweepOptions Quiet(const fs::path& out) {
  SweepOptions o;
  o.out_dir = out.string();
  o.threads = 1;
  o.progress = false;
  return o;
}

TEST(SweepLockTest, ASecondSweepOfTheSameShardIntoTheSameFolderFailsAtOnce) {
  TempDir dir;
  Write(dir / "study.toml", TinyStudy());
  const Study study = LoadStudy((dir / "study.toml").string());
  FileLock held(dir / "out" / ".locks" / "shard-0-of-1.lock", false, "test");
  const std::string error = ErrorOf<OutputError>([&] { RunSweep(study, Quiet(dir / "out")); });
  EXPECT_THAT(error, HasSubstr("is in use by another tunebench process"));
  EXPECT_FALSE(fs::exists(dir / "out" / "runs"));
  // Another shard of the same folder is not blocked.
  SweepOptions other = Quiet(dir / "out");
  other.shard = 1;
  other.num_shards = 2;
  EXPECT_EQ(RunSweep(study, other).ran, 1);
}

TEST(SweepOutputTest, AnUnwritableOutputFolderIsAnErrorBeforeAnyRun) {
  TempDir dir;
  Write(dir / "study.toml", TinyStudy());
  Write(dir / "file", "x");
  const Study study = LoadStudy((dir / "study.toml").string());
  EXPECT_THAT(ErrorOf<OutputError>([&] { RunSweep(study, Quiet(dir / "file")); }),
              HasSubstr((dir / "file").string()));
}

// ------------------------------------------------------------------ 3. bounded inputs

std::string ConfigErrorOf(const std::string& toml) {
  return ErrorOf<ConfigError>([&] { ParseConfig(toml, "test.toml"); });
}

TEST(BoundsTest, SamplesPerExperimentAreCheckedBeforeAnyCast) {
  const std::string e = ConfigErrorOf("[scenario]\nperiod = 1e9\n");
  EXPECT_THAT(e, HasSubstr("scenario.period"));
  EXPECT_THAT(e, HasSubstr("simulation.sample_time"));
  EXPECT_THAT(e, HasSubstr("<= 10000000"));
  EXPECT_THAT(ConfigErrorOf("[simulation]\nsample_time = 1e-300\n"), HasSubstr("<= 10000000"));
  EXPECT_EQ(ConfigErrorOf("[scenario]\nperiod = 10000.0\n"), "(no error)");  // N = 1e7: allowed
  EXPECT_EQ(NumSamples(1e9, 1e-3), INT_MAX);   // saturates, no overflowing cast
  EXPECT_EQ(NumSamples(1e300, 1e-300), INT_MAX);
  EXPECT_EQ(NumSamples(std::nan(""), 1e-3), 0);
  EXPECT_EQ(NumSamples(-1.0, 1e-3), 0);
  EXPECT_EQ(NumSamples(4 * std::numbers::pi, 1e-3), 12566);
}

TEST(BoundsTest, BudgetsGridAndRepetitionsHaveLimits) {
  EXPECT_THAT(ConfigErrorOf("[tuner]\nbudget = 1000000000\n"), HasSubstr("tuner.budget' = 1000000000"));
  EXPECT_THAT(ConfigErrorOf("[tuner]\nbudget = 1000000000\n"), HasSubstr("[1, 1000000]"));
  EXPECT_THAT(ConfigErrorOf("[tuner]\nmax_iterations = 100000000\n"), HasSubstr("tuner.max_iterations"));
  EXPECT_THAT(ConfigErrorOf("[compare]\ngrid_points = 100000\n"), HasSubstr("compare.grid_points' = 100000"));
  EXPECT_THAT(ConfigErrorOf("[compare]\nrepetitions = 1000000\n"), HasSubstr("compare.repetitions"));
  EXPECT_THAT(ConfigErrorOf("[compare]\nbudget = 100000000\n"), HasSubstr("compare.budget"));
  EXPECT_THAT(ConfigErrorOf("[compare]\nbudgets = [1e300]\n"), HasSubstr("compare.budgets"));
  EXPECT_THAT(ConfigErrorOf("[tuner]\nbudget = 99999999999\n"), HasSubstr("tuner.budget"));  // > int
}

TEST(BoundsTest, ConfigFilesAreRegularAndAtMostOneMebibyte) {
  EXPECT_THAT(ErrorOf<ConfigError>([] { LoadConfig("/dev/zero"); }),
              HasSubstr("'/dev/zero': it is a character device, not a regular file"));
  TempDir dir;
  Write(dir / "big.toml", "# " + std::string(std::size_t{1} << 21, 'x') + "\n");
  EXPECT_THAT(ErrorOf<ConfigError>([&] { LoadConfig((dir / "big.toml").string()); }),
              HasSubstr("more than the limit of 1048576 bytes"));
  ASSERT_EQ(::mkfifo((dir / "fifo.toml").c_str(), 0600), 0);
  EXPECT_THAT(ErrorOf<ConfigError>([&] { LoadConfig((dir / "fifo.toml").string()); }),
              HasSubstr("FIFO"));  // and does not block waiting for a writer
  EXPECT_THAT(ErrorOf<ConfigError>([&] { LoadConfig(dir.path().string()); }), HasSubstr("folder"));
  Write(dir / "study.toml", "name = \"x\"\nbase = \"/dev/zero\"\n");
  EXPECT_THAT(ErrorOf<ConfigError>([&] { LoadStudy((dir / "study.toml").string()); }),
              HasSubstr("not a regular file"));
}

TEST(BoundsTest, AHugeStudyIsRefusedBeforeItIsExpanded) {
  TempDir dir;
  std::string values;
  for (int i = 0; i < 1000; ++i) values += (i ? ", " : "") + std::to_string(0.001 * (i + 1));
  std::string study = "name = \"huge\"\n";
  for (const char* key : {"tuner.ift.step_a", "tuner.ift.step_p", "cost.calibration_target"}) {
    study += fmt::format("[[axes]]\nkey = \"{}\"\nvalues = [{}]\n", key, values);
  }
  Write(dir / "huge.toml", study);
  const auto start = std::chrono::steady_clock::now();
  const std::string error = ErrorOf<ConfigError>([&] { LoadStudy((dir / "huge.toml").string()); });
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(5));
  EXPECT_THAT(error, HasSubstr("has 1000000000 runs"));
  EXPECT_THAT(error, HasSubstr("1 × 1000 × 1000 × 1000"));
  EXPECT_THAT(error, HasSubstr("at most 100000"));
  // Products beyond 64 bits saturate instead of wrapping round to a small number.
  std::string wide = "name = \"wide\"\n";
  for (int a = 0; a < 8; ++a) wide += fmt::format("[[axes]]\nkey = \"tuner.ift.k{}\"\nvalues = [{}]\n", a, values);
  Write(dir / "wide.toml", wide);
  EXPECT_THAT(ErrorOf<ConfigError>([&] { LoadStudy((dir / "wide.toml").string()); }),
              HasSubstr("more than 1.8e19 runs"));
}

// ----------------------------------------------------------------------- 4. messages

TEST(ShardTest, ParsesKOverNStrictly) {
  for (const std::string bad : {"1/2x", "1.5/3", "", "/3", "1/", "-1/3", "3/3", "0/0", " 1/2",
                                "1/2 ", "+1/2", "0x1/2", "1//2", "1/2/3", "a/b", "1/10000001",
                                "99999999999999999999/3"}) {
    const std::string e = ErrorOf<ConfigError>([&] { ParseShard(bad); });
    EXPECT_THAT(e, HasSubstr("--shard = \"" + bad + "\" is invalid")) << bad;
    EXPECT_THAT(e, HasSubstr("0 <= K < N")) << bad;
  }
  EXPECT_EQ(ParseShard("0/1").index, 0);
  EXPECT_EQ(ParseShard("2/4").index, 2);
  EXPECT_EQ(ParseShard("2/4").count, 4);
}

std::function<const char*(const char*)> Env(std::map<std::string, std::string> vars) {
  auto store = std::make_shared<std::map<std::string, std::string>>(std::move(vars));
  return [store](const char* name) -> const char* {
    const auto it = store->find(name);
    return it == store->end() ? nullptr : it->second.c_str();
  };
}

TEST(ShardTest, SlurmArrayVariablesAreParsedStrictly) {
  EXPECT_FALSE(ShardFromSlurm(Env({})).has_value());
  for (int id = 1; id <= 4; ++id) {  // --array=1-4
    const auto s = ShardFromSlurm(Env({{"SLURM_ARRAY_TASK_ID", std::to_string(id)},
                                       {"SLURM_ARRAY_TASK_COUNT", "4"},
                                       {"SLURM_ARRAY_TASK_MIN", "1"},
                                       {"SLURM_ARRAY_TASK_STEP", "1"}}));
    ASSERT_TRUE(s.has_value());
    EXPECT_EQ(s->index, id - 1);
    EXPECT_EQ(s->count, 4);
  }
  const auto stepped = ShardFromSlurm(Env({{"SLURM_ARRAY_TASK_ID", "6"}, {"SLURM_ARRAY_TASK_COUNT", "4"},
                                           {"SLURM_ARRAY_TASK_MIN", "0"}, {"SLURM_ARRAY_TASK_STEP", "2"}}));
  ASSERT_TRUE(stepped.has_value());
  EXPECT_EQ(stepped->index, 3);  // --array=0-6:2
  EXPECT_THAT(ErrorOf<ConfigError>([] {
                ShardFromSlurm(Env({{"SLURM_ARRAY_TASK_ID", "abc"}, {"SLURM_ARRAY_TASK_COUNT", "4"}}));
              }),
              HasSubstr("SLURM_ARRAY_TASK_ID = \"abc\" is invalid"));
  EXPECT_THAT(ErrorOf<ConfigError>([] {
                ShardFromSlurm(Env({{"SLURM_ARRAY_TASK_ID", "1"}, {"SLURM_ARRAY_TASK_COUNT", "4x"}}));
              }),
              HasSubstr("SLURM_ARRAY_TASK_COUNT = \"4x\""));
  EXPECT_THAT(ErrorOf<ConfigError>([] {
                ShardFromSlurm(Env({{"SLURM_ARRAY_TASK_ID", "1"}, {"SLURM_ARRAY_TASK_COUNT", "4"},
                                    {"SLURM_ARRAY_TASK_MIN", ""}}));
              }),
              HasSubstr("SLURM_ARRAY_TASK_MIN"));
  EXPECT_THAT(ErrorOf<ConfigError>([] { ShardFromSlurm(Env({{"SLURM_ARRAY_TASK_ID", "1"}})); }),
              HasSubstr("SLURM_ARRAY_TASK_COUNT is not set"));
  // --array=1,3,8: task 8 is not (ID − MIN)/STEP < COUNT.
  EXPECT_THAT(ErrorOf<ConfigError>([] {
                ShardFromSlurm(Env({{"SLURM_ARRAY_TASK_ID", "8"}, {"SLURM_ARRAY_TASK_COUNT", "3"},
                                    {"SLURM_ARRAY_TASK_MIN", "1"}, {"SLURM_ARRAY_TASK_STEP", "1"}}));
              }),
              HasSubstr("pass --shard K/N"));
}

std::string StudyErrorOf(const std::string& text) {
  TempDir dir;
  Write(dir / "s.toml", text);
  return ErrorOf<ConfigError>([&] { LoadStudy((dir / "s.toml").string()); });
}

TEST(StudyTypesTest, WrongTypesAreRejectedNamingKeyValueAndExpectation) {
  EXPECT_THAT(StudyErrorOf("repetitions = \"2\"\n"),
              HasSubstr("study key 'repetitions' = \"2\" is a string: expected an integer >= 1"));
  EXPECT_THAT(StudyErrorOf("name = 5\n"), HasSubstr("study key 'name' = 5 is an integer: expected a string"));
  EXPECT_THAT(StudyErrorOf("[axes]\nkey = \"tuner.kind\"\nvalues = [\"random\"]\n"),
              HasSubstr("study key 'axes' = "));
  EXPECT_THAT(StudyErrorOf("[axes]\nkey = \"tuner.kind\"\nvalues = [\"random\"]\n"), HasSubstr("[[axes]]"));
  EXPECT_THAT(StudyErrorOf("seed = 1.5\n"), HasSubstr("study key 'seed' = 1.5 is a number"));
  EXPECT_THAT(StudyErrorOf("seed = -1\n"), HasSubstr("'seed' = -1 is invalid"));
  EXPECT_THAT(StudyErrorOf("base = 3\n"), HasSubstr("study key 'base' = 3 is an integer"));
  EXPECT_THAT(StudyErrorOf("config = 3\n"), HasSubstr("study key 'config' = 3 is an integer"));
  EXPECT_THAT(StudyErrorOf("repetitions = 0\n"), HasSubstr("'repetitions' = 0 is invalid"));
  EXPECT_THAT(StudyErrorOf("name = \"../../etc\"\n"), HasSubstr("study key 'name' = \"../../etc\" is invalid"));
  EXPECT_THAT(StudyErrorOf("[[axes]]\nkey = 5\nvalues = [1]\n"), HasSubstr("axes[0].key' = 5 is an integer"));
  EXPECT_THAT(StudyErrorOf("[[axes]]\nkey = \"tuner.budget\"\nvalue = [1]\n"),
              HasSubstr("unknown study key 'axes[0].value'"));
  EXPECT_THAT(StudyErrorOf("[[axes]]\nkey = \"tuner.budget\"\nkeys = [\"tuner.seed\"]\nvalues = [1]\n"),
              HasSubstr("both 'key' and 'keys'"));
  EXPECT_THAT(StudyErrorOf("[[axes]]\nkey = \"tuner.budget\"\nvalues = [1, 2]\n"
                           "[[axes]]\nkey = \"tuner.budget\"\nvalues = [3]\n"),
              HasSubstr("config key 'tuner.budget' is in axes[0] and axes[1]"));
  EXPECT_THAT(StudyErrorOf("[[axes]]\nkey = \"tuner.budget\"\nvalues = [\"2\"]\n"),
              HasSubstr("tuner.budget' = \"2\" is a string: expected an integer"));
}

TEST(LambdaTest, ALambdaThatMakesJNonFiniteIsRefused) {
  const std::string e = ConfigErrorOf("[cost]\nlambda = 1e308\n");
  EXPECT_THAT(e, HasSubstr("cost.lambda' = 1e+308 is invalid"));
  EXPECT_THAT(e, HasSubstr("[0, 1e12]"));
  EXPECT_THAT(ConfigErrorOf("[cost]\ncalibration_target = 1e308\n"), HasSubstr("cost.calibration_target"));
  EXPECT_EQ(ConfigErrorOf("[cost]\nlambda = 1e-4\n"), "(no error)");
}

// ------------------------------------------------------------- 5. damaged run folders

struct Damage {
  std::string name;
  std::string file;  // the file the report must name
  std::function<void(const fs::path& run)> apply;
  bool rerun_checks = true;  // rerun can still read config.toml and must refuse
};

nlohmann::json ReadJson(const fs::path& p) { return nlohmann::json::parse(Read(p)); }
void WriteJson(const fs::path& p, const nlohmann::json& j) { Write(p, j.dump(2)); }

std::vector<Damage> Damages() {
  return {
      {"truncated data file", "experiments.csv",
       [](const fs::path& run) {
         const std::string text = Read(run / "experiments.csv");
         Write(run / "experiments.csv", text.substr(0, text.size() / 2));
       }},
      {"garbage of the same size", "iterations.csv",
       [](const fs::path& run) {
         const std::string text = Read(run / "iterations.csv");
         Write(run / "iterations.csv", std::string(text.size(), '#'));
       }},
      {"one changed byte", "experiments.csv",
       [](const fs::path& run) {
         std::string text = Read(run / "experiments.csv");
         text[text.size() - 3] = text[text.size() - 3] == '1' ? '2' : '1';
         Write(run / "experiments.csv", text);
       }},
      {"deleted data file", "iterations.csv", [](const fs::path& run) { fs::remove(run / "iterations.csv"); }},
      {"deleted config", "config.toml", [](const fs::path& run) { fs::remove(run / "config.toml"); }, false},
      {"a folder in place of a file", "experiments.csv",
       [](const fs::path& run) {
         fs::remove(run / "experiments.csv");
         fs::create_directory(run / "experiments.csv");
       }},
      {"deleted manifest", "manifest.json", [](const fs::path& run) { fs::remove(run / "manifest.json"); }},
      {"truncated manifest", "manifest.json",
       [](const fs::path& run) {
         const std::string text = Read(run / "manifest.json");
         Write(run / "manifest.json", text.substr(0, text.size() / 3));
       }},
      {"manifest without result", "result",
       [](const fs::path& run) {
         nlohmann::json m = ReadJson(run / "manifest.json");
         m.erase("result");
         WriteJson(run / "manifest.json", m);
       }},
      {"best_gains of the wrong type", "best_gains",
       [](const fs::path& run) {
         nlohmann::json m = ReadJson(run / "manifest.json");
         m["result"]["best_gains"] = nlohmann::json::array({1, 2});
         WriteJson(run / "manifest.json", m);
       }},
      {"a best gain that is a string", "best_gains.kp",
       [](const fs::path& run) {
         nlohmann::json m = ReadJson(run / "manifest.json");
         m["result"]["best_gains"]["kp"] = "40";
         WriteJson(run / "manifest.json", m);
       }},
      {"gain_names not strings", "gain_names",
       [](const fs::path& run) {
         nlohmann::json m = ReadJson(run / "manifest.json");
         m["gain_names"] = nlohmann::json::array({1, 2});
         WriteJson(run / "manifest.json", m);
       }},
      {"an axis value that is a number", "axes.",
       [](const fs::path& run) {
         nlohmann::json m = ReadJson(run / "manifest.json");
         m["axes"]["tuner.random.include_initial"] = 1;
         WriteJson(run / "manifest.json", m);
       }},
      {"no checksums", "files",
       [](const fs::path& run) {
         nlohmann::json m = ReadJson(run / "manifest.json");
         m.erase("files");
         WriteJson(run / "manifest.json", m);
       }},
      {"manifest that is an array", "manifest.json",
       [](const fs::path& run) { Write(run / "manifest.json", "[1, 2, 3]"); }},
      {"unknown status", "status", [](const fs::path& run) {
         nlohmann::json m = ReadJson(run / "manifest.json");
         m["status"] = "complet";
         WriteJson(run / "manifest.json", m);
       }},
  };
}

TEST(DamagedRunsTest, MergeNamesTheRunAndFileResumeRedoesItAndRerunRefusesIt) {
  TempDir dir;
  Write(dir / "study.toml", TinyStudy());
  const Study study = LoadStudy((dir / "study.toml").string());
  const fs::path pristine = dir / "pristine";
  ASSERT_EQ(RunSweep(study, Quiet(pristine)).ran, 2);
  ASSERT_EQ(MergeRuns({pristine.string()}, pristine.string()), 2);
  const std::string victim = study.runs[1].run_id;
  for (const Damage& damage : Damages()) {
    SCOPED_TRACE(damage.name);
    const fs::path copy = dir / "copy";
    fs::remove_all(copy);
    fs::create_directories(copy);
    fs::copy(pristine / "runs", copy / "runs", fs::copy_options::recursive);
    damage.apply(copy / "runs" / victim);
    EXPECT_FALSE(IsCompleteRun((copy / "runs" / victim).string()));
    const fs::path merged = dir / "merged";
    fs::remove_all(merged);
    try {
      MergeRunFolders({copy.string()}, merged.string());
      ADD_FAILURE() << "merge passed a damaged run";
    } catch (const DamagedRunsError& e) {
      EXPECT_THAT(e.what(), HasSubstr("run " + victim));
      EXPECT_THAT(e.what(), HasSubstr(damage.file));
      EXPECT_EQ(e.problems().size(), 1u);
    }
    EXPECT_FALSE(fs::exists(merged));  // nothing written
    // --skip-damaged merges the other run and still lists the damaged one.
    const MergeReport skipped = MergeRunFolders({copy.string()}, merged.string(), {true});
    EXPECT_EQ(skipped.merged, 1);
    EXPECT_EQ(skipped.damaged.size(), 1u);
    if (damage.rerun_checks) {
      EXPECT_THROW(
          {
            std::string report;
            RerunAndCompare((copy / "runs" / victim).string(), &report);
          },
          std::exception);
    }
    // Resume runs exactly the damaged run again; the merged result is then byte-identical.
    if (!fs::is_directory(copy / "runs" / victim / "experiments.csv")) {
      const SweepReport r = RunSweep(study, Quiet(copy));
      EXPECT_EQ(r.ran, 1);
      EXPECT_EQ(r.skipped, 1);
      ASSERT_EQ(MergeRuns({copy.string()}, copy.string()), 2);
      for (const char* f : {"experiments.csv", "iterations.csv", "runs.csv"}) {
        EXPECT_EQ(Read(copy / f), Read(pristine / f)) << f;
      }
    } else {
      // A folder where a file belongs is not deleted by a sweep: the run fails, naming it.
      const SweepReport r = RunSweep(study, Quiet(copy));
      EXPECT_EQ(r.failed, 1);
    }
  }
}

TEST(DamagedRunsTest, ARunOfTheStudyWithNoFolderIsReported) {
  TempDir dir;
  Write(dir / "study.toml", TinyStudy());
  const Study study = LoadStudy((dir / "study.toml").string());
  ASSERT_EQ(RunSweep(study, Quiet(dir / "out")).ran, 2);
  fs::remove_all(dir / "out" / "runs" / study.runs[0].run_id);  // as if its shard never ran
  const std::string error = ErrorOf<DamagedRunsError>(
      [&] { MergeRunFolders({(dir / "out").string()}, (dir / "merged").string()); });
  EXPECT_THAT(error, HasSubstr("run " + study.runs[0].run_id + ": listed in study_runs.csv but has no folder"));
  EXPECT_FALSE(fs::exists(dir / "merged"));
}

TEST(DamagedRunsTest, FailedRunsAreListedNotMergedAndNotAnError) {
  TempDir dir;
  Write(dir / "study.toml", TinyStudy());
  const Study study = LoadStudy((dir / "study.toml").string());
  ASSERT_EQ(RunSweep(study, Quiet(dir / "out")).ran, 2);
  const fs::path run = dir / "out" / "runs" / study.runs[0].run_id;
  WriteJson(run / "manifest.json", {{"run_id", study.runs[0].run_id}, {"status", "failed"}, {"error", "diverged"}});
  const MergeReport r = MergeRunFolders({(dir / "out").string()}, (dir / "out").string());
  EXPECT_EQ(r.merged, 1);
  ASSERT_EQ(r.failed.size(), 1u);
  EXPECT_THAT(r.failed[0], HasSubstr("diverged"));
}

TEST(DamagedRunsTest, ManifestsRecordTheChecksumOfEachDataFile) {
  TempDir dir;
  Config config;
  config.scenario.period = 0.5;
  config.tuner.kind = "random";
  config.tuner.budget = 3;
  RunTuning(config, (dir / "run").string());
  const nlohmann::json m = ReadJson(dir / "run" / "manifest.json");
  for (const std::string& f : kRunDataFiles) {
    const std::string text = Read(dir / "run" / f);
    EXPECT_EQ(m["files"][f]["bytes"].get<std::size_t>(), text.size()) << f;
    EXPECT_EQ(m["files"][f]["fnv1a64"].get<std::string>(), Fnv1a64Hex(text)) << f;
  }
  EXPECT_TRUE(IsCompleteRun((dir / "run").string()));
  std::string report;
  EXPECT_TRUE(RerunAndCompare((dir / "run").string(), &report)) << report;
}

}  // namespace
}  // namespace tunebench
