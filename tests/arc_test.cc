// Chen-type adaptive robust controller (ARC), the paper's baseline (lib/control/arc_controller.h,
// docs/arc.md): behaviour on the paper scenario, the adaptive gain α̂, a Lyapunov check of
// the reconstruction's proof, continuous vs digital mode, the sampled boundary layer and
// options validation.
//
// The trace does not record α̂. In digital mode it is reconstructed exactly from the trace
// (the experiment's own forward-Euler update, α̂_{k+1} = α̂_k + T (k1 Π̂_k ‖v_k‖ − k2 α̂_k) with
// Π̂ = (1 + ‖q̇‖)², v = Aᵀ P β, β = recorded ydot). In continuous mode it is recovered from the
// recorded feedback torque, which is the law evaluated at the sample with the integrated α̂:
// μ2 = −M̄ v (κ + γ Π²), Π = α̂ Π̂, so M̄⁻¹ μ2 = −s v with s = κ + α̂ Π̂ / ‖v‖ when ‖μ‖ > ε and
// s = κ + α̂² Π̂² / ε otherwise (B = I for the manipulator).
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "lib/control/arc_controller.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

using ::testing::HasSubstr;
using testing::ContinuousDopri5;
using testing::Sci;

constexpr double kInitialY = 0.15 - 0.2;  // θ1 + θ2 at t = 0

std::shared_ptr<const ArcController> Arc(const Scenario& s, ArcController::Options o = {}) {
  return std::make_shared<ArcController>(s.system, 1, std::move(o));
}

Scenario MovingScenario() {  // β(0) = A q̇(0) = 0.8
  Scenario s = PaperScenario();
  s.name = "paper_moving";
  s.qdot0 = PositionVector(2);
  s.qdot0 << 0.5, 0.3;
  return s;
}

Trace RunArc(const Scenario& s, const SimulationOptions& sim, ArcController::Options o = {}) {
  const auto arc = Arc(s, std::move(o));
  const Experiment e(s, arc, sim);
  ExperimentInput in;
  in.gains = arc->DefaultGains();  // ρ = [κ, k1, k2, ε] of the options
  return e.Run(in);
}

double MaxAbsBeta(const Trace& tr, int from = 0) {
  double m = 0.0;
  for (int k = from; k < tr.num_recorded; ++k) m = std::max(m, std::abs(tr.ydot(k, 0)));
  return m;
}
double MaxAbsYDeviation(const Trace& tr) {
  double m = 0.0;
  for (int k = 0; k < tr.num_recorded; ++k) m = std::max(m, std::abs(tr.y(k, 0) - kInitialY));
  return m;
}
double PeakTorque(const Trace& tr) {
  return tr.tau.topRows(tr.num_recorded).cwiseAbs().maxCoeff();
}

struct SampleTerms {
  double beta;        // β = A q̇ (c = 0)
  Eigen::Vector2d v;  // Aᵀ P β
  double pi_hat;      // (1 + ‖q̇‖)²
};
SampleTerms Terms(const Trace& tr, int k) {
  const Eigen::Vector2d qd = testing::ToVector2(tr.qdot, k);
  SampleTerms s;
  s.beta = tr.ydot(k, 0);
  s.v = Eigen::Vector2d(1.0, 1.0) * s.beta;  // A = [1 1], P = 1
  s.pi_hat = (1.0 + qd.norm()) * (1.0 + qd.norm());
  return s;
}

// α̂_k, k = 0 … num_recorded, in digital mode (exact: the experiment's own update).
std::vector<double> DigitalAlphaHat(const Trace& tr, const ArcController::Options& o) {
  std::vector<double> a(tr.num_recorded + 1);
  a[0] = o.alpha0;
  for (int k = 0; k < tr.num_recorded; ++k) {
    const SampleTerms s = Terms(tr, k);
    a[k + 1] = a[k] + tr.sample_time * (o.k1 * s.pi_hat * s.v.norm() - o.k2 * a[k]);
  }
  return a;
}

