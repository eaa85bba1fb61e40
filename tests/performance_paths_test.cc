// The fast paths of the experiment give the numbers of the general one (issue 13).
//
//   - the fused loop (SimulationOptions::fused_loop, the default for digital RK4 on the two-link
//     manipulator) is bit-identical to the general loop, trace and status, on the canonical
//     scenario, with noise and a reference, on the h = 2 task, for ARC (with and without P
//     tuned), the nominal controller, diverging runs and a model error;
//   - a kTuning trace holds exactly the y, w and τ of the full recording, and J from it is the
//     same double;
//   - J, its parts and the failure messages equal the values the code gave before the fast paths
//     existed (pinned below from `tunebench simulate --json` of that build) to ≤ 1e-13
//     relative (they are in fact the same bits);
//   - glibc's sincos gives the bits of std::sin and std::cos;
//   - batches (lib/sim/batch.h, tuners/batch.h, Problem::RunBatch, the landscape) give the bits
//     of one experiment at a time on 1 and 2 threads, and Problem::RunBatch counts and notifies
//     as Run does; BatchedPoints hands points out in order within the budget, and the tuners
//     that batch (random search, BO's design, DE's and PSO's initial population) give the same
//     run on 1 and 2 threads;
//   - the landscape cache gives back exactly what was computed and names a file it cannot use.
#include <cmath>
#include <iostream>
#include <iterator>
#include <memory>
#include <random>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "experiments/suite/landscape.h"
#include "experiments/suite/truth.h"
#include "experiments/setup/setup.h"
#include "tuners/registry.h"
#include "lib/control/robust_controller.h"
#include "lib/model/two_link_manipulator.h"
#include "lib/sim/batch.h"
#include "lib/sim/cost.h"
#include "lib/sim/experiment.h"
#include "tests/test_util.h"
#include "tuners/batch.h"
#include "tuners/problem.h"

