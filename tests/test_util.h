// Shared set-up for the tunebench test suite: scenarios, random states, small test-only
// controllers and an independent reference model of the two-link manipulator.
//
// Everything here is header-only and inline, so any tests/*_test.cc may include it.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <numbers>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>

#include "lib/control/controller.h"
#include "lib/core/types.h"
#include "lib/model/constraint.h"
#include "lib/model/two_link_constraints.h"
#include "lib/model/two_link_manipulator.h"
#include "lib/model/uncertainty.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "lib/sim/trace.h"

namespace tunebench::testing {

// The one seed of every random draw in the tests (states, gains, paths).
inline constexpr std::uint64_t kTestSeed = 0x7E57'5EEDULL;

// ---------------------------------------------------------------------------------------------
// Scenarios.

// The paper's scenario with true = nominal parameters (docs/controller.md: Theorem 1 tests use the
// nominal plant).
inline Scenario NominalPaperScenario() {
  Scenario s = PaperScenario();
  s.name = "paper_nominal";
  s.uncertainty = std::make_shared<NoUncertainty>();
  return s;
}

// The h = 2 swinging-link constraint on the nominal manipulator, same initial state, one
// constraint period.
inline Scenario NominalSwingingScenario(double amplitude = 0.5, double frequency = 0.5) {
  Scenario s = NominalPaperScenario();
  s.name = "swinging_nominal";
  auto constraint = std::make_shared<SwingingLinkConstraint>(amplitude, frequency);
  s.period = constraint->period();
  s.constraint = constraint;
  return s;
}

// The same scenario with another constraint (which must be written for n = 2).
inline Scenario WithConstraint(Scenario s, std::shared_ptr<const Constraint> constraint) {
  s.constraint = std::move(constraint);
  return s;
}

inline GainVector Gains(double kp, double kd) {
  GainVector g(2);
  g << kp, kd;
  return g;
}

inline ExperimentInput Input(const GainVector& gains, std::uint64_t experiment_index = 0,
                             const Eigen::MatrixXd* reference = nullptr) {
  ExperimentInput in;
  in.gains = gains;
  in.reference = reference;
  in.experiment_index = experiment_index;
  return in;
}

// Continuous-time law (controller inside the right-hand side), dopri5 at tight tolerances.
inline SimulationOptions ContinuousDopri5(double tolerance = 1e-12) {
  SimulationOptions o;
  o.mode = ControlMode::kContinuous;
  o.integrator = IntegratorKind::kDopri5;
  o.absolute_tolerance = tolerance;
  o.relative_tolerance = tolerance;
  return o;
}

// Digital ZOH loop, dopri5 at tight tolerances (the accuracy reference for RK4).
inline SimulationOptions DigitalDopri5(double tolerance = 1e-12) {
  SimulationOptions o;
  o.mode = ControlMode::kDigital;
  o.integrator = IntegratorKind::kDopri5;
  o.absolute_tolerance = tolerance;
  o.relative_tolerance = tolerance;
  return o;
}

// ---------------------------------------------------------------------------------------------
// Random states with a fixed seed. std::mt19937_64 is fully specified by the standard and the
// mapping to doubles is done here, so the draws are the same everywhere.
class StateGenerator {
 public:
  explicit StateGenerator(std::uint64_t seed = kTestSeed) : engine_(seed) {}

  double Uniform(double lo, double hi) {
    const double u = static_cast<double>(engine_() >> 11) * 0x1.0p-53;
    return lo + (hi - lo) * u;
  }
  // log-uniform in [lo, hi], lo > 0.
  double LogUniform(double lo, double hi) {
    return std::exp(Uniform(std::log(lo), std::log(hi)));
  }
  PositionVector Positions(int n, double lo, double hi) {
    PositionVector v(n);
    for (int i = 0; i < n; ++i) v[i] = Uniform(lo, hi);
    return v;
  }
  ConstraintVector ConstraintSpace(int h, double lo, double hi) {
    ConstraintVector v(h);
    for (int i = 0; i < h; ++i) v[i] = Uniform(lo, hi);
    return v;
  }