struct Model {
  Eigen::Matrix2d M_nominal, M_true;
  Eigen::Vector2d Q_true;
};
Model Dynamics(const Scenario& s, const Trace& tr, int k) {
  const double t = tr.t[k];
  PositionVector q = tr.q.row(k).transpose(), qd = tr.qdot.row(k).transpose();
  ParameterVector nominal = s.system->nominal_parameters(), p;
  s.uncertainty->TrueParameters(t, nominal, &p);
  MassMatrix M;
  PositionVector Q;
  Model m;
  s.system->Dynamics(t, q, qd, nominal, &M, &Q);
  m.M_nominal = M;
  s.system->Dynamics(t, q, qd, p, &M, &Q);
  m.M_true = M;
  m.Q_true = Q;
  return m;
}

// ½ λ_min(E + Eᵀ), E = M̄ M⁻¹ − I.
double RhoE(const Model& m) {
  const Eigen::Matrix2d E = m.M_nominal * m.M_true.inverse() - Eigen::Matrix2d::Identity();
  const Eigen::Matrix2d S = E + E.transpose();
  return 0.5 * Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(S).eigenvalues().minCoeff();
}

// α̂ at sample k of a continuous-mode trace, from the recorded μ2 (see the file comment).
// Requires v ≠ 0.
double ContinuousAlphaHat(const Scenario& s, const Trace& tr, int k,
                          const ArcController::Options& o) {
  const SampleTerms st = Terms(tr, k);
  const Model m = Dynamics(s, tr, k);
  const Eigen::Vector2d mu2 = testing::ToVector2(tr.mu2, k);
  const double sv = -st.v.dot(m.M_nominal.inverse() * mu2) / st.v.squaredNorm();
  const double excess = std::max(0.0, sv - o.kappa);
  const double outside = excess * st.v.norm() / st.pi_hat;          // branch ‖μ‖ > ε
  if (outside * st.pi_hat * st.v.norm() > o.epsilon) return outside;
  return std::sqrt(excess * o.epsilon) / st.pi_hat;                  // branch ‖μ‖ ≤ ε
}

// ---------------------------------------------------------------------------------------------
// 1. q̇(0) = 0: β stays near 0, θ1 + θ2 is held near its initial −0.05 (ARC never sees β1).
TEST(ArcTest, PaperScenarioHoldsBetaNearZeroAndNeverRemovesBeta1) {
  const Trace tr = RunArc(PaperScenario(), SimulationOptions{});
  ASSERT_TRUE(tr.status.ok()) << tr.status.message;
  ASSERT_EQ(tr.num_recorded, 12566);
  const double beta_max = MaxAbsBeta(tr), y_dev = MaxAbsYDeviation(tr);
  RecordProperty("max_abs_beta", Sci(beta_max));
  RecordProperty("max_abs_y_minus_y0", Sci(y_dev));
  RecordProperty("peak_torque", Sci(PeakTorque(tr)));
  double rho_e = std::numeric_limits<double>::infinity();
  for (int k = 0; k < tr.num_recorded; ++k) rho_e = std::min(rho_e, RhoE(Dynamics(PaperScenario(), tr, k)));
  RecordProperty("rho_E", Sci(rho_e));
  EXPECT_GT(rho_e, -0.17);  // docs/arc.md: ≈ −0.14 on this trajectory, −0.17 over the whole mass box
  EXPECT_LT(rho_e, -0.1);
  // Measured 2.02e-3 (docs/arc.md: "around 1e-3") and 1.87e-3.
  EXPECT_LE(beta_max, 4e-3);
  EXPECT_LE(y_dev, 0.01);
  // β1 is never removed: θ1 + θ2 ends where it started, not at 0.
  EXPECT_NEAR(tr.y(tr.num_recorded - 1, 0), kInitialY, 0.01);
}

