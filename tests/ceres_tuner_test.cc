// Tests of CeresTuner (docs/tuners.md): Levenberg–Marquardt and Dogleg on a known smooth least-squares
// problem standing in for experiments, experiment counting (1 + 2 / 1 + 4 per Jacobian),
// budget, diverging runs, probes at the box edge, determinism; and the
// gradient check on the paper's scenario that chose the default relative_step.
#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "tuners/ceres/ceres_tuner.h"
#include "tuners/problem.h"

namespace tunebench {
namespace {

constexpr double kLambda = 0.4489;
constexpr int kN = 20;

GainVector Rho(double kp, double kd) {
  GainVector r(2);
  r << kp, kd;
  return r;
}

// A smooth least-squares problem in u = log(kP/50), v = log(kD/0.5) (N = 20, h = 1):
//   y_k = cos(k) u + sin(k/2) v + 0.3 u v,   w_k = sin(k + 1) (eᵛ − 1) + 0.2 u
// All residuals vanish at ρ* = [50, 0.5] and the Jacobian there has rank 2, so ρ* is the unique
// minimiser near it with J* = 0. Runs with kD < diverge_below_kd or kP > diverge_above_kp end as
// diverged.
class SmoothRunner final : public ExperimentRunner {
 public:
  explicit SmoothRunner(double diverge_below_kd = 0.0, double diverge_above_kp = 1e300)
      : diverge_below_kd_(diverge_below_kd), diverge_above_kp_(diverge_above_kp) {}
  int num_samples() const override { return kN; }
  int num_outputs() const override { return 1; }
  double sample_time() const override { return 1e-3; }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    ++runs_;
    trace->Resize(kN, 1, 1, 1);
    const double u = std::log(input.gains[0] / 50.0);
    const double v = std::log(input.gains[1] / 0.5);
    for (int k = 0; k < kN; ++k) {
      trace->y(k, 0) = std::cos(k) * u + std::sin(0.5 * k) * v + 0.3 * u * v;
      trace->w(k, 0) = std::sin(k + 1.0) * std::expm1(v) + 0.2 * u;
    }
    trace->num_recorded = kN;
    if (input.gains[1] < diverge_below_kd_ || input.gains[0] > diverge_above_kp_) {
      ++diverged_;
      trace->status.outcome = ExperimentOutcome::kDiverged;
      trace->status.message = "test runner: diverged (kD below the stable range)";
      trace->y.setConstant(std::nan(""));
    }
  }
  int runs() const { return runs_; }
  int diverged() const { return diverged_; }