namespace tunebench {
namespace {

using testing::BitIdentical;

// One case of the pins: a TOML configuration (keys not given keep the defaults), the
// controller's full gain vector ([] = its configured gains) and what the pre-fast-path build
// printed for it.
struct PinnedCase {
  std::string name;
  std::string toml;
  std::vector<double> gains;
  double tracking = 0, effort = 0;  // NaN: the run did not complete
  double end_time = 0;
  std::string message;
};

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

const std::vector<PinnedCase>& PinnedCases() {
  static const std::vector<PinnedCase> cases = {
      {"paper", "", {}, 0.003503079788309341, 5.605902827458013, 12.566, ""},
      {"paper_i8", "", {40.32, 1.2}, 0.00055305362770253, 0.9264279972678744, 12.566, ""},
      {"paper_optimum", "", {5.30791, 1.02713}, 0.0033097302227519006, 0.10178320803048395, 12.566,
       ""},
      {"paper_noisy", "[noise]\nsigma_y = 0.001\nsigma_ydot = 0.002\nseed = 7\n", {},
       0.003483522276489152, 5.574614974736943, 12.566, ""},
      {"paper_high_gains", "", {1000, 0.01}, 0.04108211954250288, 41082.168815971345, 12.566, ""},
      {"swinging_per_constraint",
       "[scenario]\nconstraint = \"swinging_link\"\ninitial_q = [0.05, -0.1]\n"
       "[controller.robust]\nlayout = \"per_constraint\"\n",
       {40, 0.1, 60, 0.5}, 0.0008450580851857852, 1.56912536884963, 12.566, ""},
      {"swinging", "[scenario]\nconstraint = \"swinging_link\"\ninitial_q = [0.05, -0.1]\n", {},
       0.0011193813054090087, 1.7906307497712728, 12.566, ""},
      {"arc", "[controller]\nkind = \"arc\"\n", {}, 0.0012795357654293853, 0.15242257971645032,
       12.566, ""},
      {"arc_diverging", "[controller]\nkind = \"arc\"\n", {20, 3, 0.05, 0.3}, kNaN, kNaN, 5.737,
       "diverged at t = 5.737 s: |qdot| = 3.499e+24 exceeds simulation.velocity_bound = 1000 (q = "
       "[20142006383.75238, -49495276545.164139], qdot = [-2.8343998726985992e+24, "
       "3.4990328750705826e+24])"},
      {"arc_noisy",
       "[controller]\nkind = \"arc\"\n[noise]\nsigma_y = 0.001\nsigma_ydot = 0.002\nseed = 7\n", {},
       kNaN, kNaN, 7.621,
       "diverged at t = 7.621 s: |qdot| = 1140 exceeds simulation.velocity_bound = 1000 (q = "
       "[-1.2514909216192811, 0.7754152242656136], qdot = [-224.07096451875674, "
       "-1139.7001195673911])"},
      {"arc_tune_P", "[controller]\nkind = \"arc\"\n[controller.arc]\ntune_P = true\n",
       {5, 1, 0.1, 0.1, 2}, kNaN, kNaN, 5.148,
       "diverged at t = 5.148 s: |qdot| = 6.535e+18 exceeds simulation.velocity_bound = 1000 (q = "
       "[20287439.78518796, 22471586.150566924], qdot = [4.1385473426743562e+18, "
       "-6.5348929717902131e+18])"},
      {"arc_swinging_6",
       "[scenario]\nconstraint = \"swinging_link\"\ninitial_q = [0.05, -0.1]\n[controller]\nkind = "
       "\"arc\"\n[controller.arc]\ntune_P = true\n",
       {}, 0.18059143077243223, 0.20852272724526005, 12.566, ""},
      {"nominal", "[controller]\nkind = \"nominal\"\n", {}, 19.588945020209326, 0.0, 12.566, ""},
  };
  return cases;
}

StudySetup SetupOf(const PinnedCase& c) {
  Config config = ParseConfig(c.toml, c.name);
  config.controller.gains = c.gains;
  return BuildSetup(config);
}

ExperimentInput InputOf(const StudySetup& setup) {
  ExperimentInput input;
  input.gains = setup.gains.all_gains;
  return input;
}

// The same experiment with the fused loop on or off.
Experiment WithFusedLoop(const StudySetup& setup, bool fused) {
  SimulationOptions options = setup.simulation;
  options.fused_loop = fused;
  return Experiment(setup.scenario, setup.controller, options);
}

double Relative(double a, double b) { return std::abs(a - b) / std::max(std::abs(b), 1e-300); }

TEST(PerformancePathsTest, TheDefaultPathGivesThePinnedValuesOfTheCodeBeforeIt) {
  for (const PinnedCase& c : PinnedCases()) {
    SCOPED_TRACE(c.name);
    const StudySetup setup = SetupOf(c);
    for (TraceRecording recording : {TraceRecording::kFull, TraceRecording::kTuning}) {
      ExperimentInput input = InputOf(setup);
      input.recording = recording;
      const Trace trace = setup.experiment->Run(input);
      EXPECT_EQ(trace.status.time, c.end_time);
      EXPECT_EQ(trace.status.message, c.message);
      const CostParts parts = ComputeCostParts(trace);
      if (std::isnan(c.tracking)) {
        EXPECT_FALSE(trace.status.ok());
        continue;
      }
      ASSERT_TRUE(trace.status.ok()) << trace.status.message;
      EXPECT_LE(Relative(parts.tracking, c.tracking), 1e-13) << parts.tracking;
      EXPECT_LE(Relative(parts.effort, c.effort), 1e-13) << parts.effort;
      const double J = parts.Total(setup.lambda.value);
      EXPECT_LE(Relative(J, CostParts{c.tracking, c.effort}.Total(setup.lambda.value)), 1e-13);
      // One constraint (the paper's task, ARC's): stronger than the issue asks, the very bits.
      // Two constraints: G⁻¹ now comes from the closed-form 2 × 2 eigenproblem
      // (udwadia_kalaba.cc), which changes the last bits.
      if (setup.scenario.constraint->num_constraints() == 1) {
        EXPECT_EQ(parts.tracking, c.tracking);
        EXPECT_EQ(parts.effort, c.effort);
      }
      RecordProperty(c.name + "_J_relative_difference",
                     fmt::format("{:.3g}", Relative(J, CostParts{c.tracking, c.effort}.Total(setup.lambda.value))));
      std::cout << c.name << ": J relative difference to the pinned value "
                << Relative(J, CostParts{c.tracking, c.effort}.Total(setup.lambda.value)) << "\n";
    }
  }
}

TEST(PerformancePathsTest, TheFusedLoopIsBitIdenticalToTheGeneralLoop) {
  for (const PinnedCase& c : PinnedCases()) {
    SCOPED_TRACE(c.name);
    const StudySetup setup = SetupOf(c);
    const Experiment fused = WithFusedLoop(setup, true), general = WithFusedLoop(setup, false);
    ExperimentInput input = InputOf(setup);
    // A reference on the channel too (IFT's experiment 2), and another noise stream.
    const Eigen::MatrixXd reference =
        0.01 * Eigen::MatrixXd::Random(fused.num_samples(), fused.num_constraints());
    for (int variant = 0; variant < 3; ++variant) {
      input.reference = variant == 1 ? &reference : nullptr;
      input.experiment_index = variant == 2 ? 5 : 0;
      const Trace a = fused.Run(input), b = general.Run(input);
      EXPECT_TRUE(BitIdentical(a, b)) << "variant " << variant << ": " << a.status.message
                                      << " | " << b.status.message;
      EXPECT_EQ(a.status.q, b.status.q);
      EXPECT_EQ(a.status.qdot, b.status.qdot);
    }
  }
}

// θ1 + θ2 = 0 whose Jacobian vanishes from t0 on: a rank loss mid-run (a task of no written-out
// law, so the fused loop runs it through the controller's Compute).
class VanishingConstraint final : public Constraint {
 public:
  std::string name() const override { return "vanishing"; }
  int num_constraints() const override { return 1; }
  int num_positions() const override { return 2; }
  void Evaluate(double t, const PositionVector& q, const PositionVector&,
                ConstraintValues* out) const override {
    const double on = t < 0.2505 ? 1.0 : 0.0;
    out->f.resize(1);
    out->f[0] = on * (q[0] + q[1]);
    out->A.resize(1, 2);
    out->A << on, on;
    out->c = ConstraintVector::Zero(1);
    out->b = ConstraintVector::Zero(1);
  }
};

TEST(PerformancePathsTest, FailuresEndBothLoopsAtTheSameSampleWithTheSameMessage) {
  struct Failing {
    Scenario scenario;
    SimulationOptions options;
    GainVector gains;
    ExperimentOutcome outcome;
  };
  Scenario vanishing = PaperScenario();
  vanishing.constraint = std::make_shared<VanishingConstraint>();
  SimulationOptions coarse;
  coarse.sample_time = 1e-2;
  SimulationOptions tight;
  tight.velocity_bound = 0.5;
  const std::vector<Failing> cases = {
      {vanishing, SimulationOptions{}, testing::Gains(40, 0.1), ExperimentOutcome::kModelError},
      {PaperScenario(), coarse, testing::Gains(1e9, 0.1), ExperimentOutcome::kDiverged},
      {PaperScenario(), tight, testing::Gains(40, 0.1), ExperimentOutcome::kDiverged},
  };
  for (const Failing& c : cases) {
    const auto controller = std::make_shared<RobustController>(c.scenario.system);
    SimulationOptions options = c.options;
    const Experiment fused(c.scenario, controller, options);
    options.fused_loop = false;
    const Experiment general(c.scenario, controller, options);
    for (TraceRecording recording : {TraceRecording::kFull, TraceRecording::kTuning}) {
      ExperimentInput input = testing::Input(c.gains);
      input.recording = recording;
      const Trace a = fused.Run(input), b = general.Run(input);
      EXPECT_EQ(a.status.outcome, c.outcome) << a.status.message;
      EXPECT_LT(a.num_recorded, a.num_samples);
      EXPECT_TRUE(BitIdentical(a, b)) << a.status.message << " | " << b.status.message;
      EXPECT_EQ(a.status.q, b.status.q);
      EXPECT_EQ(a.status.qdot, b.status.qdot);
      EXPECT_TRUE(std::isnan(a.y(a.num_samples - 1, 0)));
    }
  }
}

TEST(PerformancePathsTest, ATuningTraceHoldsTheFullRecordingsYWAndTau) {
  for (const PinnedCase& c : PinnedCases()) {
    SCOPED_TRACE(c.name);
    const StudySetup setup = SetupOf(c);
    for (bool fused : {true, false}) {
      const Experiment e = WithFusedLoop(setup, fused);
      ExperimentInput input = InputOf(setup);
      const Trace full = e.Run(input);
      input.recording = TraceRecording::kTuning;
      Trace tuning;
      e.Run(input, &tuning);
      EXPECT_EQ(tuning.recording, TraceRecording::kTuning);
      EXPECT_EQ(tuning.num_recorded, full.num_recorded);
      EXPECT_EQ(tuning.status.message, full.status.message);
      auto same = [](const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
        if (x.rows() != y.rows() || x.cols() != y.cols()) return false;
        for (Eigen::Index i = 0; i < x.size(); ++i) {
          if (!(x.data()[i] == y.data()[i]) && !(std::isnan(x.data()[i]) && std::isnan(y.data()[i]))) {
            return false;
          }
        }
        return true;
      };
      EXPECT_TRUE(same(full.y, tuning.y));
      EXPECT_TRUE(same(full.w, tuning.w));
      EXPECT_TRUE(same(full.tau, tuning.tau));
      EXPECT_EQ(tuning.q.rows(), 0);
      EXPECT_EQ(tuning.mu1.rows(), 0);
      EXPECT_EQ(tuning.t.size(), 0);
      EXPECT_EQ(ComputeCost(tuning, setup.lambda.value), ComputeCost(full, setup.lambda.value));
      // The same Trace object switches back to a full recording.
      input.recording = TraceRecording::kFull;
      e.Run(input, &tuning);
      EXPECT_TRUE(BitIdentical(tuning, full));
    }
  }
}

TEST(PerformancePathsTest, SinCosGivesTheBitsOfSinAndCos) {
  std::mt19937_64 rng(testing::kTestSeed);
  std::uniform_real_distribution<double> angle(-20.0, 20.0);
  for (int i = 0; i < 200000; ++i) {
    const double x = i % 2 ? angle(rng) : angle(rng) * 1e-4;
    double s, c;
    TwoLinkManipulator::SinCos(x, &s, &c);
    ASSERT_EQ(s, std::sin(x)) << x;
    ASSERT_EQ(c, std::cos(x)) << x;
  }
}

// ------------------------------------------------------------------------------- batches

std::vector<ExperimentInput> SomeInputs(int count, std::uint64_t first_index) {
  std::vector<ExperimentInput> inputs;
  for (int i = 0; i < count; ++i) {
    ExperimentInput input = testing::Input(testing::Gains(10.0 + 7.0 * i, 0.05 + 0.1 * i),
                                           first_index + static_cast<std::uint64_t>(i));
    input.recording = TraceRecording::kTuning;
    inputs.push_back(input);
  }
  return inputs;
}

TEST(BatchTest, ABatchGivesTheBitsOfOneExperimentAtATimeOnAnyThreadCount) {
  const Scenario s = PaperScenario();
  SimulationOptions noisy;
  noisy.noise.sigma_y = noisy.noise.sigma_ydot = 1e-3;
  noisy.noise.seed = 11;
  const Experiment e(s, std::make_shared<RobustController>(s.system), noisy);
  // Different gains, and the same gains under several noise streams.
  std::vector<ExperimentInput> inputs = SomeInputs(6, 0);
  for (std::uint64_t index = 0; index < 4; ++index) {
    inputs.push_back(testing::Input(testing::Gains(40, 0.1), index));
  }
  std::vector<Trace> one_by_one(inputs.size());
  for (std::size_t i = 0; i < inputs.size(); ++i) e.Run(inputs[i], &one_by_one[i]);
  for (int threads : {1, 2, 3, 0}) {
    std::vector<Trace> batch(inputs.size());
    RunBatch(e, inputs, threads, [&](std::size_t i, const Trace& t) { batch[i] = t; });
    const std::vector<CostParts> parts = RunBatchCostParts(e, inputs, threads);
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      EXPECT_TRUE(BitIdentical(batch[i], one_by_one[i])) << "threads " << threads << ", item " << i;
      const CostParts expected = ComputeCostParts(one_by_one[i]);
      EXPECT_EQ(parts[i].tracking, expected.tracking);
      EXPECT_EQ(parts[i].effort, expected.effort);
    }
  }
  // The noise streams differ, so the same gains gave different J.
  EXPECT_NE(ComputeCostParts(one_by_one[6]).tracking, ComputeCostParts(one_by_one[7]).tracking);
}

TEST(BatchTest, SerialBatchesRunInOrderInTheCallersThreadAndExceptionsReachTheCaller) {
  std::vector<std::size_t> order;
  const std::thread::id caller = std::this_thread::get_id();
  bool same_thread = true;
  ParallelForEach(5, 1, [&](std::size_t i, Trace*) {
    order.push_back(i);
    same_thread = same_thread && std::this_thread::get_id() == caller;
  });
  EXPECT_THAT(order, ::testing::ElementsAre(0, 1, 2, 3, 4));
  EXPECT_TRUE(same_thread);
  EXPECT_THROW(ParallelForEach(8, 2,
                               [](std::size_t i, Trace*) {
                                 if (i == 5) throw std::runtime_error("item 5");
                               }),
               std::runtime_error);
  EXPECT_EQ(BatchWorkers(3), 3);
  EXPECT_GE(BatchWorkers(0), 1);
}

// Records what observers see.
class Log final : public ExperimentObserver {
 public:
  void OnExperiment(const ExperimentRecord& r) override { records.push_back(r); }
  std::vector<ExperimentRecord> records;
};

TEST(BatchTest, ProblemRunBatchEqualsRunInOrderCountsBudgetsAndNotifiesInOrder) {
  const StudySetup setup = BuildSetup(ParseConfig(
      "[noise]\nsigma_y = 0.001\nsigma_ydot = 0.001\nseed = 3\n", "noisy paper"));
  std::vector<GainVector> rhos;
  for (int i = 0; i < 5; ++i) rhos.push_back(testing::Gains(20.0 + 10 * i, 0.1 + 0.2 * i));
  // Reference: Run one at a time.
  Problem serial = setup.MakeProblem(4);
  Log serial_log;
  serial.AddObserver(&serial_log);
  std::vector<Trace> serial_traces(4);
  ASSERT_TRUE(serial.Run(rhos[0], &serial_traces[0]));  // one before the batch: index 0
  for (int i = 1; i < 4; ++i) ASSERT_TRUE(serial.Run(rhos[static_cast<std::size_t>(i)], &serial_traces[static_cast<std::size_t>(i)]));
  EXPECT_FALSE(serial.Run(rhos[4], &serial_traces[0]));

  for (int threads : {1, 2}) {
    Problem batched = setup.MakeProblem(4);
    Log log;
    batched.AddObserver(&log);
    Trace first;
    ASSERT_TRUE(batched.Run(rhos[0], &first));
    std::vector<Trace> traces;
    const std::vector<GainVector> rest(rhos.begin() + 1, rhos.end());
    EXPECT_EQ(batched.RunBatch(rest, &traces, threads), 3);  // the budget allows 3 of 4
    ASSERT_EQ(traces.size(), 3u);
    EXPECT_EQ(batched.experiments_used(), 4);
    EXPECT_EQ(batched.RunBatch(rest, &traces, threads), 0);
    EXPECT_TRUE(traces.empty());
    EXPECT_EQ(batched.best_J(), serial.best_J());
    EXPECT_EQ(batched.best_rho(), serial.best_rho());
    ASSERT_EQ(log.records.size(), serial_log.records.size());
    for (std::size_t i = 0; i < log.records.size(); ++i) {
      EXPECT_EQ(log.records[i].index, serial_log.records[i].index);
      EXPECT_EQ(log.records[i].rho, serial_log.records[i].rho);
      EXPECT_EQ(log.records[i].J, serial_log.records[i].J) << "experiment " << i;
      EXPECT_EQ(log.records[i].best_J, serial_log.records[i].best_J);
    }
    for (std::size_t i = 0; i < traces.size(); ++i) {
      EXPECT_EQ(traces[i].recording, TraceRecording::kTuning);
      EXPECT_EQ(traces[i].y, serial_traces[i + 1].y);
      EXPECT_EQ(traces[i].w, serial_traces[i + 1].w);
      EXPECT_EQ(traces[i].tau, serial_traces[i + 1].tau);
    }
  }
  Problem p = setup.MakeProblem(10);
  std::vector<Trace> traces;
  EXPECT_THROW(p.RunBatch({testing::Gains(40, 0.1), testing::Gains(1e6, 0.1)}, &traces, 2),
               std::invalid_argument);
  EXPECT_EQ(p.experiments_used(), 0);  // nothing ran
}

// A runner with per-call state, read by an observer after each experiment (as compare's
// grading does): a serial batch reports each experiment before running the next.
class StatefulRunner final : public ExperimentRunner {
 public:
  explicit StatefulRunner(std::shared_ptr<const ExperimentRunner> r) : r_(std::move(r)) {}
  int num_samples() const override { return r_->num_samples(); }
  int num_outputs() const override { return r_->num_outputs(); }
  double sample_time() const override { return r_->sample_time(); }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    r_->Run(input, trace);
    last_tracking = ComputeCostParts(*trace).tracking;
  }
  mutable double last_tracking = 0;

