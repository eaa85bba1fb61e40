// Cost of one closed-loop experiment (docs/simulation.md) — the unit every tuner pays in — and
// of the batches and studies built on it. Results: bench/RESULTS.md.
//
//   BM_CanonicalExperiment     the library as tuners use it: PaperScenario(), RobustController,
//                              ρ = [40, 0.1], default SimulationOptions (digital ZOH, RK4 one
//                              step per sample, the fused loop), the tuning trace (y, w, τ);
//                              Arg = 1/T: 1000 (the default), 2000, 10000
//   BM_CanonicalExperimentFullRecording   the same with every signal recorded (trace CSVs)
//   BM_CanonicalExperimentGeneralLoop     the same through the general loop (fused_loop = false),
//                              full recording: the code path before the fused loop
//   BM_HandWrittenScalarLoop   the same computation as a plain scalar C++ loop recording every
//                              signal: the first yardstick (its final y is checked against the
//                              library's trace in the set-up)
//   BM_HandOptimisedLoop       the second yardstick: the same numbers with sincos, cos(θ1+θ2) by
//                              angle addition, the mass sinusoids at t_k and t_k + T/2 tabulated
//                              once per experiment shape, and only y and w recorded (what J
//                              needs); its J is checked against the library's to 1e-12
//   BM_Dopri5Experiment        digital ZOH, dopri5 with error control (the accuracy reference)
//   BM_ContinuousExperiment    the law evaluated inside the right-hand side, RK4
//   BM_ArcExperiment           PaperScenario(), ArcController at the docs/arc.md default gains (its
//                              one state α̂ forward-Euler-updated per sample), default options,
//                              tuning trace: the baseline's cost next to BM_CanonicalExperiment's
//   BM_ProblemExperiment       one experiment of a suite problem at its ρ0 (2, 4, 4, 6 gains)
//   BM_Batch                   64 canonical experiments through RunBatchCostParts on 1 and 2
//                              threads (wall time; experiments/s)
//   BM_Landscape               ComputeLandscape, 40 × 40 grid + polish, on 1 and 2 threads
//                              (wall time; bit-identical to 1 thread, checked in the set-up)
//   BM_IftIteration            one IFT iteration on the paper's problem (2 experiments and the
//                              gradient estimate), and BM_IftGradientEstimate the estimate alone
//
// Each experiment benchmark reports experiments/s and samples/s. Trace buffers are reused across
// iterations, as a tuner reuses them across experiments. Compare ratios of one run only
// (interleaved, --benchmark_repetitions=7, medians): the machine is shared.
#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <fmt/format.h>

#include "experiments/setup/setup.h"
#include "experiments/suite/landscape.h"
#include "experiments/suite/problems.h"
#include "lib/control/arc_controller.h"
#include "lib/control/robust_controller.h"
#include "lib/model/two_link_manipulator.h"
#include "lib/sim/batch.h"
#include "lib/sim/cost.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "lib/sim/trace.h"
#include "tuners/ift/ift_gradient.h"
#include "tuners/ift/ift_tuner.h"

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

ExperimentInput CanonicalInput(TraceRecording recording) {
  ExperimentInput input;
  input.gains = GainVector(2);
  input.gains << kKp, kKd;
  input.recording = recording;
  return input;
}

// Runs PaperScenario() with the robust controller at ρ0 under `options`.
void RunLibraryExperiment(benchmark::State& state, const SimulationOptions& options,
                          TraceRecording recording) {
  const Scenario scenario = PaperScenario();
  const Experiment experiment(scenario, std::make_shared<RobustController>(scenario.system),
                              options);
  TimeExperiment(state, experiment, CanonicalInput(recording));
}

SimulationOptions WithSampleRate(int per_second) {
  SimulationOptions options;
  options.sample_time = 1.0 / per_second;
  return options;
}

void BM_CanonicalExperiment(benchmark::State& state) {
  RunLibraryExperiment(state, WithSampleRate(static_cast<int>(state.range(0))),
                       TraceRecording::kTuning);
}
BENCHMARK(BM_CanonicalExperiment)->Arg(1000)->Arg(2000)->Arg(10000)->Unit(benchmark::kMillisecond);

