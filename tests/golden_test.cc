// Golden values (issue 14): the numbers of the canonical computations, pinned to 1e-9 relative.
//
// Every value lives in tests/golden/values.json, with a note of how it was obtained; this file
// and tests/cli_test.sh read it, so changing a value on purpose is one conscious edit of that
// file. A value that moves by more than ~1e-12 relative after a change that was meant to keep
// the numbers (a faster inner loop, a reordered sum) is a bug, not a reason to re-pin.
//
// Each pinned value is also checked against a computation that does not share its code:
//   - Sy, Sw (CostParts) through both the config builder and the lib's PaperScenario(), against
//     a separate long-double summation over the recorded trace, against an independent closed
//     loop written from SPEC §1–§5 (IndependentLoop below) and against dopri5 at 1e-12;
//   - λ against its defining equation with the pinned Sy, Sw;
//   - the first IFT step against the filters and sums of docs/ift.md re-implemented here;
//   - the h = 2 scenario's J against the independent loop;
//   - J* against J re-evaluated at ρ* and its compass neighbours.
// The last part tests the report verdicts (experiments/studies/verdict.h) on synthetic results.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iomanip>
#include <iostream>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "experiments/config/config.h"
#include "experiments/setup/setup.h"
#include "lib/model/two_link_constraints.h"
#include "experiments/studies/compare_controllers.h"
#include "experiments/studies/verdict.h"
#include "experiments/suite/truth.h"
#include "lib/control/robust_controller.h"
#include "lib/sim/cost.h"
#include "lib/sim/scenario.h"
#include "tests/golden/golden.h"
#include "tuners/ift/ift_gradient.h"
#include "tuners/ift/ift_tuner.h"

