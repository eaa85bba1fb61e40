// The fused loop: digital RK4 on a planar two-link arm (fused_two_link.h).
//
// The general loop (experiment.cc) pays, per sample, for five virtual calls into the system,
// bounded-size Eigen vectors between them, a thread-local trigonometry memo, a lookup of every
// stage time in the parameter table and odeint's generic stepper. For a system that declares a
// planar two-link arm this loop does the same arithmetic with none of that: the cos/sin of each
// stage's q are computed once and shared by the plant and the controller's nominal model
// (TwoLinkManipulator::DynamicsFromTrig, the formulas' one implementation), the stage parameters
// are read by slot, the RK4 step is written out with odeint's coefficients and operation order,
// and for θ1 + θ2 = 0 the robust, nominal and ARC laws are written out operation by operation as
// their Compute() evaluates them. Every other task or controller goes through its Compute()
// (FusedGenericLaw). The results are bit-identical to the general loop
// (tests/performance_paths_test.cc), so SimulationOptions::fused_loop changes the speed only.
//
// What runs is chosen once per Experiment (MakeFusedTwoLinkLoop, at the end of this file) from
// what the components declare through MechanicalSystem::planar_two_link_arm,
// Constraint::linear_form and Controller::law_description, never from their concrete types: a
// component that declares nothing takes the general loop or the generic law.
#include "lib/sim/fused_two_link.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <utility>

#include "lib/core/random.h"
#include "lib/model/two_link_manipulator.h"
#include "lib/sim/experiment_internal.h"

namespace tunebench {
namespace {

using Trig = TwoLinkManipulator::Trig;

// What the loop runs, chosen from the components' declarations (MakeFusedTwoLinkLoop, PlanLaw).
struct FusedPlan {
  enum class Law {
    kGeneric,  // constraint->Evaluate and controller->Compute, as in the general loop
    kRobust,   // ControlLawDescription::Kind::kRobust on θ1 + θ2 = 0 (h = 1), written out
    kNominal,  // kNominal on θ1 + θ2 = 0
    kArc,      // kArc on θ1 + θ2 = 0
  };
  Law law = Law::kGeneric;
  TwoLinkManipulator plant;  // the scenario's arm (its masses come from the parameter table)
  TwoLinkManipulator model;  // the controller's nominal model (written-out laws)
  double m1_nominal = 0.0, m2_nominal = 0.0;  // its nominal parameters
  double rank_tolerance = 0.0;                // its Udwadia–Kalaba rank check
  bool arc_tune_P = false;                    // ARC: P = diag(ρ_5) instead of arc_P
  double arc_P = 1.0;
};

// What a law gives for one sample (h ≤ kMaxConstraints, m = n = 2).
struct FusedSample {
  double y[kMaxConstraints], ydot[kMaxConstraints], r[kMaxConstraints], rdot[kMaxConstraints];
  double w[kMaxConstraints];
  double tau[2], mu1[2], mu2[2];
  double zdot[kMaxControllerStates];
};

// The measurement noise and the reference channel, as the general loop applies them.
struct FusedChannels {
  const NoiseOptions* noise;
  Random* rng;
  const Eigen::MatrixXd* reference;  // may be null
  double T;
  double r_prev[kMaxConstraints] = {};

