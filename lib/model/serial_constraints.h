// Servo constraints for serial manipulators of any size: joints that follow sinusoids, and an
// end effector that follows a path in task space (docs/model.md, "Constraints for serial
// manipulators"). Both implement lib/model/constraint.h (f, A = ∂f/∂q, c = −∂f/∂t,
// b = ċ − Ȧ q̇).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lib/model/constraint.h"
#include "lib/model/kdl_manipulator.h"

namespace tunebench {

// h chosen joints j follow r_j(t) = offset_j + amplitude_j sin(frequency_j t + phase_j):
//   f_j = q_j − r_j(t),  A_j = e_jᵀ,  c_j = ṙ_j(t),  b_j = r̈_j(t)   (Ȧ = 0).
class JointTrajectoryConstraint final : public Constraint {
 public:
  struct Options {
    int num_positions = 0;     // n of the system
    std::vector<int> joints;   // the constrained joints (indices into q, each once); h = size
    // One entry per constrained joint.
    std::vector<double> offset;     // [rad] (or m for a prismatic joint)
    std::vector<double> amplitude;  // [rad]
    std::vector<double> frequency;  // ω_j ≥ 0 [rad/s]
    std::vector<double> phase;      // [rad]
    std::string name = "joint_trajectory";
    // Returns false and sets *error naming the field, its value and what was expected.
    bool IsValid(std::string* error) const;
  };

  explicit JointTrajectoryConstraint(Options options);  // throws std::invalid_argument

  std::string name() const override { return options_.name; }
  int num_constraints() const override { return static_cast<int>(options_.joints.size()); }
  int num_positions() const override { return options_.num_positions; }
  void Evaluate(double t, const PositionVector& q, const PositionVector& qdot,
                ConstraintValues* out) const override;
  // 2π/ω₀ when every moving joint's frequency is an integer multiple of the smallest, ω₀ (then
  // the whole reference repeats); 0 when no joint moves or the frequencies have no such common
  // period (informational: the experiment's length is the scenario's period).
  double period() const override { return period_; }
  const Options& options() const { return options_; }

 private:
  Options options_;
  double period_ = 0.0;
};

// The end effector of a KdlManipulator (its tip link's origin) follows an ellipse in task space,
//   r(t) = centre + radius_u cos(ω t + φ) u + radius_v sin(ω t + φ) v,
// with u, v orthonormal axes of its plane, through h = 2 or 3 chosen coordinates S of the
// base frame (x, y, z = 0, 1, 2):
//   f = S (x_ee(q) − r(t)),  A = S J(q),  c = S ṙ(t),  b = S (r̈(t) − J̇ q̇).
// A circle is radius_u = radius_v; a planar arm in the x–y plane uses coordinates {0, 1}.
class TaskSpacePathConstraint final : public Constraint {
 public:
  struct Options {
    std::shared_ptr<const KdlManipulator> manipulator;
    std::vector<int> coordinates{0, 1};  // S: 2 or 3 distinct entries of {0, 1, 2}
    Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // [m], base frame
    double radius_u = 0.1;                             // [m] ≥ 0
    double radius_v = 0.1;                             // [m] ≥ 0
    Eigen::Vector3d axis_u = Eigen::Vector3d::UnitX();  // unit, orthogonal to axis_v
    Eigen::Vector3d axis_v = Eigen::Vector3d::UnitY();
    double frequency = 0.5;  // ω ≥ 0 [rad/s]
    double phase = 0.0;      // φ [rad]
    std::string name = "task_space_path";
    // Returns false and sets *error naming the field, its value and what was expected.
    bool IsValid(std::string* error) const;
  };

  explicit TaskSpacePathConstraint(Options options);  // throws std::invalid_argument

  std::string name() const override { return options_.name; }
  int num_constraints() const override { return static_cast<int>(options_.coordinates.size()); }
  int num_positions() const override { return options_.manipulator->num_positions(); }
  void Evaluate(double t, const PositionVector& q, const PositionVector& qdot,
                ConstraintValues* out) const override;
  // The path's period 2π/ω (0 for ω = 0, a fixed point).
  double period() const override;
  const Options& options() const { return options_; }

  // r(t), ṙ(t), r̈(t) in the base frame (all three coordinates).
  void Path(double t, Eigen::Vector3d* r, Eigen::Vector3d* rdot, Eigen::Vector3d* rddot) const;

 private:
  Options options_;
};

}  // namespace tunebench
