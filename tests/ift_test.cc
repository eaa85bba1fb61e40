// Tests of the tuner layer: the IFT gradient estimate (docs/ift.md), IftTuner, and the counted
// Problem (budget, best-so-far, observers, callbacks).
#include <cmath>
#include <iostream>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>
#include <gtest/gtest.h>

#include "experiments/suite/landscape.h"
#include "lib/control/robust_controller.h"
#include "lib/model/uncertainty.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "tuners/ift/ift_gradient.h"
#include "tuners/ift/ift_tuner.h"
#include "tuners/problem.h"

namespace tunebench {
namespace {

constexpr double kPaperLambda = 0.4489;

GainVector Rho(double kp, double kd) {
  GainVector r(2);
  r << kp, kd;
  return r;
}

std::shared_ptr<const Experiment> MakePaperExperiment(bool nominal, SimulationOptions o = {}) {
  Scenario s = PaperScenario();
  if (nominal) s.uncertainty = std::make_shared<NoUncertainty>();
  return std::make_shared<Experiment>(s, std::make_shared<RobustController>(s.system), o);
}

// IFT estimate at ρ from a noise-free runner: e1 (r = 0), e2 (r = −s·y¹), e3 = e1.
Eigen::Vector2d NoiseFreeIft(const ExperimentRunner& runner, const GainVector& rho, double lambda,
                             double s) {
  ExperimentInput in;
  in.gains = rho;
  Trace e1, e2;
  runner.Run(in, &e1);
  const Eigen::MatrixXd ref = -s * e1.y;
  in.reference = &ref;
  runner.Run(in, &e2);
  EXPECT_TRUE(e1.status.ok()) << e1.status.message;
  EXPECT_TRUE(e2.status.ok()) << e2.status.message;
  return EstimateIftGradient(e1, e2, e1, rho, lambda, s, IftGradientVariant::kCorrected).gradient;
}

double RelErr(const Eigen::Vector2d& est, const Eigen::Vector2d& ref) {
  return (est - ref).norm() / ref.norm();
}

// ---------------------------------------------------------------------------------------------
// 1. IFT gradient vs central finite differences of J on the paper's scenario.

// Each case carries its bounds on the relative error ‖IFT − FD‖/‖FD‖ at s = 1 and s = 1e-3:
// 1.2 × the error measured on the deterministic (noise-free) simulation, so that the bounds
// document the accuracy and a change that worsens it by more than a fifth fails.
struct GradientCase {
  bool nominal;
  double kp, kd;
  double max_err_s1, max_err_small;
};

void MeasureGradientErrors(const GradientCase& c, double* err_s1, double* err_small) {
  auto runner = MakeSimulatedRunner(MakePaperExperiment(c.nominal));
  const GainVector rho = Rho(c.kp, c.kd);
  const Eigen::Vector2d fd = FiniteDifferenceGradient(*runner, kPaperLambda, rho, 1e-4);
  const Eigen::Vector2d g1 = NoiseFreeIft(*runner, rho, kPaperLambda, 1.0);
  const Eigen::Vector2d gs = NoiseFreeIft(*runner, rho, kPaperLambda, 1e-3);
  *err_s1 = RelErr(g1, fd);
  *err_small = RelErr(gs, fd);
  std::cout << (c.nominal ? "[nominal]" : "[uncertain]") << " rho=[" << c.kp << ", " << c.kd
            << "] fd=[" << fd.transpose() << "] ift(s=1)=[" << g1.transpose()
            << "] ift(s=1e-3)=[" << gs.transpose() << "] relerr s=1: " << *err_s1
            << " s=1e-3: " << *err_small << "\n";
}

TEST(IftGradient, MatchesFiniteDifferencesWithUncertainty) {
  // Measured (λ = 0.4489, FD step 1e-4): s = 1: 0.1120 (kD 0.1), 0.2883 (kD 1.2); s = 1e-3:
  // 0.2455, 0.7965. A small injection does NOT reduce the error on the uncertain (time-varying)
  // plant. Bounds 1.2 × those.
  for (const GradientCase c : {GradientCase{false, 40, 0.1, 0.134, 0.295},
                               GradientCase{false, 40, 1.2, 0.346, 0.956}}) {
    double e1 = 0, es = 0;
    MeasureGradientErrors(c, &e1, &es);
    ::testing::Test::RecordProperty("relerr_s1_kd" + std::to_string(c.kd), std::to_string(e1));
    ::testing::Test::RecordProperty("relerr_s1e-3_kd" + std::to_string(c.kd), std::to_string(es));
    EXPECT_LT(e1, c.max_err_s1) << "kd = " << c.kd;
    EXPECT_LT(es, c.max_err_small) << "kd = " << c.kd;
  }
}

TEST(IftGradient, MatchesFiniteDifferencesOnNominalModel) {
  // Measured: 0.00480 / 0.00588 (kD 0.1, s = 1 / 1e-3), 0.1457 / 0.1462 (kD 1.2). Bounds 1.2 ×.
  for (const GradientCase c : {GradientCase{true, 40, 0.1, 0.0058, 0.0071},
                               GradientCase{true, 40, 1.2, 0.175, 0.175}}) {
    double e1 = 0, es = 0;
    MeasureGradientErrors(c, &e1, &es);
    ::testing::Test::RecordProperty("nominal_relerr_s1_kd" + std::to_string(c.kd),
                                    std::to_string(e1));
    EXPECT_LT(e1, c.max_err_s1) << "kd = " << c.kd;
    EXPECT_LT(es, c.max_err_small) << "kd = " << c.kd;
  }
}

// ---------------------------------------------------------------------------------------------
// 2. Measurement noise: tests/ift_noise_test.cc (IftGradient.NoiseShiftVsGradientOfExpectedCost).

// ---------------------------------------------------------------------------------------------
// 3. An exactly linear loop, on which the IFT estimate is exact.
//
// Double integrator β̈ = w, ZOH-discretised with sample time T, from β(0) = β0, β̇(0) = β̇0; the
// free response d_k = β0 + k T β̇0 acts as an output disturbance. The discrete PD
//   w_k = kP e_k + kD (e_k − e_{k−1})/T,  e = r − y,
// is run with e_{−1} = 0, i.e. r_{−1} = y_{−1} = 0: the controller starts at rest, exactly like
// the IFT filters C⁻¹ ∂C/∂ρ (x_{−1} = 0). Every operator (C, the zero-state plant G, the filters)
// is then a causal LTI map on sequences that are zero before k = 0, so y = T r + S d holds exactly
// and experiment 2 gives y² − y¹ = T(−y¹), w² − w¹ = C S (−y¹): the IFT estimate equals the
// true gradient up to rounding. (Taking y_{−1} = β0 instead would add an initial-condition
// term that the at-rest filter does not model.)
class LinearLoopRunner final : public ExperimentRunner {
 public:
  LinearLoopRunner(int n = 500, double t = 0.01, double beta0 = -0.05, double betadot0 = 0.0)
      : n_(n), t_(t), beta0_(beta0), betadot0_(betadot0) {}
  int num_samples() const override { return n_; }
  int num_outputs() const override { return 1; }
  double sample_time() const override { return t_; }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    trace->Resize(n_, 1, 1, 1);
    trace->sample_time = t_;
    trace->num_samples = n_;
    trace->status = ExperimentStatus{};
    trace->status.q = PositionVector::Zero(1);
    trace->status.qdot = PositionVector::Zero(1);
    const double kp = input.gains[0], kd = input.gains[1];
    double b = beta0_, bd = betadot0_, y_prev = 0.0, r_prev = 0.0;
    for (int k = 0; k < n_; ++k) {
      const double y = b;
      const double r = input.reference ? (*input.reference)(k, 0) : 0.0;
      const double w = kp * (r - y) + kd * ((r - r_prev) - (y - y_prev)) / t_;
      trace->t[k] = k * t_;
      trace->q(k, 0) = b;
      trace->qdot(k, 0) = bd;
      trace->tau(k, 0) = w;
      trace->mu1(k, 0) = 0.0;
      trace->mu2(k, 0) = w;
      trace->y(k, 0) = y;
      trace->ydot(k, 0) = bd;
      trace->r(k, 0) = r;
      trace->w(k, 0) = w;
      b += t_ * bd + 0.5 * t_ * t_ * w;
      bd += t_ * w;
      y_prev = y;
      r_prev = r;
    }
    trace->num_recorded = n_;
    trace->status.time = n_ * t_;
    trace->status.q[0] = b;
    trace->status.qdot[0] = bd;
  }