  // v_k (h values) then v'_k (h values).
  void AddNoise(int h, double* y, double* ydot) const {
    if (!noise->enabled()) return;
    for (int i = 0; i < h; ++i) y[i] += noise->sigma_y * rng->Gaussian();
    for (int i = 0; i < h; ++i) ydot[i] += noise->sigma_ydot * rng->Gaussian();
  }
  // r_k and (r_k − r_{k−1})/T with r_{−1} = r_0; zero without a reference.
  void Reference(int k, int h, double* r, double* rdot) {
    for (int i = 0; i < h; ++i) {
      if (reference == nullptr) {
        r[i] = rdot[i] = 0.0;
        continue;
      }
      r[i] = (*reference)(k, i);
      if (k == 0) r_prev[i] = r[i];
      rdot[i] = (r[i] - r_prev[i]) / T;
      r_prev[i] = r[i];
    }
  }
};

// Everything a written-out law reads at one sample.
struct FusedState {
  int k;
  double t;
  const double* x;  // [θ1, θ2, θ̇1, θ̇2]
  const double* z;  // controller state
  const Trig* trig;  // of x[0], x[1]
  const GainVector* gains;
};

// UdwadiaKalaba::Compute → ComputeOneConstraint for the two-link model, h = 1, B = I, with
// A = [1 1], b = 0 (LinkTwoHorizontalConstraint), operation by operation (sums from 0.0 in the
// loops' order, InvertSymmetricPositiveDefinite's closed form).
struct FusedUkTerms {
  double M00, M01, M11, Q0, Q1;   // M̄, Q̄
  double i00, i01, i10, i11;      // M̄⁻¹
  double K0, K1, mu1_0, mu1_1;
};
inline bool FusedUdwadiaKalaba(const FusedPlan& plan, const FusedState& s, FusedUkTerms* u) {
  plan.model.DynamicsFromTrig(*s.trig, s.x[2], s.x[3], plan.m1_nominal, plan.m2_nominal, &u->M00,
                               &u->M01, &u->M11, &u->Q0, &u->Q1);
  constexpr double A0 = 1.0, A1 = 1.0, b0 = 0.0;
  const double a = u->M00, b = u->M01, d = u->M11;
  const double det = a * d - b * b;
  if (!(a > 0) || !(det > 0)) return false;
  const double si = 1.0 / det;
  u->i00 = d * si;
  u->i01 = -b * si;
  u->i10 = -b * si;
  u->i11 = a * si;
  double X0 = 0.0, X1 = 0.0, g = 0.0, a_squared = 0.0, trace = 0.0;
  X0 += u->i00 * A0;
  X0 += u->i01 * A1;
  g += A0 * X0;
  a_squared += A0 * A0;
  trace += u->M00;
  X1 += u->i10 * A0;
  X1 += u->i11 * A1;
  g += A1 * X1;
  a_squared += A1 * A1;
  trace += u->M11;
  const double scale = a_squared / trace;
  const double tol = plan.rank_tolerance;
  if (!(g > tol * tol * scale) || !std::isfinite(g)) return false;
  const double g_inv = 1.0 / g;
  double XQ = 0.0;
  XQ += X0 * u->Q0;
  XQ += X1 * u->Q1;
  const double rhs = b0 - XQ;
  u->K0 = A0 * g_inv;
  u->K1 = A1 * g_inv;
  u->mu1_0 = u->K0 * rhs;
  u->mu1_1 = u->K1 * rhs;
  return true;
}

// β1 = f = θ1 + θ2 and β2 = A q̇ − c = θ̇1 + θ̇2 − 0 (LinkTwoHorizontalConstraint, then the
// general loop's Eigen product of the 1 × 2 A with q̇), noise, the reference.
inline void FusedHorizontalMeasure(const FusedState& s, FusedChannels* ch, FusedSample* out) {
  out->y[0] = s.x[0] + s.x[1];
  out->ydot[0] = (1.0 * s.x[2] + 1.0 * s.x[3]) - 0.0;
  ch->AddNoise(1, out->y, out->ydot);
  ch->Reference(s.k, 1, out->r, out->rdot);
}

// RobustController::Compute for h = 1: w = kP (r − y) + kD (ṙ − ẏ), μ2 = K w, τ = μ1 + μ2.
struct FusedRobustLaw {
  bool operator()(const FusedPlan& plan, const FusedState& s, FusedChannels* ch,
                  FusedSample* out) const {
    FusedHorizontalMeasure(s, ch, out);
    FusedUkTerms u;
    if (!FusedUdwadiaKalaba(plan, s, &u)) return false;
    const double kp = (*s.gains)[0], kd = (*s.gains)[1];
    const double w = kp * (out->r[0] - out->y[0]) + kd * (out->rdot[0] - out->ydot[0]);
    out->w[0] = w;
    double Kw0 = 0.0, Kw1 = 0.0;
    Kw0 += u.K0 * w;
    Kw1 += u.K1 * w;
    out->mu1[0] = u.mu1_0;
    out->mu1[1] = u.mu1_1;
    out->mu2[0] = Kw0;
    out->mu2[1] = Kw1;
    out->tau[0] = u.mu1_0 + Kw0;
    out->tau[1] = u.mu1_1 + Kw1;
    return true;
  }
};

// NominalController::Compute: τ = μ1, w = 0.
struct FusedNominalLaw {
  bool operator()(const FusedPlan& plan, const FusedState& s, FusedChannels* ch,
                  FusedSample* out) const {
    FusedHorizontalMeasure(s, ch, out);
    FusedUkTerms u;
    if (!FusedUdwadiaKalaba(plan, s, &u)) return false;
    out->w[0] = 0.0;
    out->mu1[0] = out->tau[0] = u.mu1_0;
    out->mu1[1] = out->tau[1] = u.mu1_1;
    out->mu2[0] = out->mu2[1] = 0.0;
    return true;
  }
};

// ArcController::Compute for h = 1 and B = I (arc_controller.cc, in its order of operations).
struct FusedArcLaw {
  bool operator()(const FusedPlan& plan, const FusedState& s, FusedChannels* ch,
                  FusedSample* out) const {
    FusedHorizontalMeasure(s, ch, out);
    FusedUkTerms u;
    if (!FusedUdwadiaKalaba(plan, s, &u)) return false;
    const GainVector& g = *s.gains;
    constexpr double A0 = 1.0, A1 = 1.0;
    const double alpha = s.z[0];
    // v = Aᵀ P β with β = ẏ.
    const double Pb = plan.arc_tune_P ? out->ydot[0] * g[4] : plan.arc_P * out->ydot[0];
    const double v0 = A0 * Pb, v1 = A1 * Pb;
    const double qdot_norm = std::sqrt(s.x[2] * s.x[2] + s.x[3] * s.x[3]);
    const double pi_hat = (1.0 + qdot_norm) * (1.0 + qdot_norm);
    const double pi = alpha * pi_hat;
    const double mu0 = v0 * pi, mu1 = v1 * pi;
    const double mu_norm = std::sqrt(mu0 * mu0 + mu1 * mu1);
    const double kappa = g[0], epsilon = g[3];
    const double gamma = mu_norm > epsilon ? 1.0 / mu_norm : 1.0 / epsilon;
    // p2 + p3 = −M̄ (κ v + γ Π μ)
    const double gamma_pi = gamma * pi;
    const double e0 = kappa * v0 + gamma_pi * mu0, e1 = kappa * v1 + gamma_pi * mu1;
    const double f0 = -(u.M00 * e0 + u.M01 * e1), f1 = -(u.M01 * e0 + u.M11 * e1);
    out->mu1[0] = u.mu1_0;
    out->mu1[1] = u.mu1_1;
    out->mu2[0] = f0;
    out->mu2[1] = f1;
    // w = A M̄⁻¹ μ2
    const double m0 = u.i00 * f0 + u.i01 * f1, m1 = u.i10 * f0 + u.i11 * f1;
    out->w[0] = A0 * m0 + A1 * m1;
    out->tau[0] = u.mu1_0 + f0;
    out->tau[1] = u.mu1_1 + f1;
    out->zdot[0] = g[1] * pi_hat * std::sqrt(v0 * v0 + v1 * v1) - g[2] * alpha;
    return true;
  }
};

// Any task and controller: the general loop's measurement and Compute().
struct FusedGenericLaw {
  FusedGenericLaw(const Constraint* constraint, const Controller* controller)
      : constraint(constraint), controller(controller) {}
  const Constraint* constraint;
  const Controller* controller;
  mutable PositionVector q, qdot;
  mutable ControllerStateVector z;
  mutable ConstraintValues cv;
  mutable ConstraintVector y, ydot, r, rdot, r_prev;
  mutable ControllerOutput out;
  mutable std::string error;