 private:
  std::shared_ptr<const ExperimentRunner> r_;
};

class ReadsTheRunner final : public ExperimentObserver {
 public:
  explicit ReadsTheRunner(const StatefulRunner& r) : r_(r) {}
  void OnExperiment(const ExperimentRecord& record) override {
    agree = agree && record.parts.tracking == r_.last_tracking;
    ++seen;
  }
  bool agree = true;
  int seen = 0;

 private:
  const StatefulRunner& r_;
};

TEST(BatchTest, ASerialProblemBatchReportsEachExperimentBeforeTheNextRuns) {
  const StudySetup setup = BuildSetup(Config{});
  const auto runner = std::make_shared<StatefulRunner>(setup.runner);
  Problem problem(runner, setup.lambda.value, setup.gains.box, 10);
  ReadsTheRunner observer(*runner);
  problem.AddObserver(&observer);
  std::vector<Trace> traces;
  std::vector<GainVector> rhos;
  for (int i = 0; i < 3; ++i) rhos.push_back(testing::Gains(30.0 + 20 * i, 0.1 + 0.3 * i));
  EXPECT_EQ(problem.RunBatch(rhos, &traces, 1), 3);
  EXPECT_EQ(observer.seen, 3);
  EXPECT_TRUE(observer.agree);
}

