#include "lib/components/serial_arms.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include <fmt/format.h>
#include <fmt/ranges.h>

namespace tunebench {
namespace {

constexpr std::uintmax_t kMaxUrdfBytes = std::uintmax_t{4} << 20;

Eigen::Vector3d Vector3(const char* key, const std::vector<double>& v) {
  if (v.size() != 3 || !std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); })) {
    throw std::invalid_argument(fmt::format("{} = [{}] is invalid: expected 3 finite numbers", key, fmt::join(v, ", ")));
  }
  return {v[0], v[1], v[2]};
}

// A URDF file: a regular file of at most 4 MiB (never a FIFO or a device, which could block).
std::string ReadUrdf(const std::string& path) {
  std::error_code ec;
  const auto status = std::filesystem::status(path, ec);
  if (ec || !std::filesystem::is_regular_file(status)) {
    throw std::invalid_argument(fmt::format("file = \"{}\" is invalid: expected a regular URDF file", path));
  }
  const auto bytes = std::filesystem::file_size(path, ec);
  if (ec || bytes > kMaxUrdfBytes) {
    throw std::invalid_argument(fmt::format("file = \"{}\" is invalid: expected a URDF file of at most 4 MiB", path));
  }
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  if (!in.good() && !in.eof()) throw std::invalid_argument(fmt::format("file = \"{}\" could not be read", path));
  return text.str();
}

// One value per joint, or one for all; `fill` when empty (or an error when fill is NaN).
std::vector<double> PerJoint(const char* key, const std::vector<double>& given, std::size_t h, double fill) {
  if (given.empty() && !std::isnan(fill)) return std::vector<double>(h, fill);
  if (given.size() == 1) return std::vector<double>(h, given[0]);
  if (given.size() == h) return given;
  throw std::invalid_argument(fmt::format("{} has {} values: expected 1 or {}, one per constrained joint", key, given.size(), h));
}

}  // namespace

bool UrdfArmOptions::IsValid(std::string* error) const {
  if (model.empty() == file.empty()) {
    *error = fmt::format("model = \"{}\" is invalid: expected a built-in model or a file, exactly one of them", model);
    return false;
  }
  if (!model.empty() && !BuiltinUrdf(model)) {
    *error = fmt::format("model = \"{}\" is invalid: expected one of the built-in URDFs (docs/model.md)", model);
    return false;
  }
  if (!(std::isfinite(payload_mass) && payload_mass >= 0)) {
    *error = fmt::format("payload_mass = {} is invalid: expected a finite number >= 0", payload_mass);
    return false;
  }
  for (const auto& [key, v] : {std::pair{"gravity", &gravity}, std::pair{"payload_offset", &payload_offset}}) {
    if ((v->size() != 3 && !(v->empty() && std::string(key) == "gravity")) ||
        !std::all_of(v->begin(), v->end(), [](double x) { return std::isfinite(x); })) {
      *error = fmt::format("{} = [{}] is invalid: expected 3 finite numbers", key, fmt::join(*v, ", "));
      return false;
    }
  }
  return true;
}

KdlManipulator::Options UrdfArmOptions::Resolve() const {
  std::string error;
  if (!IsValid(&error)) throw std::invalid_argument(error);
  KdlManipulator::Options o;
  if (!model.empty()) {
    o = *KdlManipulator::BuiltinOptions(model);
  } else {
    o.urdf = ReadUrdf(file);
    o.name = "kdl_urdf";
  }
  if (!base_link.empty()) o.base_link = base_link;
  if (!tip_link.empty()) o.tip_link = tip_link;
  if (!gravity.empty()) o.gravity = Vector3("gravity", gravity);
  o.payload_mass = payload_mass;
  o.payload_offset = Vector3("payload_offset", payload_offset);
  o.payload_is_parameter = payload_is_parameter;
  o.uncertain_links = uncertain_links;
  return o;
}

bool JointTrajectoryTaskOptions::IsValid(std::string* error) const {
  for (const auto& [key, v] : {std::pair{"offset", &offset}, std::pair{"amplitude", &amplitude},
                               std::pair{"frequency", &frequency}, std::pair{"phase", &phase}}) {
    if (!std::all_of(v->begin(), v->end(), [](double x) { return std::isfinite(x); })) {
      *error = fmt::format("{} = [{}] is invalid: expected finite numbers", key, fmt::join(*v, ", "));
      return false;
    }
  }
  if (std::any_of(frequency.begin(), frequency.end(), [](double w) { return w < 0; })) {
    *error = fmt::format("frequency = [{}] is invalid: expected numbers >= 0", fmt::join(frequency, ", "));
    return false;
  }
  return true;
}

JointTrajectoryConstraint::Options JointTrajectoryTaskOptions::Resolve(
    const std::vector<std::string>& joint_names) const {
  JointTrajectoryConstraint::Options o;
  o.num_positions = static_cast<int>(joint_names.size());
  const std::vector<std::string> names = joints.empty() ? joint_names : joints;
  for (const std::string& name : names) {
    const auto it = std::find(joint_names.begin(), joint_names.end(), name);
    if (it == joint_names.end()) {
      throw std::invalid_argument(fmt::format("joints = [{}] is invalid: expected names of the system's joints [{}]",
                                              fmt::join(names, ", "), fmt::join(joint_names, ", ")));
    }
    o.joints.push_back(static_cast<int>(it - joint_names.begin()));
  }
  const std::size_t h = names.size();
  o.offset = PerJoint("offset", offset, h, 0.0);
  o.amplitude = PerJoint("amplitude", amplitude, h, NAN);
  o.frequency = PerJoint("frequency", frequency, h, NAN);
  o.phase = PerJoint("phase", phase, h, 0.0);
  return o;
}

bool TaskPathOptions::IsValid(std::string* error) const {
  if (coordinates != "xy" && coordinates != "xz" && coordinates != "yz" && coordinates != "xyz") {
    *error = fmt::format("coordinates = \"{}\" is invalid: expected \"xy\", \"xz\", \"yz\" or \"xyz\"", coordinates);
    return false;
  }
  return true;
}

TaskSpacePathConstraint::Options TaskPathOptions::Resolve(std::shared_ptr<const KdlManipulator> arm) const {
  std::string error;
  if (!IsValid(&error)) throw std::invalid_argument(error);
  TaskSpacePathConstraint::Options o;
  o.manipulator = std::move(arm);
  o.coordinates.clear();
  for (char c : coordinates) o.coordinates.push_back(c - 'x');
  o.centre = Vector3("centre", centre);
  o.radius_u = radius_u;
  o.radius_v = radius_v;
  o.axis_u = Vector3("axis_u", axis_u);
  o.axis_v = Vector3("axis_v", axis_v);
  o.frequency = frequency;
  o.phase = phase;
  return o;
}

}  // namespace tunebench