// Time after which |β| < band for good; −1 if |β| ends above it.
double BandEntryTime(const Trace& tr, double band) {
  for (int k = tr.num_recorded - 1; k >= 0; --k) {
    if (std::abs(tr.ydot(k, 0)) >= band) return k + 1 < tr.num_recorded ? tr.t[k + 1] : -1.0;
  }
  return 0.0;
}

// 2. A nonzero initial β (q̇(0) = [0.5, 0.3], β(0) = 0.8) is driven into a small band and stays
// there: in continuous mode (dopri5 1e-9) and in digital mode sampled at T = 1e-4, both with the
// default ε = 0.1. At the default T = 1e-3 this scenario is NOT stable in digital mode: see
// DefaultBoundaryLayerIsUnstableWhenSampledAfterATransient below.
TEST(ArcTest, NonzeroInitialBetaIsDrivenIntoSmallBand) {
  constexpr double kBand = 0.01;
  SimulationOptions fast_digital;
  fast_digital.sample_time = 1e-4;
  const struct {
    const char* name;
    SimulationOptions sim;
  } cases[] = {{"continuous", ContinuousDopri5(1e-9)}, {"digital_T1e-4", fast_digital}};
  for (const auto& c : cases) {
    const Trace tr = RunArc(MovingScenario(), c.sim);
    ASSERT_TRUE(tr.status.ok()) << c.name << ": " << tr.status.message;
    EXPECT_DOUBLE_EQ(tr.ydot(0, 0), 0.8);
    const double entry = BandEntryTime(tr, kBand);
    const int one_second = static_cast<int>(std::lround(1.0 / tr.sample_time));
    const double after = MaxAbsBeta(tr, one_second);
    RecordProperty(std::string(c.name) + "_band_entry_time", Sci(entry));
    RecordProperty(std::string(c.name) + "_max_abs_beta_after_1s", Sci(after));
    EXPECT_GT(entry, 0.0) << c.name;
    EXPECT_LE(entry, 0.3) << c.name;  // measured 0.158 s in both modes
    EXPECT_LE(after, 4e-3) << c.name;  // measured 1.27e-3 (continuous), 1.22e-3 (T = 1e-4)
  }
}

// 3. α̂ stays positive and bounded, reconstructed exactly from digital-mode traces: the paper
// scenario at T = 1e-3 and the β(0) = 0.8 scenario at T = 1e-4 (at T = 1e-3 it diverges, test 6b).
TEST(ArcTest, AdaptiveGainStaysPositiveAndBounded) {
  const ArcController::Options o;
  SimulationOptions fast_digital;
  fast_digital.sample_time = 1e-4;
  const struct {
    Scenario s;
    SimulationOptions sim;
  } cases[] = {{PaperScenario(), SimulationOptions{}}, {MovingScenario(), fast_digital}};
  for (const auto& c : cases) {
    const Trace tr = RunArc(c.s, c.sim, o);
    ASSERT_TRUE(tr.status.ok()) << c.s.name << ": " << tr.status.message;
    const std::vector<double> a = DigitalAlphaHat(tr, o);
    for (double x : a) ASSERT_TRUE(std::isfinite(x));
    const double lo = *std::min_element(a.begin(), a.end());
    const double hi = *std::max_element(a.begin(), a.end());
    RecordProperty(c.s.name + "_alpha_hat_min", Sci(lo));
    RecordProperty(c.s.name + "_alpha_hat_max", Sci(hi));
    EXPECT_GT(lo, 0.0) << c.s.name;
    // Measured: [0.0983, 0.188] (paper), [0.1, 0.376] (β(0) = 0.8, T = 1e-4).
    EXPECT_LT(hi, 1.0) << c.s.name;
  }
}

