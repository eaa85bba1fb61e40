// The pagmo2 tuners (tuners/pagmo/): CMA-ES (IPOP), xNES, jDE and PSO on known functions of
// log ρ, through the same counted Problem as every tuner.
//
// A test-only ExperimentRunner stands in for the closed loop (the pattern of
// baseline_tuners_test.cc): a one-sample trace with y(0) = √(2 f(ρ)) and w(0) = √(2 f_effort),
// so that J = f(ρ) + λ f_effort. Two functions of u = log ρ − log ρ*, ρ* = [30, 2]:
//   quadratic:  f = 0.05 + ½ uᵀ Q u, Q = R(30°) diag(1, 10) R(30°)ᵀ (condition 10);
//   Rosenbrock: f = 0.05 + (1 − a)² + 100 (b − a²)², a = u_0 + 1, b = u_1 + 1 (shifted so that
//               the curved valley ends at ρ*).
// Both have J* = 0.1 at ρ*, well inside the default box.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <tuple>
#include <cstdio>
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

#include "tuners/pagmo/pagmo_tuner.h"
#include "tests/function_runner.h"
#include "tuners/problem.h"

namespace tunebench {
namespace {

using namespace testing;  // tests/function_runner.h

// Counts experiments and remembers the first one within `tolerance` of ρ* (in log ρ).
struct Recorder final : ExperimentObserver {
  explicit Recorder(double tolerance) : tolerance(tolerance) {}
  double tolerance;
  int count = 0;
  int first_within = -1;  // 1-based experiment count, −1: never
  void OnExperiment(const ExperimentRecord& record) override {
    ++count;
    if (first_within < 0 && record.ok && LogError(record.rho) < tolerance) first_within = count;
  }
};

std::unique_ptr<PagmoTuner> Make(PagmoTuner::Algorithm algorithm,
                                 PagmoTuner::Options o = PagmoTuner::Options{}) {
  o.algorithm = algorithm;
  return std::make_unique<PagmoTuner>(o);
}

const std::vector<PagmoTuner::Algorithm> kAll = {
    PagmoTuner::Algorithm::kCmaes, PagmoTuner::Algorithm::kXnes, PagmoTuner::Algorithm::kSade,
    PagmoTuner::Algorithm::kPso};

TuneSummary RunOn(Tuner& tuner, std::shared_ptr<const ExperimentRunner> runner, int budget,
                  std::uint64_t seed = 7, const GainVector& rho0 = kRho0,
                  int problem_budget = 100000, std::vector<ExperimentObserver*> observers = {}) {
  Problem problem(std::move(runner), kLambda, GainBox::PaperDefault(), problem_budget);
  TuneOptions options;
  options.budget = budget;
  options.seed = seed;
  options.observers = std::move(observers);
  return tuner.Tune(problem, rho0, options);
}

TEST(PagmoTuner, NamesAndOptionsAreChecked) {
  EXPECT_EQ(Make(PagmoTuner::Algorithm::kCmaes)->name(), "pagmo-cmaes");
  EXPECT_EQ(Make(PagmoTuner::Algorithm::kXnes)->name(), "pagmo-xnes");
  EXPECT_EQ(Make(PagmoTuner::Algorithm::kSade)->name(), "pagmo-sade");
  EXPECT_EQ(Make(PagmoTuner::Algorithm::kPso)->name(), "pagmo-pso");
  for (const auto& [name, algorithm] : PagmoTuner::Algorithms()) {
    EXPECT_EQ(PagmoTuner::AlgorithmFromName(name), algorithm);
    EXPECT_EQ(Make(algorithm)->name(), name);
  }
  EXPECT_FALSE(PagmoTuner::AlgorithmFromName("pagmo-gaco").has_value());
  EXPECT_EQ(PagmoTuner::DefaultPopulationSize(PagmoTuner::Algorithm::kCmaes, 2), 6);  // 4 + 3 ln 2
  EXPECT_EQ(PagmoTuner::DefaultPopulationSize(PagmoTuner::Algorithm::kCmaes, 1), 5);
  EXPECT_EQ(PagmoTuner::DefaultPopulationSize(PagmoTuner::Algorithm::kCmaes, 10), 10);

  auto expect_invalid = [](PagmoTuner::Options o, const std::string& key) {
    try {
      PagmoTuner t(o);
      FAIL() << key << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("tuner.pagmo." + key), std::string::npos) << e.what();
    }
  };
  PagmoTuner::Options o;
  o.population_size = 4;  // CMA-ES needs 5
  expect_invalid(o, "population_size");
  o.algorithm = PagmoTuner::Algorithm::kXnes;
  EXPECT_NO_THROW(PagmoTuner{o});  // xNES needs 4
  o = {};
  o.sigma0 = 0.0;
  expect_invalid(o, "sigma0");
  o = {};
  o.max_restarts = -1;
  expect_invalid(o, "max_restarts");
  o = {};
  o.xtol = std::numeric_limits<double>::quiet_NaN();
  expect_invalid(o, "xtol");
  o = {};
  o.ftol = -1.0;
  expect_invalid(o, "ftol");
}

// Budgets and tolerances (in log ρ) per algorithm, from PagmoTuner.DISABLED_Measure… below
// (seeds 1–20, experiments until the first point within the tolerance):
//
//                quadratic, 1e-3           Rosenbrock, 1e-2
//                median   90 %   worst     median   90 %   worst
//   pagmo-cmaes    212    245     312        380    644     775
//   pagmo-xnes     234    264     350        919   2148    4756
//   pagmo-sade     457    541     584        517   1522    2425
//   pagmo-pso      574    789     851        889   1804    3079
//
// Asserted on seeds 1–10 with budgets above the worst of the 20: every seed on the quadratic,
// 9 of 10 on the Rosenbrock (its long curved valley stalls xNES, jDE and PSO for a long time on
// some seeds).
struct Target {
  PagmoTuner::Algorithm algorithm;
  int budget;
  double tolerance;
};

void ExpectReaches(const char* label, std::function<double(const GainVector&)> f,
                   const std::vector<Target>& targets, int required_of_10) {
  auto runner = std::make_shared<FunctionRunner>(std::move(f));
  for (const Target& t : targets) {
    auto tuner = Make(t.algorithm);
    std::vector<int> needed;
    int reached = 0;
    for (std::uint64_t seed = 1; seed <= 10; ++seed) {
      Recorder recorder(t.tolerance);
      const TuneSummary s = RunOn(*tuner, runner, t.budget, seed, kRho0, 100000, {&recorder});
      EXPECT_NE(s.reason, StopReason::kFailure) << tuner->name() << ": " << s.message;
      EXPECT_LE(s.experiments, t.budget) << tuner->name();
      EXPECT_EQ(recorder.count, s.experiments) << tuner->name();
      EXPECT_EQ(s.final_rho, s.best_rho) << tuner->name();
      const bool ok = LogError(s.best_rho) < t.tolerance;
      reached += ok ? 1 : 0;
      needed.push_back(ok ? recorder.first_within : 99999);
    }
    std::sort(needed.begin(), needed.end());
    EXPECT_GE(reached, required_of_10) << label << " " << tuner->name() << ": seeds within "
                                       << t.tolerance << " after " << t.budget << " experiments";
    std::printf("[ measured ] %-10s %-12s within %.0e in %d of 10 seeds; experiments needed: "
                "median %d, worst %d (budget %d)\n",
                label, tuner->name().c_str(), t.tolerance, reached, needed[4], needed[9],
                t.budget);
  }
}

TEST(PagmoTuner, ReachesTheQuadraticMinimum) {
  ExpectReaches("quadratic", Quadratic,
                {{PagmoTuner::Algorithm::kCmaes, 400, 1e-3},
                 {PagmoTuner::Algorithm::kXnes, 450, 1e-3},
                 {PagmoTuner::Algorithm::kSade, 700, 1e-3},
                 {PagmoTuner::Algorithm::kPso, 1000, 1e-3}},
                10);
}

TEST(PagmoTuner, ReachesTheRosenbrockMinimum) {
  ExpectReaches("rosenbrock", Rosenbrock,
                {{PagmoTuner::Algorithm::kCmaes, 1000, 1e-2},
                 {PagmoTuner::Algorithm::kXnes, 5000, 1e-2},
                 {PagmoTuner::Algorithm::kSade, 3000, 1e-2},
                 {PagmoTuner::Algorithm::kPso, 3500, 1e-2}},
                9);
}

// Every experiment is counted and observed; iteration 0 is the initial population, then one
// report per generation of population_size experiments (the last one possibly partial).
TEST(PagmoTuner, CountsEveryExperimentAndReportsGenerations) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  for (PagmoTuner::Algorithm a : kAll) {
    auto tuner = Make(a);
    const int budget = 97;  // not a multiple of any population size
    Recorder recorder(1e-3);
    Problem problem(runner, kLambda, GainBox::PaperDefault(), 100000);
    TuneOptions options;
    options.budget = budget;
    options.observers = {&recorder};
    const TuneSummary s = tuner->Tune(problem, kRho0, options);
    const int lambda = PagmoTuner::DefaultPopulationSize(a, 2);
    EXPECT_EQ(s.reason, StopReason::kBudget) << tuner->name() << ": " << s.message;
    EXPECT_EQ(s.experiments, budget) << tuner->name();
    EXPECT_EQ(recorder.count, budget) << tuner->name();
    EXPECT_EQ(problem.experiments_used(), budget) << tuner->name();
    const bool distribution =
        a == PagmoTuner::Algorithm::kCmaes || a == PagmoTuner::Algorithm::kXnes;
    const int initial = distribution ? 1 : lambda;
    ASSERT_FALSE(s.trace.empty());
    EXPECT_EQ(s.trace.front().iteration, 0) << tuner->name();
    EXPECT_EQ(s.trace.front().experiments, initial) << tuner->name();
    for (std::size_t i = 1; i < s.trace.size(); ++i) {
      EXPECT_EQ(s.trace[i].iteration, static_cast<int>(i)) << tuner->name();
      EXPECT_EQ(s.trace[i].experiments, std::min(budget, initial + static_cast<int>(i) * lambda))
          << tuner->name() << " generation " << i;
      EXPECT_LE(s.trace[i].J, s.trace[i - 1].J) << tuner->name() << ": the best so far";
    }
    const int generations = (budget - initial + lambda - 1) / lambda;  // the last one partial
    EXPECT_EQ(static_cast<int>(s.trace.size()), 1 + generations) << tuner->name();
    EXPECT_EQ(s.trace.back().rho, s.best_rho) << tuner->name();
    EXPECT_EQ(s.trace.back().J, s.best_J) << tuner->name();
  }
}