 private:
  int n_;
  double t_, beta0_, betadot0_;
};

constexpr double kLinearLambda = 0.01;

GainBox LinearBox() {
  GainBox box;
  box.lower = Rho(0.1, 0.001);
  box.upper = Rho(1000, 100);
  return box;
}

TEST(IftLinear, GradientIsExact) {
  const LinearLoopRunner runner;
  for (const GainVector& rho : {Rho(1.1, 0.56), Rho(5, 1), Rho(20, 3), Rho(2, 0.1)}) {
    const Eigen::Vector2d fd = FiniteDifferenceGradient(runner, kLinearLambda, rho, 1e-5);
    for (double s : {1.0, 0.01}) {
      const Eigen::Vector2d g = NoiseFreeIft(runner, rho, kLinearLambda, s);
      const double err = RelErr(g, fd);
      std::cout << "linear rho=[" << rho.transpose() << "] s=" << s << " ift=[" << g.transpose()
                << "] fd=[" << fd.transpose() << "] relerr=" << err << "\n";
      EXPECT_LT(err, 1e-6) << "rho = " << rho.transpose() << ", s = " << s;
    }
  }
}

// Ground truth optimum: ComputeLandscape's grid + compass search, then Newton on the central-
// difference gradient (Hessian by differences of that gradient) to polish below 1e-6.
GainVector LinearOptimum(const LinearLoopRunner& runner) {
  const Landscape land = ComputeLandscape(runner, kLinearLambda, LinearBox(), 41, 1);
  GainVector x = land.best_rho;
  for (int it = 0; it < 20; ++it) {
    const Eigen::Vector2d g = FiniteDifferenceGradient(runner, kLinearLambda, x, 1e-5);
    Eigen::Matrix2d H;
    for (int j = 0; j < 2; ++j) {
      GainVector p = x, m = x;
      const double h = 1e-4 * x[j];
      p[j] += h;
      m[j] -= h;
      H.col(j) = (FiniteDifferenceGradient(runner, kLinearLambda, p, 1e-5) -
                  FiniteDifferenceGradient(runner, kLinearLambda, m, 1e-5)) /
                 (2 * h);
    }
    H = 0.5 * (H + H.transpose()).eval();
    const Eigen::Vector2d dx = H.inverse() * g;
    x -= GainVector(dx);
    if (dx.norm() < 1e-12 * x.norm()) break;
  }
  return x;
}

TEST(IftLinear, GaussNewtonConstantStepReachesOptimum) {
  auto runner = std::make_shared<LinearLoopRunner>();
  const GainVector opt = LinearOptimum(*runner);
  std::cout << "linear optimum=[" << opt.transpose() << "] J=" << EvaluateJ(*runner, kLinearLambda, opt)
            << " |fd grad|=" << FiniteDifferenceGradient(*runner, kLinearLambda, opt, 1e-5).norm()
            << "\n";
  ASSERT_TRUE(LinearBox().Contains(opt));
  ASSERT_GT(opt[0], 1.5 * LinearBox().lower[0]);  // interior

  IftTuner::Options io;
  io.step_a = 1.0;
  io.step_p = 0;
  io.gauss_newton = true;
  IftTuner tuner(io);
  Problem problem(runner, kLinearLambda, LinearBox(), 100000);
  TuneOptions to;
  to.max_iterations = 200;
  const GainVector rho0 = Rho(1.3 * opt[0], 0.8 * opt[1]);
  const TuneSummary sum = tuner.Tune(problem, rho0, to);
  int first_within = -1;
  for (const IterationInfo& info : sum.trace) {
    if (first_within < 0 && (info.rho - opt).norm() <= 1e-6 * opt.norm()) first_within = info.iteration;
  }
  const double err = (sum.final_rho - opt).norm() / opt.norm();
  std::cout << "IFT GN final=[" << sum.final_rho.transpose() << "] relerr=" << err
            << " first iteration within 1e-6: " << first_within << " reason "
            << ToString(sum.reason) << "\n";
  EXPECT_EQ(sum.reason, StopReason::kIterations) << sum.message;
  EXPECT_LT(err, 1e-6);
  EXPECT_GE(first_within, 0);
  EXPECT_LE(first_within, 50);
}

// ---------------------------------------------------------------------------------------------
// 4. Budget, counting, best-so-far, callbacks, observers.

class CountingRunner final : public ExperimentRunner {
 public:
  explicit CountingRunner(std::shared_ptr<const ExperimentRunner> inner) : inner_(std::move(inner)) {}
  int num_samples() const override { return inner_->num_samples(); }
  int num_outputs() const override { return inner_->num_outputs(); }
  double sample_time() const override { return inner_->sample_time(); }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    ++count;
    inner_->Run(input, trace);
  }
  mutable int count = 0;