namespace tunebench {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

const fs::path kSourceDir = golden::SourceDir();
const json& Golden() { return golden::Values(); }
using golden::ExpectRel;
using golden::RelTol;

// A cross-check by an independent computation: prints the measured relative difference (the
// numbers quoted in the comments below come from these lines) and expects it within `tol`.
void CrossCheck(double computed, double reference, double tol, const std::string& what) {
  std::cout << "cross-check " << what << ": relative difference "
            << std::abs(computed - reference) / std::abs(reference) << "\n";
  ExpectRel(computed, reference, tol, what);
}

// A pinned value: computed against its golden value to rel_tol, the difference printed.
void Pin(double computed, double golden, const std::string& what) {
  std::cout << "pin " << what << ": relative difference "
            << std::abs(computed - golden) / std::abs(golden) << "\n";
  ExpectRel(computed, golden, RelTol(), what);
}

GainVector Vec(const json& a) {
  GainVector g(static_cast<Eigen::Index>(a.size()));
  for (std::size_t i = 0; i < a.size(); ++i) g[static_cast<Eigen::Index>(i)] = a[i].get<double>();
  return g;
}

// The canonical set-up (default Config: the paper's scenario, calibrated λ), built once.
const StudySetup& Canonical() {
  static const StudySetup setup = BuildSetup(Config{});
  return setup;
}

Config SwingingConfig() {
  const fs::path path = kSourceDir / Golden().at("swinging_link").at("config").get<std::string>();
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return ParseConfig(text.str(), path.string());
}

// 1/(2N) Σ‖x_k‖², summed row by row in long double: a different summation from CostParts'
// Eigen squaredNorm.
double SeparateSum(const Eigen::MatrixXd& x, int rows) {
  long double sum = 0;
  for (int k = 0; k < rows; ++k) {
    for (Eigen::Index j = 0; j < x.cols(); ++j) sum += static_cast<long double>(x(k, j)) * x(k, j);
  }
  return static_cast<double>(sum / (2.0L * rows));
}

// ---------------------------------------------------------------------------------------------
// An independent closed loop, written from SPEC §1–§5 and sharing no code with lib/: the two-link
// arm's M and Q as printed in SPEC §1 (l1 = 1, l2 = 2, g = 9.8), the true masses
// m1 = 1 + 0.1 sin(t/2), m2 = 0.5 + 0.05 cos(t/2) at every RK4 stage, the controller's nominal
// m̄ = [1, 0.5], K = Aᵀ(A M̄⁻¹ Aᵀ)⁻¹ (B = I), τ = K(b − A M̄⁻¹ Q̄) + K w with
// w_j = kP_j(0 − β1_j) + kD_j(0 − β2_j), held over [t_k, t_k+1) and integrated by one classic RK4
// step per sample.
struct ConstraintTerms {
  Eigen::VectorXd f, c, b;
  Eigen::MatrixXd A;
};
using Task = std::function<void(double t, const Eigen::Vector2d& q, ConstraintTerms*)>;

// θ1 + θ2 = 0 (h = 1).
void PaperTask(double, const Eigen::Vector2d& q, ConstraintTerms* k) {
  k->f = Eigen::VectorXd::Constant(1, q[0] + q[1]);
  k->A = Eigen::MatrixXd::Ones(1, 2);
  k->c = k->b = Eigen::VectorXd::Zero(1);
}

// θ1 − a sin(ωt) = 0 and θ1 + θ2 = 0 (h = 2, SPEC §2): c = [aω cos ωt, 0], b = [−aω² sin ωt, 0].
Task SwingingTask(double a, double w) {
  return [a, w](double t, const Eigen::Vector2d& q, ConstraintTerms* k) {
    k->f = Eigen::Vector2d(q[0] - a * std::sin(w * t), q[0] + q[1]);
    k->A = (Eigen::MatrixXd(2, 2) << 1, 0, 1, 1).finished();
    k->c = Eigen::Vector2d(a * w * std::cos(w * t), 0);
    k->b = Eigen::Vector2d(-a * w * w * std::sin(w * t), 0);
  };
}

struct Arm {
  static constexpr double l1 = 1, l2 = 2, g = 9.8;
  static Eigen::Matrix2d M(const Eigen::Vector2d& q, double m1, double m2) {
    const double c2 = std::cos(q[1]);
    Eigen::Matrix2d M;
    M(0, 0) = l2 * l2 * m2 + 2 * l1 * l2 * m2 * c2 + l1 * l1 * (m1 + m2);
    M(0, 1) = M(1, 0) = l2 * l2 * m2 + l1 * l2 * m2 * c2;
    M(1, 1) = l2 * l2 * m2;
    return M;
  }
  static Eigen::Vector2d Q(const Eigen::Vector2d& q, const Eigen::Vector2d& v, double m1, double m2) {
    const double s2 = std::sin(q[1]), c12 = std::cos(q[0] + q[1]), c1 = std::cos(q[0]);
    return {m2 * l1 * l2 * v[1] * v[1] * s2 + 2 * m2 * l1 * l2 * v[0] * v[1] * s2 -
                m2 * l2 * g * c12 - (m1 + m2) * l1 * g * c1,
            -m2 * l1 * l2 * v[0] * v[0] * s2 - m2 * l2 * g * c12};
  }
};

struct IndependentResult {
  double Sy = 0, Sw = 0;
  std::vector<double> row;  // θ1, θ2, θ̇1, θ̇2, τ1, τ2, y_1.., ẏ_1.., w_1.. at the requested row
};

// gains: [kP, kD] shared by every constraint, or [kP_1, kD_1, kP_2, kD_2] per constraint.
IndependentResult IndependentLoop(const Task& task, int h, const Eigen::Vector2d& q0,
                                  const GainVector& gains, int N, double T, int row) {
  auto true_m1 = [](double t) { return 1.0 + 0.1 * std::sin(0.5 * t); };
  auto true_m2 = [](double t) { return 0.5 + 0.05 * std::cos(0.5 * t); };
  Eigen::Vector4d x;
  x << q0, 0, 0;
  long double sy = 0, sw = 0;
  IndependentResult out;
  ConstraintTerms k;
  for (int i = 0; i < N; ++i) {
    const double t = i * T;
    const Eigen::Vector2d q = x.head<2>(), v = x.tail<2>();
    task(t, q, &k);
    const Eigen::VectorXd beta1 = k.f, beta2 = k.A * v - k.c;
    Eigen::VectorXd w(h);
    for (int j = 0; j < h; ++j) {
      const int s = gains.size() == 2 ? 0 : 2 * j;
      w[j] = gains[s] * (0.0 - beta1[j]) + gains[s + 1] * (0.0 - beta2[j]);
    }
    const Eigen::Matrix2d Mbar_inv = Arm::M(q, 1.0, 0.5).inverse();
    const Eigen::MatrixXd K = k.A.transpose() * (k.A * Mbar_inv * k.A.transpose()).inverse();
    const Eigen::Vector2d tau = K * (k.b - k.A * Mbar_inv * Arm::Q(q, v, 1.0, 0.5)) + K * w;
    sy += static_cast<long double>(beta1.squaredNorm());
    sw += static_cast<long double>(w.squaredNorm());
    if (i == row) {
      out.row = {q[0], q[1], v[0], v[1], tau[0], tau[1]};
      for (int j = 0; j < h; ++j) out.row.push_back(beta1[j]);
      for (int j = 0; j < h; ++j) out.row.push_back(beta2[j]);
      for (int j = 0; j < h; ++j) out.row.push_back(w[j]);
    }
    auto rhs = [&](const Eigen::Vector4d& s, double ts) {
      const double m1 = true_m1(ts), m2 = true_m2(ts);
      const Eigen::Vector2d qs = s.head<2>(), vs = s.tail<2>();
      Eigen::Vector4d d;
      d << vs, Arm::M(qs, m1, m2).inverse() * (Arm::Q(qs, vs, m1, m2) + tau);
      return d;
    };
    const Eigen::Vector4d k1 = rhs(x, t);
    const Eigen::Vector4d k2 = rhs(x + 0.5 * T * k1, t + 0.5 * T);
    const Eigen::Vector4d k3 = rhs(x + 0.5 * T * k2, t + 0.5 * T);
    const Eigen::Vector4d k4 = rhs(x + T * k3, t + T);
    x += T / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  out.Sy = static_cast<double>(sy / (2.0L * N));
  out.Sw = static_cast<double>(sw / (2.0L * N));
  return out;
}

// Agreement of the independent loop with the golden values (the same algorithm, different code
// and order of operations). Measured: ≤ 1.5e-13 relative in Sy, Sw (canonical: 1.5e-13 at ρ0;
// h = 2: 1.5e-14) and ≤ 1.9e-13 in the trace row (ẏ). Bound 1e-12: a rewrite of the inner loop
// that keeps the numbers (~1e-13) passes, one that moves them by more than 1e-12 does not, and
// any modelling difference (a sign, a mass, a stage time) is many orders above it.
constexpr double kIndependentRel = 1e-12;

// ---------------------------------------------------------------------------------------------
// 1. The canonical scenario: Sy and Sw at four gain points.

TEST(GoldenTest, CanonicalTrackingAndEffortSums) {
  const StudySetup& setup = Canonical();
  const json& points = Golden().at("canonical").at("points");
  ASSERT_EQ(points.size(), 4u);
  const int N = setup.experiment->num_samples();
  const double T = setup.simulation.sample_time;
  const Scenario paper = PaperScenario();
  const Experiment paper_experiment(paper, std::make_shared<RobustController>(paper.system),
                                    SimulationOptions{});
  for (const json& p : points) {
    const GainVector rho = Vec(p.at("gains"));
    const std::string at = "ρ = " + p.at("gains").dump();
    const Trace trace = setup.RunClean(rho);
    ASSERT_TRUE(trace.status.ok()) << at << ": " << trace.status.message;
    const CostParts parts = ComputeCostParts(trace);
    Pin(parts.tracking, p.at("Sy").get<double>(), "Sy at " + at);
    Pin(parts.effort, p.at("Sw").get<double>(), "Sw at " + at);
    // A separate summation over the recorded trace (rounding only: 1e-14).
    CrossCheck(SeparateSum(trace.y, trace.num_recorded), parts.tracking, 1e-14, "separate Σy² at " + at);
    CrossCheck(SeparateSum(trace.w, trace.num_recorded), parts.effort, 1e-14, "separate Σw² at " + at);
    // The lib's own PaperScenario() (not built from the config) gives the same experiment.
    const CostParts direct_parts = ComputeCostParts(paper_experiment.Run(ExperimentInput{.gains = rho}));
    Pin(direct_parts.tracking, p.at("Sy").get<double>(), "PaperScenario() Sy at " + at);
    Pin(direct_parts.effort, p.at("Sw").get<double>(), "PaperScenario() Sw at " + at);
    // The independent loop of SPEC §1–§5.
    const IndependentResult ind = IndependentLoop(PaperTask, 1, setup.scenario.q0, rho, N, T, -1);
    CrossCheck(ind.Sy, p.at("Sy").get<double>(), kIndependentRel, "independent Sy at " + at);
    CrossCheck(ind.Sw, p.at("Sw").get<double>(), kIndependentRel, "independent Sw at " + at);
  }
}

// The pinned RK4 values against the digital loop integrated by dopri5 at 1e-12: how far the
// default integrator (one RK4 step per 1 ms sample) is from the exact ZOH loop. Measured at ρ0:
// 5.8e-11 relative in both Sy and Sw; bound 1e-10, so that a coarser default integrator (or a
// wrong stage time) fails here while the golden values themselves stay RK4's.
TEST(GoldenTest, CanonicalSumsAgainstATighterIntegrator) {
  Config tight;
  tight.simulation.integrator = "dopri5";
  tight.simulation.absolute_tolerance = tight.simulation.relative_tolerance = 1e-12;
  tight.cost.lambda = {false, 0.0};  // λ plays no part here
  const StudySetup setup = BuildSetup(tight);
  const json& p = Golden().at("canonical").at("points").at(0);
  const CostParts parts = ComputeCostParts(setup.RunClean(Vec(p.at("gains"))));
  CrossCheck(parts.tracking, p.at("Sy").get<double>(), 1e-10, "dopri5 Sy at ρ0");
  CrossCheck(parts.effort, p.at("Sw").get<double>(), 1e-10, "dopri5 Sw at ρ0");
}

TEST(GoldenTest, CanonicalTraceRow) {
  const json& g = Golden().at("canonical").at("trace_row");
  const int k = g.at("k").get<int>();
  const GainVector rho = Vec(g.at("gains"));
  const Trace trace = Canonical().RunClean(rho);
  ASSERT_GT(trace.num_recorded, k);
  const json& v = g.at("values");
  const std::vector<std::pair<std::string, double>> got = {
      {"t", trace.t[k]},          {"theta1", trace.q(k, 0)},    {"theta2", trace.q(k, 1)},
      {"dtheta1", trace.qdot(k, 0)}, {"dtheta2", trace.qdot(k, 1)}, {"tau1", trace.tau(k, 0)},
      {"tau2", trace.tau(k, 1)},  {"y", trace.y(k, 0)},         {"dy", trace.ydot(k, 0)},
      {"w", trace.w(k, 0)}};
  for (const auto& [name, value] : got) Pin(value, v.at(name).get<double>(), name);
  // The independent loop's row k (measured ≤ 1.9e-13 relative).
  const IndependentResult ind = IndependentLoop(PaperTask, 1, Canonical().scenario.q0, rho,
                                                trace.num_samples, trace.sample_time, k);
  const std::vector<std::string> names = {"theta1", "theta2", "dtheta1", "dtheta2", "tau1",
                                          "tau2",   "y",      "dy",      "w"};
  ASSERT_EQ(ind.row.size(), names.size());
  for (std::size_t i = 0; i < names.size(); ++i) {
    CrossCheck(ind.row[i], v.at(names[i]).get<double>(), kIndependentRel, "independent " + names[i]);
  }
}

// ---------------------------------------------------------------------------------------------
// 2. λ, calibrated so that J(ρ0) = 2.52.

TEST(GoldenTest, CalibratedLambda) {
  const json& g = Golden().at("canonical").at("lambda");
  const LambdaChoice& lambda = Canonical().lambda;
  ASSERT_TRUE(lambda.calibrated);
  Pin(lambda.value, g.at("value").get<double>(), "λ");
  // Its defining equation, with the golden parts at the calibration gains (point 0 = ρ0).
  const json& p0 = Golden().at("canonical").at("points").at(0);
  ASSERT_EQ(Vec(p0.at("gains")), Vec(json(Config{}.cost.calibration_gains)));
  const double from_parts = (Config{}.cost.calibration_target - p0.at("Sy").get<double>()) /
                            p0.at("Sw").get<double>();
  CrossCheck(from_parts, g.at("value").get<double>(), 1e-12, "λ = (2.52 − Sy(ρ0))/Sw(ρ0)");
  ExpectRel(Canonical().CleanJ(Vec(p0.at("gains"))), 2.52, 1e-13, "J(ρ0)");
}

// ---------------------------------------------------------------------------------------------
// 3. The first IFT step from ρ0: the corrected estimate and the paper's printed (40)–(41).

// The filters C⁻¹ ∂C/∂ρ_j of docs/ift.md#filters, at rest, re-implemented.
Eigen::MatrixXd Filter(const Eigen::MatrixXd& x, double kp, double kd, double T, bool kd_row) {
  Eigen::MatrixXd g(x.rows(), x.cols());
  for (Eigen::Index c = 0; c < x.cols(); ++c) {
    double prev_g = 0, prev_x = 0;
    for (Eigen::Index k = 0; k < x.rows(); ++k) {
      const double in = kd_row ? x(k, c) - prev_x : T * x(k, c);
      g(k, c) = (in + kd * prev_g) / (kp * T + kd);
      prev_g = g(k, c);
      prev_x = x(k, c);
    }
  }
  return g;
}

TEST(GoldenTest, FirstIftStepFromRho0) {
  const StudySetup& setup = Canonical();
  const json& g = Golden().at("ift_first_step");
  const GainVector rho0 = setup.gains.initial;
  ASSERT_EQ(rho0, Vec(g.at("rho0")));
  const double lambda = setup.lambda.value, T = setup.simulation.sample_time;
  for (const std::string variant : {"corrected", "paper"}) {
    IftTuner::Options o = setup.config.tuner.options.Table<IftTuner::Options>("ift");
    o.gradient = variant == "corrected" ? IftGradientVariant::kCorrected : IftGradientVariant::kPaper;
    ASSERT_EQ(o.step_a, g.at("step_a").get<double>());
    Problem problem = setup.MakeProblem(100);
    TuneOptions to;
    to.max_iterations = 1;
    const TuneSummary sum = IftTuner(o).Tune(problem, rho0, to);
    ASSERT_EQ(sum.trace.size(), 2u) << sum.message;
    ASSERT_TRUE(sum.trace[1].gradient.has_value());
    EXPECT_EQ(sum.experiments, 3);  // e1, e2 at ρ0 (noise-free: e3 = e1), e1 at ρ1
    const GainVector grad = *sum.trace[1].gradient, rho1 = sum.trace[1].rho;
    const json& gv = g.at(variant);
    for (int j = 0; j < 2; ++j) {
      Pin(grad[j], gv.at("gradient")[j].get<double>(), variant + " ∇J[" + std::to_string(j) + "]");
      Pin(rho1[j], gv.at("rho1")[j].get<double>(), variant + " ρ1[" + std::to_string(j) + "]");
    }

    // Independently: the two experiments, the filters and sums of docs/ift.md, and the step
    // ρ1 = Π(ρ0 − a R⁻¹ ∇J).
    const double sign = variant == "corrected" ? -1.0 : 1.0;
    const Trace e1 = setup.RunClean(rho0);
    const Eigen::MatrixXd reference = sign * e1.y;
    ExperimentInput in;
    in.gains = rho0;
    in.reference = &reference;
    Trace e2;
    setup.clean_runner->Run(in, &e2);
    ASSERT_TRUE(e2.status.ok()) << e2.status.message;
    const double kp = rho0[0], kd = rho0[1];
    Eigen::MatrixXd dy[2], dw[2];
    if (variant == "corrected") {  // both rows F_j (y² − y³), y³ = y¹
      for (int j = 0; j < 2; ++j) {
        dy[j] = Filter(e2.y - e1.y, kp, kd, T, j == 1);
        dw[j] = Filter(e2.w - e1.w, kp, kd, T, j == 1);
      }
    } else {  // (40)–(41) as printed: kP row F(y³ − y²), kD row −F y²
      dy[0] = Filter(e1.y - e2.y, kp, kd, T, false);
      dw[0] = Filter(e1.w - e2.w, kp, kd, T, false);
      dy[1] = -Filter(e2.y, kp, kd, T, true);
      dw[1] = -Filter(e2.w, kp, kd, T, true);
    }
    const double n = static_cast<double>(e1.y.rows());
    Eigen::Vector2d grad_ind;
    Eigen::Matrix2d R;
    for (int j = 0; j < 2; ++j) {
      grad_ind[j] = ((e1.y.array() * dy[j].array()).sum() + lambda * (e1.w.array() * dw[j].array()).sum()) / n;
      for (int l = 0; l < 2; ++l) {
        R(j, l) = ((dy[j].array() * dy[l].array()).sum() + lambda * (dw[j].array() * dw[l].array()).sum()) / n;
      }
    }
    const GainVector step = GainVector(R.inverse() * grad_ind);
    const GainVector rho1_ind = setup.gains.box.Project(rho0 - o.step_a * step);
    for (int j = 0; j < 2; ++j) {
      CrossCheck(grad_ind[j], gv.at("gradient")[j].get<double>(), 1e-12, variant + " independent ∇J");
      CrossCheck(rho1_ind[j], gv.at("rho1")[j].get<double>(), 1e-12, variant + " independent ρ1");
    }
  }
}

// ---------------------------------------------------------------------------------------------
// 4. The h = 2 swinging-link scenario (experiments/configs/swinging_link_per_constraint.toml).

TEST(GoldenTest, SwingingLinkJ) {
  const json& g = Golden().at("swinging_link");
  const StudySetup setup = BuildSetup(SwingingConfig());
  ASSERT_EQ(setup.scenario.constraint->num_constraints(), 2);
  Pin(setup.lambda.value, g.at("lambda").at("value").get<double>(), "h = 2 λ");
  ASSERT_EQ(g.at("points").size(), 2u);
  for (const json& p : g.at("points")) {
    const GainVector rho = Vec(p.at("gains"));
    const Trace trace = setup.RunClean(rho);
    ASSERT_TRUE(trace.status.ok()) << trace.status.message;
    const CostParts parts = ComputeCostParts(trace);
    const std::string at = "h = 2 at " + p.at("gains").dump();
    Pin(parts.Total(setup.lambda.value), p.at("J").get<double>(), "J " + at);
    Pin(parts.tracking, p.at("Sy").get<double>(), "Sy " + at);
    Pin(parts.effort, p.at("Sw").get<double>(), "Sw " + at);
    const auto& task = setup.config.scenario.constraint_options.Table<SwingingLinkConstraint::Options>("swinging_link");
    const IndependentResult ind =
        IndependentLoop(SwingingTask(task.amplitude, task.frequency), 2,
                        setup.scenario.q0, rho, trace.num_samples, trace.sample_time, -1);
    CrossCheck(ind.Sy, p.at("Sy").get<double>(), kIndependentRel, "independent Sy " + at);
    CrossCheck(ind.Sw, p.at("Sw").get<double>(), kIndependentRel, "independent Sw " + at);
    CrossCheck(ind.Sy + setup.lambda.value * ind.Sw, p.at("J").get<double>(), kIndependentRel,
              "independent J " + at);
  }
}

// ---------------------------------------------------------------------------------------------
// 5. The ground truth J* of the paper problem (experiments/suite/truth.h: 40 × 40 log grid and
// a compass polish in log gains; ~1,700 experiments, a few seconds on 2 threads).

TEST(GoldenTest, GroundTruthOfThePaperProblem) {
  const json& g = Golden().at("ground_truth");
  const StudySetup& setup = Canonical();
  const GroundTruth truth = ComputeGroundTruth(setup, 2);
  Pin(truth.J_star, g.at("J_star").get<double>(), "J*");
  // ρ* is where the compass search stopped (step 1e-6 in log ρ); a change of J in the last bits
  // can move it by a step, so it is pinned to the resolution of the search, not to 1e-9.
  const double rho_tol = g.at("rho_star_rel_tol").get<double>();
  for (int j = 0; j < 2; ++j) {
    ExpectRel(truth.rho_star[j], g.at("rho_star")[j].get<double>(), rho_tol, "ρ*[" + std::to_string(j) + "]");
  }
  EXPECT_EQ(truth.experiments, g.at("experiments").get<int>());
  // Cross-checks: J re-evaluated at ρ* is J*, and no compass neighbour at ±1e-3 in log ρ is lower.
  CrossCheck(setup.CleanJ(truth.rho_star), truth.J_star, 1e-14, "J(ρ*)");
  for (int j = 0; j < 2; ++j) {
    for (const double step : {-1e-3, 1e-3}) {
      GainVector n = truth.rho_star;
      n[j] *= std::exp(step);
      EXPECT_GE(setup.CleanJ(n), truth.J_star) << "neighbour " << j << " " << step;
    }
  }
  // And J* lies below every pinned canonical point's J.
  for (const json& p : Golden().at("canonical").at("points")) {
    EXPECT_LT(truth.J_star, p.at("Sy").get<double>() + setup.lambda.value * p.at("Sw").get<double>());
  }
}

// ---------------------------------------------------------------------------------------------
// How the values were obtained: this printer runs the code as it is and prints every golden
// number in full (run by hand when a value is changed on purpose, then edit values.json):
//   tunebench_tests --gtest_also_run_disabled_tests --gtest_filter='GoldenTest.DISABLED_Print*'
TEST(GoldenTest, DISABLED_PrintCurrentValues) {
  const StudySetup& setup = Canonical();
  std::cout << std::setprecision(17) << "canonical.lambda " << setup.lambda.value << "\n";
  for (const json& p : Golden().at("canonical").at("points")) {
    const CostParts parts = ComputeCostParts(setup.RunClean(Vec(p.at("gains"))));
    std::cout << "canonical " << p.at("gains").dump() << " Sy " << parts.tracking << " Sw "
              << parts.effort << " J " << parts.Total(setup.lambda.value) << "\n";
  }
  const json& row = Golden().at("canonical").at("trace_row");
  const Trace t = setup.RunClean(Vec(row.at("gains")));
  const int k = row.at("k").get<int>();
  std::cout << "trace_row k " << k << " t " << t.t[k] << " theta1 " << t.q(k, 0) << " theta2 "
            << t.q(k, 1) << " dtheta1 " << t.qdot(k, 0) << " dtheta2 " << t.qdot(k, 1) << " tau1 "
            << t.tau(k, 0) << " tau2 " << t.tau(k, 1) << " y " << t.y(k, 0) << " dy "
            << t.ydot(k, 0) << " w " << t.w(k, 0) << "\n";
  for (const auto variant : {IftGradientVariant::kCorrected, IftGradientVariant::kPaper}) {
    IftTuner::Options o = setup.config.tuner.options.Table<IftTuner::Options>("ift");
    o.gradient = variant;
    Problem problem = setup.MakeProblem(100);
    TuneOptions to;
    to.max_iterations = 1;
    const TuneSummary sum = IftTuner(o).Tune(problem, setup.gains.initial, to);
    std::cout << "ift " << (variant == IftGradientVariant::kCorrected ? "corrected" : "paper")
              << " step_a " << o.step_a << " gradient " << sum.trace[1].gradient->transpose()
              << " rho1 " << sum.trace[1].rho.transpose() << "\n";
  }
  const StudySetup swinging = BuildSetup(SwingingConfig());
  std::cout << "swinging.lambda " << swinging.lambda.value << "\n";
  for (const json& p : Golden().at("swinging_link").at("points")) {
    const CostParts parts = ComputeCostParts(swinging.RunClean(Vec(p.at("gains"))));
    std::cout << "swinging " << p.at("gains").dump() << " Sy " << parts.tracking << " Sw "
              << parts.effort << " J " << parts.Total(swinging.lambda.value) << "\n";
  }
  const GroundTruth truth = ComputeGroundTruth(setup, 2);
  std::cout << "ground_truth J* " << truth.J_star << " rho* " << truth.rho_star.transpose()
            << " experiments " << truth.experiments << "\n";
}

// ---------------------------------------------------------------------------------------------
// 6. Report verdicts with stated tolerances (experiments/studies/verdict.h), on synthetic results.

TEST(VerdictTest, JudgeHoldsExactlyWithinTheRelativeTolerance) {
  // ΔkD from 8 to 50: the paper's +0.1 with ±50 %.
  EXPECT_FALSE(Judge(0.0076, 0.1, 0.5).holds);  // the measured +0.0076 does not hold
  EXPECT_FALSE(Judge(0.0, 0.1, 0.5).holds);     // nor does no change at all
  EXPECT_FALSE(Judge(0.049, 0.1, 0.5).holds);
  EXPECT_TRUE(Judge(0.051, 0.1, 0.5).holds);
  EXPECT_TRUE(Judge(0.149, 0.1, 0.5).holds);
  EXPECT_FALSE(Judge(0.151, 0.1, 0.5).holds);
  EXPECT_FALSE(Judge(-0.1, 0.1, 0.5).holds);
  // A negative claim is judged on its magnitude.
  EXPECT_TRUE(Judge(-0.09, -0.1, 0.2).holds);
  EXPECT_FALSE(Judge(0.09, -0.1, 0.2).holds);
  // A run that stopped early (NaN) or diverged (∞) never holds.
  EXPECT_FALSE(Judge(std::nan(""), 0.1, 0.5).holds);
  EXPECT_FALSE(Judge(std::numeric_limits<double>::infinity(), 0.1, 1e9).holds);
  // The text names the tolerance and the relative difference.
  const ClaimVerdict v = Judge(0.0076, 0.1, 0.5);
  EXPECT_EQ(v.text, "does not hold (-92.4 % from the paper's 0.1; tolerance ±50 %)");
  EXPECT_NEAR(v.rel_error, 0.924, 1e-12);
  EXPECT_THAT(Judge(0.75, 0.75, 0.1).text, HasSubstr("holds (+0.0 % from the paper's 0.75; tolerance ±10 %)"));

  EXPECT_TRUE(JudgeAtMost(9.9, 10, " %").holds);
  EXPECT_TRUE(JudgeAtMost(10, 10, " %").holds);
  EXPECT_FALSE(JudgeAtMost(10.1, 10, " %").holds);
  EXPECT_FALSE(JudgeAtMost(std::nan(""), 10, " %").holds);
  EXPECT_EQ(JudgeAtMost(0.8, 10, " %").text, "holds (0.8 % ≤ 10 %)");
  EXPECT_TRUE(JudgeAbove(10.1, 10, " %").holds);
  EXPECT_FALSE(JudgeAbove(10, 10, " %").holds);
  EXPECT_EQ(JudgeAbove(9, 10, " %").text, "does not hold (9 % ≤ 10 %)");
}

// Synthetic results on which every claim of REPORT.md holds; each case below moves one of them
// just outside its tolerance.
ReproductionClaimInputs AllHold() {
  ReproductionClaimInputs in;
  in.J0 = 2.52;
  in.J8 = 0.75;
  in.J50 = 0.74;
  in.kp0 = 40;
  in.kd0 = 0.1;
  in.kp8 = 40.32;
  in.kd8 = 1.2;
  in.kp50 = 40.36;
  in.kd50 = 1.3;
  in.late_rms_i0 = 0.02;
  in.late_rms_i8 = 0.001;
  in.initial_error = 0.05;
  return in;
}

int CountOf(const std::string& s, const std::string& what) {
  int n = 0;
  for (std::size_t at = s.find(what); at != std::string::npos; at = s.find(what, at + 1)) ++n;
  return n;
}

// The table row of a claim (the line that starts with "| <claim> |").
std::string Row(const std::string& md, const std::string& claim) {
  const std::size_t at = md.find("| " + claim + " |");
  if (at == std::string::npos) return "";
  return md.substr(at, md.find('\n', at) - at);
}

TEST(VerdictTest, ReproductionClaimsOnBothSidesOfEachTolerance) {
  const std::string all = ReproductionClaimsMarkdown(AllHold());
  EXPECT_EQ(CountOf(all, "does not hold"), 0) << all;
  EXPECT_EQ(CountOf(all, "| holds ("), 9) << all;
  EXPECT_THAT(all, HasSubstr("tolerance ±50 %"));

  struct Case {
    std::string claim;
    std::function<void(ReproductionClaimInputs*, bool inside)> set;
  };
  // inside = true: just within the tolerance; false: just outside.
  const std::vector<Case> cases = {
      {"J after 8 iterations", [](auto* in, bool inside) { in->J8 = 0.75 * (inside ? 1.099 : 1.101); in->J50 = in->J8; }},
      {"ΔkP after 8", [](auto* in, bool inside) { in->kp8 = 40 + 0.32 * (inside ? 0.751 : 0.749); in->kp50 = in->kp8 + 0.04; }},
      {"ΔkD after 8", [](auto* in, bool inside) { in->kd8 = 0.1 + 1.1 * (inside ? 1.249 : 1.251); in->kd50 = in->kd8 + 0.1; }},
      {"kP from 8 to 50", [](auto* in, bool inside) { in->kp50 = in->kp8 + 0.04 * (inside ? 0.501 : 0.499); }},
      {"kD from 8 to 50", [](auto* in, bool inside) { in->kd50 = in->kd8 + (inside ? 0.0501 : 0.0076); }},
      {"J steady after 8", [](auto* in, bool inside) { in->J50 = in->J8 * (inside ? 0.901 : 0.899); }},
      {"tuned controller removes the error within about one period",
       [](auto* in, bool inside) { in->late_rms_i8 = in->initial_error * (inside ? 0.0999 : 0.1001); }},
      {"the untuned one does not",
       [](auto* in, bool inside) { in->late_rms_i0 = in->initial_error * (inside ? 0.1001 : 0.0999); }},
  };
  for (const Case& c : cases) {
    for (const bool inside : {true, false}) {
      ReproductionClaimInputs in = AllHold();
      c.set(&in, inside);
      const std::string md = ReproductionClaimsMarkdown(in);
      const std::string row = Row(md, c.claim);
      ASSERT_FALSE(row.empty()) << c.claim << "\n" << md;
      if (inside) {
        EXPECT_THAT(row, Not(HasSubstr("does not hold"))) << row;
        EXPECT_EQ(CountOf(md, "does not hold"), 0) << md;
      } else {
        EXPECT_THAT(row, HasSubstr("does not hold")) << row;
        EXPECT_EQ(CountOf(md, "does not hold"), 1) << "only the moved claim fails\n" << md;
      }
      // Every judged row names its tolerance or bound.
      EXPECT_TRUE(row.find("tolerance ±") != std::string::npos || row.find(" % of the initial error") != std::string::npos) << row;
    }
  }
  // A run that stopped before iteration 50 cannot hold the late claims.
  ReproductionClaimInputs early = AllHold();
  early.J50 = early.kp50 = early.kd50 = std::nan("");
  const std::string md = ReproductionClaimsMarkdown(early);
  EXPECT_THAT(Row(md, "kP from 8 to 50"), HasSubstr("does not hold"));
  EXPECT_THAT(Row(md, "kD from 8 to 50"), HasSubstr("does not hold"));
  EXPECT_THAT(Row(md, "J steady after 8"), HasSubstr("does not hold"));
}


// The comparison's claims (ComparisonMarkdown): synthetic metrics on both sides of each bound.
ControllerMetrics Metrics(const std::string& label, double rms, double late, double peak_tau,
                          double energy) {
  ControllerMetrics m;
  m.label = m.legend = m.controller = label;
  m.outcome = "completed";
  m.rms_error = m.peak_error = rms;
  m.rms_error_late = m.peak_error_late = late;
  m.rms_tau = m.peak_tau = {peak_tau, 0.5 * peak_tau};
  m.energy = energy;
  return m;
}

ComparisonResult AllComparisonClaimsHold() {
  ComparisonResult r;
  r.initial_value = -0.05;
  r.initial_error = 0.05;
  r.rho_untuned = GainVector::Constant(2, 1.0);
  r.rho_tuned = GainVector::Constant(2, 2.0);
  r.metrics = {Metrics("i0", 0.04, 0.03, 30, 100),  // untuned: larger peak than the tuned
               Metrics("i8", 0.01, 0.001, 20, 100),
               Metrics("arc", 0.03, 0.04, 25, 150),
               Metrics("nominal_controller", 0.05, 0.05, 10, 50),
               Metrics("i8_nominal_plant", 0.005, 0.0, 20, 100)};
  return r;
}

TEST(VerdictTest, ComparisonClaimsOnBothSidesOfEachBound) {
  const Config config;
  const std::string all = ComparisonMarkdown(AllComparisonClaimsHold(), config);
  EXPECT_EQ(CountOf(all, "does not hold"), 0) << all;
  struct Case {
    std::string claim;
    std::function<void(ComparisonResult*, bool inside)> set;
  };
  const std::vector<Case> cases = {
      {"the tuned controller's error is much smaller than ARC's (at most half)",
       [](auto* r, bool inside) { r->metrics[1].rms_error = r->metrics[2].rms_error * (inside ? 0.499 : 0.501); }},
      {"the tuned controller removes the error in about one period",
       [](auto* r, bool inside) { r->metrics[1].rms_error_late = 0.05 * (inside ? 0.0999 : 0.1001); }},
      {"ARC cannot remove the error in one period",
       [](auto* r, bool inside) { r->metrics[2].rms_error_late = 0.05 * (inside ? 0.1001 : 0.0999); }},
      {"ARC's torques are larger than the tuned controller's (peak torque)",
       [](auto* r, bool inside) { r->metrics[2].peak_tau[0] = 20 * (inside ? 1.051 : 1.049); }},
      {"the untuned controller has larger peak torques than the tuned one",
       [](auto* r, bool inside) { r->metrics[0].peak_tau[0] = 20 * (inside ? 1.051 : 1.049); }},
  };
  for (const Case& c : cases) {
    for (const bool inside : {true, false}) {
      ComparisonResult r = AllComparisonClaimsHold();
      c.set(&r, inside);
      const std::string md = ComparisonMarkdown(r, config);
      const std::string row = Row(md, c.claim);
      ASSERT_FALSE(row.empty()) << c.claim << "\n" << md;
      const std::string verdict = row.substr(row.rfind(" | ") + 3);  // the last column
      if (inside) {
        EXPECT_EQ(CountOf(md, "does not hold"), 0) << md;
      } else {
        EXPECT_THAT(verdict, ::testing::StartsWith("does not hold")) << row;
      }
      // The verdict names its bound.
      EXPECT_TRUE(verdict.find("0.5 × ARC's RMS") != std::string::npos ||
                  verdict.find("10 % of the initial error") != std::string::npos ||
                  verdict.find("1.05 × the tuned") != std::string::npos)
          << row;
    }
  }
}

}  // namespace
}  // namespace tunebench
