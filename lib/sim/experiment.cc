// The experiment loop and all of its Boost.Odeint details.
#include "lib/sim/experiment.h"

#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/generation.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>
#include <fmt/format.h>

#include "lib/control/arc_controller.h"
#include "lib/control/robust_controller.h"
#include "lib/core/random.h"
#include "lib/core/small_linear_algebra.h"
#include "lib/model/two_link_constraints.h"
#include "lib/model/two_link_manipulator.h"

namespace tunebench {

std::string ToString(ControlMode mode) {
  return mode == ControlMode::kDigital ? "digital" : "continuous";
}
std::string ToString(IntegratorKind kind) {
  return kind == IntegratorKind::kRk4 ? "rk4" : "dopri5";
}

bool SimulationOptions::IsValid(std::string* error) const {
  auto positive = [&](const char* key, double v) {
    if (std::isfinite(v) && v > 0) return true;
    *error = fmt::format("simulation.{} = {} is invalid: expected a finite number > 0", key, v);
    return false;
  };
  auto non_negative = [&](const char* key, double v) {
    if (std::isfinite(v) && v >= 0) return true;
    *error = fmt::format("noise.{} = {} is invalid: expected a finite number >= 0", key, v);
    return false;
  };
  if (!positive("sample_time", sample_time) || !positive("velocity_bound", velocity_bound) ||
      !positive("absolute_tolerance", absolute_tolerance) ||
      !positive("relative_tolerance", relative_tolerance) ||
      !non_negative("sigma_y", noise.sigma_y) || !non_negative("sigma_ydot", noise.sigma_ydot)) {
    return false;
  }
  if (noise.enabled() && mode == ControlMode::kContinuous) {
    *error = "noise.sigma_y / sigma_ydot > 0 with simulation.mode = \"continuous\": measurement "
             "noise is sampled, expected simulation.mode = \"digital\"";
    return false;
  }
  return true;
}

int NumSamples(double period, double sample_time) {
  // floor(Tp/T), but 1.0/0.1 = 9.999… must give 10: allow a relative rounding slack.
  const double n = std::floor(period / sample_time * (1.0 + 1e-12));
  // Range-checked before the cast (a double beyond int's range is undefined behaviour): NaN and
  // negative give 0 (no sample), anything above INT_MAX saturates (config validation refuses
  // N > 1e7 long before, naming the keys).
  if (!(n >= 0)) return 0;
  if (n >= static_cast<double>(std::numeric_limits<int>::max())) return std::numeric_limits<int>::max();
  return static_cast<int>(n);
}

namespace {

namespace odeint = boost::numeric::odeint;

constexpr int kMaxOdeState = 2 * kMaxPositions + kMaxControllerStates;
// [q (n), q̇ (n), controller state (nz), unused…]. A fixed array keeps odeint allocation-free;
// its size is picked per run from a few instantiations (see Experiment::Run), because RK4's
// vector operations run over the whole array and 16 entries for a 4-state plant triple their cost.
template <int kSize>
using OdeState = std::array<double, kSize>;
constexpr int kMaxStepsPerSample = 100000;  // dopri5: more than this is "no progress"

}  // namespace

// p(t) of the uncertainty model at every time classic RK4 evaluates on the sample grid:
// t_k, t_k + T/2 and t_k + T, computed exactly as odeint computes them (t + c·dt). p depends on
// t alone, so the table is built once per Experiment and a lookup returns the very bits a direct
// evaluation would; any other t (dopri5) misses and is evaluated directly.
class TrueParameterTable {
 public:
  TrueParameterTable(const UncertaintyModel& model, const ParameterVector& nominal, int N,
                     double T)
      : np_(static_cast<int>(nominal.size())), two_over_T_(2.0 / T), times_(3 * N), values_(3 * N * np_) {
    ParameterVector p;
    for (int k = 0; k < N; ++k) {
      const double t = k * T;
      const double stage_times[3] = {t, t + 0.5 * T, t + 1.0 * T};
      for (int s = 0; s < 3; ++s) {
        times_[3 * k + s] = stage_times[s];
        model.TrueParameters(stage_times[s], nominal, &p);
        for (int i = 0; i < np_; ++i) values_[(3 * k + s) * np_ + i] = p[i];
      }
    }
  }