// The Problem refuses the 6th experiment, inside the initial population of jDE and PSO (10):
// kBudget with a message naming the population size, never pagmo's "needs at least" error.
TEST(PagmoTuner, StopsCleanlyOnBudget) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  for (PagmoTuner::Algorithm a : kAll) {
    auto tuner = Make(a);
    const TuneSummary by_problem = RunOn(*tuner, runner, 1000, 7, kRho0, 5);
    EXPECT_EQ(by_problem.reason, StopReason::kBudget)
        << tuner->name() << ": " << by_problem.message;
    EXPECT_EQ(by_problem.experiments, 5) << tuner->name();
    EXPECT_TRUE(std::isfinite(by_problem.best_J)) << tuner->name();
    if (a == PagmoTuner::Algorithm::kSade || a == PagmoTuner::Algorithm::kPso) {
      EXPECT_NE(by_problem.message.find("population_size"), std::string::npos)
          << by_problem.message;
    }
    const TuneSummary one = RunOn(*tuner, runner, 1);
    EXPECT_EQ(one.reason, StopReason::kBudget) << tuner->name() << ": " << one.message;
    EXPECT_EQ(one.experiments, 1) << tuner->name();
    EXPECT_EQ(one.best_rho, kRho0) << tuner->name();
    for (int budget : {6, 13, 50}) {
      const TuneSummary s = RunOn(*tuner, runner, budget);
      EXPECT_EQ(s.reason, StopReason::kBudget) << tuner->name() << ": " << s.message;
      EXPECT_EQ(s.experiments, budget) << tuner->name();
    }
  }
}