// 4. Lyapunov. Continuous-time closed loop, B = I, h = 1, A = [1 1] constant, c = b = 0, P = 1.
//
//   β̇ = A q̈ = A M⁻¹ (Q + p1 + p2 + p3)          (true M, Q)
//   p2 + p3 = −M̄ v (κ + γ Π²),  v = Aᵀ P β,  μ = Π v,  Π = α̂ Π̂
//   M⁻¹ M̄ = I + Eᵀ,  E = M̄ M⁻¹ − I,  vᵀ(I + Eᵀ)v ≥ (1 + ρ_E) ‖v‖²
//   φ := A M⁻¹ (Q + p1) − b   the mismatch (zero on the nominal plant, where p1 is exact)
//
//   V = βᵀ P β + (1 + ρ_E) k1⁻¹ (α̂ − α)²
//   V̇ = 2 βᵀ P φ − 2 (κ + γ Π²) vᵀ(I + Eᵀ)v + 2 (1 + ρ_E) k1⁻¹ (α̂ − α)(k1 Π̂ ‖v‖ − k2 α̂)
//
// Uncertainty bound of the proof: 2 βᵀ P φ ≤ 2 (1 + ρ_E) α Π̂ ‖v‖. Here ‖v‖ = √2 |β|, so the
// smallest α that makes it hold along the trajectory is
//
//   α = max_k |φ_k| / (√2 (1 + ρ_E) Π̂_k).
//
// With ‖μ‖ = α̂ Π̂ ‖v‖ (α̂ > 0), ‖μ‖ − γ‖μ‖² ≤ ε/4 and −(α̂ − α) α̂ ≤ −½(α̂ − α)² + ½ α²:
//
//   V̇ ≤ 2 (1 + ρ_E) [ε/4 − κ ‖v‖² − (k2 / 2k1)(α̂ − α)² + (k2 / 2k1) α²]  =: V̇_bound
//
// so V̇ ≤ 0 whenever κ ‖v‖² ≥ ε/4 + k2 α² / (2 k1), i.e. |β| ≥ β* = √((ε/4 + k2 α²/(2k1)) / (2κ)).
// Checked on β(0) = 0.8 (the q̇(0) = 0 scenario never leaves the band): the exact V̇ at each sample
// (from the true plant) is ≤ V̇_bound; V̇_bound ≤ 0 outside β*; the finite differences of V
// between samples agree with the trapezoid of V̇ and are ≤ 0 (up to integration error) whenever
// both samples lie outside β*. ρ_E is the minimum of ½ λ_min(E + Eᵀ) over the samples of the
// same trajectory, α the maximum above; both are sample-based.
TEST(ArcTest, LyapunovFunctionDecreasesOutsideTheProofBound) {
  const ArcController::Options o;
  Scenario s = MovingScenario();
  s.period = 1.0;
  const Trace tr = RunArc(s, ContinuousDopri5(1e-10), o);
  ASSERT_TRUE(tr.status.ok()) << tr.status.message;
  const int N = tr.num_recorded;

  std::vector<Model> models(N);
  std::vector<double> phi(N);
  double rho_e = std::numeric_limits<double>::infinity();
  for (int k = 0; k < N; ++k) {
    models[k] = Dynamics(s, tr, k);
    rho_e = std::min(rho_e, RhoE(models[k]));
    const Eigen::Vector2d mu1 = testing::ToVector2(tr.mu1, k);
    phi[k] = Eigen::RowVector2d(1.0, 1.0) * models[k].M_true.inverse() * (models[k].Q_true + mu1);
  }
  ASSERT_GT(rho_e, -1.0);
  double alpha = 0.0;
  for (int k = 0; k < N; ++k) {
    alpha = std::max(alpha, std::abs(phi[k]) / (std::sqrt(2.0) * (1 + rho_e) * Terms(tr, k).pi_hat));
  }
  const double beta_star =
      std::sqrt((o.epsilon / 4 + o.k2 * alpha * alpha / (2 * o.k1)) / (2 * o.kappa));
  RecordProperty("rho_E", Sci(rho_e));
  RecordProperty("alpha", Sci(alpha));
  RecordProperty("beta_star", Sci(beta_star));

  std::vector<double> V(N), Vdot(N), ahat(N);
  std::vector<bool> outside(N);
  double worst_bound_violation = -1e300, worst_trapezoid = 0.0, worst_increase = -1e300;
  int checked = 0;
  for (int k = 0; k < N; ++k) {
    const SampleTerms st = Terms(tr, k);
    outside[k] = std::abs(st.beta) > beta_star;
    if (st.v.norm() < 1e-6) {  // α̂ cannot be recovered; never happens while outside β*
      ASSERT_FALSE(outside[k]);
      V[k] = Vdot[k] = std::numeric_limits<double>::quiet_NaN();
      continue;
    }
    ahat[k] = ContinuousAlphaHat(s, tr, k, o);
    const Eigen::Vector2d tau = testing::ToVector2(tr.tau, k);
    const Eigen::Vector2d qdd = models[k].M_true.inverse() * (models[k].Q_true + tau);
    const double beta_dot = qdd[0] + qdd[1];
    const double ahat_dot = o.k1 * st.pi_hat * st.v.norm() - o.k2 * ahat[k];
    V[k] = st.beta * st.beta + (1 + rho_e) / o.k1 * (ahat[k] - alpha) * (ahat[k] - alpha);
    Vdot[k] = 2 * st.beta * beta_dot + 2 * (1 + rho_e) / o.k1 * (ahat[k] - alpha) * ahat_dot;
    const double bound =
        2 * (1 + rho_e) *
        (o.epsilon / 4 - o.kappa * st.v.squaredNorm() -
         o.k2 / (2 * o.k1) * (ahat[k] - alpha) * (ahat[k] - alpha) + o.k2 / (2 * o.k1) * alpha * alpha);
    worst_bound_violation = std::max(worst_bound_violation, Vdot[k] - bound);
    EXPECT_LE(Vdot[k], bound + 1e-9) << "k = " << k;
    if (outside[k]) {
      EXPECT_LE(bound, 0.0) << "k = " << k;
    }
  }
  EXPECT_NEAR(ahat[0], o.alpha0, 1e-12);
  for (int k = 0; k + 1 < N; ++k) {
    if (!outside[k] || !outside[k + 1]) continue;
    ++checked;
    const double dV = V[k + 1] - V[k];
    const double trapezoid = 0.5 * tr.sample_time * (Vdot[k] + Vdot[k + 1]);
    worst_trapezoid = std::max(worst_trapezoid, std::abs(dV - trapezoid));
    worst_increase = std::max(worst_increase, dV);
    EXPECT_LE(dV, 1e-9) << "k = " << k;
    EXPECT_NEAR(dV, trapezoid, 1e-6 * std::max(1.0, std::abs(Vdot[k]))) << "k = " << k;
  }
  RecordProperty("samples_checked", checked);
  RecordProperty("worst_Vdot_minus_bound", Sci(worst_bound_violation));
  RecordProperty("worst_dV_outside", Sci(worst_increase));
  RecordProperty("worst_dV_minus_trapezoid", Sci(worst_trapezoid));
  EXPECT_GE(checked, 100);
}

