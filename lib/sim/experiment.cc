// The experiment loop and all of its Boost.Odeint details.
#include "lib/sim/experiment.h"

#include <array>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <vector>

#include <boost/numeric/odeint/stepper/controlled_runge_kutta.hpp>
#include <boost/numeric/odeint/stepper/generation.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta4.hpp>
#include <boost/numeric/odeint/stepper/runge_kutta_dopri5.hpp>
#include <fmt/format.h>

#include "lib/core/random.h"
#include "lib/core/small_linear_algebra.h"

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

  trace->Resize(N, n, m, h);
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

    trace->t[k] = t;
    trace->q.row(k) = q.transpose();
    trace->qdot.row(k) = qdot.transpose();
    trace->tau.row(k) = out.tau.transpose();
    trace->mu1.row(k) = out.mu1.transpose();
    trace->mu2.row(k) = out.mu2.transpose();
    trace->y.row(k) = y.transpose();
    trace->ydot.row(k) = ydot.transpose();
    trace->r.row(k) = ctx.r.transpose();
    trace->w.row(k) = out.w.transpose();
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
    // Rows never recorded are NaN, so nothing downstream mistakes them for data.
    const int from = trace->num_recorded;
    const int rows = N - from;
    constexpr double nan = std::numeric_limits<double>::quiet_NaN();
    if (rows > 0) {
      trace->t.tail(rows).setConstant(nan);
      for (Eigen::MatrixXd* mat : {&trace->q, &trace->qdot, &trace->tau, &trace->mu1, &trace->mu2,
                                   &trace->y, &trace->ydot, &trace->r, &trace->w}) {
        mat->bottomRows(rows).setConstant(nan);
      }
    }
  }
}

}  // namespace tunebench