  // p at tabulated slot 3k + s (s = 0, 1, 2: t_k, t_k + T/2, t_k + T): np() doubles.
  const double* Slot(long slot) const { return values_.data() + slot * np_; }
  int np() const { return np_; }

  // True and fills *p when t is a tabulated stage time.
  bool Find(double t, ParameterVector* p) const {
    const long j = static_cast<long>(t * two_over_T_ + 0.5);  // nearest half-sample, t >= 0
    const long slots = static_cast<long>(times_.size());
    auto hit = [&](long slot) {
      if (slot < 0 || slot >= slots || times_[slot] != t) return false;
      p->resize(np_);
      for (int i = 0; i < np_; ++i) (*p)[i] = values_[slot * np_ + i];
      return true;
    };
    if (j % 2 == 1) return hit(3 * (j / 2) + 1);
    return hit(3 * (j / 2)) || hit(3 * (j / 2 - 1) + 2);
  }

 private:
  int np_;
  double two_over_T_;
  std::vector<double> times_;
  std::vector<double> values_;
};

namespace {

// What one run needs inside the integrator's right-hand side. Lives on Run()'s stack.
struct RunContext {
  const Scenario* scenario = nullptr;
  const Controller* controller = nullptr;
  int n = 0, m = 0, h = 0, nz = 0;
  ParameterVector nominal;
  const TrueParameterTable* parameter_table = nullptr;  // may be null
  bool constant_actuation = false;
  bool identity_actuation = false;  // B = I exactly (the manipulator): B τ = τ
  InputMatrix B;
  // Held over the current sample interval.
  InputVector tau;                  // digital mode: the ZOH torque
  const GainVector* gains = nullptr;  // continuous mode: the law's inputs
  ConstraintVector r, rdot;
  // Set by the continuous-mode right-hand side when the law fails.
  bool failed = false;
  std::string error;
};

template <class State>
void UnpackState(const State& x, int n, PositionVector* q, PositionVector* qdot) {
  q->resize(n);
  qdot->resize(n);
  for (int i = 0; i < n; ++i) {
    (*q)[i] = x[i];
    (*qdot)[i] = x[n + i];
  }
}

// q̈ from M(q,t) q̈ = Q(q,q̇,t) + B τ with the true parameters.
void TrueAcceleration(const RunContext& c, double t, const PositionVector& q,
                      const PositionVector& qdot, const InputVector& tau, PositionVector* qddot) {
  ParameterVector p;
  if (c.parameter_table == nullptr || !c.parameter_table->Find(t, &p)) {
    c.scenario->uncertainty->TrueParameters(t, c.nominal, &p);
  }
  MassMatrix M;
  PositionVector Q;
  c.scenario->system->Dynamics(t, q, qdot, p, &M, &Q);
  if (c.identity_actuation) {
    SolveSymmetricPositiveDefiniteSum(M, Q, tau, qddot);  // q̈ = M⁻¹ (Q + τ)
    return;
  }
  if (c.constant_actuation) {
    Q.noalias() += c.B * tau;
  } else {
    InputMatrix B;
    c.scenario->system->Actuation(t, q, &B);
    Q.noalias() += B * tau;
  }
  SolveSymmetricPositiveDefinite(M, Q, qddot);
}

// Digital mode: the plant under the held torque.
struct DigitalRhs {
  const RunContext* c;
  template <class State>
  void operator()(const State& x, State& dxdt, double t) const {
    const int n = c->n;
    PositionVector q, qdot, qddot;
    UnpackState(x, n, &q, &qdot);
    TrueAcceleration(*c, t, q, qdot, c->tau, &qddot);
    // Element by element (not fill + copy): the array is 4 doubles for the manipulator, and
    // each entry is written exactly once.
    for (int i = 0; i < n; ++i) {
      dxdt[i] = x[n + i];
      dxdt[n + i] = qddot[i];
    }
    for (std::size_t i = 2 * static_cast<std::size_t>(n); i < dxdt.size(); ++i) dxdt[i] = 0.0;
  }
};

// Continuous mode: the law evaluated at every stage (noise-free measurements).
struct ContinuousRhs {
  RunContext* c;
  template <class State>
  void operator()(const State& x, State& dxdt, double t) const {
    const int n = c->n;
    PositionVector q, qdot, qddot;
    UnpackState(x, n, &q, &qdot);
    ControllerStateVector z(c->nz);
    for (int i = 0; i < c->nz; ++i) z[i] = x[2 * n + i];
    ConstraintValues cv;
    c->scenario->constraint->Evaluate(t, q, qdot, &cv);
    const ConstraintVector y = cv.f;
    const ConstraintVector ydot = cv.A * qdot - cv.c;
    const ControllerInput in{t, q, qdot, cv, y, ydot, c->r, c->rdot, *c->gains, z};
    ControllerOutput out;
    dxdt.fill(0.0);
    if (!c->controller->Compute(in, &out, &c->error)) {
      c->failed = true;
      return;
    }
    TrueAcceleration(*c, t, q, qdot, out.tau, &qddot);
    for (int i = 0; i < n; ++i) {
      dxdt[i] = qdot[i];
      dxdt[n + i] = qddot[i];
    }
    for (int i = 0; i < c->nz; ++i) dxdt[2 * n + i] = out.state_derivative[i];
  }
};

std::string VectorText(const PositionVector& v) {
  std::ostringstream s;
  s.precision(17);
  s << "[";
  for (Eigen::Index i = 0; i < v.size(); ++i) s << (i ? ", " : "") << v[i];
  s << "]";
  return s.str();
}

// Integrates x over [t0, t1] with dopri5, restarting the FSAL derivative (the ZOH input jumps
// at every sample). `dt` carries the step size from one interval to the next.
template <class Stepper, class Rhs, class State>
bool Dopri5Interval(Stepper& stepper, Rhs rhs, State& x, double t0, double t1, double* dt,
                    std::string* error) {
  stepper.reset();
  double t = t0;
  for (int steps = 0; steps < kMaxStepsPerSample; ++steps) {
    const double remaining = t1 - t;
    if (remaining <= 0.0) return true;
    const bool last = remaining <= *dt;
    double step = last ? remaining : *dt;
    const double t_before = t;
    const odeint::controlled_step_result result = stepper.try_step(rhs, x, t, step);
    if (result == odeint::success) {
      if (last) return true;
      *dt = step;  // the stepper's suggestion for the next step
    } else {
      t = t_before;
      *dt = step;  // reduced
    }
    if (!std::isfinite(*dt) || *dt <= 0.0) break;
  }
  *error = fmt::format("dopri5 made no progress in [{}, {}] s (step size {:.3g})", t0, t1, *dt);
  return false;
}

// A failed run: the rows it never recorded are NaN, so nothing downstream mistakes them for data.
void FillUnrecordedRows(Trace* trace) {
  const int rows = trace->num_samples - trace->num_recorded;
  if (rows <= 0) return;
  constexpr double nan = std::numeric_limits<double>::quiet_NaN();
  if (trace->t.size() > 0) trace->t.tail(rows).setConstant(nan);
  for (Eigen::MatrixXd* mat : {&trace->q, &trace->qdot, &trace->tau, &trace->mu1, &trace->mu2,
                               &trace->y, &trace->ydot, &trace->r, &trace->w}) {
    if (mat->rows() > 0) mat->bottomRows(rows).setConstant(nan);  // kTuning leaves some at 0
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// The fused loop: digital RK4 on the two-link manipulator.
//
// The general loop above pays, per sample, for five virtual calls into the system, bounded-size
// Eigen vectors between them, a thread-local trigonometry memo, a lookup of every stage time
// in the parameter table and odeint's generic stepper. For the shipped plant this loop does
// the same arithmetic with none of that: the cos/sin of each stage's q are computed once and
// shared by the plant and the controller's nominal model (TwoLinkManipulator::DynamicsFromTrig,
// the formulas' one implementation), the stage parameters are read by slot, the RK4 step is
// written out with odeint's coefficients and operation order, and for θ1 + θ2 = 0 the robust,
// nominal and ARC laws are written out operation by operation as their Compute() evaluates
// them. Every other task or controller goes through its Compute() (FusedGenericLaw). The results
// are bit-identical to the general loop (tests/performance_paths_test.cc), so
// SimulationOptions::fused_loop changes the speed only.

struct FusedPlan {
  enum class Law {
    kGeneric,  // constraint->Evaluate and controller->Compute, as in the general loop
    kRobust,   // RobustController on LinkTwoHorizontalConstraint (h = 1), written out
    kNominal,  // NominalController on LinkTwoHorizontalConstraint
    kArc,      // ArcController on LinkTwoHorizontalConstraint
  };
  Law law = Law::kGeneric;
  const TwoLinkManipulator* plant = nullptr;  // the scenario's system (true parameters)
  const TwoLinkManipulator* model = nullptr;  // the controller's nominal model (written-out laws)
  double m1_nominal = 0.0, m2_nominal = 0.0;  // its nominal parameters
  double rank_tolerance = 0.0;                // its Udwadia–Kalaba rank check
  bool arc_tune_P = false;                    // ARC: P = diag(ρ_5) instead of arc_P
  double arc_P = 1.0;
};

namespace {

using Trig = TwoLinkManipulator::Trig;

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
  plan.model->DynamicsFromTrig(*s.trig, s.x[2], s.x[3], plan.m1_nominal, plan.m2_nominal, &u->M00,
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
    q.resize(2);
    qdot.resize(2);
    q << s.x[0], s.x[1];
    qdot << s.x[2], s.x[3];
    z.resize(nz);
    for (int i = 0; i < nz; ++i) z[i] = s.z[i];
    constraint->Evaluate(s.t, q, qdot, &cv);
    y = cv.f;
    ydot.noalias() = cv.A * qdot;
    ydot -= cv.c;
    if (ch->noise->enabled()) {
      for (int i = 0; i < h; ++i) y[i] += ch->noise->sigma_y * ch->rng->Gaussian();
      for (int i = 0; i < h; ++i) ydot[i] += ch->noise->sigma_ydot * ch->rng->Gaussian();
    }
    if (ch->reference != nullptr) {
      r = ch->reference->row(s.k).transpose();
      if (s.k == 0) r_prev = r;
      rdot = (r - r_prev) / ch->T;
      r_prev = r;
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

// The message of a law that failed at sample k: the general path's, from the controller itself
// (it fails at the same sample with the same values; a failure ends the run, so its cost does
// not matter).
std::string FusedFailureMessage(const Experiment& e, const FusedState& s, const FusedSample& m) {
  const int h = e.num_constraints(), nz = e.controller().num_states();
  PositionVector q(2), qdot(2);
  q << s.x[0], s.x[1];
  qdot << s.x[2], s.x[3];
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

std::string FusedVectorText(double a, double b) {
  PositionVector v(2);
  v << a, b;
  return VectorText(v);
}

template <class Law>
void RunFusedLoop(const Experiment& e, const FusedPlan& plan, const TrueParameterTable& table,
                  const Law& law, const ExperimentInput& input, Trace* trace) {
  const Scenario& scenario = e.scenario();
  const SimulationOptions& options = e.options();
  const TwoLinkManipulator& plant = *plan.plant;
  const int N = e.num_samples(), h = e.num_constraints(), nz = e.controller().num_states();
  const double T = options.sample_time;
  const bool full = input.recording == TraceRecording::kFull;
  trace->Resize(N, 2, 2, h, input.recording);
  trace->sample_time = T;

  double x[4] = {scenario.q0[0], scenario.q0[1], scenario.qdot0[0], scenario.qdot0[1]};
  double z[kMaxControllerStates] = {};
  {
    const ControllerStateVector z0 = e.controller().InitialState();
    for (int i = 0; i < nz; ++i) z[i] = z0[i];
  }
  Random rng(StreamSeed(options.noise.seed, input.experiment_index));
  FusedChannels channels{&options.noise, &rng, input.reference, T};

  // odeint's runge_kutta4: stage coefficients a·dt and weights b·dt; its stage times t + c·dt
  // are the table's slots 3k, 3k + 1, 3k + 2 (TrueParameterTable).
  const double a_half = 0.5 * T, a_zero = 0.0 * T, a_one = 1.0 * T;
  const double b_sixth = (1.0 / 6.0) * T, b_third = (1.0 / 3.0) * T;

  double* const y_out = trace->y.data();
  double* const w_out = trace->w.data();
  double* const tau_out = trace->tau.data();
  ExperimentStatus& status = trace->status;
  auto fail = [&](ExperimentOutcome outcome, double t, const std::string& what) {
    status.outcome = outcome;
    status.time = t;
    status.q.resize(2);
    status.qdot.resize(2);
    status.q << x[0], x[1];
    status.qdot << x[2], x[3];
    status.message = fmt::format("{} at t = {} s: {} (q = {}, qdot = {})", ToString(outcome), t,
                                 what, FusedVectorText(x[0], x[1]), FusedVectorText(x[2], x[3]));
  };

  FusedSample m{};
  int k = 0;
  for (; k < N; ++k) {
    const double t = k * T;
    const Trig trig = TwoLinkManipulator::TrigOf(x[0], x[1]);
    const FusedState state{k, t, x, z, &trig, &input.gains};
    if (!law(plan, state, &channels, &m)) {
      std::string error;
      if constexpr (std::is_same_v<Law, FusedGenericLaw>) {
        error = law.error;
      } else {
        error = FusedFailureMessage(e, state, m);
      }
      fail(ExperimentOutcome::kModelError, t, error);
      break;
    }
    if (!(std::isfinite(m.tau[0]) && std::isfinite(m.tau[1]))) {
      fail(ExperimentOutcome::kDiverged, t, "the control torque is not finite");
      break;
    }

    tau_out[k] = m.tau[0];
    tau_out[N + k] = m.tau[1];
    for (int j = 0; j < h; ++j) {
      y_out[j * N + k] = m.y[j];
      w_out[j * N + k] = m.w[j];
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

    // One classic RK4 step of T under the held τ, the masses at t_k, t_k + T/2, t_k + T.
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
    // Controller state: held through the step (odeint adds zero derivatives), then forward
    // Euler over T.
    for (int i = 0; i < nz; ++i) {
      z[i] = 1.0 * z[i] + b_sixth * 0.0 + b_third * 0.0 + b_third * 0.0 + b_sixth * 0.0;
      z[i] += T * m.zdot[i];
    }

    // Divergence: a non-finite state or a velocity above the bound.
    const double t_next = (k + 1) * T;
    bool finite = true;
    for (int i = 0; i < 4; ++i) finite = finite && std::isfinite(x[i]);
    for (int i = 0; i < nz; ++i) finite = finite && std::isfinite(z[i]);
    const double peak = std::max(std::max(0.0, std::abs(x[2])), std::abs(x[3]));
    if (!finite) {
      fail(ExperimentOutcome::kDiverged, t_next, "the state is not finite");
      ++k;
      break;
    }
    if (peak > options.velocity_bound) {
      fail(ExperimentOutcome::kDiverged, t_next,
           fmt::format("|qdot| = {:.4g} exceeds simulation.velocity_bound = {:.4g}", peak,
                       options.velocity_bound));
      ++k;
      break;
    }
  }

  if (status.ok()) {
    status.time = N * T;
    status.q.resize(2);
    status.qdot.resize(2);
    status.q << x[0], x[1];
    status.qdot << x[2], x[3];
  } else {
    FillUnrecordedRows(trace);
  }
}

// The plan for the fused loop, or null when the general loop must run.
std::shared_ptr<const FusedPlan> MakeFusedPlan(const Scenario& scenario, const Controller& controller,
                                               const SimulationOptions& options) {
  if (!options.fused_loop || options.mode != ControlMode::kDigital ||
      options.integrator != IntegratorKind::kRk4) {
    return nullptr;
  }
  const auto* plant = dynamic_cast<const TwoLinkManipulator*>(scenario.system.get());
  if (plant == nullptr || controller.num_states() > kMaxControllerStates) return nullptr;
  auto plan = std::make_shared<FusedPlan>();
  plan->plant = plant;
  if (dynamic_cast<const LinkTwoHorizontalConstraint*>(scenario.constraint.get()) == nullptr) {
    return plan;  // the generic law
  }
  const UdwadiaKalaba* uk = nullptr;
  FusedPlan::Law law = FusedPlan::Law::kGeneric;
  if (const auto* robust = dynamic_cast<const RobustController*>(&controller)) {
    uk = &robust->uk();
    law = FusedPlan::Law::kRobust;
  } else if (const auto* nominal = dynamic_cast<const NominalController*>(&controller)) {
    uk = &nominal->uk();
    law = FusedPlan::Law::kNominal;
  } else if (const auto* arc = dynamic_cast<const ArcController*>(&controller);
             arc != nullptr && arc->P().rows() == 1) {
    uk = &arc->uk();
    law = FusedPlan::Law::kArc;
    plan->arc_tune_P = arc->options().tune_P;
    plan->arc_P = arc->P()(0, 0);
  }
  const auto* model = uk != nullptr ? dynamic_cast<const TwoLinkManipulator*>(&uk->system()) : nullptr;
  if (model == nullptr) return plan;
  const ParameterVector nominal = model->nominal_parameters();
  plan->law = law;
  plan->model = model;
  plan->m1_nominal = nominal[0];
  plan->m2_nominal = nominal[1];
  plan->rank_tolerance = uk->options().rank_tolerance;
  return plan;
}

}  // namespace

Experiment::Experiment(Scenario scenario, std::shared_ptr<const Controller> controller,
                       SimulationOptions options)
    : scenario_(std::move(scenario)), controller_(std::move(controller)), options_(options) {
  std::string error;
  if (!scenario_.IsValid(&error)) throw std::invalid_argument(error);
  if (!controller_) throw std::invalid_argument("experiment: controller is null");
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
  if (controller_->num_states() > kMaxControllerStates) {
    throw std::invalid_argument(fmt::format("controller '{}' has {} states, at most {} supported",
                                            controller_->name(), controller_->num_states(),
                                            kMaxControllerStates));
  }
  num_samples_ = NumSamples(scenario_.period, options_.sample_time);
  if (num_samples_ < 1) {
    throw std::invalid_argument(fmt::format(
        "scenario.period = {} with simulation.sample_time = {} gives no sample: expected "
        "period >= sample_time",
        scenario_.period, options_.sample_time));
  }
  if (options_.integrator == IntegratorKind::kRk4) {
    parameter_table_ = std::make_shared<const TrueParameterTable>(
        *scenario_.uncertainty, scenario_.system->nominal_parameters(), num_samples_,
        options_.sample_time);
  }
  fused_ = MakeFusedPlan(scenario_, *controller_, options_);
}

Trace Experiment::Run(const ExperimentInput& input) const {
  Trace trace;
  Run(input, &trace);
  return trace;
}

void Experiment::Run(const ExperimentInput& input, Trace* trace) const {
  const int N = num_samples_, h = num_constraints();
  std::string error;
  if (!controller_->ValidateGains(input.gains, &error)) throw std::invalid_argument(error);
  if (input.reference != nullptr &&
      (input.reference->rows() != N || input.reference->cols() != h)) {
    throw std::invalid_argument(fmt::format("experiment reference is {} × {}: expected N × h = {} × {}",
                                            input.reference->rows(), input.reference->cols(), N, h));
  }
  if (fused_ != nullptr) {
    const TrueParameterTable& table = *parameter_table_;
    switch (fused_->law) {
      case FusedPlan::Law::kRobust:
        return RunFusedLoop(*this, *fused_, table, FusedRobustLaw{}, input, trace);
      case FusedPlan::Law::kNominal:
        return RunFusedLoop(*this, *fused_, table, FusedNominalLaw{}, input, trace);
      case FusedPlan::Law::kArc:
        return RunFusedLoop(*this, *fused_, table, FusedArcLaw{}, input, trace);
      case FusedPlan::Law::kGeneric: {
        const FusedGenericLaw law(scenario_.constraint.get(), controller_.get());
        return RunFusedLoop(*this, *fused_, table, law, input, trace);
      }
    }
  }
  const int size = 2 * scenario_.system->num_positions() + controller_->num_states();
  if (size <= 4) {
    RunWithStateSize<4>(input, trace);
  } else if (size <= 6) {
    RunWithStateSize<6>(input, trace);
  } else if (size <= 8) {
    RunWithStateSize<8>(input, trace);
  } else {
    RunWithStateSize<kMaxOdeState>(input, trace);
  }
}

template <int kSize>
void Experiment::RunWithStateSize(const ExperimentInput& input, Trace* trace) const {
  using State = OdeState<kSize>;
  const MechanicalSystem& system = *scenario_.system;
  const Constraint& constraint = *scenario_.constraint;
  const int n = system.num_positions(), m = system.num_inputs();
  const int h = constraint.num_constraints(), nz = controller_->num_states();
  const int N = num_samples_;
  const double T = options_.sample_time;
  std::string error;

  const bool full = input.recording == TraceRecording::kFull;
  trace->Resize(N, n, m, h, input.recording);
  trace->sample_time = T;

  RunContext ctx;
  ctx.scenario = &scenario_;
  ctx.controller = controller_.get();
  ctx.n = n;
  ctx.m = m;
  ctx.h = h;
  ctx.nz = nz;
  ctx.nominal = system.nominal_parameters();
  ctx.parameter_table = parameter_table_.get();
  ctx.constant_actuation = system.actuation_is_constant();
  if (ctx.constant_actuation) {
    system.Actuation(0.0, scenario_.q0, &ctx.B);
    ctx.identity_actuation = ctx.B.rows() == ctx.B.cols() && ctx.B == InputMatrix::Identity(n, n);
  }
  ctx.gains = &input.gains;

  State x{};
  for (int i = 0; i < n; ++i) {
    x[i] = scenario_.q0[i];
    x[n + i] = scenario_.qdot0[i];
  }
  const ControllerStateVector z0 = controller_->InitialState();
  for (int i = 0; i < nz; ++i) x[2 * n + i] = z0[i];

  const NoiseOptions& noise = options_.noise;
  Random rng(StreamSeed(noise.seed, input.experiment_index));

  odeint::runge_kutta4<State> rk4;
  auto dopri5 = odeint::make_controlled(options_.absolute_tolerance, options_.relative_tolerance,
                                        odeint::runge_kutta_dopri5<State>());
  double dopri5_dt = T;

  PositionVector q, qdot;
  ControllerStateVector z(nz);
  ConstraintValues cv;
  ConstraintVector y, ydot, r_prev;
  ControllerOutput out;
  ExperimentStatus& status = trace->status;
  auto fail = [&](ExperimentOutcome outcome, double t, std::string what) {
    status.outcome = outcome;
    status.time = t;
    UnpackState(x, n, &status.q, &status.qdot);
    status.message = fmt::format("{} at t = {} s: {} (q = {}, qdot = {})", ToString(outcome), t,
                                 what, VectorText(status.q), VectorText(status.qdot));
  };

  ctx.r = ConstraintVector::Zero(h);
  ctx.rdot = ConstraintVector::Zero(h);

  int k = 0;
  for (; k < N; ++k) {
    const double t = k * T;
    UnpackState(x, n, &q, &qdot);
    for (int i = 0; i < nz; ++i) z[i] = x[2 * n + i];

    // Measure: β1 = f, β2 = A q̇ − c, plus noise drawn as v_k (h values) then v'_k (h values).
    constraint.Evaluate(t, q, qdot, &cv);
    y = cv.f;
    ydot.noalias() = cv.A * qdot;
    ydot -= cv.c;
    if (noise.enabled()) {
      for (int i = 0; i < h; ++i) y[i] += noise.sigma_y * rng.Gaussian();
      for (int i = 0; i < h; ++i) ydot[i] += noise.sigma_ydot * rng.Gaussian();
    }
    // Reference and its backward difference, r_{−1} = r_0. Without a reference r = ṙ = 0 for
    // the whole run, set once before the loop (a division per sample saved).
    if (input.reference != nullptr) {
      ctx.r = input.reference->row(k).transpose();
      if (k == 0) r_prev = ctx.r;
      ctx.rdot = (ctx.r - r_prev) / T;
      r_prev = ctx.r;
    }

    const ControllerInput in{t, q, qdot, cv, y, ydot, ctx.r, ctx.rdot, input.gains, z};
    if (!controller_->Compute(in, &out, &error)) {
      fail(ExperimentOutcome::kModelError, t, error);
      break;
    }
    if (!out.tau.allFinite()) {
      fail(ExperimentOutcome::kDiverged, t, "the control torque is not finite");
      break;
    }

    trace->tau.row(k) = out.tau.transpose();
    trace->y.row(k) = y.transpose();
    trace->w.row(k) = out.w.transpose();
    if (full) {
      trace->t[k] = t;
      trace->q.row(k) = q.transpose();
      trace->qdot.row(k) = qdot.transpose();
      trace->mu1.row(k) = out.mu1.transpose();
      trace->mu2.row(k) = out.mu2.transpose();
      trace->ydot.row(k) = ydot.transpose();
      trace->r.row(k) = ctx.r.transpose();
    }
    trace->num_recorded = k + 1;

    // Advance to t_{k+1}. A failure inside the step reports the state at t_k, not the
    // half-integrated one the stepper leaves behind.
    const double t_next = (k + 1) * T;
    const State x_at_sample = x;
    bool stepped = true;
    try {
      if (options_.mode == ControlMode::kDigital) {
        ctx.tau = out.tau;
        const DigitalRhs rhs{&ctx};
        if (options_.integrator == IntegratorKind::kRk4) {
          rk4.do_step(rhs, x, t, T);
        } else {
          stepped = Dopri5Interval(dopri5, rhs, x, t, t_next, &dopri5_dt, &error);
        }
        // Controller state: forward Euler over T (docs/arc.md).
        for (int i = 0; i < nz; ++i) x[2 * n + i] += T * out.state_derivative[i];
      } else {
        const ContinuousRhs rhs{&ctx};
        if (options_.integrator == IntegratorKind::kRk4) {
          rk4.do_step(rhs, x, t, T);
        } else {
          stepped = Dopri5Interval(dopri5, rhs, x, t, t_next, &dopri5_dt, &error);
        }
        if (ctx.failed) {
          x = x_at_sample;
          fail(ExperimentOutcome::kModelError, t, ctx.error);
          break;
        }
      }
    } catch (const std::exception& e) {  // odeint reports failures by exception
      stepped = false;
      error = e.what();
    }
    if (!stepped) {
      x = x_at_sample;
      fail(ExperimentOutcome::kDiverged, t, error);
      break;
    }

    // Divergence: a non-finite state or a velocity above the bound.
    bool finite = true;
    double peak = 0.0;
    for (int i = 0; i < 2 * n + nz; ++i) finite = finite && std::isfinite(x[i]);
    for (int i = 0; i < n; ++i) peak = std::max(peak, std::abs(x[n + i]));
    if (!finite) {
      fail(ExperimentOutcome::kDiverged, t_next, "the state is not finite");
      ++k;
      break;
    }
    if (peak > options_.velocity_bound) {
      fail(ExperimentOutcome::kDiverged, t_next,
           fmt::format("|qdot| = {:.4g} exceeds simulation.velocity_bound = {:.4g}", peak,
                       options_.velocity_bound));
      ++k;
      break;
    }
  }

  if (status.ok()) {
    status.time = N * T;
    UnpackState(x, n, &status.q, &status.qdot);
  } else {
    FillUnrecordedRows(trace);
  }
}

}  // namespace tunebench
