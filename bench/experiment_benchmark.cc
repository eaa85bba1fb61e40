// Cost of one closed-loop experiment (docs/simulation.md) — the unit every tuner pays in.
//
//   BM_CanonicalExperiment    the library: PaperScenario(), RobustController, ρ = [40, 0.1],
//                             default SimulationOptions (digital ZOH, RK4 one step per sample)
//   BM_HandWrittenScalarLoop  the same computation as a plain scalar C++ loop: the yardstick the
//                             library's overhead is measured against (its final y is checked
//                             against the library's trace in the set-up, so the comparison is
//                             of the same numbers)
//   BM_Dopri5Experiment       digital ZOH, dopri5 with error control (the accuracy reference)
//   BM_ContinuousExperiment   the law evaluated inside the right-hand side, RK4
//   BM_ArcExperiment          PaperScenario(), ArcController at the docs/arc.md default gains (its one
//                             state α̂ forward-Euler-updated per sample), default SimulationOptions:
//                             the baseline's cost next to BM_CanonicalExperiment's
//
// Each reports experiments/s and samples/s. Trace buffers are reused across iterations, as a
// tuner reuses them across experiments.
#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "lib/control/arc_controller.h"
#include "lib/control/robust_controller.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "lib/sim/trace.h"

namespace tunebench {
namespace {

constexpr double kKp = 40.0;  // the paper's initial gains ρ0 = [kP, kD]
constexpr double kKd = 0.1;

void SetRateCounters(benchmark::State& state, int samples_per_experiment) {
  const double experiments = static_cast<double>(state.iterations());
  state.counters["experiments/s"] = benchmark::Counter(experiments, benchmark::Counter::kIsRate);
  state.counters["samples/s"] =
      benchmark::Counter(experiments * samples_per_experiment, benchmark::Counter::kIsRate);
}

// Times `experiment` at `input` into a reused trace (sized once, outside the timed loop).
void TimeExperiment(benchmark::State& state, const Experiment& experiment,
                    const ExperimentInput& input) {
  Trace trace;
  experiment.Run(input, &trace);
  if (!trace.status.ok()) {
    state.SkipWithError(("experiment failed: " + trace.status.message).c_str());
    return;
  }
  for (auto _ : state) {
    experiment.Run(input, &trace);
    double final_y = trace.y(trace.num_samples - 1, 0);
    benchmark::DoNotOptimize(final_y);
    benchmark::DoNotOptimize(trace);
  }
  SetRateCounters(state, experiment.num_samples());
}

// Runs PaperScenario() with the robust controller at ρ0 under `options`.
void RunLibraryExperiment(benchmark::State& state, const SimulationOptions& options) {
  const Scenario scenario = PaperScenario();
  const Experiment experiment(scenario, std::make_shared<RobustController>(scenario.system),
                              options);
  ExperimentInput input;
  input.gains = GainVector(2);
  input.gains << kKp, kKd;
  TimeExperiment(state, experiment, input);
}

void BM_CanonicalExperiment(benchmark::State& state) {
  RunLibraryExperiment(state, SimulationOptions{});
}
BENCHMARK(BM_CanonicalExperiment)->Unit(benchmark::kMillisecond);

void BM_Dopri5Experiment(benchmark::State& state) {
  SimulationOptions options;
  options.integrator = IntegratorKind::kDopri5;
  RunLibraryExperiment(state, options);
}
BENCHMARK(BM_Dopri5Experiment)->Unit(benchmark::kMillisecond);

void BM_ContinuousExperiment(benchmark::State& state) {
  SimulationOptions options;
  options.mode = ControlMode::kContinuous;
  RunLibraryExperiment(state, options);
}
BENCHMARK(BM_ContinuousExperiment)->Unit(benchmark::kMillisecond);

// The ARC baseline at its default gains [κ, k1, k2, ε] in the canonical set-up: digital ZOH,
// RK4 one step per sample.
void BM_ArcExperiment(benchmark::State& state) {
  const Scenario scenario = PaperScenario();
  const auto arc = std::make_shared<ArcController>(
      scenario.system, scenario.constraint->num_constraints(), ArcController::Options{});
  const Experiment experiment(scenario, arc, SimulationOptions{});
  ExperimentInput input;
  input.gains = arc->DefaultGains();
  TimeExperiment(state, experiment, input);
}
BENCHMARK(BM_ArcExperiment)->Unit(benchmark::kMillisecond);

// ---------------------------------------------------------------------------------------------
// The yardstick: the canonical experiment written out by hand for this one plant.
//
// Two-link manipulator (docs/model.md) with l1 = 1, l2 = 2, g = 9.8, true masses
// m1 = 1 + 0.1 sin(t/2), m2 = 0.5 + 0.05 cos(t/2), nominal masses 1 and 0.5 in the controller;
// constraint θ1 + θ2 = 0 (A = [1 1], c = b = 0); K = Aᵀ (A M̄⁻¹ Aᵀ)⁻¹, μ1 = K (b − A M̄⁻¹ Q̄),
// w = kP (0 − β1) + kD (0 − β2), τ = μ1 + K w held over each sample; classic RK4, one step of
// T per sample, with odeint's coefficients and stage times (t + c·T) so the results agree to
// rounding. Every signal the library records goes into preallocated arrays.

struct HandWrittenRecord {
  explicit HandWrittenRecord(int N)
      : t(N), q(2 * N), qdot(2 * N), tau(2 * N), mu1(2 * N), mu2(2 * N), y(N), ydot(N), r(N),
        w(N) {}
  std::vector<double> t, q, qdot, tau, mu1, mu2, y, ydot, r, w;  // sample-major, n = m = 2
};

constexpr double kL1 = 1.0, kL2 = 2.0, kG = 9.8;

// M(q) and Q(q, q̇) of the manipulator for masses m1, m2.
inline void ManipulatorDynamics(double m1, double m2, double th1, double th2, double w1,
                                double w2, double* M11, double* M12, double* M22, double* Q1,
                                double* Q2) {
  const double c1 = std::cos(th1), s1 = std::sin(th1);
  const double c2 = std::cos(th2), s2 = std::sin(th2);
  const double c12 = c1 * c2 - s1 * s2;
  const double m22 = kL2 * kL2 * m2;
  *M11 = m22 + 2.0 * kL1 * kL2 * m2 * c2 + kL1 * kL1 * (m1 + m2);
  *M12 = m22 + kL1 * kL2 * m2 * c2;
  *M22 = m22;
  const double hh = m2 * kL1 * kL2 * s2;
  const double gravity2 = m2 * kL2 * kG * c12;
  *Q1 = hh * w2 * w2 + 2.0 * hh * w1 * w2 - gravity2 - (m1 + m2) * kL1 * kG * c1;
  *Q2 = -hh * w1 * w1 - gravity2;
}

// dx/dt of the plant under the held torque (tau1, tau2); x = [θ1, θ2, θ̇1, θ̇2].
inline void PlantRhs(const double x[4], double t, double tau1, double tau2, double dxdt[4]) {
  const double m1 = 1.0 + 0.1 * std::sin(0.5 * t);
  const double m2 = 0.5 + 0.05 * std::cos(0.5 * t);
  double M11, M12, M22, Q1, Q2;
  ManipulatorDynamics(m1, m2, x[0], x[1], x[2], x[3], &M11, &M12, &M22, &Q1, &Q2);
  Q1 += tau1;
  Q2 += tau2;
  const double s = 1.0 / (M11 * M22 - M12 * M12);
  dxdt[0] = x[2];
  dxdt[1] = x[3];
  dxdt[2] = (M22 * Q1 - M12 * Q2) * s;
  dxdt[3] = (M11 * Q2 - M12 * Q1) * s;
}

void HandWrittenExperiment(int N, double T, double kp, double kd, HandWrittenRecord* rec) {
  double x[4] = {0.15, -0.2, 0.0, 0.0};
  const double a_half = 0.5 * T, b_sixth = (1.0 / 6.0) * T, b_third = (1.0 / 3.0) * T;
  for (int k = 0; k < N; ++k) {
    const double t = k * T;
    const double th1 = x[0], th2 = x[1], w1 = x[2], w2 = x[3];
    // Measurements β1 = θ1 + θ2, β2 = θ̇1 + θ̇2 (noise-free; r = ṙ = 0).
    const double y = th1 + th2;
    const double ydot = w1 + w2;
    // Udwadia–Kalaba terms on the nominal model.
    double M11, M12, M22, Q1, Q2;
    ManipulatorDynamics(1.0, 0.5, th1, th2, w1, w2, &M11, &M12, &M22, &Q1, &Q2);
    const double s = 1.0 / (M11 * M22 - M12 * M12);
    const double Mi11 = M22 * s, Mi12 = -M12 * s, Mi22 = M11 * s;
    const double X1 = Mi11 + Mi12, X2 = Mi12 + Mi22;  // M̄⁻¹ Aᵀ
    const double G = X1 + X2;                         // A M̄⁻¹ Aᵀ
    const double K = 1.0 / G;                         // both entries of K = Aᵀ G⁻¹
    const double rhs = 0.0 - (X1 * Q1 + X2 * Q2);     // b − A M̄⁻¹ Q̄
    const double mu1 = K * rhs;
    const double w = kp * (0.0 - y) + kd * (0.0 - ydot);
    const double mu2 = K * w;
    const double tau = mu1 + mu2;

    rec->t[k] = t;
    rec->q[2 * k] = th1;
    rec->q[2 * k + 1] = th2;
    rec->qdot[2 * k] = w1;
    rec->qdot[2 * k + 1] = w2;
    rec->tau[2 * k] = rec->tau[2 * k + 1] = tau;
    rec->mu1[2 * k] = rec->mu1[2 * k + 1] = mu1;
    rec->mu2[2 * k] = rec->mu2[2 * k + 1] = mu2;
    rec->y[k] = y;
    rec->ydot[k] = ydot;
    rec->r[k] = 0.0;
    rec->w[k] = w;

    // Classic RK4 over [t, t + T] with τ held.
    double k1[4], k2[4], k3[4], k4[4], xt[4];
    PlantRhs(x, t, tau, tau, k1);
    for (int i = 0; i < 4; ++i) xt[i] = x[i] + a_half * k1[i];
    PlantRhs(xt, t + 0.5 * T, tau, tau, k2);
    for (int i = 0; i < 4; ++i) xt[i] = x[i] + a_half * k2[i];
    PlantRhs(xt, t + 0.5 * T, tau, tau, k3);
    for (int i = 0; i < 4; ++i) xt[i] = x[i] + T * k3[i];
    PlantRhs(xt, t + 1.0 * T, tau, tau, k4);
    for (int i = 0; i < 4; ++i) {
      x[i] = x[i] + b_sixth * k1[i] + b_third * k2[i] + b_third * k3[i] + b_sixth * k4[i];
    }
  }
}

void BM_HandWrittenScalarLoop(benchmark::State& state) {
  const SimulationOptions options;
  const int N = NumSamples(4.0 * std::numbers::pi, options.sample_time);
  HandWrittenRecord record(N);

  // Honesty check: the hand-written loop must compute what the library computes.
  const Scenario scenario = PaperScenario();
  const Experiment experiment(scenario, std::make_shared<RobustController>(scenario.system),
                              options);
  ExperimentInput input;
  input.gains = GainVector(2);
  input.gains << kKp, kKd;
  Trace trace;
  experiment.Run(input, &trace);
  HandWrittenExperiment(N, options.sample_time, kKp, kKd, &record);
  if (!trace.status.ok() || trace.num_samples != N) {
    state.SkipWithError("the library's canonical experiment did not complete N samples");
    return;
  }
  const double difference = std::abs(record.y[N - 1] - trace.y(N - 1, 0));
  if (!(difference <= 1e-12)) {
    state.SkipWithError(fmt::format("hand-written loop disagrees with the library: final y "
                                    "{:.17g} vs {:.17g} (|difference| = {:.3g} > 1e-12)",
                                    record.y[N - 1], trace.y(N - 1, 0), difference)
                            .c_str());
    return;
  }

  for (auto _ : state) {
    HandWrittenExperiment(N, options.sample_time, kKp, kKd, &record);
    double final_y = record.y[N - 1];
    benchmark::DoNotOptimize(final_y);
    benchmark::DoNotOptimize(record);
  }
  SetRateCounters(state, N);
}
BENCHMARK(BM_HandWrittenScalarLoop)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace tunebench