  bool operator()(const FusedPlan& /*plan*/, const FusedState& s, FusedChannels* ch,
                  FusedSample* sample) const {
    const int h = constraint->num_constraints(), nz = controller->num_states();
    UnpackState(s.x, 2, &q, &qdot);
    z.resize(nz);
    for (int i = 0; i < nz; ++i) z[i] = s.z[i];
    constraint->Evaluate(s.t, q, qdot, &cv);
    MeasureConstraint(cv, qdot, *ch->noise, ch->rng, &y, &ydot);
    if (ch->reference != nullptr) {
      ReadReference(*ch->reference, s.k, ch->T, &r_prev, &r, &rdot);
    } else {
      r = ConstraintVector::Zero(h);
      rdot = ConstraintVector::Zero(h);
    }
    const ControllerInput in{s.t, q, qdot, cv, y, ydot, r, rdot, *s.gains, z};
    if (!controller->Compute(in, &out, &error)) return false;
    for (int i = 0; i < h; ++i) {
      sample->y[i] = y[i];
      sample->ydot[i] = ydot[i];
      sample->r[i] = r[i];
      sample->rdot[i] = rdot[i];
      sample->w[i] = out.w[i];
    }
    for (int i = 0; i < 2; ++i) {
      sample->tau[i] = out.tau[i];
      sample->mu1[i] = out.mu1[i];
      sample->mu2[i] = out.mu2[i];
    }
    for (int i = 0; i < nz; ++i) sample->zdot[i] = out.state_derivative[i];
    return true;
  }
};

// Why a written-out law failed at sample k: the general loop's message, from the controller
// itself (it fails at the same sample with the same values; a failure ends the run, so its cost
// does not matter).
std::string MessageFromCompute(const Experiment& e, const FusedState& s, const FusedSample& m) {
  const int h = e.num_constraints(), nz = e.controller().num_states();
  PositionVector q, qdot;
  UnpackState(s.x, 2, &q, &qdot);
  ControllerStateVector z(nz);
  for (int i = 0; i < nz; ++i) z[i] = s.z[i];
  ConstraintValues cv;
  e.scenario().constraint->Evaluate(s.t, q, qdot, &cv);
  ConstraintVector y(h), ydot(h), r(h), rdot(h);
  for (int i = 0; i < h; ++i) {
    y[i] = m.y[i];
    ydot[i] = m.ydot[i];
    r[i] = m.r[i];
    rdot[i] = m.rdot[i];
  }
  ControllerOutput out;
  std::string error;
  const ControllerInput in{s.t, q, qdot, cv, y, ydot, r, rdot, *s.gains, z};
  if (e.controller().Compute(in, &out, &error)) {
    return "the controller's model broke down (the fused loop's check)";
  }
  return error;
}

// Why `law` failed at sample k. The generic law ran Compute() itself and kept its message.
std::string LawFailureMessage(const FusedGenericLaw& law, const Experiment& /*e*/,
                              const FusedState& /*s*/, const FusedSample& /*m*/) {
  return law.error;
}
template <class Law>
std::string LawFailureMessage(const Law& /*law*/, const Experiment& e, const FusedState& s,
                              const FusedSample& m) {
  return MessageFromCompute(e, s, m);
}

// q̈ = M⁻¹ (Q + τ) with the true parameters p (TrueAcceleration → SolveSymmetricPositiveDefiniteSum,
// n = 2) and the digital right-hand side's d = [q̇, q̈].
inline void FusedDerivative(const TwoLinkManipulator& plant, const Trig& trig, const double* x,
                            const double* p, const double* tau, double* d) {
  double M00, M01, M11, Q0, Q1;
  plant.DynamicsFromTrig(trig, x[2], x[3], p[0], p[1], &M00, &M01, &M11, &Q0, &Q1);
  const double a = M00, b = M01, dd = M11;
  const double s = 1.0 / (a * dd - b * b);
  const double v0 = Q0 + tau[0], v1 = Q1 + tau[1];
  d[0] = x[2];
  d[1] = x[3];
  d[2] = (dd * v0 - b * v1) * s;
  d[3] = (a * v1 - b * v0) * s;
}

// odeint's runge_kutta4 written out: its stage coefficients a·dt and weights b·dt, in its
// operation order; its stage times t + c·dt are the table's slots 3k, 3k + 1, 3k + 2.
struct FusedRk4 {
  FusedRk4(const TwoLinkManipulator& plant, const TrueParameterTable& table, double T)
      : plant(plant),
        table(table),
        T(T),
        a_half(0.5 * T),
        a_zero(0.0 * T),
        a_one(1.0 * T),
        b_sixth((1.0 / 6.0) * T),
        b_third((1.0 / 3.0) * T) {}