// 5. Continuous (dopri5 1e-9, ε = 0.01) and digital (RK4, ε = 0.1) agree in character on the
// paper scenario: both complete all N samples, max |β| of the same order (ratio ≤ 10), θ1 + θ2
// within 0.01 of −0.05 in both, and peak |τ| (over both joints and all samples) within 20 %.
TEST(ArcTest, ContinuousAndDigitalModesAgreeInCharacter) {
  const Scenario s = PaperScenario();
  ArcController::Options continuous_options;
  continuous_options.epsilon = 0.01;
  const Trace digital = RunArc(s, SimulationOptions{});
  const Trace continuous = RunArc(s, ContinuousDopri5(1e-9), continuous_options);
  ASSERT_TRUE(digital.status.ok()) << digital.status.message;
  ASSERT_TRUE(continuous.status.ok()) << continuous.status.message;
  const double bd = MaxAbsBeta(digital), bc = MaxAbsBeta(continuous);
  const double pd = PeakTorque(digital), pc = PeakTorque(continuous);
  RecordProperty("digital_max_abs_beta", Sci(bd));
  RecordProperty("continuous_max_abs_beta", Sci(bc));
  RecordProperty("digital_peak_torque", Sci(pd));
  RecordProperty("continuous_peak_torque", Sci(pc));
  EXPECT_LE(bd, 5e-3);
  EXPECT_LE(bc, 5e-3);
  EXPECT_LE(MaxAbsYDeviation(digital), 0.01);
  EXPECT_LE(MaxAbsYDeviation(continuous), 0.01);
  // Measured: max |β| 2.02e-3 (digital) vs 1.05e-3 (continuous), ratio 1.93; peak |τ| 34.25 vs
  // 34.31 N·m, ratio 1.002.
  EXPECT_LE(std::max(bd, bc) / std::min(bd, bc), 10.0);  // same order of magnitude
  EXPECT_NEAR(pc / pd, 1.0, 0.2);
}