TEST(PagmoTuner, SameSeedSameResultDifferentSeedDifferentResult) {
  auto runner = std::make_shared<FunctionRunner>(Rosenbrock);
  for (PagmoTuner::Algorithm a : kAll) {
    auto tuner = Make(a);
    const TuneSummary s1 = RunOn(*tuner, runner, 120, 11);
    const TuneSummary s2 = RunOn(*tuner, runner, 120, 11);
    EXPECT_EQ(s1.message, s2.message) << tuner->name();
    EXPECT_EQ(s1.experiments, s2.experiments) << tuner->name();
    EXPECT_EQ(s1.best_rho, s2.best_rho) << tuner->name();  // bitwise
    EXPECT_EQ(s1.best_J, s2.best_J) << tuner->name();
    ASSERT_EQ(s1.trace.size(), s2.trace.size()) << tuner->name();
    for (std::size_t i = 0; i < s1.trace.size(); ++i) {
      EXPECT_EQ(s1.trace[i].rho, s2.trace[i].rho) << tuner->name() << " generation " << i;
    }
    const TuneSummary other = RunOn(*tuner, runner, 120, 12);
    EXPECT_NE(other.best_rho, s1.best_rho) << tuner->name();
  }
}

// Every individual is recorded, so whole runs can be compared experiment by experiment.
struct RhoLog final : ExperimentObserver {
  std::vector<GainVector> rhos;
  void OnExperiment(const ExperimentRecord& record) override { rhos.push_back(record.rho); }
};