 private:
  std::shared_ptr<const ExperimentRunner> inner_;
};

class RecordingObserver final : public ExperimentObserver {
 public:
  void OnExperiment(const ExperimentRecord& r) override { records.push_back(r); }
  std::vector<ExperimentRecord> records;
};

TEST(ProblemBudget, RefusesExperimentBeyondBudget) {
  auto counting = std::make_shared<CountingRunner>(std::make_shared<LinearLoopRunner>());
  Problem p(counting, kLinearLambda, LinearBox(), 3);
  RecordingObserver obs;
  p.AddObserver(&obs);
  Trace t;
  const Eigen::MatrixXd ref = Eigen::MatrixXd::Constant(500, 1, 0.01);
  EXPECT_TRUE(p.Run(Rho(5, 1), &t));
  EXPECT_TRUE(p.Run(Rho(1.1, 0.56), &t, &ref));  // injected: never the best
  EXPECT_TRUE(p.Run(Rho(20, 3), &t));
  EXPECT_FALSE(p.Run(Rho(5, 1), &t));
  EXPECT_EQ(counting->count, 3);
  EXPECT_EQ(p.experiments_used(), 3);
  EXPECT_EQ(p.experiments_left(), 0);
  ASSERT_EQ(obs.records.size(), 3u);
  const double j5 = EvaluateJ(*counting, kLinearLambda, Rho(5, 1));
  const double j20 = EvaluateJ(*counting, kLinearLambda, Rho(20, 3));
  EXPECT_EQ(p.best_J(), std::min(j5, j20));
  EXPECT_EQ(p.best_rho(), j5 < j20 ? Rho(5, 1) : Rho(20, 3));
  EXPECT_TRUE(obs.records[1].injected);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(obs.records[i].index, i);
}

