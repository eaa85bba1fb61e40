// The benchmark suite: COCO's statistics on hand-worked cases, seeded instances, the cached
// ground truth, honest grading under noise, and thread-count independence.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "experiments/setup/setup.h"
#include "experiments/studies/coco.h"
#include "experiments/studies/compare_tuners.h"
#include "experiments/suite/problems.h"
#include "experiments/suite/truth.h"
#include "experiments/setup/setup.h"
#include "tuners/registry.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
constexpr double kInf = std::numeric_limits<double>::infinity();

// ------------------------------------------------------------------- COCO, worked by hand

TEST(CocoTest, FortyOneTargetsByFifthsOfADecadeBelowOne) {
  const std::vector<double> t = CocoTargets(0, -8);
  ASSERT_EQ(t.size(), 41u);
  EXPECT_DOUBLE_EQ(t.front(), 1.0);
  EXPECT_DOUBLE_EQ(t[5], 0.1);
  EXPECT_NEAR(t.back(), 1e-8, 1e-22);
}

// Three runs, target 0.1: run A hits at 3, run B never and stops after 4 experiments, run C hits
// at 5 of 10. COCO charges B what it spent (4), not the budget: ERT = (3 + 4 + 5) / 2 = 6.
TEST(CocoTest, ErtChargesUnsuccessfulRunsWhatTheySpent) {
  const CocoRun a{{1.0, 0.5, 0.05, 0.01}};
  const CocoRun b{{1.0, 0.9, 0.8, 0.7}};
  const CocoRun c{{1.0, 1.0, 1.0, 1.0, 0.09, 0.08, 0.07, 0.06, 0.05, 0.04}};
  EXPECT_EQ(HitAt(a, 0.1), 3);
  EXPECT_EQ(HitAt(b, 0.1), 0);
  EXPECT_EQ(HitAt(c, 0.1), 5);
  EXPECT_DOUBLE_EQ(ExpectedRunningTime({a, b, c}, 0.1), 6.0);
  EXPECT_DOUBLE_EQ(ExpectedRunningTime({a, b, c}, 0.01), (4 + 4 + 10) / 1.0);  // only A hits, at 4
  EXPECT_EQ(ExpectedRunningTime({b}, 0.1), kInf);
  EXPECT_DOUBLE_EQ(ExpectedRunningTime(std::vector<int>{3, 0, 5}, std::vector<int>{4, 4, 10}), 6.0);
}

// Two runs × two targets {0.1, 0.01}: hits (run, target) at A: 2, 3; B: 4, never. The ECDF at
// e = 1…5 counts hits within e over the 4 pairs: 0, 1/4, 2/4, 3/4, 3/4.
TEST(CocoTest, RuntimeEcdfPoolsRunTargetPairs) {
  const CocoRun a{{0.5, 0.05, 0.005}};
  const CocoRun b{{1.0, 0.5, 0.2, 0.09, 0.05}};
  const std::vector<double> ecdf = RuntimeEcdf({a, b}, {0.1, 0.01}, 5);
  EXPECT_THAT(ecdf, ::testing::ElementsAre(0.0, 0.25, 0.5, 0.75, 0.75));
  EXPECT_DOUBLE_EQ(EcdfArea({1.0, 1.0, 1.0}), 1.0);
  EXPECT_DOUBLE_EQ(EcdfArea({0.0, 0.0, 0.0}), 0.0);
}

// ------------------------------------------------------------------------ the suite

TEST(SuiteTest, InstanceOneOfPaperIsThePapersSetUp) {
  const Config c = BaseInstanceConfig(FindProblem("paper"), 1);
  EXPECT_EQ(CanonicalValues(c), CanonicalValues(Config{}));
  EXPECT_EQ(ProblemLambda(FindProblem("paper")), 0.4489012738297485);
}

TEST(SuiteTest, InstancesAreSeededAndDiffer) {
  const BenchmarkProblem& p = FindProblem("arc");
  const Config a = BaseInstanceConfig(p, 2), b = BaseInstanceConfig(p, 2), c = BaseInstanceConfig(p, 3);
  EXPECT_EQ(CanonicalValues(a), CanonicalValues(b));  // the same on every call (and machine)
  EXPECT_NE(CanonicalValues(a), CanonicalValues(c));
  EXPECT_EQ(a.scenario.uncertainty.kind, "sinusoid");
  // The gain box moved in log space: not the declared one.
  const StudySetup declared = BuildSetup(BaseInstanceConfig(p, 1));
  const StudySetup shifted = BuildSetup(InstanceConfig(p, 2));
  EXPECT_NE(shifted.gains.box.lower, declared.gains.box.lower);
  EXPECT_TRUE(shifted.gains.box.Contains(shifted.gains.initial));
  // λ is the problem's (instance 1's, noise-free) on every instance.
  EXPECT_EQ(shifted.lambda.value, ProblemLambda(p));
}