TEST(BatchTest, BatchedPointsHandsOutPointsInOrderWithinTheBudget) {
  const StudySetup setup = BuildSetup(Config{});
  auto point = [](int i) { return testing::Gains(20.0 + 5 * i, 0.1 + 0.1 * i); };
  for (int threads : {1, 2}) {
    SCOPED_TRACE(threads);
    // A count below the budget: every point, then false without running more.
    Problem problem = setup.MakeProblem(10);
    problem.set_batch_threads(threads);
    std::vector<int> calls;
    BatchedPoints points(problem, [&](int i) { calls.push_back(i); return point(i); }, 3);
    GainVector rho;
    const Trace* trace = nullptr;
    for (int i = 0; i < 3; ++i) {
      ASSERT_TRUE(points.Next(&rho, &trace));
      EXPECT_EQ(rho, point(i));
      EXPECT_EQ(points.next_index(), i + 1);
      EXPECT_EQ(points.experiments_through(), i + 1);  // the count right after point i ran
      Trace alone;
      Problem reference = setup.MakeProblem(10);
      for (int k = 0; k < i; ++k) reference.Run(point(k), &alone);  // noise stream i
      reference.Run(point(i), &alone);
      EXPECT_EQ(problem.Cost(*trace), reference.Cost(alone)) << "point " << i;
    }
    EXPECT_FALSE(points.Next(&rho, &trace));
    EXPECT_EQ(problem.experiments_used(), 3);
    EXPECT_THAT(calls, ::testing::ElementsAre(0, 1, 2));
    // The budget below the count: a batch never asks for more than is left.
    Problem small = setup.MakeProblem(3);
    small.set_batch_threads(threads);
    BatchedPoints unbounded(small, point);
    int handed = 0;
    while (unbounded.Next(&rho, &trace)) ++handed;
    EXPECT_EQ(handed, 3);
    EXPECT_EQ(unbounded.next_index(), 3);
    EXPECT_EQ(small.experiments_used(), 3);
  }
  Problem problem = setup.MakeProblem(3);
  EXPECT_THROW(problem.set_batch_threads(-1), std::invalid_argument);
}