void BM_CanonicalExperimentFullRecording(benchmark::State& state) {
  RunLibraryExperiment(state, SimulationOptions{}, TraceRecording::kFull);
}
BENCHMARK(BM_CanonicalExperimentFullRecording)->Unit(benchmark::kMillisecond);

void BM_CanonicalExperimentGeneralLoop(benchmark::State& state) {
  SimulationOptions options;
  options.fused_loop = false;
  RunLibraryExperiment(state, options, TraceRecording::kFull);
}
BENCHMARK(BM_CanonicalExperimentGeneralLoop)->Unit(benchmark::kMillisecond);

void BM_Dopri5Experiment(benchmark::State& state) {
  SimulationOptions options;
  options.integrator = IntegratorKind::kDopri5;
  RunLibraryExperiment(state, options, TraceRecording::kTuning);
}
BENCHMARK(BM_Dopri5Experiment)->Unit(benchmark::kMillisecond);

void BM_ContinuousExperiment(benchmark::State& state) {
  SimulationOptions options;
  options.mode = ControlMode::kContinuous;
  RunLibraryExperiment(state, options, TraceRecording::kTuning);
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
  input.recording = state.range(0) == 0 ? TraceRecording::kTuning : TraceRecording::kFull;
  TimeExperiment(state, experiment, input);
}
BENCHMARK(BM_ArcExperiment)->Arg(0)->Arg(1)->ArgName("full")->Unit(benchmark::kMillisecond);

// One noise-free experiment of suite problem `name` (instance 1) at its ρ0: how the cost grows
// with the number of gains (and h).
const char* const kProblems[] = {"paper", "swinging-link", "arc", "arc-swinging-5-bound"};

void BM_ProblemExperiment(benchmark::State& state) {
  const char* name = kProblems[state.range(0)];
  const StudySetup setup = BuildSetup(InstanceConfig(FindProblem(name), 1));
  ExperimentInput input;
  input.gains = setup.gains.all_gains;
  input.recording = TraceRecording::kTuning;
  state.SetLabel(fmt::format("{} ({} gains)", name, setup.gains.size()));
  TimeExperiment(state, *setup.clean_experiment, input);
}
BENCHMARK(BM_ProblemExperiment)->DenseRange(0, 3)->Unit(benchmark::kMillisecond);