TEST(PagmoTuner, EveryExperimentIsReproducible) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  for (PagmoTuner::Algorithm a : kAll) {
    auto tuner = Make(a);
    RhoLog first, second;
    RunOn(*tuner, runner, 80, 3, kRho0, 100000, {&first});
    RunOn(*tuner, runner, 80, 3, kRho0, 100000, {&second});
    ASSERT_EQ(first.rhos.size(), 80u) << tuner->name();
    EXPECT_EQ(first.rhos, second.rhos) << tuner->name();
  }
}

// No shared state: runs on concurrent threads give the sequential runs' experiments bit for bit.
TEST(PagmoTuner, ConcurrentRunsMatchSequentialOnes) {
  auto runner = std::make_shared<FunctionRunner>(Rosenbrock);
  std::vector<std::unique_ptr<PagmoTuner>> tuners;
  for (PagmoTuner::Algorithm a : kAll) tuners.push_back(Make(a));
  std::vector<RhoLog> sequential(tuners.size()), concurrent(tuners.size());
  for (std::size_t i = 0; i < tuners.size(); ++i) {
    RunOn(*tuners[i], runner, 150, 5, kRho0, 100000, {&sequential[i]});
  }
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < tuners.size(); ++i) {
    threads.emplace_back(
        [&, i] { RunOn(*tuners[i], runner, 150, 5, kRho0, 100000, {&concurrent[i]}); });
  }
  for (std::thread& t : threads) t.join();
  for (std::size_t i = 0; i < tuners.size(); ++i) {
    EXPECT_EQ(concurrent[i].rhos, sequential[i].rhos) << tuners[i]->name();
  }
}