// Records every iteration a tuner reports.
class Iterations final : public IterationCallback {
 public:
  CallbackResult operator()(const IterationInfo& info) override {
    seen.push_back(info);
    return CallbackResult::kContinue;
  }
  std::vector<IterationInfo> seen;
};

// The tuners that batch what they know ahead (random search's samples, BO's initial design, DE's
// and PSO's initial population) give the same run on 1 and 2 batch threads: experiments,
// iterations, recommendation and summary. Noisy, and a budget that ends mid-batch.
TEST(BatchTest, BatchingTunersGiveTheSameRunOnOneAndTwoThreads) {
  const Config config = ParseConfig(
      "[noise]\nsigma_y = 0.001\nsigma_ydot = 0.001\nseed = 5\n", "noisy paper");
  const StudySetup setup = BuildSetup(config);
  for (const std::string name : {"random", "bo", "pagmo-sade", "pagmo-pso"}) {
    SCOPED_TRACE(name);
    struct Outcome {
      std::vector<ExperimentRecord> experiments;
      std::vector<IterationInfo> iterations;
      TuneSummary summary;
    };
    auto tune = [&](int threads) {
      Outcome out;
      Problem problem = setup.MakeProblem(23);
      problem.set_batch_threads(threads);
      Log log;
      Iterations iterations;
      TuneOptions options;
      options.budget = 23;
      options.seed = 11;
      options.observers = {&log};
      options.callbacks = {&iterations};
      auto tuner = MakeTunerFor(name, config, setup.gains.box);
      out.summary = tuner->Tune(problem, setup.gains.initial, options);
      out.experiments = log.records;
      out.iterations = iterations.seen;
      return out;
    };
    const Outcome one = tune(1);
    const Outcome two = tune(2);
    ASSERT_EQ(one.experiments.size(), 23u);
    ASSERT_EQ(two.experiments.size(), one.experiments.size());
    for (std::size_t i = 0; i < one.experiments.size(); ++i) {
      EXPECT_EQ(two.experiments[i].rho, one.experiments[i].rho) << "experiment " << i;
      EXPECT_EQ(two.experiments[i].J, one.experiments[i].J) << "experiment " << i;
    }
    ASSERT_EQ(two.iterations.size(), one.iterations.size());
    for (std::size_t i = 0; i < one.iterations.size(); ++i) {
      EXPECT_EQ(two.iterations[i].experiments, one.iterations[i].experiments) << "iteration " << i;
      EXPECT_EQ(two.iterations[i].rho, one.iterations[i].rho) << "iteration " << i;
      EXPECT_EQ(two.iterations[i].J, one.iterations[i].J) << "iteration " << i;
    }
    EXPECT_EQ(two.summary.reason, one.summary.reason);
    EXPECT_EQ(two.summary.message, one.summary.message);
    EXPECT_EQ(two.summary.final_rho, one.summary.final_rho);
    EXPECT_EQ(two.summary.recommended_rho, one.summary.recommended_rho);
    EXPECT_EQ(two.summary.best_J, one.summary.best_J);
  }
}

