#include "lib/model/serial_constraints.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>

#include <fmt/format.h>

namespace tunebench {
namespace {

// Unit length and orthogonality of the path's axes are checked to this tolerance: the axes are
// typed in by hand, and 1e-9 still keeps the ellipse's radii exact to 1e-9 relative.
constexpr double kAxisTolerance = 1e-9;

std::string VectorText(const Eigen::Vector3d& v) {
  return fmt::format("[{}, {}, {}]", v.x(), v.y(), v.z());
}

}  // namespace

bool JointTrajectoryConstraint::Options::IsValid(std::string* error) const {
  const std::string field = "joint_trajectory";
  if (name.empty()) {
    *error = field + ".name is empty: expected a constraint name";
    return false;
  }
  if (num_positions < 1 || num_positions > kMaxPositions) {
    *error = fmt::format("{}.num_positions = {} is invalid: expected 1 to {} (kMaxPositions)",
                         field, num_positions, kMaxPositions);
    return false;
  }
  const int h = static_cast<int>(joints.size());
  const int max_h = std::min(num_positions, kMaxConstraints);
  if (h < 1 || h > max_h) {
    *error = fmt::format("{}.joints has {} entries: expected 1 to {} (min(n, kMaxConstraints))",
                         field, h, max_h);
    return false;
  }
  for (int j = 0; j < h; ++j) {
    if (joints[j] < 0 || joints[j] >= num_positions) {
      *error = fmt::format("{}.joints[{}] = {} is invalid: expected a joint index 0 to {}", field,
                           j, joints[j], num_positions - 1);
      return false;
    }
    if (std::find(joints.begin(), joints.begin() + j, joints[j]) != joints.begin() + j) {
      *error = fmt::format("{}.joints[{}] = {} is invalid: expected each joint once", field, j,
                           joints[j]);
      return false;
    }
  }
  struct List {
    const char* name;
    const std::vector<double>& values;
    bool non_negative;
  };
  for (const List& list : {List{"offset", offset, false}, List{"amplitude", amplitude, false},
                           List{"frequency", frequency, true}, List{"phase", phase, false}}) {
    if (static_cast<int>(list.values.size()) != h) {
      *error = fmt::format("{}.{} has {} entries: expected one per constrained joint ({})", field,
                           list.name, list.values.size(), h);
      return false;
    }
    for (int j = 0; j < h; ++j) {
      const double v = list.values[j];
      if (!std::isfinite(v) || (list.non_negative && v < 0)) {
        *error = fmt::format("{}.{}[{}] = {} is invalid: expected a finite number{}", field,
                             list.name, j, v, list.non_negative ? " >= 0" : "");
        return false;
      }
    }
  }
  return true;
}

JointTrajectoryConstraint::JointTrajectoryConstraint(Options options)
    : options_(std::move(options)) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
  // The smallest frequency of a moving joint, and whether every other is a multiple of it.
  double base = 0.0;
  for (std::size_t j = 0; j < options_.joints.size(); ++j) {
    const double w = options_.frequency[j];
    if (options_.amplitude[j] != 0 && w > 0 && (base == 0 || w < base)) base = w;
  }
  bool common = base > 0;
  for (std::size_t j = 0; common && j < options_.joints.size(); ++j) {
    if (options_.amplitude[j] == 0 || options_.frequency[j] == 0) continue;
    const double ratio = options_.frequency[j] / base;
    common = std::abs(ratio - std::round(ratio)) <= 1e-9 * ratio;
  }
  period_ = common ? 2.0 * std::numbers::pi / base : 0.0;
}

void JointTrajectoryConstraint::Evaluate(double t, const PositionVector& q,
                                         const PositionVector& /*qdot*/,
                                         ConstraintValues* out) const {
  const int h = num_constraints();
  out->f.resize(h);
  out->A = ConstraintJacobian::Zero(h, options_.num_positions);
  out->c.resize(h);
  out->b.resize(h);
  for (int j = 0; j < h; ++j) {
    const double a = options_.amplitude[j], w = options_.frequency[j];
    const double angle = w * t + options_.phase[j];
    const double s = std::sin(angle), c = std::cos(angle);
    const int joint = options_.joints[j];
    out->f[j] = q[joint] - (options_.offset[j] + a * s);
    out->A(j, joint) = 1.0;
    out->c[j] = a * w * c;       // −∂f/∂t = ṙ
    out->b[j] = -a * w * w * s;  // ċ − Ȧ q̇ = r̈ (A is constant)
  }
}