TEST(SuiteTest, NoisyProblemsHaveTheirNoiseAndTheSameTruthKey) {
  const Config clean = InstanceConfig(FindProblem("paper"), 2);
  const Config noisy = InstanceConfig(FindProblem("paper-noise-high"), 2);
  EXPECT_EQ(clean.noise.sigma_y, 0);
  EXPECT_GT(noisy.noise.sigma_y, 0);
  EXPECT_EQ(noisy.cost.lambda.value, clean.cost.lambda.value);  // never from a noisy experiment
  EXPECT_EQ(TruthKey(clean), TruthKey(noisy));
}

TEST(SuiteTest, BadNamesAreClearErrors) {
  try {
    FindProblem("papr");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("problem 'papr' is unknown: expected one of paper, swinging-link"));
  }
  EXPECT_THROW(FindSuite("everything"), ConfigError);
  EXPECT_THAT(ParseInstances("1-3,5"), ::testing::ElementsAre(1, 2, 3, 5));
  for (const char* bad : {"", "0", "3-1", "1.5", "x", "1-2000"}) {
    EXPECT_THROW(ParseInstances(bad), ConfigError) << bad;
  }
}

TEST(TruthTest, ComputedOnceThenReadFromTheCacheAndAnUnusableFileIsRecomputed) {
  const fs::path dir = fs::temp_directory_path() / ("tunebench-truth-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  Config c = InstanceConfig(FindProblem("paper"), 1);
  c.compare.grid_points = 5;
  std::string note;
  const GroundTruth first = CachedGroundTruth(c, dir.string(), 2, false, &note);
  EXPECT_FALSE(first.from_cache);
  EXPECT_EQ(first.experiments > 25, true);
  const GroundTruth second = CachedGroundTruth(c, dir.string(), 2, false, &note);
  EXPECT_TRUE(second.from_cache);
  EXPECT_EQ(second.J_star, first.J_star);
  EXPECT_EQ(second.rho_star, first.rho_star);
  { std::ofstream(dir / (first.key + ".json")) << "{\"key\": 3"; }  // damaged
  const GroundTruth third = CachedGroundTruth(c, dir.string(), 2, false, &note);
  EXPECT_FALSE(third.from_cache);
  EXPECT_THAT(note, HasSubstr("could not be used"));
  EXPECT_EQ(third.J_star, first.J_star);
  fs::remove_all(dir);
}

// ---------------------------------------------------- grading what a user would get

// A "tuner" that only reports luck: it measures ρ0 again and again and keeps the best noisy value.
class RepeatStart final : public Tuner {
 public:
  std::string name() const override { return "repeat-start"; }

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions&, TuneSummary* s) override {
    Trace t;
    while (problem.Run(rho0, &t)) {
    }
    s->reason = StopReason::kBudget;
  }
};

// Re-measures ρ0 but recommends the box's geometric centre from its third experiment on, a point
// it never measures: the grading must follow the recommendation, not the measured best.
class RecommendElsewhere final : public Tuner {
 public:
  std::string name() const override { return "recommend-elsewhere"; }

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions&, TuneSummary* s) override {
    Trace t;
    for (int i = 0; problem.Run(rho0, &t); ++i) {
      if (i == 1) problem.Recommend((problem.box().lower.array() * problem.box().upper.array()).sqrt().matrix());
    }
    s->reason = StopReason::kBudget;
  }
};

CompareOptions QuietOptions(const fs::path& dir, int threads) {
  CompareOptions o;
  o.out_dir = (dir / "out").string();
  o.truth_dir = (dir / "truth").string();
  o.threads = threads;
  o.figures = false;
  return o;
}

TEST(CompareTest, UnderNoiseLuckGainsNothingAndNoRecordBeatsTheNoiseFreeOptimum) {
  static const bool registered = [] {
    Tuners().Add<NoOptions>("test-repeat-start", "re-measures ρ0 (tests only)", "test-repeat-start",
                            [](const NoOptions&) -> std::unique_ptr<Tuner> { return std::make_unique<RepeatStart>(); });
    return true;
  }();
  ASSERT_TRUE(registered);
  const fs::path dir = fs::temp_directory_path() / ("tunebench-noise-" + std::to_string(::getpid()));
  Config config;
  config.compare.tuners = {"test-repeat-start", "random"};
  config.compare.repetitions = 2;
  config.compare.budget = 12;
  config.compare.grid_points = 6;
  CompareOptions o = QuietOptions(dir, 2);
  o.problems = {"paper-noise-high"};
  const CompareResult r = RunCompareStudy(config, o);
  ASSERT_EQ(r.runs.size(), 4u);
  for (const CompareRun& run : r.runs) {
    const double truth = r.instances[run.instance].reference.J_star;
    for (double J : run.best_clean) EXPECT_GE(J, truth) << run.tuner;
    for (double J : run.recommended_clean) EXPECT_GE(J, truth) << run.tuner;
    if (run.tuner == "test-repeat-start") {
      // Twelve noisy measurements of one point: its noise-free J never moves, nor does its gap.
      for (double J : run.best_clean) EXPECT_EQ(J, run.J0);
      for (double J : run.recommended_clean) EXPECT_EQ(J, run.J0);
    }
  }
  fs::remove_all(dir);
}