// 64 canonical experiments at different gains in one batch: experiments/s on 1 and 2 threads.
void BM_Batch(benchmark::State& state) {
  const Scenario scenario = PaperScenario();
  const Experiment experiment(scenario, std::make_shared<RobustController>(scenario.system),
                              SimulationOptions{});
  std::vector<ExperimentInput> inputs(64, CanonicalInput(TraceRecording::kTuning));
  for (std::size_t i = 0; i < inputs.size(); ++i) {
    inputs[i].gains << kKp * (1.0 + 0.01 * static_cast<double>(i)), kKd;
  }
  const int threads = static_cast<int>(state.range(0));
  const std::vector<CostParts> reference = RunBatchCostParts(experiment, inputs, 1);
  if (threads != 1) {
    const std::vector<CostParts> parts = RunBatchCostParts(experiment, inputs, threads);
    for (std::size_t i = 0; i < inputs.size(); ++i) {
      if (parts[i].tracking != reference[i].tracking || parts[i].effort != reference[i].effort) {
        state.SkipWithError("the batch on several threads differs from one thread");
        return;
      }
    }
  }
  for (auto _ : state) {
    std::vector<CostParts> parts = RunBatchCostParts(experiment, inputs, threads);
    benchmark::DoNotOptimize(parts);
  }
  state.counters["experiments/s"] = benchmark::Counter(
      static_cast<double>(state.iterations() * inputs.size()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Batch)->Arg(1)->Arg(2)->ArgName("threads")->UseRealTime()->Unit(benchmark::kMillisecond);

// The landscape of the paper's problem on the reproduction's 40 × 40 grid with its polish.
void BM_Landscape(benchmark::State& state) {
  static const StudySetup setup = BuildSetup(Config{});
  const int threads = static_cast<int>(state.range(0));
  constexpr int kPoints = 40;  // the reproduction's landscape
  auto compute = [&](int t) {
    return ComputeLandscape(*setup.clean_runner, setup.lambda.value, setup.gains.box, kPoints, t);
  };
  static const Landscape reference = compute(1);
  const Landscape check = compute(threads);
  bool same = check.best_J == reference.best_J && check.best_rho == reference.best_rho &&
              check.experiments == reference.experiments;
  for (std::size_t i = 0; i < reference.grid.size(); ++i) {
    same = same && check.grid[i].J == reference.grid[i].J;
  }
  if (!same) {
    state.SkipWithError("the landscape on several threads differs from one thread");
    return;
  }
  for (auto _ : state) {
    Landscape land = compute(threads);
    benchmark::DoNotOptimize(land);
  }
  state.counters["experiments"] = reference.experiments;
  state.counters["experiments/s"] = benchmark::Counter(
      static_cast<double>(state.iterations()) * reference.experiments, benchmark::Counter::kIsRate);
}
BENCHMARK(BM_Landscape)->Arg(1)->Arg(2)->ArgName("threads")->UseRealTime()->Unit(benchmark::kMillisecond);

// One IFT iteration on the paper's problem: experiment 1 at ρ, experiment 2 with r = −s y¹ and
// the Gauss–Newton estimate (the tuner's own bookkeeping aside), tuning traces as a Problem
// hands them out.
struct IftFixture {
  StudySetup setup = BuildSetup(Config{});
  GainVector rho = setup.gains.initial;
  double s = setup.config.tuner.options.Table<IftTuner::Options>("ift").injection_scale;
};

void BM_IftIteration(benchmark::State& state) {
  static const IftFixture f;
  Trace e1, e2;
  Eigen::MatrixXd reference;
  ExperimentInput input;
  input.gains = f.rho;
  input.recording = TraceRecording::kTuning;
  for (auto _ : state) {
    input.reference = nullptr;
    f.setup.clean_runner->Run(input, &e1);
    reference = -f.s * e1.y;
    input.reference = &reference;
    f.setup.clean_runner->Run(input, &e2);
    const IftGradientEstimate est = EstimateIftGradient(e1, e2, e1, f.rho, f.setup.lambda.value,
                                                        f.s, IftGradientVariant::kCorrected);
    benchmark::DoNotOptimize(est);
  }
}
BENCHMARK(BM_IftIteration)->Unit(benchmark::kMillisecond);

void BM_IftGradientEstimate(benchmark::State& state) {
  static const IftFixture f;
  Trace e1, e2;
  ExperimentInput input;
  input.gains = f.rho;
  input.recording = TraceRecording::kTuning;
  f.setup.clean_runner->Run(input, &e1);
  const Eigen::MatrixXd reference = -f.s * e1.y;
  input.reference = &reference;
  f.setup.clean_runner->Run(input, &e2);
  for (auto _ : state) {
    const IftGradientEstimate est = EstimateIftGradient(e1, e2, e1, f.rho, f.setup.lambda.value,
                                                        f.s, IftGradientVariant::kCorrected);
    benchmark::DoNotOptimize(est);
  }
}
BENCHMARK(BM_IftGradientEstimate)->Unit(benchmark::kMillisecond);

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


// ---------------------------------------------------------------------------------------------
// The second yardstick: the canonical experiment hand-optimised. The same ZOH + RK4 numbers (to
// rounding) with sincos for each angle, cos(θ1+θ2) by angle addition, the mass sinusoids at t_k
// and t_k + T/2 tabulated once per experiment shape (t_k + T reads t_{k+1}'s entry, one rounding
// of the time away from the library's t_k + T), and only y and w recorded, which is all J needs.

struct MassTable {
  MassTable(int N, double T) : m1(N + 1), m2(N + 1), m1_half(N), m2_half(N) {
    for (int k = 0; k <= N; ++k) {
      const double t = k * T;
      m1[k] = 1.0 + 0.1 * std::sin(0.5 * t);
      m2[k] = 0.5 + 0.05 * std::cos(0.5 * t);
      if (k < N) {
        m1_half[k] = 1.0 + 0.1 * std::sin(0.5 * (t + 0.5 * T));
        m2_half[k] = 0.5 + 0.05 * std::cos(0.5 * (t + 0.5 * T));
      }
    }
  }
  std::vector<double> m1, m2, m1_half, m2_half;
};

// q̈ of the plant for masses m1, m2 at the angles of (c1, s1, c2, s2), under τ on both joints.
inline void HandOptimisedAcceleration(double m1, double m2, double c1, double s1, double c2,
                                      double s2, double w1, double w2, double tau, double* a1,
                                      double* a2) {
  const double c12 = c1 * c2 - s1 * s2;
  const double m22 = kL2 * kL2 * m2;
  const double M11 = m22 + 2.0 * kL1 * kL2 * m2 * c2 + kL1 * kL1 * (m1 + m2);
  const double M12 = m22 + kL1 * kL2 * m2 * c2;
  const double hh = m2 * kL1 * kL2 * s2;
  const double gravity2 = m2 * kL2 * kG * c12;
  const double Q1 = hh * w2 * w2 + 2.0 * hh * w1 * w2 - gravity2 - (m1 + m2) * kL1 * kG * c1 + tau;
  const double Q2 = (-hh * w1 * w1 - gravity2) + tau;
  const double s = 1.0 / (M11 * m22 - M12 * M12);
  *a1 = (m22 * Q1 - M12 * Q2) * s;
  *a2 = (M11 * Q2 - M12 * Q1) * s;
}

void HandOptimisedExperiment(const MassTable& masses, int N, double T, double kp, double kd,
                             double* y_out, double* w_out) {
  double th1 = 0.15, th2 = -0.2, w1 = 0.0, w2 = 0.0;
  const double h2 = 0.5 * T, h6 = (1.0 / 6.0) * T, h3 = (1.0 / 3.0) * T;
  for (int k = 0; k < N; ++k) {
    double s1, c1, s2, c2;
    TwoLinkManipulator::SinCos(th1, &s1, &c1);
    TwoLinkManipulator::SinCos(th2, &s2, &c2);
    const double y = th1 + th2, ydot = w1 + w2;
    // Udwadia–Kalaba on the nominal model (m1 = 1, m2 = 0.5), A = [1 1]:
    // K = Aᵀ/g with g = A M̄⁻¹ Aᵀ, μ1 = −K A M̄⁻¹ Q̄, τ = μ1 + K w.
    const double c12 = c1 * c2 - s1 * s2;
    const double m22 = kL2 * kL2 * 0.5;
    const double M11 = m22 + 2.0 * kL1 * kL2 * 0.5 * c2 + kL1 * kL1 * 1.5;
    const double M12 = m22 + kL1 * kL2 * 0.5 * c2;
    const double hh = 0.5 * kL1 * kL2 * s2;
    const double gravity2 = 0.5 * kL2 * kG * c12;
    const double Q1 = hh * w2 * w2 + 2.0 * hh * w1 * w2 - gravity2 - 1.5 * kL1 * kG * c1;
    const double Q2 = -hh * w1 * w1 - gravity2;
    const double inv_det = 1.0 / (M11 * m22 - M12 * M12);
    const double X1 = m22 * inv_det - M12 * inv_det, X2 = M11 * inv_det - M12 * inv_det;  // M̄⁻¹ Aᵀ
    const double K = 1.0 / (X1 + X2);
    const double w = kp * (0.0 - y) + kd * (0.0 - ydot);
    const double tau = K * (0.0 - (X1 * Q1 + X2 * Q2)) + K * w;
    y_out[k] = y;
    w_out[k] = w;

    double a1, a2, b1, b2, d1, d2, e1, e2;
    HandOptimisedAcceleration(masses.m1[k], masses.m2[k], c1, s1, c2, s2, w1, w2, tau, &a1, &a2);
    const double v1 = w1 + h2 * a1, v2 = w2 + h2 * a2;  // stage 2
    TwoLinkManipulator::SinCos(th1 + h2 * w1, &s1, &c1);
    TwoLinkManipulator::SinCos(th2 + h2 * w2, &s2, &c2);
    HandOptimisedAcceleration(masses.m1_half[k], masses.m2_half[k], c1, s1, c2, s2, v1, v2, tau,
                              &b1, &b2);
    const double u1 = w1 + h2 * b1, u2 = w2 + h2 * b2;  // stage 3
    TwoLinkManipulator::SinCos(th1 + h2 * v1, &s1, &c1);
    TwoLinkManipulator::SinCos(th2 + h2 * v2, &s2, &c2);
    HandOptimisedAcceleration(masses.m1_half[k], masses.m2_half[k], c1, s1, c2, s2, u1, u2, tau,
                              &d1, &d2);
    const double z1 = w1 + T * d1, z2 = w2 + T * d2;  // stage 4, at t_{k+1}'s masses
    TwoLinkManipulator::SinCos(th1 + T * u1, &s1, &c1);
    TwoLinkManipulator::SinCos(th2 + T * u2, &s2, &c2);
    HandOptimisedAcceleration(masses.m1[k + 1], masses.m2[k + 1], c1, s1, c2, s2, z1, z2, tau,
                              &e1, &e2);
    th1 = th1 + h6 * w1 + h3 * v1 + h3 * u1 + h6 * z1;
    th2 = th2 + h6 * w2 + h3 * v2 + h3 * u2 + h6 * z2;
    w1 = w1 + h6 * a1 + h3 * b1 + h3 * d1 + h6 * e1;
    w2 = w2 + h6 * a2 + h3 * b2 + h3 * d2 + h6 * e2;
  }
}

void BM_HandOptimisedLoop(benchmark::State& state) {
  const SimulationOptions options;
  const double T = options.sample_time;
  const int N = NumSamples(4.0 * std::numbers::pi, T);
  const MassTable masses(N, T);  // once per experiment shape, outside the timing
  std::vector<double> y(N), w(N);

  // Honesty check: J (its two parts) must be the library's to 1e-12.
  const Scenario scenario = PaperScenario();
  const Experiment experiment(scenario, std::make_shared<RobustController>(scenario.system),
                              options);
  const Trace trace = experiment.Run(CanonicalInput(TraceRecording::kTuning));
  HandOptimisedExperiment(masses, N, T, kKp, kKd, y.data(), w.data());
  const CostParts library = ComputeCostParts(trace);
  const double scale = 1.0 / (2.0 * N);
  const CostParts hand{scale * Eigen::Map<const Eigen::VectorXd>(y.data(), N).squaredNorm(),
                       scale * Eigen::Map<const Eigen::VectorXd>(w.data(), N).squaredNorm()};
  const double worst = std::max(std::abs(hand.tracking - library.tracking) / library.tracking,
                                std::abs(hand.effort - library.effort) / library.effort);
  if (!trace.status.ok() || !(worst <= 1e-12)) {
    state.SkipWithError(fmt::format("the hand-optimised loop disagrees with the library: J parts "
                                    "{:.17g}, {:.17g} vs {:.17g}, {:.17g} (relative {:.3g} > 1e-12)",
                                    hand.tracking, hand.effort, library.tracking, library.effort,
                                    worst)
                            .c_str());
    return;
  }
  state.counters["J rel. diff"] = worst;

  for (auto _ : state) {
    HandOptimisedExperiment(masses, N, T, kKp, kKd, y.data(), w.data());
    double final_y = y[N - 1];
    benchmark::DoNotOptimize(final_y);
    benchmark::DoNotOptimize(y.data());
    benchmark::DoNotOptimize(w.data());
  }
  SetRateCounters(state, N);
}
BENCHMARK(BM_HandOptimisedLoop)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace tunebench
