// The config-facing declarations of serial manipulators from URDF and their tasks: what
// `[scenario.urdf]`, `[scenario.joint_trajectory]` and `[scenario.task_path]` hold, turned into
// KdlManipulator / JointTrajectoryConstraint / TaskSpacePathConstraint options (which take
// Eigen vectors, joint indices and the arm itself). Registered in components.cc.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "lib/model/kdl_manipulator.h"
#include "lib/model/serial_constraints.h"

namespace tunebench {

// A serial arm: a built-in URDF by name, or a URDF file (read once, at most 4 MiB).
struct UrdfArmOptions {
  std::string model = "three_link_planar";  // BuiltinUrdf names; "" when `file` is given
  std::string file;                         // a URDF file instead of a built-in model
  std::string base_link, tip_link;          // "" = the built-in model's
  std::vector<double> gravity;              // [gx, gy, gz] [m/s²]; [] = the model's
  double payload_mass = 0.0;                // nominal payload at the tip [kg]
  std::vector<double> payload_offset = {0.0, 0.0, 0.0};  // in the tip link's frame [m]
  bool payload_is_parameter = true;         // m_payload is the last physical parameter
  std::vector<std::string> uncertain_links;  // [] = every moving link with a mass

  template <class Visitor>
  void VisitFields(Visitor& v) {
    v.Field("model", &model, "built-in URDF: \"two_link\", \"three_link_planar\", \"puma560\" (docs/model.md)");
    v.Field("file", &file, "a URDF file instead of a built-in model (model = \"\")");
    v.Field("base_link", &base_link, "the chain's root link; \"\" = the model's");
    v.Field("tip_link", &tip_link, "the chain's last link (the end effector); \"\" = the model's");
    v.Field("gravity", &gravity, "[gx, gy, gz] in the base frame [m/s²]; [] = the model's");
    v.Field("payload_mass", &payload_mass, "nominal point mass at the tip >= 0 [kg]");
    v.Field("payload_offset", &payload_offset, "the payload's position in the tip frame [m]");
    v.Field("payload_is_parameter", &payload_is_parameter,
            "the payload mass is an uncertain parameter (the last one)");
    v.Field("uncertain_links", &uncertain_links,
            "links whose masses are parameters, in order; [] = every moving link with a mass");
  }
  bool IsValid(std::string* error) const;  // what can be checked without reading the URDF
  // The manipulator's options (reads `file`); throws std::invalid_argument naming the key.
  KdlManipulator::Options Resolve() const;
};

// Joints that follow q_j = offset_j + amplitude_j sin(frequency_j t + phase_j).
struct JointTrajectoryTaskOptions {
  std::vector<std::string> joints;  // joint names; [] = every joint
  std::vector<double> offset, amplitude, frequency, phase;  // one per joint, or one for all
  template <class Visitor>
  void VisitFields(Visitor& v) {
    v.Field("joints", &joints, "constrained joints by name; [] = every joint of the system");
    v.Field("offset", &offset, "offset_j [rad], one per joint or one for all");
    v.Field("amplitude", &amplitude, "amplitude_j [rad], one per joint or one for all");
    v.Field("frequency", &frequency, "ω_j >= 0 [rad/s], one per joint or one for all");
    v.Field("phase", &phase, "phase_j [rad], one per joint or one for all ([] = 0)");
  }
  bool IsValid(std::string* error) const;
  // For the system's joint names; throws std::invalid_argument naming the key.
  JointTrajectoryConstraint::Options Resolve(const std::vector<std::string>& joint_names) const;
};

// The end effector follows an ellipse through 2 or 3 base-frame coordinates.
struct TaskPathOptions {
  std::string coordinates = "xy";  // "xy", "xz", "yz" or "xyz"
  std::vector<double> centre = {1.0, -0.6, 0.0};  // [m]
  double radius_u = 0.15, radius_v = 0.15;        // [m]
  std::vector<double> axis_u = {1.0, 0.0, 0.0}, axis_v = {0.0, 1.0, 0.0};
  double frequency = 0.5, phase = 0.0;            // [rad/s], [rad]
  template <class Visitor>
  void VisitFields(Visitor& v) {
    v.Field("coordinates", &coordinates, "the end effector's constrained coordinates: \"xy\", \"xz\", \"yz\" or \"xyz\"");
    v.Field("centre", &centre, "the ellipse's centre in the base frame [m]");
    v.Field("radius_u", &radius_u, "semi-axis along axis_u >= 0 [m]");
    v.Field("radius_v", &radius_v, "semi-axis along axis_v >= 0 [m]");
    v.Field("axis_u", &axis_u, "unit vector of the ellipse's plane");
    v.Field("axis_v", &axis_v, "unit vector orthogonal to axis_u");
    v.Field("frequency", &frequency, "ω >= 0 [rad/s]: r(t) = centre + radius_u cos(ωt + φ) u + radius_v sin(ωt + φ) v");
    v.Field("phase", &phase, "φ [rad]");
  }
  bool IsValid(std::string* error) const;
  TaskSpacePathConstraint::Options Resolve(std::shared_ptr<const KdlManipulator> arm) const;
};

}  // namespace tunebench