  // One classic RK4 step of T from t_k under the held τ, the masses at t_k, t_k + T/2, t_k + T
  // (`trig` is x's, shared with the law). The controller state z is held through the step
  // (odeint adds zero derivatives), then advanced by forward Euler over T. Always inlined into
  // each law's loop: GCC calls it otherwise (four loops share it), and a call passes x and the
  // stage values through memory, which makes the canonical experiment a third slower.
  [[gnu::always_inline]] void Step(int k, const Trig& trig, const FusedSample& m, int nz,
                                   double* x, double* z) const {
    const double* p0 = table.Slot(3L * k);
    const double* p_half = table.Slot(3L * k + 1);
    const double* p1 = table.Slot(3L * k + 2);
    double d1[4], d2[4], d3[4], d4[4], xt[4];
    FusedDerivative(plant, trig, x, p0, m.tau, d1);
    for (int i = 0; i < 4; ++i) xt[i] = 1.0 * x[i] + a_half * d1[i];
    FusedDerivative(plant, TwoLinkManipulator::TrigOf(xt[0], xt[1]), xt, p_half, m.tau, d2);
    for (int i = 0; i < 4; ++i) xt[i] = 1.0 * x[i] + a_zero * d1[i] + a_half * d2[i];
    FusedDerivative(plant, TwoLinkManipulator::TrigOf(xt[0], xt[1]), xt, p_half, m.tau, d3);
    for (int i = 0; i < 4; ++i) xt[i] = 1.0 * x[i] + a_zero * d1[i] + a_zero * d2[i] + a_one * d3[i];
    FusedDerivative(plant, TwoLinkManipulator::TrigOf(xt[0], xt[1]), xt, p1, m.tau, d4);
    for (int i = 0; i < 4; ++i) {
      x[i] = 1.0 * x[i] + b_sixth * d1[i] + b_third * d2[i] + b_third * d3[i] + b_sixth * d4[i];
    }
    for (int i = 0; i < nz; ++i) {
      z[i] = 1.0 * z[i] + b_sixth * 0.0 + b_third * 0.0 + b_third * 0.0 + b_sixth * 0.0;
      z[i] += T * m.zdot[i];
    }
  }

