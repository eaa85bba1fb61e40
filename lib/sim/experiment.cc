// The experiment and its general sample loop: any n, m, h, RK4 or dopri5, digital or continuous
// (docs/simulation.md). All Boost.Odeint details are in this file. Digital RK4 runs of a planar
// two-link arm take the fused loop of fused_two_link.cc instead, with the same bits; what the two
// loops share is in experiment_internal.h.
#include "lib/sim/experiment.h"

#include <array>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/generation.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>
#include <fmt/format.h>

#include "lib/core/random.h"
#include "lib/core/small_linear_algebra.h"
#include "lib/sim/experiment_internal.h"
#include "lib/sim/fused_two_link.h"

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

// What one run needs inside the integrator's right-hand side. Lives on the run's stack.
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

// The general loop: one run of `e` through virtual calls into its components, for an
// integrator state of kSize doubles. Each sample: measure, control, record, step, check.
template <int kSize>
class GeneralLoop {
 public:
  GeneralLoop(const Experiment& e, const TrueParameterTable* parameter_table,
              const ExperimentInput& input, Trace* trace);
  void Run();

 private:
  using State = OdeState<kSize>;
  using Dopri5 =
      typename odeint::result_of::make_controlled<odeint::runge_kutta_dopri5<State>>::type;

  void Measure(int k, double t);
  void Record(int k, double t);
  bool Advance(double t, double t_next);
  template <class Rhs>
  bool Integrate(Rhs rhs, double t, double t_next);
  bool StayedBounded(double t_next);
  void Fail(ExperimentOutcome outcome, double t, const std::string& what);

  const Experiment& e_;
  const SimulationOptions& options_;
  const Controller& controller_;
  const ExperimentInput& input_;
  Trace* trace_;
  const int n_, h_, nz_, N_;
  const double T_;
  RunContext ctx_;
  State x_{};
  Random rng_;
  odeint::runge_kutta4<State> rk4_;
  Dopri5 dopri5_;
  double dopri5_dt_;
  // The sample's measurements and law, reused from sample to sample.
  PositionVector q_, qdot_;
  ControllerStateVector z_;
  ConstraintValues cv_;
  ConstraintVector y_, ydot_, r_prev_;
  ControllerOutput out_;
  std::string error_;
};

template <int kSize>
GeneralLoop<kSize>::GeneralLoop(const Experiment& e, const TrueParameterTable* parameter_table,
                                const ExperimentInput& input, Trace* trace)
    : e_(e),
      options_(e.options()),
      controller_(e.controller()),
      input_(input),
      trace_(trace),
      n_(e.scenario().system->num_positions()),
      h_(e.num_constraints()),
      nz_(e.controller().num_states()),
      N_(e.num_samples()),
      T_(e.options().sample_time),
      rng_(StreamSeed(e.options().noise.seed, input.experiment_index)),
      dopri5_(odeint::make_controlled(e.options().absolute_tolerance,
                                      e.options().relative_tolerance,
                                      odeint::runge_kutta_dopri5<State>())),
      dopri5_dt_(e.options().sample_time),
      z_(e.controller().num_states()) {
  const Scenario& scenario = e.scenario();
  const MechanicalSystem& system = *scenario.system;
  trace_->Resize(N_, n_, system.num_inputs(), h_, input.recording);
  trace_->sample_time = T_;

  ctx_.scenario = &scenario;
  ctx_.controller = &controller_;
  ctx_.n = n_;
  ctx_.m = system.num_inputs();
  ctx_.h = h_;
  ctx_.nz = nz_;
  ctx_.nominal = system.nominal_parameters();
  ctx_.parameter_table = parameter_table;
  ctx_.constant_actuation = system.actuation_is_constant();
  if (ctx_.constant_actuation) {
    system.Actuation(0.0, scenario.q0, &ctx_.B);
    ctx_.identity_actuation =
        ctx_.B.rows() == ctx_.B.cols() && ctx_.B == InputMatrix::Identity(n_, n_);
  }
  ctx_.gains = &input.gains;
  // Without a reference r = ṙ = 0 for the whole run, set once here (a division per sample saved).
  ctx_.r = ConstraintVector::Zero(h_);
  ctx_.rdot = ConstraintVector::Zero(h_);

  for (int i = 0; i < n_; ++i) {
    x_[i] = scenario.q0[i];
    x_[n_ + i] = scenario.qdot0[i];
  }
  const ControllerStateVector z0 = controller_.InitialState();
  for (int i = 0; i < nz_; ++i) x_[2 * n_ + i] = z0[i];
}

template <int kSize>
void GeneralLoop<kSize>::Run() {
  for (int k = 0; k < N_; ++k) {
    const double t = k * T_;
    UnpackState(x_, n_, &q_, &qdot_);
    for (int i = 0; i < nz_; ++i) z_[i] = x_[2 * n_ + i];
    Measure(k, t);
    const ControllerInput in{t, q_, qdot_, cv_, y_, ydot_, ctx_.r, ctx_.rdot, input_.gains, z_};
    if (!controller_.Compute(in, &out_, &error_)) {
      Fail(ExperimentOutcome::kModelError, t, error_);
      break;
    }
    if (!out_.tau.allFinite()) {
      Fail(ExperimentOutcome::kDiverged, t, "the control torque is not finite");
      break;
    }
    Record(k, t);
    const double t_next = (k + 1) * T_;
    if (!Advance(t, t_next) || !StayedBounded(t_next)) break;
  }
  PositionVector q, qdot;
  UnpackState(x_, n_, &q, &qdot);
  FinishRun(N_ * T_, q, qdot, trace_);
}