// Diverged experiments for kP > 200, started next to the region: no failure; CMA-ES still finds
// the minimum, the others stay out of the failed region.
TEST(PagmoTuner, DivergedRegionIsPenalisedNotFatal) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  runner->diverges = [](const GainVector& rho) { return rho[0] > 200.0; };
  const GainVector rho0 = Rho(150.0, 1.0);
  for (PagmoTuner::Algorithm a : kAll) {
    auto tuner = Make(a);
    int failed = 0;
    struct CountFailed final : ExperimentObserver {
      int* failed;
      explicit CountFailed(int* f) : failed(f) {}
      void OnExperiment(const ExperimentRecord& r) override { *failed += r.ok ? 0 : 1; }
    } count(&failed);
    const TuneSummary s = RunOn(*tuner, runner, 400, 7, rho0, 100000, {&count});
    EXPECT_NE(s.reason, StopReason::kFailure) << tuner->name() << ": " << s.message;
    EXPECT_TRUE(std::isfinite(s.best_J)) << tuner->name();
    EXPECT_LE(s.best_rho[0], 200.0) << tuner->name();
    EXPECT_GT(failed, 0) << tuner->name() << ": the test should reach the region";
    for (const IterationInfo& info : s.trace) EXPECT_TRUE(std::isfinite(info.J)) << tuner->name();
    if (a == PagmoTuner::Algorithm::kCmaes) {
      EXPECT_LT(LogError(s.best_rho), 1e-3) << s.message;
    } else {
      EXPECT_LT(LogError(s.best_rho), 0.1) << tuner->name() << ": " << s.message;
    }
    std::printf("[ measured ] diverged region %-12s experiments %3d (%3d failed)  log-error %.2e  "
                "%s\n",
                tuner->name().c_str(), s.experiments, failed, LogError(s.best_rho),
                ToString(s.reason).c_str());
  }
}

TEST(PagmoTuner, DivergedEverywhereEndsOnTheBudget) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  runner->diverges = [](const GainVector&) { return true; };
  for (PagmoTuner::Algorithm a : kAll) {
    auto tuner = Make(a);
    const TuneSummary s = RunOn(*tuner, runner, 60);
    EXPECT_EQ(s.reason, StopReason::kBudget) << tuner->name() << ": " << s.message;
    EXPECT_EQ(s.experiments, 60) << tuner->name();
    EXPECT_FALSE(std::isfinite(s.best_J)) << tuner->name();
    EXPECT_EQ(s.final_rho, kRho0) << tuner->name();
  }
}

TEST(PagmoTuner, ThrowingRunnerEndsWithItsMessage) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  runner->throws = [](const GainVector& rho) { return rho[0] > 200.0; };
  for (PagmoTuner::Algorithm a : kAll) {
    auto tuner = Make(a);
    const TuneSummary s = RunOn(*tuner, runner, 400, 7, Rho(150.0, 1.0));
    EXPECT_EQ(s.reason, StopReason::kFailure) << tuner->name() << ": " << s.message;
    EXPECT_NE(s.message.find("test runner exploded at kP"), std::string::npos) << s.message;
    EXPECT_TRUE(std::isfinite(s.best_J)) << tuner->name();
  }
}