TEST(CompareTest, RecommendationsAreGradedNoiseFreeWhereverTheyAre) {
  static const bool registered = [] {
    Tuners().Add<NoOptions>("test-recommend-elsewhere", "recommends an unmeasured point (tests only)", "test-recommend-elsewhere",
                            [](const NoOptions&) -> std::unique_ptr<Tuner> { return std::make_unique<RecommendElsewhere>(); });
    return true;
  }();
  ASSERT_TRUE(registered);
  const fs::path dir = fs::temp_directory_path() / ("tunebench-rec-" + std::to_string(::getpid()));
  Config config;
  config.compare.tuners = {"test-recommend-elsewhere"};
  config.compare.repetitions = 1;
  config.compare.budget = 5;
  config.compare.grid_points = 4;
  CompareOptions o = QuietOptions(dir, 1);
  o.problems = {"paper-noise-high"};
  const CompareResult r = RunCompareStudy(config, o);
  ASSERT_EQ(r.runs.size(), 1u);
  const CompareRun& run = r.runs[0];
  const StudySetup& setup = *r.instances[run.instance].setup;
  const GainBox& box = setup.gains.box;
  const GainVector centre = (box.lower.array() * box.upper.array()).sqrt().matrix();
  ASSERT_EQ(run.recommended_clean.size(), 5u);
  // Experiment 1 (before the recommendation): the best measured point, ρ0.
  EXPECT_EQ(run.recommended_clean[0], run.J0);
  // From experiment 2 on — the recommendation was formed from experiments 1 and 2, right after
  // the second — the recommended centre's noise-free J, though it was never measured.
  for (std::size_t e = 1; e < 5; ++e) EXPECT_EQ(run.recommended_clean[e], setup.CleanJ(centre)) << e;
  EXPECT_NE(setup.CleanJ(centre), run.J0);
  for (double J : run.best_clean) EXPECT_EQ(J, run.J0);  // the record is of what was evaluated
  EXPECT_EQ(run.recommended, centre);
  fs::remove_all(dir);
}

TEST(CompareTest, SameBitsOnOneAndTwoThreads) {
  const fs::path dir = fs::temp_directory_path() / ("tunebench-threads-" + std::to_string(::getpid()));
  Config config;
  config.compare.tuners = {"random", "nlopt-ln_bobyqa", "spsa"};
  config.compare.repetitions = 2;
  config.compare.budget = 8;
  config.compare.grid_points = 4;
  CompareOptions o1 = QuietOptions(dir, 1), o2 = QuietOptions(dir, 2);
  o1.problems = o2.problems = {"paper-noise-low"};
  o1.instances = o2.instances = {2, 3};
  const CompareResult a = RunCompareStudy(config, o1), b = RunCompareStudy(config, o2);
  ASSERT_EQ(a.runs.size(), b.runs.size());
  for (std::size_t i = 0; i < a.runs.size(); ++i) {
    EXPECT_EQ(a.runs[i].best_clean, b.runs[i].best_clean) << i;
    EXPECT_EQ(a.runs[i].recommended_clean, b.runs[i].recommended_clean) << i;
    EXPECT_EQ(a.runs[i].peak_torque, b.runs[i].peak_torque) << i;
  }
  fs::remove_all(dir);
}

TEST(CompareTest, ATunerThatFitsNoProblemIsAnErrorBeforeAnythingRuns) {
  Config config;
  config.compare.tuners = {"ift"};
  CompareOptions o = QuietOptions(fs::temp_directory_path() / "tunebench-never-written", 1);
  o.problems = {"arc"};
  try {
    RunCompareStudy(config, o);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_THAT(e.what(), HasSubstr("tuner 'ift' cannot tune any problem of this study"));
  }
  EXPECT_FALSE(fs::exists(o.out_dir));
  EXPECT_FALSE(fs::exists(o.truth_dir));
}

}  // namespace
}  // namespace tunebench