 private:
  double diverge_below_kd_, diverge_above_kp_;
  mutable std::atomic<int> runs_{0};
  mutable std::atomic<int> diverged_{0};
};

struct Bench {
  std::shared_ptr<SmoothRunner> runner;
  std::unique_ptr<Problem> problem;
};

Bench MakeBench(double diverge_below_kd = 0.0, double diverge_above_kp = 1e300,
                int budget = 10000) {
  Bench s;
  s.runner = std::make_shared<SmoothRunner>(diverge_below_kd, diverge_above_kp);
  s.problem = std::make_unique<Problem>(s.runner, kLambda, GainBox::PaperDefault(), budget);
  return s;
}

TuneOptions ManyIterations() {
  TuneOptions o;
  o.max_iterations = 100;
  o.budget = 10000;
  return o;
}

struct Variant {
  CeresTuner::Method method;
  bool central;
  bool log_gains;
};

std::string VariantName(const ::testing::TestParamInfo<Variant>& info) {
  return std::string(info.param.method == CeresTuner::Method::kDogleg ? "Dogleg" : "LM") +
         (info.param.central ? "Central" : "Forward") + (info.param.log_gains ? "Log" : "Linear");
}

class CeresTunerVariants : public ::testing::TestWithParam<Variant> {
 protected:
  CeresTuner::Options MakeOptions() const {
    CeresTuner::Options o;
    o.method = GetParam().method;
    o.central_differences = GetParam().central;
    o.log_gains = GetParam().log_gains;
    return o;
  }
};

// LM and Dogleg reach ρ* = [50, 0.5] to 1e-5 relative in each gain, from both sides of it.
TEST_P(CeresTunerVariants, ReachesTheKnownMinimiser) {
  for (const GainVector& rho0 : {Rho(40, 0.1), Rho(200, 5.0)}) {
    Bench s = MakeBench();
    CeresTuner tuner(MakeOptions());
    const TuneSummary sum = tuner.Tune(*s.problem, rho0, ManyIterations());
    SCOPED_TRACE(sum.message);
    EXPECT_EQ(sum.reason, StopReason::kConverged);
    EXPECT_NEAR(sum.final_rho[0] / 50.0, 1.0, 1e-5);
    EXPECT_NEAR(sum.final_rho[1] / 0.5, 1.0, 1e-5);
    EXPECT_LT(sum.best_J, 1e-10);
    EXPECT_GE(sum.iterations, 1);
    ASSERT_FALSE(sum.trace.empty());
    EXPECT_EQ(sum.trace.front().iteration, 0);
    EXPECT_TRUE(sum.trace.front().rho.isApprox(rho0));
    // J of the trace is Ceres' cost = ½‖e‖² = J(ρ_i), never increasing.
    for (size_t i = 1; i < sum.trace.size(); ++i) {
      EXPECT_LE(sum.trace[i].J, sum.trace[i - 1].J);
      EXPECT_LE(sum.trace[i - 1].experiments, sum.trace[i].experiments);
    }
    // Counting: every experiment is the runner's, and each Jacobian has 2 or 4 probes.
    const CeresTuner::EvaluationCounts& c = tuner.last_counts();
    EXPECT_EQ(sum.experiments, s.runner->runs());
    EXPECT_EQ(sum.experiments, c.point_experiments + c.probe_experiments);
    EXPECT_EQ(c.probe_experiments, (GetParam().central ? 4 : 2) * c.jacobians);
    EXPECT_LE(c.jacobians, c.point_experiments + c.reused_points);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Ceres, CeresTunerVariants,
    ::testing::Values(Variant{CeresTuner::Method::kLevenbergMarquardt, false, true},
                      Variant{CeresTuner::Method::kLevenbergMarquardt, true, true},
                      Variant{CeresTuner::Method::kLevenbergMarquardt, false, false},
                      Variant{CeresTuner::Method::kDogleg, false, true},
                      Variant{CeresTuner::Method::kDogleg, true, true},
                      Variant{CeresTuner::Method::kDogleg, false, false}),
    VariantName);

TEST(CeresTunerTest, NamesAndOptionValidation) {
  CeresTuner::Options o;
  EXPECT_EQ(CeresTuner(o).name(), "ceres-lm");
  o.method = CeresTuner::Method::kDogleg;
  EXPECT_EQ(CeresTuner(o).name(), "ceres-dogleg");
  std::string error;
  o.relative_step = 0.0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("tuner.ceres.relative_step"), std::string::npos) << error;
  EXPECT_THROW(CeresTuner{o}, std::invalid_argument);
  o = {};
  o.num_threads = 0;
  EXPECT_FALSE(o.IsValid(&error));
  EXPECT_NE(error.find("tuner.ceres.num_threads"), std::string::npos) << error;
  CeresTuner::Method m;
  EXPECT_TRUE(ParseCeresMethod("dogleg", &m, &error));
  EXPECT_EQ(m, CeresTuner::Method::kDogleg);
  EXPECT_TRUE(ParseCeresMethod("levenberg_marquardt", &m, &error));
  EXPECT_EQ(m, CeresTuner::Method::kLevenbergMarquardt);
  EXPECT_FALSE(ParseCeresMethod("gauss_newton", &m, &error));
  EXPECT_NE(error.find("tuner.ceres.method"), std::string::npos) << error;
}

// One Jacobian = 1 + 2 (forward) or 1 + 4 (central) experiments; its Jᵀe agrees with central
// differences of J computed directly from the runner (another code path).
TEST(CeresTunerTest, OneJacobianCostsOnePlusTwoOrFourExperimentsAndGivesTheGradient) {
  const GainVector rho = Rho(40, 0.1);
  const SmoothRunner reference_runner;
  auto J = [&](const GainVector& r) {
    ExperimentInput in;
    in.gains = r;
    Trace t;
    reference_runner.Run(in, &t);
    return ComputeCost(t, kLambda);
  };
  Eigen::Vector2d g_ref;
  for (int j = 0; j < 2; ++j) {
    const double h = 1e-5 * rho[j];
    GainVector p = rho, m = rho;
    p[j] += h;
    m[j] -= h;
    g_ref[j] = (J(p) - J(m)) / (2 * h);
  }
  for (bool central : {false, true}) {
    for (bool log_gains : {true, false}) {
      Bench s = MakeBench();
      CeresTuner::Options o;
      o.central_differences = central;
      o.log_gains = log_gains;
      const std::optional<GainVector> g = CeresTuner(o).MeasureGradient(*s.problem, rho);
      ASSERT_TRUE(g.has_value());
      EXPECT_EQ(s.runner->runs(), central ? 5 : 3);
      EXPECT_EQ(s.problem->experiments_used(), central ? 5 : 3);
      EXPECT_LT((*g - g_ref).norm() / g_ref.norm(), central ? 1e-6 : 1e-3)
          << "central " << central << " log " << log_gains << ": " << g->transpose() << " vs "
          << g_ref.transpose();
    }
  }
}

// Without reuse every Jacobian pays its own base: experiments = cost-only evaluations +
// 3 × Jacobians, and reuse never costs more.
TEST(CeresTunerTest, ReuseOfTheAcceptedPointSavesOneExperimentPerJacobian) {
  int with_reuse = 0, without_reuse = 0;
  for (bool reuse : {true, false}) {
    Bench s = MakeBench();
    CeresTuner::Options o;
    o.reuse_point_evaluation = reuse;
    CeresTuner tuner(o);
    const TuneSummary sum = tuner.Tune(*s.problem, Rho(40, 0.1), ManyIterations());
    const CeresTuner::EvaluationCounts& c = tuner.last_counts();
    EXPECT_EQ(sum.reason, StopReason::kConverged) << sum.message;
    EXPECT_EQ(sum.experiments, s.runner->runs());
    EXPECT_EQ(c.probe_experiments, 2 * c.jacobians);
    if (reuse) {
      EXPECT_GT(c.reused_points, 0);
      with_reuse = sum.experiments;
    } else {
      EXPECT_EQ(c.reused_points, 0);
      without_reuse = sum.experiments;
    }
  }
  EXPECT_LT(with_reuse, without_reuse);
}

TEST(CeresTunerTest, BudgetOfSevenStopsWithBudgetAfterSevenExperiments) {
  for (CeresTuner::Method method : {CeresTuner::Method::kLevenbergMarquardt,
                                    CeresTuner::Method::kDogleg}) {
    for (bool central : {false, true}) {
      Bench s = MakeBench();
      CeresTuner::Options o;
      o.method = method;
      o.central_differences = central;
      TuneOptions t = ManyIterations();
      t.budget = 7;
      const TuneSummary sum = CeresTuner(o).Tune(*s.problem, Rho(40, 0.1), t);
      EXPECT_EQ(sum.reason, StopReason::kBudget) << sum.message;
      EXPECT_EQ(sum.experiments, 7);
      EXPECT_EQ(s.runner->runs(), 7);
      EXPECT_TRUE(s.problem->box().Contains(sum.final_rho));
      EXPECT_TRUE(std::isfinite(sum.best_J));
    }
  }
}

// kD < 0.3 and kP > 50 diverge: ρ* = [50, 0.5] sits on the edge of the bad region, so trial
// points and probes near it fail while the iterates close in from ρ0 = [40, 50]. The tuner must
// not crash, must end with a reason, and the best J must come from a completed run.
TEST(CeresTunerTest, DivergingPartOfTheBoxDoesNotCrash) {
  int total_diverged = 0;
  for (CeresTuner::Method method : {CeresTuner::Method::kLevenbergMarquardt,
                                    CeresTuner::Method::kDogleg}) {
    for (bool log_gains : {true, false}) {
      Bench s = MakeBench(/*diverge_below_kd=*/0.3, /*diverge_above_kp=*/50.0);
      CeresTuner::Options o;
      o.method = method;
      o.log_gains = log_gains;
      o.initial_trust_region_radius = 1e6;  // big first steps, likely into the bad region
      const TuneSummary sum = CeresTuner(o).Tune(*s.problem, Rho(40, 50), ManyIterations());
      EXPECT_NE(sum.reason, StopReason::kNotRun);
      EXPECT_FALSE(sum.message.empty());
      EXPECT_EQ(sum.experiments, s.runner->runs());
      EXPECT_TRUE(std::isfinite(sum.best_J)) << sum.message;
      EXPECT_GE(sum.best_rho[1], 0.3);
      EXPECT_GE(sum.final_rho[1], 0.3);
      EXPECT_LE(sum.best_rho[0], 50.0);
      std::printf("[ measured ] %s log_gains=%d: %d of %d runs diverged; %s: %s\n",
                  sum.tuner.c_str(), log_gains, s.runner->diverged(), s.runner->runs(),
                  ToString(sum.reason).c_str(), sum.message.c_str());
      total_diverged += s.runner->diverged();
    }
  }
  EXPECT_GT(total_diverged, 0);  // the bad region was actually visited
  // Diverged at ρ0 itself: a failure with Ceres' message, not a crash.
  Bench s = MakeBench(/*diverge_below_kd=*/0.3);
  const TuneSummary sum = CeresTuner({}).Tune(*s.problem, Rho(40, 0.1), ManyIterations());
  EXPECT_EQ(sum.reason, StopReason::kFailure) << sum.message;
  EXPECT_EQ(sum.experiments, 1);
}

// At the upper corner of the box a forward probe would leave it (Problem::Run throws there);
// the tuner steps backwards instead.
TEST(CeresTunerTest, ProbesStayInsideTheBoxAtItsCorners) {
  const GainBox box = GainBox::PaperDefault();
  for (bool central : {false, true}) {
    for (bool log_gains : {true, false}) {
      for (const GainVector& corner : {box.upper, box.lower}) {
        Bench s = MakeBench();
        CeresTuner::Options o;
        o.central_differences = central;
        o.log_gains = log_gains;
        const TuneSummary sum = CeresTuner(o).Tune(*s.problem, corner, ManyIterations());
        EXPECT_NE(sum.reason, StopReason::kFailure) << sum.message;
        EXPECT_LT(sum.best_J, 1e-8) << sum.message;
      }
    }
  }
}

TEST(CeresTunerTest, SameInputsGiveIdenticalResults) {
  for (bool central : {false, true}) {
    TuneSummary a, b;
    for (TuneSummary* out : {&a, &b}) {
      Bench s = MakeBench(/*diverge_below_kd=*/0.3, /*diverge_above_kp=*/50.0);
      CeresTuner::Options o;
      o.central_differences = central;
      o.initial_trust_region_radius = 1e6;
      *out = CeresTuner(o).Tune(*s.problem, Rho(40, 50), ManyIterations());
    }
    EXPECT_EQ(a.reason, b.reason);
    EXPECT_EQ(a.message, b.message);
    EXPECT_EQ(a.experiments, b.experiments);
    EXPECT_EQ(a.final_rho, b.final_rho);
    EXPECT_EQ(a.best_rho, b.best_rho);
    EXPECT_EQ(a.best_J, b.best_J);
    ASSERT_EQ(a.trace.size(), b.trace.size());
    for (size_t i = 0; i < a.trace.size(); ++i) {
      EXPECT_EQ(a.trace[i].rho, b.trace[i].rho);
      EXPECT_EQ(a.trace[i].J, b.trace[i].J);
      EXPECT_EQ(a.trace[i].experiments, b.trace[i].experiments);
    }
  }
}

class StopAt final : public IterationCallback {
 public:
  explicit StopAt(int iteration) : iteration_(iteration) {}
  CallbackResult operator()(const IterationInfo& info) override {
    return info.iteration >= iteration_ ? CallbackResult::kStop : CallbackResult::kContinue;
  }