  struct State {
    double t;
    PositionVector q;
    PositionVector qdot;
  };
  // q ∈ [−π, π]ⁿ, q̇ ∈ [−3, 3]ⁿ rad/s, t ∈ [0, 4π] s.
  State Next(int n = 2) {
    State s;
    s.t = Uniform(0.0, 4.0 * std::numbers::pi);
    s.q = Positions(n, -std::numbers::pi, std::numbers::pi);
    s.qdot = Positions(n, -3.0, 3.0);
    return s;
  }

 private:
  std::mt19937_64 engine_;
};

// ---------------------------------------------------------------------------------------------
// Owns the storage a ControllerInput refers to.
struct ControllerInputData {
  double t = 0.0;
  PositionVector q, qdot;
  ConstraintValues constraint;
  ConstraintVector y, ydot, r, rdot;
  GainVector gains;
  ControllerStateVector state = ControllerStateVector(0);

  ControllerInput View() const {
    return ControllerInput{t, q, qdot, constraint, y, ydot, r, rdot, gains, state};
  }
};

// ---------------------------------------------------------------------------------------------
// Test-only controllers.

// τ = 0, w = 0: the free (passive) plant. NominalController is not this: it applies μ1.
class ZeroTorqueController final : public Controller {
 public:
  explicit ZeroTorqueController(int num_inputs) : m_(num_inputs) {}
  std::string name() const override { return "zero_torque"; }
  std::vector<GainSpec> gain_specs() const override { return {}; }
  bool Compute(const ControllerInput& input, ControllerOutput* output,
               std::string* /*error*/) const override {
    const Eigen::Index h = input.constraint.f.size();
    output->tau = InputVector::Zero(m_);
    output->mu1 = InputVector::Zero(m_);
    output->mu2 = InputVector::Zero(m_);
    output->w = ConstraintVector::Zero(h);
    output->state_derivative.resize(0);
    return true;
  }

 private:
  int m_;
};

// ---------------------------------------------------------------------------------------------
// Test-only systems.

// The manipulator with one input, B(q) = M̄(q)⁻¹ Aᵀ for A = [1 1]: an under-actuated (m = 1),
// state-dependent B for which Assumption 2 holds at every q, because A M̄⁻¹ = Bᵀ (M̄ symmetric)
// and Bᵀ B B⁺ = (B B⁺ B)ᵀ = Bᵀ, so A M̄⁻¹ B B⁺ = A M̄⁻¹.
class SingleInputTwoLink final : public MechanicalSystem {
 public:
  std::string name() const override { return "single_input_two_link"; }
  int num_positions() const override { return 2; }
  int num_inputs() const override { return 1; }
  int num_parameters() const override { return 2; }
  ParameterVector nominal_parameters() const override { return arm_.nominal_parameters(); }
  std::vector<std::string> parameter_names() const override { return arm_.parameter_names(); }
  std::vector<std::string> position_names() const override { return arm_.position_names(); }
  void Dynamics(double t, const PositionVector& q, const PositionVector& qdot,
                const ParameterVector& p, MassMatrix* M, PositionVector* Q) const override {
    arm_.Dynamics(t, q, qdot, p, M, Q);
  }
  void Actuation(double t, const PositionVector& q, InputMatrix* B) const override {
    MassMatrix M;
    PositionVector Q;
    const PositionVector zero = PositionVector::Zero(2);
    arm_.Dynamics(t, q, zero, arm_.nominal_parameters(), &M, &Q);
    const Eigen::Matrix2d M_inv = Eigen::Matrix2d(M).inverse();
    B->resize(2, 1);
    (*B)(0, 0) = M_inv(0, 0) + M_inv(0, 1);  // M̄⁻¹ [1 1]ᵀ
    (*B)(1, 0) = M_inv(1, 0) + M_inv(1, 1);
  }
  bool actuation_is_constant() const override { return false; }

