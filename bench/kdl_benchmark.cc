// Cost of one closed-loop experiment on the KDL arms (lib/model/kdl_manipulator.h) against the
// cost of the KDL calls inside it: how much the experiment loop, the controller and the
// KdlManipulator wrapper add to KDL's own work. Results: docs/model.md#cost-of-an-experiment.
//
//   BM_KdlExperiment/<arm>      one experiment: the robust controller, digital ZOH, RK4 one step
//                               per sample (the general loop: fused_loop = false), tuning trace,
//                               Tp = 4π (N = 12 566). Arms: 0 two_link (the paper's scenario:
//                               θ1 + θ2 = 0, its mass sinusoids, ρ = [40, 0.1]), 1
//                               three_link_planar (two joints on sinusoids, per-constraint gains),
//                               2 puma560 (all six joints on sinusoids, shared gains)
//   BM_KdlDynamicsCalls/<arm>   the bare KDL calls of that experiment: ChainDynParam's JntToMass,
//                               JntToCoriolis and JntToGravity at every (q, q̇) at which the
//                               experiment called Dynamics (five per sample: the controller's
//                               nominal model and RK4's four stages), recorded once in the set-up
//   BM_KdlTaskSpaceExperiment   the three-link arm's end effector on a circle (h = 2)
//   BM_KdlTaskSpaceCalls        its bare KDL calls: the dynamics calls as above, and the
//                               constraint's forward kinematics, Jacobian and J̇ q̇ once per sample
//
//   ./build/bench/tunebench_bench --benchmark_filter='Kdl' --benchmark_repetitions=7
//       --benchmark_enable_random_interleaving=true --benchmark_report_aggregates_only=true
//   (one command; the two lines above are one)
//
// Each benchmark reports kdl_calls (Dynamics calls per experiment). Compare ratios of one run.
#include <cmath>
#include <memory>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>
#include <Eigen/QR>
#include <benchmark/benchmark.h>
#include <kdl/chain.hpp>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacdotsolver.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntarrayvel.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>

#include "lib/control/robust_controller.h"
#include "lib/model/kdl_manipulator.h"
#include "lib/model/serial_constraints.h"
#include "lib/model/uncertainty.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "lib/sim/trace.h"

namespace tunebench {
namespace {

// Forwards to a system and records the (q, q̇) of every Dynamics call (single-threaded set-up
// only). It changes no number: the experiment it runs is the real one.
class RecordingSystem final : public MechanicalSystem {
 public:
  explicit RecordingSystem(std::shared_ptr<const MechanicalSystem> system)
      : system_(std::move(system)) {}
  std::string name() const override { return system_->name(); }
  int num_positions() const override { return system_->num_positions(); }
  int num_inputs() const override { return system_->num_inputs(); }
  int num_parameters() const override { return system_->num_parameters(); }
  ParameterVector nominal_parameters() const override { return system_->nominal_parameters(); }
  std::vector<std::string> parameter_names() const override {
    return system_->parameter_names();
  }
  std::vector<std::string> position_names() const override { return system_->position_names(); }
  void Dynamics(double t, const PositionVector& q, const PositionVector& qdot,
                const ParameterVector& p, MassMatrix* M, PositionVector* Q) const override {
    if (recording_) calls_.push_back({q, qdot});
    system_->Dynamics(t, q, qdot, p, M, Q);
  }
  void Actuation(double t, const PositionVector& q, InputMatrix* B) const override {
    system_->Actuation(t, q, B);
  }
  bool actuation_is_constant() const override { return system_->actuation_is_constant(); }

  void StartRecording() const {
    calls_.clear();
    recording_ = true;
  }
  void StopRecording() const { recording_ = false; }
  const std::vector<std::pair<PositionVector, PositionVector>>& calls() const { return calls_; }

 private:
  std::shared_ptr<const MechanicalSystem> system_;
  mutable bool recording_ = false;
  mutable std::vector<std::pair<PositionVector, PositionVector>> calls_;
};

// The same for a constraint's Evaluate calls.
class RecordingConstraint final : public Constraint {
 public:
  explicit RecordingConstraint(std::shared_ptr<const Constraint> constraint)
      : constraint_(std::move(constraint)) {}
  std::string name() const override { return constraint_->name(); }
  int num_constraints() const override { return constraint_->num_constraints(); }
  int num_positions() const override { return constraint_->num_positions(); }
  void Evaluate(double t, const PositionVector& q, const PositionVector& qdot,
                ConstraintValues* out) const override {
    if (recording_) calls_.push_back({q, qdot});
    constraint_->Evaluate(t, q, qdot, out);
  }
  double period() const override { return constraint_->period(); }