TEST(ProblemBudget, InjectedExperimentNeverBest) {
  auto runner = std::make_shared<LinearLoopRunner>();
  Problem p(runner, kLinearLambda, LinearBox(), 10);
  Trace t;
  // An injected run whose J is tiny (reference = y of the run itself is not possible, but a
  // reference equal to the disturbance makes y small is not needed: any injected J is ignored).
  const Eigen::MatrixXd ref = Eigen::MatrixXd::Constant(500, 1, -0.05);
  EXPECT_TRUE(p.Run(Rho(1.1, 0.56), &t, &ref));
  EXPECT_TRUE(std::isinf(p.best_J()));
  EXPECT_TRUE(p.Run(Rho(5, 1), &t));
  EXPECT_EQ(p.best_J(), p.Cost(t));
  EXPECT_EQ(p.best_rho(), Rho(5, 1));
}

TEST(IftTunerBudget, StopsWithBudgetMidIterationAndCountsMatch) {
  for (int budget : {1, 2, 3, 4, 5, 8}) {
    auto counting = std::make_shared<CountingRunner>(std::make_shared<LinearLoopRunner>());
    Problem p(counting, kLinearLambda, LinearBox(), budget);
    RecordingObserver obs;
    TuneOptions to;
    to.max_iterations = 100;
    to.observers.push_back(&obs);
    IftTuner tuner(IftTuner::Options{});
    const TuneSummary sum = tuner.Tune(p, Rho(5, 1), to);
    EXPECT_EQ(sum.reason, StopReason::kBudget) << "budget " << budget << ": " << sum.message;
    EXPECT_EQ(sum.experiments, counting->count) << "budget " << budget;
    EXPECT_EQ(p.experiments_used(), counting->count);
    EXPECT_EQ(counting->count, budget);
    EXPECT_EQ(static_cast<int>(obs.records.size()), counting->count);
    // best tracks the minimum over un-injected experiments only.
    double best = std::numeric_limits<double>::infinity();
    GainVector best_rho;
    for (const ExperimentRecord& r : obs.records) {
      if (!r.injected && r.ok && r.J < best) {
        best = r.J;
        best_rho = r.rho;
      }
      EXPECT_EQ(r.best_J, best);
    }
    EXPECT_EQ(sum.best_J, best);
    EXPECT_EQ(sum.best_rho, best_rho);
  }
}