  const TwoLinkManipulator& plant;
  const TrueParameterTable& table;
  double T, a_half, a_zero, a_one, b_sixth, b_third;
};

// Row k of the trace: y, w and τ always (through raw column pointers), the other signals in a
// full recording.
struct FusedRecorder {
  FusedRecorder(Trace* trace, int h, bool full)
      : trace(trace),
        y(trace->y.data()),
        w(trace->w.data()),
        tau(trace->tau.data()),
        N(trace->num_samples),
        h(h),
        full(full) {}

  // Inlined into each law's loop for the reason FusedRk4::Step is.
  [[gnu::always_inline]] void Record(int k, double t, const double* x, const FusedSample& m) const {
    tau[k] = m.tau[0];
    tau[N + k] = m.tau[1];
    for (int j = 0; j < h; ++j) {
      y[j * N + k] = m.y[j];
      w[j * N + k] = m.w[j];
    }
    if (full) {
      trace->t[k] = t;
      trace->q(k, 0) = x[0];
      trace->q(k, 1) = x[1];
      trace->qdot(k, 0) = x[2];
      trace->qdot(k, 1) = x[3];
      for (int i = 0; i < 2; ++i) {
        trace->mu1(k, i) = m.mu1[i];
        trace->mu2(k, i) = m.mu2[i];
      }
      for (int j = 0; j < h; ++j) {
        trace->ydot(k, j) = m.ydot[j];
        trace->r(k, j) = m.r[j];
      }
    }
    trace->num_recorded = k + 1;
  }