// 6. The sampled boundary layer with too small an ε diverges, reported in the status (not a
// crash or an exception). Inside the layer the feedback gain on β is ≈ g = 2 (κ + α̂² Π̂² / ε)
// (A M̄⁻¹ M̄ Aᵀ ≈ 2), and the sampled loop β_{k+1} ≈ (1 − T g) β_k chatters and grows once
// T g > 2. Measured on the paper scenario at T = 1e-3: ε = 1e-2, 1e-3, 1e-4 diverge at
// t = 7.47, 6.65, 6.64 s (|q̇| > velocity_bound); ε = 0.1 completes (test 1).
TEST(ArcTest, UnstableDigitalBoundaryLayerIsReportedAsDiverged) {
  for (double eps : {1e-2, 1e-3, 1e-4}) {
    ArcController::Options o;
    o.epsilon = eps;
    Trace tr;
    ASSERT_NO_THROW(tr = RunArc(PaperScenario(), SimulationOptions{}, o));
    const std::string key = "epsilon_" + Sci(eps);
    RecordProperty(key + "_outcome", ToString(tr.status.outcome));
    RecordProperty(key + "_end_time", Sci(tr.status.time));
    EXPECT_EQ(tr.status.outcome, ExperimentOutcome::kDiverged) << tr.status.message;
    EXPECT_LT(tr.num_recorded, tr.num_samples);
    EXPECT_THAT(tr.status.message, HasSubstr("diverged"));
  }
}