TEST(PagmoTuner, CallbackAndMaxIterationsStopAtAGeneration) {
  struct StopAt final : IterationCallback {
    int at;
    explicit StopAt(int at) : at(at) {}
    CallbackResult operator()(const IterationInfo& info) override {
      return info.iteration >= at ? CallbackResult::kStop : CallbackResult::kContinue;
    }
  };
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  for (PagmoTuner::Algorithm a : kAll) {
    auto tuner = Make(a);
    const int lambda = PagmoTuner::DefaultPopulationSize(a, 2);
    const bool distribution =
        a == PagmoTuner::Algorithm::kCmaes || a == PagmoTuner::Algorithm::kXnes;
    const int initial = distribution ? 1 : lambda;
    {
      StopAt stop(3);
      Problem problem(runner, kLambda, GainBox::PaperDefault(), 1000);
      TuneOptions options;
      options.callbacks = {&stop};
      const TuneSummary s = tuner->Tune(problem, kRho0, options);
      EXPECT_EQ(s.reason, StopReason::kCallback) << tuner->name() << ": " << s.message;
      EXPECT_EQ(s.iterations, 3) << tuner->name();
      EXPECT_EQ(s.experiments, initial + 3 * lambda) << tuner->name();
    }
    {
      Problem problem(runner, kLambda, GainBox::PaperDefault(), 1000);
      TuneOptions options;
      options.max_iterations = 4;
      const TuneSummary s = tuner->Tune(problem, kRho0, options);
      EXPECT_EQ(s.reason, StopReason::kIterations) << tuner->name() << ": " << s.message;
      EXPECT_EQ(s.iterations, 4) << tuner->name();
      EXPECT_EQ(s.experiments, initial + 4 * lambda) << tuner->name();
    }
  }
}

// IPOP: on the quadratic CMA-ES converges long before 3000 experiments and restarts with
// doubled populations; without restarts it stops at convergence, budget unspent.
TEST(PagmoTuner, CmaesRestartsWithADoubledPopulation) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  for (PagmoTuner::Algorithm a : {PagmoTuner::Algorithm::kCmaes, PagmoTuner::Algorithm::kXnes}) {
    auto tuner = Make(a);
    const TuneSummary s = RunOn(*tuner, runner, 3000);
    EXPECT_NE(s.message.find("IPOP restart"), std::string::npos) << s.message;
    EXPECT_EQ(s.message.find("(0 IPOP restarts"), std::string::npos) << s.message;
    EXPECT_LT(LogError(s.best_rho), 1e-4) << s.message;
    // The generation sizes in the trace double at each restart.
    int growths = 0;
    int last_size = 0;
    for (std::size_t i = 1; i < s.trace.size(); ++i) {
      const int size = s.trace[i].experiments - s.trace[i - 1].experiments;
      if (last_size > 0 && size == 2 * last_size) ++growths;
      if (i + 1 < s.trace.size()) last_size = size;  // the last generation may be partial
    }
    EXPECT_GE(growths, 1) << s.message;
    std::printf("[ measured ] %s budget 3000: %d experiments, %d population doublings, %s: %s\n",
                tuner->name().c_str(), s.experiments, growths, ToString(s.reason).c_str(),
                s.message.c_str());

    PagmoTuner::Options no_restarts;
    no_restarts.max_restarts = 0;
    auto plain = Make(a, no_restarts);
    const TuneSummary p = RunOn(*plain, runner, 3000);
    EXPECT_EQ(p.reason, StopReason::kConverged) << p.message;
    EXPECT_LT(p.experiments, 3000);
    EXPECT_LT(LogError(p.best_rho), 1e-4) << p.message;
    std::printf("[ measured ] %s without restarts: converged after %d experiments: %s\n",
                plain->name().c_str(), p.experiments, p.message.c_str());
  }
}

// An explicit population size is used as given (and must fit the algorithm's minimum); linear
// gain coordinates work too.
TEST(PagmoTuner, PopulationSizeAndLinearCoordinates) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  PagmoTuner::Options o;
  o.population_size = 12;
  for (PagmoTuner::Algorithm a : kAll) {
    auto tuner = Make(a, o);
    const TuneSummary s = RunOn(*tuner, runner, 61);
    ASSERT_GE(s.trace.size(), 3u);
    EXPECT_EQ(s.trace[2].experiments - s.trace[1].experiments, 12) << tuner->name();
  }
  PagmoTuner::Options linear;
  linear.log_gains = false;
  auto tuner = Make(PagmoTuner::Algorithm::kCmaes, linear);
  const TuneSummary s = RunOn(*tuner, runner, 600);
  EXPECT_NE(s.reason, StopReason::kFailure) << s.message;
  EXPECT_LT(LogError(s.best_rho), 1e-2) << s.message;
  std::printf("[ measured ] pagmo-cmaes linear gains: 600 experiments, log-error %.2e\n",
              LogError(s.best_rho));
}

