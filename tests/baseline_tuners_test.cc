// The baseline tuners of docs/tuners.md (NLopt, SPSA, random search) on a known smooth function.
//
// A test-only ExperimentRunner stands in for the closed loop: a one-sample trace with
// y(0) = √(2 f_track(ρ)) and w(0) = √(2 f_effort), so that ComputeCost's
// J = 1/(2N)(Σy² + λΣw²) equals f_track + λ f_effort, a rotated quadratic in log ρ with its
// minimum J* = 0.1 at ρ* = [30, 2], well inside the default box.
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Core>
#include <fmt/format.h>
#include <gtest/gtest.h>

#include "tuners/nlopt/nlopt_tuner.h"
#include "tests/function_runner.h"
#include "tuners/problem.h"
#include "tuners/random_search/random_search_tuner.h"
#include "tuners/spsa/spsa_tuner.h"

namespace tunebench {
namespace {

using namespace testing;  // tests/function_runner.h
// J(ρ) − J* = LogQuadratic (tests/function_runner.h).
std::shared_ptr<FunctionRunner> MakeQuadraticRunner() { return std::make_shared<FunctionRunner>(Quadratic); }

Problem MakeProblem(std::shared_ptr<const ExperimentRunner> runner, int budget) {
  return Problem(std::move(runner), kLambda, GainBox::PaperDefault(), budget);
}


const std::vector<std::string> kNloptAlgorithms = {"LN_BOBYQA",  "LN_COBYLA",   "LN_NELDERMEAD",
                                                   "LN_SBPLX",   "GN_DIRECT_L", "GN_CRS2_LM"};

bool IsGlobal(const std::string& algorithm) { return algorithm.rfind("GN_", 0) == 0; }

std::unique_ptr<Tuner> MakeNlopt(const std::string& algorithm) {
  NloptTuner::Options o;
  o.algorithm = algorithm;
  return std::make_unique<NloptTuner>(o);
}

// Every tuner under test, by a label for messages.
std::vector<std::unique_ptr<Tuner>> AllTuners() {
  std::vector<std::unique_ptr<Tuner>> tuners;
  for (const std::string& a : kNloptAlgorithms) tuners.push_back(MakeNlopt(a));
  tuners.push_back(std::make_unique<SpsaTuner>(SpsaTuner::Options{}));
  tuners.push_back(std::make_unique<RandomSearchTuner>());
  return tuners;
}


TuneSummary RunOn(Tuner& tuner, std::shared_ptr<const ExperimentRunner> runner, int budget,
                  std::uint64_t seed = 7, const GainVector& rho0 = kRho0,
                  int problem_budget = 100000) {
  Problem problem = MakeProblem(std::move(runner), problem_budget);
  TuneOptions options;
  options.budget = budget;
  options.seed = seed;
  return tuner.Tune(problem, rho0, options);
}

TEST(BaselineTuners, NloptNamesAndOptionsAreChecked) {
  EXPECT_EQ(MakeNlopt("LN_BOBYQA")->name(), "nlopt-ln_bobyqa");
  EXPECT_EQ(MakeNlopt("gn_crs2_lm")->name(), "nlopt-gn_crs2_lm");
  NloptTuner::Options o;
  o.algorithm = "LD_LBFGS";
  try {
    NloptTuner t(o);
    FAIL() << "a gradient-based algorithm was accepted";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("tuner.nlopt.algorithm"), std::string::npos) << e.what();
  }
  o = {};
  o.initial_step = 0.0;
  EXPECT_THROW(NloptTuner{o}, std::invalid_argument);
  SpsaTuner::Options s;
  s.alpha = 1.5;
  EXPECT_THROW(SpsaTuner{s}, std::invalid_argument);
}

// Local NLopt algorithms to 1e-3 in log ρ, global ones to 0.05, within 300 experiments.
TEST(BaselineTuners, NloptReachesTheMinimum) {
  auto runner = MakeQuadraticRunner();
  for (const std::string& algorithm : kNloptAlgorithms) {
    auto tuner = MakeNlopt(algorithm);
    const TuneSummary s = RunOn(*tuner, runner, 300);
    const double tol = IsGlobal(algorithm) ? 0.05 : 1e-3;
    EXPECT_LT(LogError(s.best_rho), tol) << algorithm << ": " << s.message;
    EXPECT_LT(s.best_J - kJStar, 0.5 * tol * tol * 10) << algorithm;
    EXPECT_LE(s.experiments, 300) << algorithm;
    EXPECT_NE(s.reason, StopReason::kFailure) << algorithm << ": " << s.message;
    EXPECT_EQ(s.final_rho, s.best_rho) << algorithm;
    EXPECT_EQ(static_cast<int>(s.trace.size()), s.experiments) << algorithm;
    std::printf("[ measured ] %-14s experiments %3d  log-error %.2e  J-J* %.2e  %s: %s\n",
                algorithm.c_str(), s.experiments, LogError(s.best_rho), s.best_J - kJStar,
                ToString(s.reason).c_str(), s.message.c_str());
  }
}

TEST(BaselineTuners, NloptInLinearGainCoordinates) {
  auto runner = MakeQuadraticRunner();
  for (const char* algorithm : {"LN_BOBYQA", "LN_SBPLX"}) {
    NloptTuner::Options o;
    o.algorithm = algorithm;
    o.log_gains = false;
    NloptTuner tuner(o);
    const TuneSummary s = RunOn(tuner, runner, 400);
    EXPECT_LT(LogError(s.best_rho), 1e-2) << algorithm << ": " << s.message;
    std::printf("[ measured ] linear %-9s experiments %3d  log-error %.2e  %s\n", algorithm,
                s.experiments, LogError(s.best_rho), s.message.c_str());
  }
}

// SPSA on the noise-free quadratic. With Spall's first step (0.1 log units, the a <= 0 rule) the
// gains a_k are small for this function and SPSA is slow: within 2000 experiments (1000
// iterations) the iterate gets to 0.05 in log ρ. With first_step = 0.5 it gets to 1e-3 within
// 1000 experiments. The best *measured* point is one of θ_k ± c_k Δ, so it stays about c_k
// (≈ 0.05 here) from the minimum even when θ_k is on it: best_rho is checked to 0.05 only.
TEST(BaselineTuners, SpsaReachesTheMinimum) {
  auto runner = MakeQuadraticRunner();
  {
    SpsaTuner::Options spall;
    spall.first_step = 0.1;
    SpsaTuner tuner(spall);
    const TuneSummary s = RunOn(tuner, runner, 2000);
    EXPECT_EQ(s.reason, StopReason::kBudget) << s.message;
    EXPECT_EQ(s.experiments, 2000);
    EXPECT_EQ(s.iterations, 1000);
    EXPECT_LT(LogError(s.final_rho), 0.05);
    EXPECT_LT(LogError(s.best_rho), 0.05);
    EXPECT_TRUE(std::isnan(s.trace.back().J));
    EXPECT_TRUE(s.trace.back().gradient.has_value());
    std::printf("[ measured ] spsa step 0.1  experiments %d  best log-error %.2e  final log-error "
                "%.2e  J-J* %.2e\n",
                s.experiments, LogError(s.best_rho), LogError(s.final_rho), s.best_J - kJStar);
  }
  {
    SpsaTuner::Options o;
    o.first_step = 0.5;
    SpsaTuner tuner(o);
    const TuneSummary s = RunOn(tuner, runner, 1000);
    EXPECT_EQ(s.experiments, 1000);
    EXPECT_LT(LogError(s.final_rho), 1e-3);
    EXPECT_LT(LogError(s.best_rho), 0.05);
    std::printf("[ measured ] spsa step 0.5  experiments %d  best log-error %.2e  final log-error "
                "%.2e  J-J* %.2e\n",
                s.experiments, LogError(s.best_rho), LogError(s.final_rho), s.best_J - kJStar);
  }
}

// measure_J: 1 experiment at ρ0 + 3 per iteration, every reported J finite, and the measured
// iterates make best_rho as good as the iterate.
TEST(BaselineTuners, SpsaMeasuringJReportsIt) {
  auto runner = MakeQuadraticRunner();
  SpsaTuner::Options o;
  o.measure_J = true;
  o.first_step = 0.5;
  SpsaTuner tuner(o);
  const TuneSummary s = RunOn(tuner, runner, 1501);
  EXPECT_EQ(s.reason, StopReason::kBudget);
  EXPECT_EQ(s.experiments, 1501);
  EXPECT_EQ(s.iterations, 500);
  for (const IterationInfo& info : s.trace) EXPECT_TRUE(std::isfinite(info.J));
  EXPECT_LT(LogError(s.best_rho), 1e-3);
  std::printf("[ measured ] spsa measure_J experiments %d  best log-error %.2e\n", s.experiments,
              LogError(s.best_rho));
}

// Random search, loosely: 300 log-uniform samples over a 6.9 × 9.2 log-box land within 0.3.
TEST(BaselineTuners, RandomSearchGetsNearTheMinimum) {
  auto runner = MakeQuadraticRunner();
  RandomSearchTuner tuner;
  const TuneSummary s = RunOn(tuner, runner, 300);
  EXPECT_EQ(s.reason, StopReason::kBudget);
  EXPECT_EQ(s.experiments, 300);
  EXPECT_EQ(s.trace.front().rho, kRho0);
  EXPECT_LT(LogError(s.best_rho), 0.3);
  std::printf("[ measured ] random experiments %d  log-error %.2e  J-J* %.2e\n", s.experiments,
              LogError(s.best_rho), s.best_J - kJStar);
}

// The Problem refuses the 6th experiment (tuner budget 1000), or the tuner's own budget is 5.
TEST(BaselineTuners, StopCleanlyOnBudget) {
  auto runner = MakeQuadraticRunner();
  for (auto& tuner : AllTuners()) {
    const TuneSummary by_problem = RunOn(*tuner, runner, 1000, 7, kRho0, 5);
    EXPECT_EQ(by_problem.reason, StopReason::kBudget) << tuner->name() << ": " << by_problem.message;
    EXPECT_EQ(by_problem.experiments, 5) << tuner->name();
    EXPECT_TRUE(std::isfinite(by_problem.best_J)) << tuner->name();
    const TuneSummary by_options = RunOn(*tuner, runner, 5);
    EXPECT_EQ(by_options.reason, StopReason::kBudget) << tuner->name() << ": " << by_options.message;
    EXPECT_EQ(by_options.experiments, 5) << tuner->name();
  }
}

TEST(BaselineTuners, SameSeedSameSummary) {
  auto runner = MakeQuadraticRunner();
  for (auto& tuner : AllTuners()) {
    const TuneSummary a = RunOn(*tuner, runner, 60, 11);
    const TuneSummary b = RunOn(*tuner, runner, 60, 11);
    EXPECT_EQ(a.reason, b.reason) << tuner->name();
    EXPECT_EQ(a.message, b.message) << tuner->name();
    EXPECT_EQ(a.experiments, b.experiments) << tuner->name();
    EXPECT_EQ(a.best_rho, b.best_rho) << tuner->name();  // bitwise
    EXPECT_EQ(a.final_rho, b.final_rho) << tuner->name();
    EXPECT_EQ(a.best_J, b.best_J) << tuner->name();
    ASSERT_EQ(a.trace.size(), b.trace.size()) << tuner->name();
    for (size_t i = 0; i < a.trace.size(); ++i) {
      EXPECT_EQ(a.trace[i].rho, b.trace[i].rho) << tuner->name() << " iteration " << i;
    }
  }
  // And the seed matters to the stochastic ones.
  std::vector<std::unique_ptr<Tuner>> stochastic;
  stochastic.push_back(MakeNlopt("GN_CRS2_LM"));
  stochastic.push_back(std::make_unique<SpsaTuner>(SpsaTuner::Options{}));
  stochastic.push_back(std::make_unique<RandomSearchTuner>());
  for (auto& tuner : stochastic) {
    const TuneSummary a = RunOn(*tuner, runner, 60, 11);
    const TuneSummary b = RunOn(*tuner, runner, 60, 12);
    EXPECT_NE(a.trace.back().rho, b.trace.back().rho) << tuner->name();
  }
}

// NLopt's RNG is process-global; the tuner's mutex keeps concurrent CRS runs reproducible.
TEST(BaselineTuners, ConcurrentCrsRunsMatchSequentialOnes) {
  auto runner = MakeQuadraticRunner();
  auto tuner = MakeNlopt("GN_CRS2_LM");
  const TuneSummary reference_a = RunOn(*tuner, runner, 200, 21);
  const TuneSummary reference_b = RunOn(*tuner, runner, 200, 22);
  std::vector<TuneSummary> results(8);
  std::vector<std::thread> threads;
  for (size_t i = 0; i < results.size(); ++i) {
    threads.emplace_back([&, i] { results[i] = RunOn(*tuner, runner, 200, i % 2 ? 22 : 21); });
  }
  for (std::thread& t : threads) t.join();
  for (size_t i = 0; i < results.size(); ++i) {
    const TuneSummary& reference = i % 2 ? reference_b : reference_a;
    EXPECT_EQ(results[i].best_rho, reference.best_rho) << "run " << i;
    EXPECT_EQ(results[i].trace.size(), reference.trace.size()) << "run " << i;
  }
}

TEST(BaselineTuners, CallbackStops) {
  struct StopAt final : IterationCallback {
    int at;
    explicit StopAt(int at) : at(at) {}
    CallbackResult operator()(const IterationInfo& info) override {
      return info.iteration >= at ? CallbackResult::kStop : CallbackResult::kContinue;
    }
  };
  auto runner = MakeQuadraticRunner();
  for (auto& tuner : AllTuners()) {
    StopAt stop(3);
    Problem problem = MakeProblem(runner, 1000);
    TuneOptions options;
    options.callbacks = {&stop};
    const TuneSummary s = tuner->Tune(problem, kRho0, options);
    EXPECT_EQ(s.reason, StopReason::kCallback) << tuner->name() << ": " << s.message;
    EXPECT_EQ(s.iterations, 3) << tuner->name();
    EXPECT_LE(s.experiments, 7) << tuner->name();
  }
}

// Diverged experiments for kP > 200: every tuner goes on; the local NLopt ones still converge.
TEST(BaselineTuners, DivergedRegionIsPenalisedNotFatal) {
  auto runner = MakeQuadraticRunner();
  runner->diverges = [](const GainVector& rho) { return rho[0] > 200.0; };
  const GainVector rho0 = Rho(150.0, 1.0);
  for (auto& tuner : AllTuners()) {
    const TuneSummary s = RunOn(*tuner, runner, 300, 7, rho0);
    EXPECT_NE(s.reason, StopReason::kFailure) << tuner->name() << ": " << s.message;
    EXPECT_TRUE(std::isfinite(s.best_J)) << tuner->name();
    EXPECT_LE(s.best_rho[0], 200.0) << tuner->name();
    const bool local = tuner->name().rfind("nlopt-ln_", 0) == 0;
    if (local) {
      EXPECT_LT(LogError(s.best_rho), 1e-2) << tuner->name() << ": " << s.message;
    }
    std::printf("[ measured ] diverged region %-18s experiments %3d  log-error %.2e  %s\n",
                tuner->name().c_str(), s.experiments, LogError(s.best_rho),
                ToString(s.reason).c_str());
  }
}

TEST(BaselineTuners, DivergedEverywhereEndsWithAReason) {
  auto runner = MakeQuadraticRunner();
  runner->diverges = [](const GainVector&) { return true; };
  for (auto& tuner : AllTuners()) {
    const TuneSummary s = RunOn(*tuner, runner, 50);
    EXPECT_NE(s.reason, StopReason::kNotRun) << tuner->name();
    EXPECT_FALSE(std::isfinite(s.best_J)) << tuner->name();
    EXPECT_TRUE(s.final_rho.allFinite()) << tuner->name();
    EXPECT_GE(s.experiments, 1) << tuner->name();
  }
}

// A runner that throws for kP > 200: NLopt's failure carries the runner's own message, not
// NLopt's generic "nlopt failure"; the others end as failures too, via Tune().
TEST(BaselineTuners, ThrowingRunnerEndsWithItsMessage) {
  auto runner = MakeQuadraticRunner();
  runner->throws = [](const GainVector& rho) { return rho[0] > 200.0; };
  const GainVector rho0 = Rho(150.0, 1.0);
  for (auto& tuner : AllTuners()) {
    const TuneSummary s = RunOn(*tuner, runner, 300, 7, rho0);
    const bool nlopt = tuner->name().rfind("nlopt-", 0) == 0;
    if (nlopt || tuner->name() == "random") {
      EXPECT_EQ(s.reason, StopReason::kFailure) << tuner->name() << ": " << s.message;
    }
    if (s.reason == StopReason::kFailure) {
      EXPECT_NE(s.message.find("test runner exploded at kP"), std::string::npos)
          << tuner->name() << ": " << s.message;
    } else {
      EXPECT_EQ(s.reason, StopReason::kBudget) << tuner->name() << ": " << s.message;
    }
    EXPECT_TRUE(std::isfinite(s.best_J)) << tuner->name();
    std::printf("[ measured ] throwing runner %-18s experiments %3d  %s: %s\n",
                tuner->name().c_str(), s.experiments, ToString(s.reason).c_str(),
                s.message.c_str());
  }
}

}  // namespace
}  // namespace tunebench