TEST(BatchTest, TheLandscapeIsBitIdenticalOnOneAndTwoThreads) {
  const StudySetup setup = BuildSetup(Config{});
  const Landscape one = ComputeLandscape(*setup.clean_runner, setup.lambda.value, setup.gains.box, 7, 1);
  const Landscape two = ComputeLandscape(*setup.clean_runner, setup.lambda.value, setup.gains.box, 7, 2);
  EXPECT_EQ(one.best_J, two.best_J);
  EXPECT_EQ(one.best_rho, two.best_rho);
  EXPECT_EQ(one.experiments, two.experiments);
  ASSERT_EQ(one.grid.size(), two.grid.size());
  for (std::size_t i = 0; i < one.grid.size(); ++i) {
    EXPECT_EQ(one.grid[i].J, two.grid[i].J);
    EXPECT_EQ(one.grid[i].tracking, two.grid[i].tracking);
  }
  const GainVector g1 = FiniteDifferenceGradient(*setup.clean_runner, setup.lambda.value,
                                                 setup.gains.initial, 1e-3, 1);
  const GainVector g2 = FiniteDifferenceGradient(*setup.clean_runner, setup.lambda.value,
                                                 setup.gains.initial, 1e-3, 2);
  EXPECT_EQ(g1, g2);
}