class StopAfter final : public IterationCallback {
 public:
  explicit StopAfter(int n) : n_(n) {}
  CallbackResult operator()(const IterationInfo& info) override {
    ++calls;
    return info.iteration >= n_ ? CallbackResult::kStop : CallbackResult::kContinue;
  }
  int calls = 0;

 private:
  int n_;
};

TEST(IftTunerBudget, CallbackStopsRun) {
  auto counting = std::make_shared<CountingRunner>(std::make_shared<LinearLoopRunner>());
  Problem p(counting, kLinearLambda, LinearBox(), 1000);
  StopAfter cb(2);
  RecordingObserver obs;
  TuneOptions to;
  to.max_iterations = 100;
  to.callbacks.push_back(&cb);
  to.observers.push_back(&obs);
  IftTuner tuner(IftTuner::Options{});
  const TuneSummary sum = tuner.Tune(p, Rho(5, 1), to);
  EXPECT_EQ(sum.reason, StopReason::kCallback) << sum.message;
  EXPECT_EQ(cb.calls, 3);
  EXPECT_EQ(sum.experiments, counting->count);
  EXPECT_EQ(counting->count, 5);  // 2 per update (noise-free) + the measurement at iteration 2
  EXPECT_EQ(static_cast<int>(obs.records.size()), counting->count);
}

// ---------------------------------------------------------------------------------------------
// 5. Options validation.

void ExpectInvalid(const IftTuner::Options& o, const std::string& key) {
  try {
    IftTuner t(o);
    ADD_FAILURE() << "no exception for " << key;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(key), std::string::npos) << e.what();
  }
}

TEST(IftTunerOptions, RejectsInvalidValues) {
  IftTuner::Options o;
  o.step_a = 0;
  ExpectInvalid(o, "step_a");
  o.step_a = -1;
  ExpectInvalid(o, "step_a");
  o = {};
  o.step_p = 3;
  ExpectInvalid(o, "step_p");
  o = {};
  o.injection_scale = 0;
  ExpectInvalid(o, "injection_scale");
  o.injection_scale = -0.5;
  ExpectInvalid(o, "injection_scale");
  o = {};
  EXPECT_NO_THROW(IftTuner t(o));
}

}  // namespace
}  // namespace tunebench