// The constraint at (t_k, q_k, q̇_k), the measured y_k, ẏ_k, and the reference channel.
template <int kSize>
void GeneralLoop<kSize>::Measure(int k, double t) {
  e_.scenario().constraint->Evaluate(t, q_, qdot_, &cv_);
  MeasureConstraint(cv_, qdot_, options_.noise, &rng_, &y_, &ydot_);
  if (input_.reference != nullptr) {
    ReadReference(*input_.reference, k, T_, &r_prev_, &ctx_.r, &ctx_.rdot);
  }
}

// Row k of the trace: y, w and τ always, the other signals in a full recording.
template <int kSize>
void GeneralLoop<kSize>::Record(int k, double t) {
  Trace& trace = *trace_;
  trace.tau.row(k) = out_.tau.transpose();
  trace.y.row(k) = y_.transpose();
  trace.w.row(k) = out_.w.transpose();
  if (input_.recording == TraceRecording::kFull) {
    trace.t[k] = t;
    trace.q.row(k) = q_.transpose();
    trace.qdot.row(k) = qdot_.transpose();
    trace.mu1.row(k) = out_.mu1.transpose();
    trace.mu2.row(k) = out_.mu2.transpose();
    trace.ydot.row(k) = ydot_.transpose();
    trace.r.row(k) = ctx_.r.transpose();
  }
  trace.num_recorded = k + 1;
}

// Advances x from t_k to t_{k+1}: the plant under the held τ_k and then the controller state by
// forward Euler (digital), or plant and law together (continuous). A failure inside the step
// ends the run with the state at t_k, not the half-integrated one the stepper leaves behind.
template <int kSize>
bool GeneralLoop<kSize>::Advance(double t, double t_next) {
  const State x_at_sample = x_;
  bool stepped = true;
  try {
    if (options_.mode == ControlMode::kDigital) {
      ctx_.tau = out_.tau;
      stepped = Integrate(DigitalRhs{&ctx_}, t, t_next);
      for (int i = 0; i < nz_; ++i) x_[2 * n_ + i] += T_ * out_.state_derivative[i];
    } else {
      stepped = Integrate(ContinuousRhs{&ctx_}, t, t_next);
      if (ctx_.failed) {
        x_ = x_at_sample;
        Fail(ExperimentOutcome::kModelError, t, ctx_.error);
        return false;
      }
    }
  } catch (const std::exception& e) {  // odeint reports failures by exception
    stepped = false;
    error_ = e.what();
  }
  if (!stepped) {
    x_ = x_at_sample;
    Fail(ExperimentOutcome::kDiverged, t, error_);
  }
  return stepped;
}

// One interval [t, t_next] of the configured integrator; false (and error_) when dopri5 made no
// progress.
template <int kSize>
template <class Rhs>
bool GeneralLoop<kSize>::Integrate(Rhs rhs, double t, double t_next) {
  if (options_.integrator == IntegratorKind::kRk4) {
    rk4_.do_step(rhs, x_, t, T_);
    return true;
  }
  return Dopri5Interval(dopri5_, rhs, x_, t, t_next, &dopri5_dt_, &error_);
}

// The divergence test after a step: false (the run failed at t_{k+1}) when the state is not
// finite or some |q̇_i| exceeds the bound.
template <int kSize>
bool GeneralLoop<kSize>::StayedBounded(double t_next) {
  bool finite = true;
  double peak = 0.0;
  for (int i = 0; i < 2 * n_ + nz_; ++i) finite = finite && std::isfinite(x_[i]);
  for (int i = 0; i < n_; ++i) peak = std::max(peak, std::abs(x_[n_ + i]));
  if (finite && !(peak > options_.velocity_bound)) return true;
  Fail(ExperimentOutcome::kDiverged, t_next,
       DivergenceMessage(finite, peak, options_.velocity_bound));
  return false;
}

template <int kSize>
void GeneralLoop<kSize>::Fail(ExperimentOutcome outcome, double t, const std::string& what) {
  PositionVector q, qdot;
  UnpackState(x_, n_, &q, &qdot);
  RecordFailure(outcome, t, what, q, qdot, &trace_->status);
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
  if (controller_->num_gains() > kMaxGains) {
    throw std::invalid_argument(fmt::format("controller '{}' has {} gains, at most {} supported",
                                            controller_->name(), controller_->num_gains(),
                                            kMaxGains));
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
  fused_loop_ = MakeFusedTwoLinkLoop(scenario_, *controller_, options_, parameter_table_);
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
  if (fused_loop_ != nullptr) return fused_loop_->Run(*this, input, trace);
  const TrueParameterTable* table = parameter_table_.get();
  const int size = 2 * scenario_.system->num_positions() + controller_->num_states();
  if (size <= 4) {
    GeneralLoop<4>(*this, table, input, trace).Run();
  } else if (size <= 6) {
    GeneralLoop<6>(*this, table, input, trace).Run();
  } else if (size <= 8) {
    GeneralLoop<8>(*this, table, input, trace).Run();
  } else {
    GeneralLoop<kMaxOdeState>(*this, table, input, trace).Run();
  }
}

}  // namespace tunebench