// Four gains, one of them on a linear scale (searched as itself): every algorithm runs, stays in
// the box and gets close to the minimum f = Σ (log ρ_i − log c_i)² + (ρ_3 − 0.5)².
TEST(PagmoTuner, FourGainsWithALinearOne) {
  GainBox box;
  box.lower = GainVector::Constant(4, 0.1);
  box.upper = GainVector::Constant(4, 10.0);
  box.lower[3] = -1.0;
  box.upper[3] = 2.0;
  box.names = {"a", "b", "c", "d"};
  box.log_scale = {true, true, true, false};
  auto f = [](const GainVector& rho) {
    double v = (rho[3] - 0.5) * (rho[3] - 0.5);
    for (int i = 0; i < 3; ++i) v += std::pow(std::log(rho[i] / (0.5 + i)), 2);
    return v;
  };
  auto runner = std::make_shared<FunctionRunner>(f);
  GainVector rho0 = GainVector::Constant(4, 5.0);
  rho0[3] = 1.5;
  for (PagmoTuner::Algorithm a : kAll) {
    auto tuner = Make(a);
    Problem problem(runner, kLambda, box, 100000);
    TuneOptions options;
    options.budget = 1500;
    const TuneSummary s = tuner->Tune(problem, rho0, options);
    EXPECT_EQ(s.reason, StopReason::kBudget) << tuner->name() << ": " << s.message;
    EXPECT_TRUE(box.Contains(s.best_rho)) << tuner->name();
    EXPECT_LT(s.best_J - kJStar, 1e-3) << tuner->name() << ": " << s.message;
    std::printf("[ measured ] 4 gains %-12s J-J* %.2e after %d experiments\n",
                tuner->name().c_str(), s.best_J - kJStar, s.experiments);
  }
}

// The measurements behind the budgets above, by hand:
//   tunebench_tests --gtest_also_run_disabled_tests --gtest_filter='PagmoTuner.DISABLED_*'
// For each algorithm and function, over seeds 1–20: experiments until the first point within
// the tolerance (median and worst; budget 5000).
TEST(PagmoTuner, DISABLED_MeasureExperimentsToTheMinimum) {
  const char* sizes = std::getenv("PAGMO_POPULATION");
  for (const auto& [label, f, tolerance] :
       std::vector<std::tuple<const char*, std::function<double(const GainVector&)>, double>>{
           {"quadratic", Quadratic, 1e-3}, {"rosenbrock", Rosenbrock, 1e-2}}) {
    auto runner = std::make_shared<FunctionRunner>(f);
    for (PagmoTuner::Algorithm a : kAll) {
      PagmoTuner::Options o;
      if (sizes != nullptr) o.population_size = std::atoi(sizes);
      if (o.population_size != 0 && o.population_size < PagmoTuner::MinimumPopulationSize(a)) {
        continue;
      }
      auto tuner = Make(a, o);
      std::vector<int> needed;
      for (std::uint64_t seed = 1; seed <= 20; ++seed) {
        Recorder recorder(tolerance);
        RunOn(*tuner, runner, 5000, seed, kRho0, 100000, {&recorder});
        needed.push_back(recorder.first_within < 0 ? 99999 : recorder.first_within);
      }
      std::sort(needed.begin(), needed.end());
      std::printf("[ measured ] %-10s %-12s tol %.0e: median %5d, 90%% %5d, worst %5d\n", label,
                  tuner->name().c_str(), tolerance, needed[10], needed[17], needed.back());
    }
  }
}

}  // namespace
}  // namespace tunebench