bool TaskSpacePathConstraint::Options::IsValid(std::string* error) const {
  const std::string field = "task_space_path";
  if (name.empty()) {
    *error = field + ".name is empty: expected a constraint name";
    return false;
  }
  if (manipulator == nullptr) {
    *error = field + ".manipulator is null: expected a KdlManipulator";
    return false;
  }
  const int h = static_cast<int>(coordinates.size());
  if (h != 2 && h != 3) {
    *error = fmt::format("{}.coordinates has {} entries: expected 2 or 3 of x, y, z (0, 1, 2)",
                         field, h);
    return false;
  }
  for (int i = 0; i < h; ++i) {
    if (coordinates[i] < 0 || coordinates[i] > 2) {
      *error = fmt::format("{}.coordinates[{}] = {} is invalid: expected 0, 1 or 2 (x, y, z)",
                           field, i, coordinates[i]);
      return false;
    }
    if (std::find(coordinates.begin(), coordinates.begin() + i, coordinates[i]) !=
        coordinates.begin() + i) {
      *error = fmt::format("{}.coordinates[{}] = {} is invalid: expected each coordinate once",
                           field, i, coordinates[i]);
      return false;
    }
  }
  const int n = manipulator->num_positions();
  if (h > n) {
    *error = fmt::format(
        "{}.coordinates has {} entries for '{}' with n = {} joints: expected at most n", field, h,
        manipulator->name(), n);
    return false;
  }
  if (!centre.allFinite()) {
    *error = fmt::format("{}.centre = {} is invalid: expected finite numbers [m]", field,
                         VectorText(centre));
    return false;
  }
  for (const auto& [radius_name, radius] :
       {std::pair<const char*, double>{"radius_u", radius_u}, {"radius_v", radius_v}}) {
    if (!(std::isfinite(radius) && radius >= 0)) {
      *error = fmt::format("{}.{} = {} is invalid: expected a finite number >= 0 [m]", field,
                           radius_name, radius);
      return false;
    }
  }
  for (const auto& [axis_name, axis] : {std::pair<const char*, const Eigen::Vector3d&>{
                                            "axis_u", axis_u},
                                        {"axis_v", axis_v}}) {
    if (!axis.allFinite() || std::abs(axis.norm() - 1.0) > kAxisTolerance) {
      *error = fmt::format("{}.{} = {} is invalid: expected a unit vector", field, axis_name,
                           VectorText(axis));
      return false;
    }
  }
  if (std::abs(axis_u.dot(axis_v)) > kAxisTolerance) {
    *error = fmt::format("{}.axis_u = {} and axis_v = {} are invalid: expected orthogonal axes",
                         field, VectorText(axis_u), VectorText(axis_v));
    return false;
  }
  if (!(std::isfinite(frequency) && frequency >= 0)) {
    *error = fmt::format("{}.frequency = {} is invalid: expected a finite number >= 0 [rad/s]",
                         field, frequency);
    return false;
  }
  if (!std::isfinite(phase)) {
    *error = fmt::format("{}.phase = {} is invalid: expected a finite number [rad]", field, phase);
    return false;
  }
  return true;
}

TaskSpacePathConstraint::TaskSpacePathConstraint(Options options) : options_(std::move(options)) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
}

double TaskSpacePathConstraint::period() const {
  return options_.frequency > 0 ? 2.0 * std::numbers::pi / options_.frequency : 0.0;
}

void TaskSpacePathConstraint::Path(double t, Eigen::Vector3d* r, Eigen::Vector3d* rdot,
                                   Eigen::Vector3d* rddot) const {
  const Options& o = options_;
  const double w = o.frequency;
  const double angle = w * t + o.phase;
  const double c = std::cos(angle), s = std::sin(angle);
  const Eigen::Vector3d u = o.radius_u * o.axis_u, v = o.radius_v * o.axis_v;
  *r = o.centre + c * u + s * v;
  *rdot = w * (-s * u + c * v);
  *rddot = -w * w * (c * u + s * v);
}

void TaskSpacePathConstraint::Evaluate(double t, const PositionVector& q,
                                       const PositionVector& qdot, ConstraintValues* out) const {
  Eigen::Vector3d x, jacobian_dot_qdot, r, rdot, rddot;
  EndEffectorJacobian J;
  options_.manipulator->EndEffectorKinematics(q, qdot, &x, &J, &jacobian_dot_qdot);
  Path(t, &r, &rdot, &rddot);
  const int h = num_constraints();
  const int n = num_positions();
  out->f.resize(h);
  out->A.resize(h, n);
  out->c.resize(h);
  out->b.resize(h);
  for (int i = 0; i < h; ++i) {
    const int k = options_.coordinates[i];
    out->f[i] = x[k] - r[k];
    out->A.row(i) = J.row(k);
    out->c[i] = rdot[k];                           // −∂f/∂t
    out->b[i] = rddot[k] - jacobian_dot_qdot[k];   // ċ − Ȧ q̇ with Ȧ q̇ = J̇ q̇
  }
}

}  // namespace tunebench