  void StartRecording() const {
    calls_.clear();
    recording_ = true;
  }
  void StopRecording() const { recording_ = false; }
  const std::vector<std::pair<PositionVector, PositionVector>>& calls() const { return calls_; }

 private:
  std::shared_ptr<const Constraint> constraint_;
  mutable bool recording_ = false;
  mutable std::vector<std::pair<PositionVector, PositionVector>> calls_;
};

std::shared_ptr<KdlManipulator> Arm(const std::string& urdf_name, bool payload_is_parameter) {
  KdlManipulator::Options o = *KdlManipulator::BuiltinOptions(urdf_name);
  o.payload_is_parameter = payload_is_parameter;
  return std::make_shared<KdlManipulator>(o);
}

// Joints `joints` of an n-joint arm on sinusoids about `offsets`, period 4π.
std::shared_ptr<JointTrajectoryConstraint> JointSinusoids(int n, std::vector<int> joints,
                                                          const PositionVector& offsets) {
  JointTrajectoryConstraint::Options o;
  o.num_positions = n;
  for (std::size_t j = 0; j < joints.size(); ++j) {
    o.offset.push_back(offsets[joints[j]]);
    o.amplitude.push_back(0.2 + 0.05 * static_cast<double>(j));
    o.frequency.push_back(0.5 * static_cast<double>(1 + j % 2));
    o.phase.push_back(0.0);
  }
  o.joints = std::move(joints);
  return std::make_shared<JointTrajectoryConstraint>(o);
}

// ±5 % on every link mass (two frequencies), and the payload as it is.
std::shared_ptr<SinusoidalUncertainty> MassSinusoids(const KdlManipulator& arm) {
  std::vector<SinusoidalUncertainty::Term> terms(arm.num_parameters());
  const ParameterVector nominal = arm.nominal_parameters();
  for (int k = 0; k < arm.num_parameters(); ++k) {
    terms[k].sin_amplitude = 0.05 * nominal[k];
    terms[k].frequency = 0.5 * (1 + k % 2);
  }
  return std::make_shared<SinusoidalUncertainty>(std::move(terms));
}

// Joint angles that put the three-link arm's end effector at `target` (Gauss–Newton with the
// minimum-norm step).
PositionVector ReachFor(const KdlManipulator& arm, const Eigen::Vector2d& target) {
  PositionVector q(3);
  q << -0.3, 0.9, 0.9;
  for (int iteration = 0; iteration < 50; ++iteration) {
    Eigen::Vector3d x;
    EndEffectorJacobian J;
    arm.EndEffectorKinematics(q, q, &x, &J, nullptr);
    const Eigen::Vector2d error = target - x.head<2>();
    if (error.norm() < 1e-14) break;
    const Eigen::MatrixXd J2 = J.topRows(2);
    q += J2.completeOrthogonalDecomposition().solve(error);
  }
  return q;
}

struct KdlCase {
  std::string label;
  std::shared_ptr<KdlManipulator> arm;
  std::shared_ptr<RecordingSystem> recording_system;
  std::shared_ptr<RecordingConstraint> recording_constraint;
  Scenario scenario;
  std::shared_ptr<const Controller> controller;
  GainVector gains;
};

SimulationOptions GeneralLoop() {
  SimulationOptions o;
  o.fused_loop = false;
  return o;
}

// Arm 0, 1, 2 (see the header); task_space: the three-link circle.
KdlCase MakeCase(int arm_index, bool task_space) {
  KdlCase c;
  Scenario& s = c.scenario;
  s.period = 4.0 * std::numbers::pi;
  std::shared_ptr<const Constraint> constraint;
  if (task_space) {
    c.label = "three_link_planar/circle";
    c.arm = Arm("three_link_planar", true);
    TaskSpacePathConstraint::Options path;
    path.manipulator = c.arm;
    path.centre = Eigen::Vector3d(0.8, -0.6, 0.0);  // below the shoulder, the arm hanging
    path.radius_u = path.radius_v = 0.3;
    path.frequency = 0.5;
    constraint = std::make_shared<TaskSpacePathConstraint>(path);
    s.q0 = ReachFor(*c.arm, Eigen::Vector2d(1.11, -0.61));  // 1 cm off r(0) = (1.1, −0.6)
    s.uncertainty = MassSinusoids(*c.arm);
    RobustController::Gains gains;
    gains.layout = RobustController::Layout::kPerConstraint;
    gains.num_constraints = 2;
    c.controller = std::make_shared<RobustController>(c.arm, gains);
    c.gains.resize(4);
    c.gains << 100, 20, 100, 20;
  } else if (arm_index == 0) {
    c.label = "two_link/paper";
    c.arm = Arm("two_link", false);
    const Scenario paper = PaperScenario();
    constraint = paper.constraint;
    s.q0 = paper.q0;
    s.uncertainty = paper.uncertainty;
    c.controller = std::make_shared<RobustController>(c.arm);
    c.gains.resize(2);
    c.gains << 40, 0.1;
  } else if (arm_index == 1) {
    c.label = "three_link_planar/joints";
    c.arm = Arm("three_link_planar", true);
    s.q0.resize(3);
    s.q0 << 0.3, -0.6, 0.4;
    constraint = JointSinusoids(3, {0, 1}, s.q0);
    s.uncertainty = MassSinusoids(*c.arm);
    RobustController::Gains gains;
    gains.layout = RobustController::Layout::kPerConstraint;
    gains.num_constraints = 2;
    c.controller = std::make_shared<RobustController>(c.arm, gains);
    c.gains.resize(4);
    c.gains << 100, 20, 100, 20;
  } else {
    c.label = "puma560/joints";
    c.arm = Arm("puma560", true);
    s.q0.resize(6);
    s.q0 << 0, std::numbers::pi / 4, std::numbers::pi, 0, std::numbers::pi / 4, 0;  // "qn"
    constraint = JointSinusoids(6, {0, 1, 2, 3, 4, 5}, s.q0);
    s.uncertainty = MassSinusoids(*c.arm);
    c.controller = std::make_shared<RobustController>(c.arm);
    c.gains.resize(2);
    c.gains << 100, 20;
  }
  s.name = "kdl_" + c.label;
  s.qdot0 = PositionVector::Zero(c.arm->num_positions());
  s.system = c.arm;
  s.constraint = constraint;
  c.recording_system = std::make_shared<RecordingSystem>(c.arm);
  c.recording_constraint = std::make_shared<RecordingConstraint>(constraint);
  return c;
}

ExperimentInput Input(const GainVector& gains) {
  ExperimentInput in;
  in.gains = gains;
  in.recording = TraceRecording::kTuning;
  return in;
}

// Records every Dynamics and Evaluate call of one experiment, the plant's and the controller's
// nominal model's, by running it with both wrapped in recorders.
struct Recorded {
  std::vector<std::pair<PositionVector, PositionVector>> dynamics;
  std::vector<std::pair<PositionVector, PositionVector>> constraint;
  int samples = 0;
};

Recorded RecordCalls(const KdlCase& c, benchmark::State& state) {
  std::shared_ptr<const Controller> controller;
  if (c.gains.size() == 2) {
    controller = std::make_shared<RobustController>(c.recording_system);
  } else {
    RobustController::Gains gains;
    gains.layout = RobustController::Layout::kPerConstraint;
    gains.num_constraints = c.scenario.constraint->num_constraints();
    controller = std::make_shared<RobustController>(c.recording_system, gains);
  }
  Scenario recording = c.scenario;
  recording.system = c.recording_system;
  recording.constraint = c.recording_constraint;
  const Experiment e(recording, controller, GeneralLoop());
  Trace trace;
  c.recording_system->StartRecording();
  c.recording_constraint->StartRecording();
  e.Run(Input(c.gains), &trace);
  c.recording_system->StopRecording();
  c.recording_constraint->StopRecording();
  if (!trace.status.ok()) {
    state.SkipWithError(("experiment failed: " + trace.status.message).c_str());
  }
  return {c.recording_system->calls(), c.recording_constraint->calls(), e.num_samples()};
}

void TimeExperiment(benchmark::State& state, bool task_space) {
  const KdlCase c = MakeCase(static_cast<int>(state.range(0)), task_space);
  const Recorded recorded = RecordCalls(c, state);
  const Experiment e(c.scenario, c.controller, GeneralLoop());
  Trace trace;
  e.Run(Input(c.gains), &trace);
  for (auto _ : state) {
    e.Run(Input(c.gains), &trace);
    benchmark::DoNotOptimize(trace);
  }
  state.SetLabel(c.label);
  state.counters["kdl_calls"] = static_cast<double>(recorded.dynamics.size());
  state.counters["experiments/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void TimeBareCalls(benchmark::State& state, bool task_space) {
  const KdlCase c = MakeCase(static_cast<int>(state.range(0)), task_space);
  const Recorded recorded = RecordCalls(c, state);
  const unsigned n = static_cast<unsigned>(c.arm->num_positions());
  const KDL::Chain chain = c.arm->ChainWithParameters(c.arm->nominal_parameters());
  const Eigen::Vector3d g = c.arm->options().gravity;
  KDL::ChainDynParam dynamics(chain, KDL::Vector(g.x(), g.y(), g.z()));
  KDL::ChainFkSolverPos_recursive position_solver(chain);
  KDL::ChainJntToJacSolver jacobian_solver(chain);
  KDL::ChainJntToJacDotSolver jacobian_dot_solver(chain);
  // The recorded states as KDL arrays, so that only the solvers are timed.
  std::vector<KDL::JntArray> q, qdot;
  for (const auto& [qi, qdoti] : recorded.dynamics) {
    q.emplace_back(n);
    qdot.emplace_back(n);
    q.back().data = qi;
    qdot.back().data = qdoti;
  }
  std::vector<KDL::JntArrayVel> kinematics;
  for (const auto& [qi, qdoti] : recorded.constraint) {
    kinematics.emplace_back(n);
    kinematics.back().q.data = qi;
    kinematics.back().qdot.data = qdoti;
  }
  KDL::JntSpaceInertiaMatrix M(n);
  KDL::JntArray coriolis(n), gravity(n);
  KDL::Frame frame;
  KDL::Jacobian jacobian(n);
  KDL::Twist jacobian_dot_qdot;
  for (auto _ : state) {
    for (std::size_t i = 0; i < q.size(); ++i) {
      dynamics.JntToMass(q[i], M);
      dynamics.JntToCoriolis(q[i], qdot[i], coriolis);
      dynamics.JntToGravity(q[i], gravity);
      benchmark::DoNotOptimize(M.data.data());
      benchmark::DoNotOptimize(coriolis.data.data());
      benchmark::DoNotOptimize(gravity.data.data());
    }
    if (task_space) {
      for (const KDL::JntArrayVel& state_i : kinematics) {
        position_solver.JntToCart(state_i.q, frame);
        jacobian_solver.JntToJac(state_i.q, jacobian);
        jacobian_dot_solver.JntToJacDot(state_i, jacobian_dot_qdot);
        benchmark::DoNotOptimize(frame);
        benchmark::DoNotOptimize(jacobian.data.data());
        benchmark::DoNotOptimize(jacobian_dot_qdot);
      }
    }
  }
  state.SetLabel(c.label);
  state.counters["kdl_calls"] = static_cast<double>(recorded.dynamics.size());
  state.counters["experiments/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

void BM_KdlExperiment(benchmark::State& state) { TimeExperiment(state, false); }
BENCHMARK(BM_KdlExperiment)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

void BM_KdlDynamicsCalls(benchmark::State& state) { TimeBareCalls(state, false); }
BENCHMARK(BM_KdlDynamicsCalls)->DenseRange(0, 2)->Unit(benchmark::kMillisecond);

void BM_KdlTaskSpaceExperiment(benchmark::State& state) { TimeExperiment(state, true); }
BENCHMARK(BM_KdlTaskSpaceExperiment)->Arg(1)->Unit(benchmark::kMillisecond);

void BM_KdlTaskSpaceCalls(benchmark::State& state) { TimeBareCalls(state, true); }
BENCHMARK(BM_KdlTaskSpaceCalls)->Arg(1)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace tunebench