// ------------------------------------------------------------------------- the landscape cache

namespace fs = std::filesystem;

TEST(LandscapeCacheTest, ComputedOnceThenReadBackExactlyAndAnUnusableFileIsNamedAndRecomputed) {
  const fs::path dir =
      fs::temp_directory_path() / ("tunebench-landscape-" + std::to_string(::getpid()));
  fs::remove_all(dir);
  const StudySetup setup = BuildSetup(Config{});
  constexpr int kPoints = 6;
  std::string note;
  bool cached = true;
  const Landscape first = CachedLandscape(setup, kPoints, dir.string(), 2, false, &note, {}, &cached);
  EXPECT_FALSE(cached);
  EXPECT_TRUE(note.empty());
  const Landscape direct =
      ComputeLandscape(*setup.clean_runner, setup.lambda.value, setup.gains.box, kPoints, 1);
  auto expect_same = [](const Landscape& a, const Landscape& b) {
    EXPECT_EQ(a.names, b.names);
    EXPECT_EQ(a.best_J, b.best_J);
    EXPECT_EQ(a.best_rho, b.best_rho);
    EXPECT_EQ(a.experiments, b.experiments);
    ASSERT_EQ(a.grid.size(), b.grid.size());
    for (std::size_t i = 0; i < a.grid.size(); ++i) {
      EXPECT_EQ(a.grid[i].gains, b.grid[i].gains);
      EXPECT_EQ(a.grid[i].J, b.grid[i].J);
      EXPECT_EQ(a.grid[i].tracking, b.grid[i].tracking);
      EXPECT_EQ(a.grid[i].effort, b.grid[i].effort);
    }
  };
  expect_same(first, direct);
  const Landscape second = CachedLandscape(setup, kPoints, dir.string(), 1, false, &note, {}, &cached);
  EXPECT_TRUE(cached);
  expect_same(second, direct);
  std::ostringstream a, b;
  WriteLandscapeCsv(first, a);
  WriteLandscapeCsv(second, b);
  EXPECT_EQ(a.str(), b.str());

  // The same file is the problem's ground truth for compare (compare.grid_points = kPoints).
  Config config;
  config.compare.grid_points = kPoints;
  const GroundTruth truth = CachedGroundTruth(config, dir.string(), 1, false, &note);
  EXPECT_TRUE(truth.from_cache);
  EXPECT_EQ(truth.J_star, direct.best_J);
  const fs::path file = dir / (truth.key + ".json");
  ASSERT_TRUE(fs::exists(file));

  // A cached value this build does not reproduce (a changed simulation) is caught by the rerun.
  std::string text;
  {
    std::ifstream in(file);
    text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  const std::string best = fmt::format("\"best_J\": {}", nlohmann::json(direct.best_J).dump());
  const std::size_t at = text.find(best);
  ASSERT_NE(at, std::string::npos) << best;
  std::string stale = text;
  stale.replace(at, best.size(), fmt::format("\"best_J\": {}", direct.best_J * (1 + 1e-15)));
  { std::ofstream(file) << stale; }
  note.clear();
  const Landscape third = CachedLandscape(setup, kPoints, dir.string(), 1, false, &note, {}, &cached);
  EXPECT_FALSE(cached);
  EXPECT_THAT(note, ::testing::HasSubstr(file.string()));
  EXPECT_THAT(note, ::testing::HasSubstr("could not be used"));
  expect_same(third, direct);

  // A damaged file is named and recomputed.
  { std::ofstream(file) << "{\"key\": 3"; }
  note.clear();
  const Landscape fourth = CachedLandscape(setup, kPoints, dir.string(), 1, false, &note, {}, &cached);
  EXPECT_FALSE(cached);
  EXPECT_THAT(note, ::testing::HasSubstr(file.string()));
  expect_same(fourth, direct);
  // And the file is good again.
  CachedLandscape(setup, kPoints, dir.string(), 1, false, &note, {}, &cached);
  EXPECT_TRUE(cached);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace tunebench