 private:
  TwoLinkManipulator arm_;
};

// ---------------------------------------------------------------------------------------------
// An independent model of the two-link manipulator, written from the geometry (docs/model.md: point
// masses at the link tips, angles from the horizontal), not from the lib's formulas.
//
//   p1 = l1 [cos θ1, sin θ1],   p2 = p1 + l2 [cos(θ1+θ2), sin(θ1+θ2)]
//   T  = ½ m1 |ṗ1|² + ½ m2 |ṗ2|² = ½ q̇ᵀ M q̇,  M = Σ m_i J_iᵀ J_i,   V = g (m1 y1 + m2 y2)
struct ReferenceTwoLink {
  double l1 = 1.0, l2 = 2.0, g = 9.8;

  // Jacobians of the tip positions.
  void Jacobians(const Eigen::Vector2d& q, Eigen::Matrix2d* J1, Eigen::Matrix2d* J2) const {
    const double s1 = std::sin(q[0]), c1 = std::cos(q[0]);
    const double s12 = std::sin(q[0] + q[1]), c12 = std::cos(q[0] + q[1]);
    *J1 << -l1 * s1, 0.0,  //
        l1 * c1, 0.0;
    *J2 << -l1 * s1 - l2 * s12, -l2 * s12,  //
        l1 * c1 + l2 * c12, l2 * c12;
  }
  Eigen::Matrix2d MassMatrix(const Eigen::Vector2d& q, double m1, double m2) const {
    Eigen::Matrix2d J1, J2;
    Jacobians(q, &J1, &J2);
    return m1 * J1.transpose() * J1 + m2 * J2.transpose() * J2;
  }
  double Potential(const Eigen::Vector2d& q, double m1, double m2) const {
    const double y1 = l1 * std::sin(q[0]);
    const double y2 = y1 + l2 * std::sin(q[0] + q[1]);
    return g * (m1 * y1 + m2 * y2);
  }
  double Kinetic(const Eigen::Vector2d& q, const Eigen::Vector2d& qdot, double m1,
                 double m2) const {
    Eigen::Matrix2d J1, J2;
    Jacobians(q, &J1, &J2);
    return 0.5 * m1 * (J1 * qdot).squaredNorm() + 0.5 * m2 * (J2 * qdot).squaredNorm();
  }
  double Energy(const Eigen::Vector2d& q, const Eigen::Vector2d& qdot, double m1,
                double m2) const {
    return Kinetic(q, qdot, m1, m2) + Potential(q, m1, m2);
  }
};

// ---------------------------------------------------------------------------------------------
// Small numeric helpers.

// "1.23e-11": for RecordProperty of achieved accuracies.
inline std::string Sci(double x) {
  std::ostringstream s;
  s.precision(3);
  s << std::scientific << x;
  return s.str();
}

inline double MaxAbsDiff(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  return (a - b).cwiseAbs().maxCoeff();
}

inline Eigen::Vector2d ToVector2(const Eigen::MatrixXd& rows, int k) {
  return Eigen::Vector2d(rows(k, 0), rows(k, 1));
}

// True when every recorded signal of the two traces is bit-identical (NaN rows included).
inline bool BitIdentical(const Trace& a, const Trace& b) {
  auto same = [](const Eigen::MatrixXd& x, const Eigen::MatrixXd& y) {
    if (x.rows() != y.rows() || x.cols() != y.cols()) return false;
    for (Eigen::Index i = 0; i < x.size(); ++i) {
      const double u = x.data()[i], v = y.data()[i];
      if (!(u == v) && !(std::isnan(u) && std::isnan(v))) return false;
    }
    return true;
  };
  return a.num_samples == b.num_samples && a.num_recorded == b.num_recorded &&
         a.sample_time == b.sample_time && same(a.t, b.t) && same(a.q, b.q) &&
         same(a.qdot, b.qdot) && same(a.tau, b.tau) && same(a.mu1, b.mu1) &&
         same(a.mu2, b.mu2) && same(a.y, b.y) && same(a.ydot, b.ydot) && same(a.r, b.r) &&
         same(a.w, b.w) && a.status.outcome == b.status.outcome &&
         a.status.time == b.status.time && a.status.message == b.status.message;
}

}  // namespace tunebench::testing