// 6b. Finding (a limitation of the sampled law with the docs/arc.md defaults, not a coding error):
// with ε = 0.1 at T = 1e-3 the digital loop is stable on the paper scenario only because q̇(0) = 0
// keeps α̂ and Π̂ small. After the β(0) = 0.8 transient (q̇(0) = [0.5, 0.3]), the free joint swings
// with ‖q̇‖ up to ≈ 6 rad/s (Π̂ ≈ 50) and α̂ grows, T g exceeds 2 inside the layer, β chatters, the
// chatter feeds the adaptation (α̂ winds up: leakage k2 = 0.1 is slow) and the run diverges at
// t ≈ 5.45 s. The same scenario is fine in continuous mode and at T = 1e-4 (test 2).
TEST(ArcTest, DefaultBoundaryLayerIsUnstableWhenSampledAfterATransient) {
  const ArcController::Options o;
  Trace tr;
  ASSERT_NO_THROW(tr = RunArc(MovingScenario(), SimulationOptions{}, o));
  RecordProperty("outcome", ToString(tr.status.outcome));
  RecordProperty("end_time", Sci(tr.status.time));
  EXPECT_EQ(tr.status.outcome, ExperimentOutcome::kDiverged) << tr.status.message;
  EXPECT_NEAR(tr.status.time, 5.45, 0.5);
  // The mechanism: the sampled in-layer gain T g exceeded 2 before the run diverged.
  const std::vector<double> a = DigitalAlphaHat(tr, o);
  double max_tg = 0.0, first_unstable = -1.0;
  for (int k = 0; k < tr.num_recorded; ++k) {
    const SampleTerms st = Terms(tr, k);
    const double tg =
        2 * tr.sample_time * (o.kappa + a[k] * a[k] * st.pi_hat * st.pi_hat / o.epsilon);
    const bool in_layer = a[k] * st.pi_hat * st.v.norm() <= o.epsilon;
    if (in_layer && tg > 2 && first_unstable < 0) first_unstable = tr.t[k];
    if (in_layer) max_tg = std::max(max_tg, tg);
  }
  RecordProperty("first_in_layer_Tg_above_2", Sci(first_unstable));
  RecordProperty("max_in_layer_Tg", Sci(max_tg));
  EXPECT_GT(first_unstable, 0.0);
  EXPECT_LT(first_unstable, tr.status.time - 1.0);
}

// 7. Options validation names the field.
TEST(ArcTest, InvalidOptionsThrowNamingTheField) {
  const Scenario s = PaperScenario();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Field {
    const char* name;
    double ArcController::Options::*member;
  };
  const Field fields[] = {{"kappa", &ArcController::Options::kappa},
                          {"k1", &ArcController::Options::k1},
                          {"k2", &ArcController::Options::k2},
                          {"epsilon", &ArcController::Options::epsilon},
                          {"alpha0", &ArcController::Options::alpha0}};
  for (const Field& f : fields) {
    for (double bad : {0.0, -1.0, nan, std::numeric_limits<double>::infinity()}) {
      ArcController::Options o;
      o.*f.member = bad;
      try {
        ArcController c(s.system, 1, o);
        ADD_FAILURE() << f.name << " = " << bad << " accepted";
      } catch (const std::invalid_argument& e) {
        EXPECT_THAT(e.what(), HasSubstr(std::string(f.name) + " = ")) << bad;
      }
    }
  }
  auto expect_p_rejected = [&](const Eigen::MatrixXd& P, int h, const char* what) {
    ArcController::Options o;
    for (Eigen::Index i = 0; i < P.rows(); ++i) {
      for (Eigen::Index j = 0; j < P.cols(); ++j) o.P.push_back(P(i, j));  // row-major
    }
    try {
      ArcController c(s.system, h, o);
      ADD_FAILURE() << what << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_THAT(e.what(), HasSubstr("P ")) << what;
    }
  };
  expect_p_rejected(Eigen::MatrixXd::Constant(1, 1, -1.0), 1, "P = -1");
  expect_p_rejected(Eigen::MatrixXd::Zero(1, 1), 1, "P = 0");
  expect_p_rejected(Eigen::MatrixXd::Constant(1, 1, nan), 1, "P = NaN");
  Eigen::MatrixXd nonsymmetric(2, 2);
  nonsymmetric << 2, 1, 0, 2;
  expect_p_rejected(nonsymmetric, 2, "non-symmetric P");
  Eigen::MatrixXd indefinite(2, 2);
  indefinite << 1, 2, 2, 1;
  expect_p_rejected(indefinite, 2, "indefinite P");
  expect_p_rejected(Eigen::MatrixXd::Identity(2, 2), 1, "2 × 2 P for h = 1");
  // Valid P is accepted.
  ArcController::Options ok;
  ok.P = {2.0};
  EXPECT_NO_THROW(ArcController(s.system, 1, ok));
}

}  // namespace
}  // namespace tunebench