  Trace* trace;
  double* y;
  double* w;
  double* tau;
  int N, h;
  bool full;
};

// The general loop's divergence test after a step: a non-finite state (x and z) or a velocity
// above the bound. *finite and *peak say which, for the message.
inline bool FusedStepDiverged(const double* x, const double* z, int nz, double velocity_bound,
                              bool* finite, double* peak) {
  *finite = true;
  for (int i = 0; i < 4; ++i) *finite = *finite && std::isfinite(x[i]);
  for (int i = 0; i < nz; ++i) *finite = *finite && std::isfinite(z[i]);
  *peak = std::max(std::max(0.0, std::abs(x[2])), std::abs(x[3]));
  return !*finite || *peak > velocity_bound;
}

// Ends the run at time t in state x = [θ1, θ2, θ̇1, θ̇2].
void FailFusedRun(ExperimentOutcome outcome, double t, const std::string& what, const double* x,
                  ExperimentStatus* status) {
  PositionVector q, qdot;
  UnpackState(x, 2, &q, &qdot);
  RecordFailure(outcome, t, what, q, qdot, status);
}

template <class Law>
void RunFusedLoop(const Experiment& e, const FusedPlan& plan, const TrueParameterTable& table,
                  const Law& law, const ExperimentInput& input, Trace* trace) {
  const Scenario& scenario = e.scenario();
  const SimulationOptions& options = e.options();
  const int N = e.num_samples(), h = e.num_constraints(), nz = e.controller().num_states();
  const double T = options.sample_time;
  trace->Resize(N, 2, 2, h, input.recording);
  trace->sample_time = T;
  const FusedRecorder recorder(trace, h, input.recording == TraceRecording::kFull);
  const FusedRk4 rk4(plan.plant, table, T);
  ExperimentStatus& status = trace->status;

  double x[4] = {scenario.q0[0], scenario.q0[1], scenario.qdot0[0], scenario.qdot0[1]};
  double z[kMaxControllerStates] = {};
  {
    const ControllerStateVector z0 = e.controller().InitialState();
    for (int i = 0; i < nz; ++i) z[i] = z0[i];
  }
  Random rng(StreamSeed(options.noise.seed, input.experiment_index));
  FusedChannels channels{&options.noise, &rng, input.reference, T};

  FusedSample m{};
  for (int k = 0; k < N; ++k) {
    const double t = k * T;
    const Trig trig = TwoLinkManipulator::TrigOf(x[0], x[1]);
    const FusedState state{k, t, x, z, &trig, &input.gains};
    if (!law(plan, state, &channels, &m)) {
      FailFusedRun(ExperimentOutcome::kModelError, t, LawFailureMessage(law, e, state, m), x,
                   &status);
      break;
    }
    if (!(std::isfinite(m.tau[0]) && std::isfinite(m.tau[1]))) {
      FailFusedRun(ExperimentOutcome::kDiverged, t, "the control torque is not finite", x, &status);
      break;
    }
    recorder.Record(k, t, x, m);
    rk4.Step(k, trig, m, nz, x, z);
    bool finite;
    double peak;
    if (FusedStepDiverged(x, z, nz, options.velocity_bound, &finite, &peak)) {
      FailFusedRun(ExperimentOutcome::kDiverged, (k + 1) * T,
                   DivergenceMessage(finite, peak, options.velocity_bound), x, &status);
      break;
    }
  }
  PositionVector q, qdot;
  UnpackState(x, 2, &q, &qdot);
  FinishRun(N * T, q, qdot, trace);
}

// The fused loop of one plan.
class PlannedFusedLoop final : public FusedTwoLinkLoop {
 public:
  PlannedFusedLoop(FusedPlan plan, std::shared_ptr<const TrueParameterTable> table)
      : plan_(std::move(plan)), table_(std::move(table)) {}

  void Run(const Experiment& e, const ExperimentInput& input, Trace* trace) const override {
    switch (plan_.law) {
      case FusedPlan::Law::kRobust:
        return RunFusedLoop(e, plan_, *table_, FusedRobustLaw{}, input, trace);
      case FusedPlan::Law::kNominal:
        return RunFusedLoop(e, plan_, *table_, FusedNominalLaw{}, input, trace);
      case FusedPlan::Law::kArc:
        return RunFusedLoop(e, plan_, *table_, FusedArcLaw{}, input, trace);
      case FusedPlan::Law::kGeneric: {
        const FusedGenericLaw law(e.scenario().constraint.get(), &e.controller());
        return RunFusedLoop(e, plan_, *table_, law, input, trace);
      }
    }
  }