 private:
  int iteration_;
};

TEST(CeresTunerTest, CallbackStopsAndIterationLimitIsReported) {
  {
    Bench s = MakeBench();
    StopAt stop(2);
    TuneOptions t = ManyIterations();
    t.callbacks.push_back(&stop);
    const TuneSummary sum = CeresTuner({}).Tune(*s.problem, Rho(200, 5.0), t);
    EXPECT_EQ(sum.reason, StopReason::kCallback) << sum.message;
    EXPECT_EQ(sum.iterations, 2);
    ASSERT_EQ(sum.trace.size(), 3u);
    // Trace entries after 0 carry the step and the gradient at the previous point.
    EXPECT_EQ(sum.trace[1].step.size(), 2);
    EXPECT_TRUE(sum.trace[1].gradient.has_value());
    EXPECT_TRUE(std::isfinite(sum.trace[0].parts.tracking));
  }
  {
    Bench s = MakeBench();
    TuneOptions t = ManyIterations();
    t.max_iterations = 2;
    const TuneSummary sum = CeresTuner({}).Tune(*s.problem, Rho(200, 5.0), t);
    EXPECT_EQ(sum.reason, StopReason::kIterations) << sum.message;
  }
}

// ---------------------------------------------------------------------------------------------
// The gradient check behind the default relative_step (formerly disabled and run by hand; it
// costs 316 experiments, ~1 s of CPU, so it runs with the suite). Forward-difference ∇J = Jᵀe
// for relative steps 1e-8 … 1e-1 against a central reference on the paper's scenario; prints
// the table kept beside Options::relative_step and asserts what that table is used for:
//   - the reference is converged: central differences at 1e-4 and 1e-6 agree with it to
//     ≤ 4.6e-6 per component (measured worst, at log ρ [40, 0.1] against 1e-4); bound 1.2 × that;
//   - the default step's forward error, worst component, is ≤ 3.6e-6 (measured worst of the four
//     cases; 1.8e-6 … 3.6e-6); bound 1.2 × that;
//   - the default is the best step of the scan by the worst case over the four cases (1e-8 is
//     better at [40, 1.2] alone, 1.3e-6 against 2.6e-6, but 20× worse at [40, 0.1]).
TEST(CeresGradientCheck, ForwardStepOnThePaperScenario) {
  const Scenario sc = PaperScenario();
  auto experiment = std::make_shared<Experiment>(sc, std::make_shared<RobustController>(sc.system),
                                                 SimulationOptions{});
  auto runner = MakeSimulatedRunner(experiment);
  const double default_step = CeresTuner::Options{}.relative_step;
  std::vector<double> worst_forward(8, 0.0);  // per step 1e-8 … 1e-1, worst over the cases
  for (bool log_gains : {true, false}) {
    for (const GainVector& rho : {Rho(40, 0.1), Rho(40, 1.2)}) {
      auto gradient = [&](double h, bool central) {
        Problem problem(runner, kLambda, GainBox::PaperDefault(), 10);
        CeresTuner::Options o;
        o.relative_step = h;
        o.central_differences = central;
        o.log_gains = log_gains;
        const std::optional<GainVector> g = CeresTuner(o).MeasureGradient(problem, rho);
        EXPECT_TRUE(g.has_value());
        return g.value_or(GainVector::Zero(2));
      };
      // Reference: central differences at 1e-5 (truncation O(h²) ≈ 1e-10; checked against 1e-4
      // and 1e-6 below). Errors: ‖·‖ relative, and the worst component relative (∂J/∂kP is
      // ~20× smaller than ∂J/∂kD at [40, 0.1], so the norm alone hides it).
      const GainVector ref = gradient(1e-5, true);
      auto err = [&](const GainVector& g) {
        return std::pair((g - ref).norm() / ref.norm(),
                         ((g - ref).array() / ref.array()).abs().maxCoeff());
      };
      const double vs4 = err(gradient(1e-4, true)).second, vs6 = err(gradient(1e-6, true)).second;
      std::printf("log_gains=%d rho=[%g, %g] central ref h=1e-5: [%.9g, %.9g]; vs h=1e-4 %.1e, "
                  "vs h=1e-6 %.1e\n",
                  log_gains, rho[0], rho[1], ref[0], ref[1], vs4, vs6);
      EXPECT_LT(std::max(vs4, vs6), 5.5e-6) << "the central reference is not converged";
      for (int e = -8; e <= -1; ++e) {
        const double h = std::pow(10.0, e);
        const auto [fn, fc] = err(gradient(h, false));
        const auto [cn, cc] = err(gradient(h, true));
        std::printf("  h=1e%d forward relerr %.1e (worst component %.1e)   central %.1e (%.1e)\n",
                    e, fn, fc, cn, cc);
        worst_forward[e + 8] = std::max(worst_forward[e + 8], fc);
        if (std::abs(h - default_step) <= 1e-9 * default_step) {
          EXPECT_LT(fc, 4.3e-6) << "log_gains = " << log_gains << ", ρ = " << rho.transpose();
        }
      }
    }
  }
  const auto best = std::min_element(worst_forward.begin(), worst_forward.end()) - worst_forward.begin();
  EXPECT_NEAR(std::pow(10.0, static_cast<double>(best - 8)), default_step, 1e-9 * default_step)
      << "the default relative_step is no longer the best forward step of the scan";
}

}  // namespace
}  // namespace tunebench
