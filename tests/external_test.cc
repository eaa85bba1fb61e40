// Outside tuners (experiments/external/, studies/run_records.h): a run driven through
// EvaluationSession or the JSON-lines protocol is the run a native tuner makes — same starts,
// noise streams and measured J bits — and its record is graded exactly like the native run;
// bad points are refused and not counted; forged or stale records are refused, naming the file.
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "experiments/config/config.h"
#include "experiments/external/protocol.h"
#include "experiments/external/session.h"
#include "experiments/io/atomic_file.h"
#include "experiments/io/gzip.h"
#include "experiments/studies/compare_tuners.h"
#include "experiments/studies/run_records.h"
#include "experiments/suite/problems.h"
#include "lib/core/random.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

fs::path TempDir(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("tunebench-external-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

// A native compare of `random` on one noisy instance, its rows kept.
struct NativeStudy {
  Config config;
  CompareOptions options;
  CompareResult result;
};

NativeStudy RunNative(const fs::path& dir, const std::string& problem, int budget) {
  NativeStudy s;
  s.config.compare.tuners = {"random"};
  s.config.compare.repetitions = 1;
  s.config.compare.budget = budget;
  s.options.out_dir = (dir / "out").string();
  s.options.truth_dir = (dir / "truth").string();
  s.options.threads = 1;
  s.options.figures = false;
  s.options.problems = {problem};
  s.result = RunCompareStudy(s.config, s.options);
  return s;
}

SessionOptions Options(const std::string& problem, int budget, const std::string& tuner = "replay") {
  SessionOptions o;
  o.problem = problem;
  o.instance = 1;
  o.repetition = 0;
  o.budget = budget;
  o.tuner = tuner;
  o.threads = 1;
  return o;
}

std::string PointJson(const GainVector& rho) {
  return nlohmann::json(std::vector<double>(rho.data(), rho.data() + rho.size())).dump();
}

TEST(ExternalTest, SessionProtocolAndNativeTunerMeasureTheSameBits) {
  const fs::path dir = TempDir("bits");
  const NativeStudy native = RunNative(dir, "paper-noise-high", 12);
  ASSERT_EQ(native.result.runs.size(), 1u);
  const CompareRun& run = native.result.runs[0];
  ASSERT_EQ(run.rows.size(), 12u);

  EvaluationSession session(Options("paper-noise-high", 12));
  EvaluationSession served(Options("paper-noise-high", 12));
  EXPECT_TRUE(session.info().noisy);
  EXPECT_EQ(session.info().rho0, run.rho0);  // the study's start of repetition 0
  ProtocolOptions protocol;
  for (std::size_t e = 0; e < run.rows.size(); ++e) {
    const Evaluation got = session.Evaluate(run.rows[e].rho);
    EXPECT_TRUE(SameBits(got.J, run.rows[e].J)) << "experiment " << e + 1 << ": " << got.J << " vs " << run.rows[e].J;
    EXPECT_EQ(got.experiment, static_cast<int>(e) + 1);
    bool finished = false;
    const nlohmann::json answer = nlohmann::json::parse(
        AnswerRequest(served, "{\"op\": \"evaluate\", \"x\": " + PointJson(run.rows[e].rho) + "}", protocol, &finished));
    ASSERT_TRUE(answer.at("ok").get<bool>()) << answer.dump();
    EXPECT_TRUE(SameBits(answer.at("J").get<double>(), run.rows[e].J)) << "protocol, experiment " << e + 1;
  }
  fs::remove_all(dir);
}

TEST(ExternalTest, BatchesGiveTheBitsOfOneByOneOnAnyThreads) {
  std::vector<GainVector> points;
  EvaluationSession probe(Options("swinging-link-noise-low", 8));
  Random rng(7);
  const CompareInstance inst = SessionInstance(Options("swinging-link-noise-low", 8));
  for (int i = 0; i < 6; ++i) points.push_back(inst.setup->gains.DrawStart(rng));
  std::vector<double> one_by_one;
  for (const GainVector& p : points) one_by_one.push_back(probe.Evaluate(p).J);
  for (int threads : {1, 2}) {
    SessionOptions o = Options("swinging-link-noise-low", 8);
    o.threads = threads;
    EvaluationSession s(o);
    const std::vector<Evaluation> got = s.EvaluateBatch(points);
    ASSERT_EQ(got.size(), points.size());
    for (std::size_t i = 0; i < got.size(); ++i) {
      EXPECT_TRUE(SameBits(got[i].J, one_by_one[i])) << "threads " << threads << ", point " << i;
      EXPECT_EQ(got[i].experiment, static_cast<int>(i) + 1);
    }
    // Two more than are left: refused whole, nothing counted.
    EXPECT_THROW(s.EvaluateBatch(points), EvaluationError);
    EXPECT_EQ(s.experiments_used(), 6);
  }
}

TEST(ExternalTest, BadPointsAreRefusedAndNotCounted) {
  EvaluationSession s(Options("paper", 2));
  const GainVector rho0 = s.info().rho0;
  auto refused = [&](const GainVector& rho, const std::string& says, int used = 0) {
    try {
      s.Evaluate(rho);
      ADD_FAILURE() << "accepted " << rho.transpose();
    } catch (const EvaluationError& e) {
      EXPECT_NE(std::string(e.what()).find(says), std::string::npos) << e.what();
    }
    EXPECT_EQ(s.experiments_used(), used);
  };
  refused(GainVector::Constant(3, 1.0), "3 gains given, the problem has 2");
  GainVector nan = rho0;
  nan[1] = std::nan("");
  refused(nan, "kd");
  GainVector outside = rho0;
  outside[0] = s.info().box.upper[0] * 1.0000001;
  refused(outside, "outside its bounds");
  EXPECT_THROW(s.Recommend(outside), EvaluationError);
  s.Evaluate(rho0);
  s.Evaluate(rho0);
  refused(rho0, "spent", 2);
  s.Finish();
  refused(rho0, "finished", 2);
}

TEST(ExternalTest, ProtocolAnswersBadRequestsWithoutCountingThem) {
  EvaluationSession s(Options("paper", 5));
  ProtocolOptions protocol;
  bool finished = false;
  for (const char* bad : {"not json", "[]", "{\"op\": \"evaluate\"}", "{\"op\": \"evaluate\", \"x\": [1]}",
                                 "{\"op\": \"evaluate\", \"x\": [\"a\", 1]}", "{\"op\": \"fly\"}",
                                 "{\"op\": \"batch\", \"x\": [[40, 0.1], [1e12, 0.1]]}"}) {
    const nlohmann::json a = nlohmann::json::parse(AnswerRequest(s, bad, protocol, &finished));
    EXPECT_FALSE(a.at("ok").get<bool>()) << bad;
    EXPECT_FALSE(a.at("error").get<std::string>().empty());
  }
  EXPECT_EQ(s.experiments_used(), 0);
  EXPECT_FALSE(finished);
  std::istringstream in("{\"op\": \"info\"}\n{\"op\": \"evaluate\", \"x\": " + PointJson(s.info().rho0) + "}\n");
  std::ostringstream out;
  EXPECT_EQ(ServeEvaluateProtocol(s, in, out, protocol), 0);
  std::istringstream lines(out.str());
  std::string line;
  int count = 0;
  while (std::getline(lines, line)) {
    const nlohmann::json j = nlohmann::json::parse(line);
    if (count == 0) EXPECT_EQ(j.at("protocol"), "tunebench-evaluate");
    if (count == 2) EXPECT_EQ(j.at("experiment"), 1);
    ++count;
  }
  EXPECT_EQ(count, 3);  // hello, info, evaluate; end of input finished the run
  EXPECT_TRUE(s.finished());
}

// A native run replayed from outside (the same points, no recommendation) gets the native run's
// grade: curves, recommendation and statistics bit for bit.
TEST(ExternalTest, ARecordIsGradedExactlyLikeTheNativeRun) {
  const fs::path dir = TempDir("grade");
  const NativeStudy native = RunNative(dir, "paper-noise-low", 15);
  const CompareRun& run = native.result.runs[0];
  EvaluationSession replay(Options("paper-noise-low", 15));
  for (const ExperimentRow& row : run.rows) replay.Evaluate(row.rho);
  const std::string path = replay.WriteRecord((dir / "records").string());
  EXPECT_TRUE(fs::is_regular_file(path));

  CompareOptions with = native.options;
  with.external_dirs = {(dir / "records").string()};
  with.out_dir = (dir / "out2").string();
  const CompareResult graded = RunCompareStudy(native.config, with);
  ASSERT_EQ(graded.tuners, (std::vector<std::string>{"random", "replay"}));
  ASSERT_EQ(graded.runs.size(), 2u);
  const CompareRun& back = graded.runs[1];
  EXPECT_TRUE(back.external);
  EXPECT_EQ(back.best_clean, run.best_clean);
  EXPECT_EQ(back.recommended_clean, run.recommended_clean);
  EXPECT_EQ(back.recommended, run.recommended);
  ASSERT_EQ(graded.statistics.size(), 2u);
  EXPECT_EQ(graded.statistics[0].ecdf, graded.statistics[1].ecdf);
  for (std::size_t b = 0; b < graded.statistics[0].fixed_budget.size(); ++b) {
    EXPECT_EQ(graded.statistics[0].fixed_budget[b].median, graded.statistics[1].fixed_budget[b].median);
  }
  // The same record graded against the records alone (no native run): the same curves.
  CompareOptions alone = with;
  alone.recorded_only = true;
  const CompareResult only = RunCompareStudy(native.config, alone);
  ASSERT_EQ(only.runs.size(), 1u);
  EXPECT_EQ(only.runs[0].recommended_clean, run.recommended_clean);
  fs::remove_all(dir);
}

// Every kind of damage to a record is refused with the file named, never graded.
TEST(ExternalTest, ForgedOrStaleRecordsAreRefusedNamingTheFile) {
  const fs::path dir = TempDir("forged");
  const NativeStudy native = RunNative(dir, "paper", 10);
  EvaluationSession s(Options("paper", 10, "mine"));
  for (const ExperimentRow& row : native.result.runs[0].rows) s.Evaluate(row.rho);
  const nlohmann::json good = nlohmann::json::parse(s.Finish());
  using Forge = std::function<void(nlohmann::json&)>;
  const std::vector<std::pair<std::string, Forge>> forgeries = {
      {"re-simulates", [](nlohmann::json& j) { j["run"]["recommended_clean"].back() = 1e-9; }},
      {"re-simulates", [](nlohmann::json& j) {
         for (auto& x : j["run"]["best_clean"]) x = std::min(x.get<double>(), 1e-3);
         for (auto& r : j["run"]["rows"]) r[2] = std::min(r[2].get<double>(), 1e-3);
       }},
      {"rises", [](nlohmann::json& j) { j["run"]["best_clean"][3] = 1e6; }},
      {"experiments", [](nlohmann::json& j) { j["run"]["experiments"] = -5; }},
      {"gains", [](nlohmann::json& j) { j["run"]["recommended"] = nlohmann::json::array(); }},
      {"diverged", [](nlohmann::json& j) { j["run"]["diverged"] = -7; }},
      {"budget", [](nlohmann::json& j) { j["budget"] = 11; }},
      {"instance key", [](nlohmann::json& j) { j["instance_key"] = "0000000000000000"; }},
      {"start", [](nlohmann::json& j) { j["run"]["rho0"][0] = j["run"]["rho0"][0].get<double>() * 1.01; }},
      {"does not hold", [](nlohmann::json& j) { j["instance"] = 7; }},
      {"format_version", [](nlohmann::json& j) { j["format_version"] = 99; }},
      {"tuner name", [](nlohmann::json& j) { j["tuner"] = "a b;rm"; }},
      {"also run natively", [](nlohmann::json& j) { j["tuner"] = "random"; j["run"]["tuner"] = "random"; }},
  };
  for (const auto& [says, forge] : forgeries) {
    const fs::path records = dir / "records";
    fs::remove_all(records);
    fs::create_directories(records);
    nlohmann::json j = good;
    forge(j);
    const fs::path file = records / "mine.run.json";
    std::ofstream(file) << j.dump() << "\n";
    CompareOptions o = native.options;
    o.external_dirs = {records.string()};
    try {
      RunCompareStudy(native.config, o);
      ADD_FAILURE() << "a record forged for '" << says << "' was graded";
    } catch (const DamagedFileError& e) {  // exit 3, the file named
      const std::string what = e.what();
      EXPECT_NE(what.find(says), std::string::npos) << what;
      EXPECT_NE(what.find("mine.run.json"), std::string::npos) << what;
      EXPECT_NE(what.find("compare --external"), std::string::npos) << what;
    }
  }
  // A FIFO or a symlink named like a record is not read (not followed, never blocks).
  const fs::path records = dir / "records";
  fs::remove_all(records);
  fs::create_directories(records);
  ASSERT_EQ(::mkfifo((records / "fifo.run.json").c_str(), 0600), 0);
  CompareOptions o = native.options;
  o.external_dirs = {records.string()};
  EXPECT_THROW(RunCompareStudy(native.config, o), ConfigError);  // no record found, no hang
  fs::remove_all(dir);
}

TEST(ExternalTest, ArchivesRoundTripWithoutRows) {
  const fs::path dir = TempDir("archive");
  NativeStudy native = RunNative(dir, "paper", 10);
  WriteRunArchive(native.result, (dir / "archive").string());
  ASSERT_TRUE(fs::is_regular_file(dir / "archive" / "random.runs.jsonl.gz"));
  CompareOptions o = native.options;
  o.external_dirs = {(dir / "archive").string()};
  o.recorded_only = true;
  const CompareResult back = RunCompareStudy(native.config, o);
  ASSERT_EQ(back.runs.size(), 1u);
  EXPECT_TRUE(back.runs[0].rows.empty());
  EXPECT_EQ(back.runs[0].recommended_clean, native.result.runs[0].recommended_clean);
  EXPECT_EQ(back.runs[0].tuner, "random");
  // Damaged: truncated gzip.
  std::string bytes;
  {
    std::ifstream in(dir / "archive" / "random.runs.jsonl.gz", std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  std::ofstream(dir / "archive" / "random.runs.jsonl.gz", std::ios::binary) << bytes.substr(0, bytes.size() / 2);
  EXPECT_THROW(RunCompareStudy(native.config, o), DamagedFileError);
  fs::remove_all(dir);
}

TEST(ExternalTest, GzipRoundTripsAndBoundsWhatItInflates) {
  std::string text;
  for (int i = 0; i < 10000; ++i) text += "row " + std::to_string(i) + "\n";
  const std::string z = Gzip(text);
  EXPECT_LT(z.size(), text.size() / 3);
  EXPECT_EQ(Gunzip(z, text.size()), text);
  EXPECT_EQ(Gzip(text), z);  // deterministic
  EXPECT_THROW(Gunzip(z, text.size() - 1), std::runtime_error);
  EXPECT_THROW(Gunzip("not gzip", 100), std::runtime_error);
}

}  // namespace
}  // namespace tunebench

namespace tunebench {
namespace {

// The shipped archive (archive/, made by `compare --write-archive`) holds this build's runs: the
// runs of two native tuners on paper instance 1, rerun now, are the archived ones bit for bit,
// and an outside record is graded against the archive beside every archived tuner.
TEST(ArchiveTest, TheShippedArchiveHoldsThisBuildsRuns) {
  if (!fs::is_directory(RunArchiveFolder())) GTEST_SKIP() << "no archive at " << RunArchiveFolder();
  const fs::path dir = TempDir("shipped-archive");
  Config config;
  const SuiteSelection suite = FindSuite("default");
  config.compare.repetitions = suite.repetitions;
  config.compare.budget = suite.budget;
  config.compare.tuners = {"random", "nlopt-ln_bobyqa"};
  CompareOptions o;
  o.out_dir = (dir / "out").string();
  o.truth_dir = (dir / "truth").string();
  o.threads = 2;
  o.figures = false;
  o.problems = {"paper"};
  o.instances = {1};
  o.budget_per_gain = suite.budget_per_gain;
  const CompareResult native = RunCompareStudy(config, o);

  EvaluationSession mine(Options("paper", 0, "mine"));
  mine.Evaluate(mine.info().rho0);
  mine.WriteRecord((dir / "records").string());
  CompareOptions a = o;
  a.recorded_only = true;
  a.archive_dirs = {RunArchiveFolder()};
  a.external_dirs = {(dir / "records").string()};
  const CompareResult archived = RunCompareStudy(config, a);
  EXPECT_GE(archived.tuners.size(), 10u);
  EXPECT_NE(std::find(archived.tuners.begin(), archived.tuners.end(), "mine"), archived.tuners.end());
  int matched = 0;
  for (const CompareRun& n : native.runs) {
    for (const CompareRun& r : archived.runs) {
      if (r.tuner != n.tuner || r.repetition != n.repetition) continue;
      EXPECT_EQ(r.recommended_clean, n.recommended_clean) << n.tuner << " " << n.repetition;
      EXPECT_EQ(r.best_clean, n.best_clean) << n.tuner << " " << n.repetition;
      EXPECT_EQ(r.recommended, n.recommended) << n.tuner;
      ++matched;
    }
  }
  EXPECT_EQ(matched, 4);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tunebench