 private:
  FusedPlan plan_;
  std::shared_ptr<const TrueParameterTable> table_;
};

// The manipulator a declared arm describes (its formulas' one implementation), or nothing when
// there is no arm or no manipulator has it.
std::optional<TwoLinkManipulator> ManipulatorOf(const std::optional<PlanarTwoLinkArm>& arm) {
  if (!arm) return std::nullopt;
  TwoLinkManipulator::Options options;
  options.l1 = arm->l1;
  options.l2 = arm->l2;
  options.g = arm->g;
  options.m1_nominal = arm->m1_nominal;
  options.m2_nominal = arm->m2_nominal;
  std::string error;
  if (!options.IsValid(&error)) return std::nullopt;
  return TwoLinkManipulator(options);
}

// θ1 + θ2 = 0: f = A q with exactly A = [1 1], the task the written-out laws are written for.
bool IsLinkTwoHorizontal(const std::optional<ConstraintJacobian>& A) {
  return A && A->rows() == 1 && A->cols() == 2 && (*A)(0, 0) == 1.0 && (*A)(0, 1) == 1.0;
}

// Picks the written-out law for the task and the controller; leaves kGeneric (Evaluate and
// Compute) when either declares nothing the loop can write out.
void PlanLaw(const Constraint& constraint, const Controller& controller, FusedPlan* plan) {
  if (!IsLinkTwoHorizontal(constraint.linear_form())) return;
  const std::optional<ControlLawDescription> law = controller.law_description();
  if (!law || law->model == nullptr) return;
  const std::optional<PlanarTwoLinkArm> arm = law->model->planar_two_link_arm();
  std::optional<TwoLinkManipulator> model = ManipulatorOf(arm);
  if (!model) return;
  switch (law->kind) {
    case ControlLawDescription::Kind::kRobust:
      plan->law = FusedPlan::Law::kRobust;
      break;
    case ControlLawDescription::Kind::kNominal:
      plan->law = FusedPlan::Law::kNominal;
      break;
    case ControlLawDescription::Kind::kArc:
      if (law->P.rows() != 1 || law->P.cols() != 1) return;  // an ARC built for another h
      plan->law = FusedPlan::Law::kArc;
      plan->arc_tune_P = law->tune_P;
      plan->arc_P = law->P(0, 0);
      break;
  }
  plan->model = std::move(*model);
  plan->m1_nominal = arm->m1_nominal;
  plan->m2_nominal = arm->m2_nominal;
  plan->rank_tolerance = law->rank_tolerance;
}

}  // namespace

std::shared_ptr<const FusedTwoLinkLoop> MakeFusedTwoLinkLoop(
    const Scenario& scenario, const Controller& controller, const SimulationOptions& options,
    std::shared_ptr<const TrueParameterTable> parameter_table) {
  if (!options.fused_loop || options.mode != ControlMode::kDigital ||
      options.integrator != IntegratorKind::kRk4 || parameter_table == nullptr) {
    return nullptr;
  }
  std::optional<TwoLinkManipulator> plant = ManipulatorOf(scenario.system->planar_two_link_arm());
  // The loop's fixed arrays: two positions and inputs, masses [m1, m2], at most
  // kMaxControllerStates controller states. A declaration that contradicts the system's own
  // sizes is not trusted.
  if (!plant || scenario.system->num_positions() != 2 || scenario.system->num_inputs() != 2 ||
      parameter_table->np() != 2 || controller.num_states() > kMaxControllerStates) {
    return nullptr;
  }
  FusedPlan plan;
  plan.plant = std::move(*plant);
  PlanLaw(*scenario.constraint, controller, &plan);
  return std::make_shared<const PlannedFusedLoop>(std::move(plan), std::move(parameter_table));
}

}  // namespace tunebench
