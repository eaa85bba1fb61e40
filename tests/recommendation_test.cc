// Recommendations (Problem::Recommend), the IFT variants and the noise-aware baselines.
#include <cmath>
#include <memory>
#include <string>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "experiments/setup/setup.h"
#include "tuners/registry.h"
#include "tuners/ift/ift_tuner.h"

namespace tunebench {
namespace {

// Remembers every recommendation and the experiments' ρ.
class Watcher final : public ExperimentObserver {
 public:
  void OnExperiment(const ExperimentRecord& r) override { experiments.push_back(r); }
  void OnRecommendation(const GainVector& rho) override { recommendations.push_back(rho); }
  std::vector<ExperimentRecord> experiments;
  std::vector<GainVector> recommendations;
};

GainVector Rho(double kp, double kd) {
  GainVector rho(2);
  rho << kp, kd;
  return rho;
}

TEST(RecommendTest, ProjectsOntoTheBoxTellsObserversAndDefaultsToTheBestMeasured) {
  const StudySetup setup = BuildSetup(Config{});
  Problem problem = setup.MakeProblem(3);
  Watcher watcher;
  problem.AddObserver(&watcher);
  Trace trace;
  ASSERT_TRUE(problem.Run(Rho(40, 0.1), &trace));
  ASSERT_TRUE(problem.Run(Rho(40, 1.2), &trace));
  EXPECT_FALSE(problem.has_recommendation());
  EXPECT_EQ(problem.recommendation(), problem.best_rho());  // the incumbent by default
  EXPECT_EQ(problem.recommendation(), Rho(40, 1.2));
  problem.Recommend(Rho(5000, 0.001));
  EXPECT_TRUE(problem.has_recommendation());
  EXPECT_EQ(problem.recommendation(), Rho(1000, 0.01));  // projected
  ASSERT_EQ(watcher.recommendations.size(), 1u);
  EXPECT_EQ(watcher.recommendations[0], Rho(1000, 0.01));
  EXPECT_THROW(problem.Recommend(Rho(NAN, 1)), std::invalid_argument);
  EXPECT_THROW(problem.Recommend(GainVector::Ones(3)), std::invalid_argument);
}

// `tuner` on the paper's problem from ρ0 within `budget` experiments, `watcher` observing.
TuneSummary TuneWatched(const std::string& tuner, int budget, int max_iterations, Watcher* watcher) {
  const Config config;
  const StudySetup setup = BuildSetup(config);
  Problem problem = setup.MakeProblem(budget);
  TuneOptions options;
  options.budget = budget;
  options.max_iterations = max_iterations;
  options.observers = {watcher};
  return MakeTuner(tuner, config)->Tune(problem, setup.gains.initial, options);
}

TEST(RecommendTest, IftRecommendsItsIterateAndTheSummaryCarriesIt) {
  Watcher watcher;
  const TuneSummary s = TuneWatched("ift", 100, 3, &watcher);
  ASSERT_EQ(s.trace.size(), 4u) << s.message;
  // ρ0 and each update: the iterate at every iteration is recommended before it is measured.
  ASSERT_EQ(watcher.recommendations.size(), 4u);
  for (std::size_t i = 0; i < s.trace.size(); ++i) EXPECT_EQ(watcher.recommendations[i], s.trace[i].rho) << i;
  EXPECT_EQ(s.recommended_rho, s.trace.back().rho);
}

TEST(RecommendTest, NloptRecommendsItsIncumbent) {
  Watcher watcher;
  const TuneSummary s = TuneWatched("nlopt-ln_bobyqa", 12, TuneOptions::kTunerDefault, &watcher);
  EXPECT_TRUE(watcher.recommendations.empty());
  EXPECT_EQ(s.recommended_rho, s.best_rho);
}

TEST(IftVariantsTest, AreRegisteredWithTheirSchedules) {
  const Config config;
  const auto names = Tuners().names();
  EXPECT_THAT(names, ::testing::IsSupersetOf({"ift", "ift-p1", "ift-lm"}));
  const IftTuner::Options p1 = IftTuner::P1Variant(config.tuner.options.Table<IftTuner::Options>("ift"));
  EXPECT_EQ(p1.step_p, 1);
  EXPECT_EQ(p1.step_a, 10.0);
  EXPECT_EQ(p1.damping, IftTuner::Damping::kNone);
  const IftTuner::Options lm = IftTuner::LmVariant(config.tuner.options.Table<IftTuner::Options>("ift"));
  EXPECT_EQ(lm.damping, IftTuner::Damping::kLevenbergMarquardt);
  EXPECT_EQ(lm.step_p, 0);
  EXPECT_EQ(lm.step_a, 1.0);
  EXPECT_EQ(MakeTuner("ift-p1", config)->name(), "ift-p1");
  EXPECT_EQ(MakeTuner("ift-lm", config)->name(), "ift-lm");
}

// On the paper's problem the damped variant never accepts a worse point, so its recommendations'
// measured J fall monotonically, and within the paper's 8 iterations it gets below where the
// paper's schedule (which Σ a/k² = aπ²/6 freezes) stops.
TEST(IftVariantsTest, LevenbergMarquardtAcceptsOnlyDecreasesAndBeatsThePapersSchedule) {
  const Config config;
  const StudySetup setup = BuildSetup(config);
  auto run = [&](const std::string& name, Watcher* watcher) {
    Problem problem = setup.MakeProblem(200);
    TuneOptions options;
    options.max_iterations = 8;
    options.observers = {watcher};
    return MakeTuner(name, config)->Tune(problem, setup.gains.initial, options);
  };
  Watcher lm_watch, paper_watch;
  const TuneSummary lm = run("ift-lm", &lm_watch);
  const TuneSummary paper = run("ift", &paper_watch);
  ASSERT_FALSE(lm_watch.recommendations.empty());
  std::vector<double> accepted_J;
  for (const GainVector& rho : lm_watch.recommendations) accepted_J.push_back(setup.CleanJ(rho));
  for (std::size_t i = 1; i < accepted_J.size(); ++i) EXPECT_LT(accepted_J[i], accepted_J[i - 1]) << i;
  EXPECT_LT(setup.CleanJ(lm.recommended_rho), setup.CleanJ(paper.recommended_rho))
      << lm.message << " / " << paper.message;
}

// A trial that does not lower J is retried from the accepted point with more damping: with an
// absurd step (a = 1e6) every trial lands on the box's corner, is rejected, and the run stops
// after max_backtracks retries, recommending ρ0 (never a worse point).
TEST(IftVariantsTest, LevenbergMarquardtBacktracksAndStops) {
  Config config;
  config.tuner.options.Table<IftTuner::Options>("ift").max_backtracks = 3;
  const StudySetup setup = BuildSetup(config);
  IftTuner::Options o = IftTuner::LmVariant(config.tuner.options.Table<IftTuner::Options>("ift"));
  o.step_a = 1e6;
  o.lm_mu = 1e-12;
  IftTuner tuner(o, "ift-lm");
  Problem problem = setup.MakeProblem(100);
  TuneOptions options;
  options.max_iterations = 50;
  const TuneSummary s = tuner.Tune(problem, setup.gains.initial, options);
  EXPECT_EQ(s.reason, StopReason::kConverged) << s.message;
  EXPECT_THAT(s.message, ::testing::HasSubstr("did not lower the measured J"));
  EXPECT_LE(setup.CleanJ(s.recommended_rho), setup.CleanJ(setup.gains.initial));
}

// Under noise Ceres raises its difference step to ≈ 1.7 √(σ/RMS(y)) and says so.
TEST(NoiseAwareTest, CeresRaisesItsStepAndNamesItUnderNoise) {
  Config config;
  config.noise.sigma_y = config.noise.sigma_ydot = 1e-3;
  const StudySetup setup = BuildSetup(config);
  Problem problem = setup.MakeProblem(6);
  TuneOptions options;
  options.budget = 6;
  const TuneSummary s = MakeTuner("ceres-lm", config)->Tune(problem, setup.gains.initial, options);
  EXPECT_THAT(s.message, ::testing::HasSubstr("difference step"));
  EXPECT_THAT(s.message, ::testing::HasSubstr("output noise σ = 0.001"));
  // RMS(y) at ρ0 is ≈ 0.084 rad: h = 1.7 √(0.001/0.084) ≈ 0.19.
  Trace trace;
  ExperimentInput input;
  input.gains = setup.gains.initial;
  setup.runner->Run(input, &trace);
  EXPECT_NEAR(problem.RelativeCostNoise(trace), 2 * 1e-3 / (0.084 * std::sqrt(trace.num_recorded)), 2e-5);
}

TEST(NoiseAwareTest, RelativeCostNoiseMatchesTheSpreadOfRepeatedMeasurements) {
  Config config;
  config.noise.sigma_y = config.noise.sigma_ydot = 4e-3;
  const StudySetup setup = BuildSetup(config);
  Problem problem = setup.MakeProblem(40);
  Trace trace;
  std::vector<double> J;
  double predicted = 0.0;
  for (int i = 0; i < 40; ++i) {
    ASSERT_TRUE(problem.Run(setup.gains.initial, &trace));
    J.push_back(problem.Cost(trace));
    predicted += problem.RelativeCostNoise(trace) / 40;
  }
  double mean = 0.0, var = 0.0;
  for (double j : J) mean += j / 40;
  for (double j : J) var += (j - mean) * (j - mean) / 39;
  const double measured = std::sqrt(var) / mean;
  // First order, tracking part only: the effort part's noise (through β2's) adds to it, so the
  // estimate is a lower bound of the right order.
  EXPECT_GT(measured, 0.5 * predicted);
  EXPECT_LT(measured, 20 * predicted);
}

}  // namespace
}  // namespace tunebench
