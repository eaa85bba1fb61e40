#include "lib/model/kdl_manipulator.h"

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>
#include <kdl/chaindynparam.hpp>
#include <kdl/chainfksolverpos_recursive.hpp>
#include <kdl/chainjnttojacdotsolver.hpp>
#include <kdl/chainjnttojacsolver.hpp>
#include <kdl/frames.hpp>
#include <kdl/jacobian.hpp>
#include <kdl/jntarray.hpp>
#include <kdl/jntarrayvel.hpp>
#include <kdl/jntspaceinertiamatrix.hpp>
#include <kdl/tree.hpp>
#include <kdl_parser/kdl_parser.hpp>

#include "lib/model/urdf/builtin_urdf.h"

namespace tunebench {
namespace {

// Ids start at 1 and are never reused, so a workspace can never be taken for another arm's.
std::atomic<std::uint64_t> g_next_instance_id{1};

KDL::Vector ToKdl(const Eigen::Vector3d& v) { return KDL::Vector(v.x(), v.y(), v.z()); }

std::string VectorText(const Eigen::Vector3d& v) {
  return fmt::format("[{}, {}, {}]", v.x(), v.y(), v.z());
}

bool IsMovable(const KDL::Segment& segment) {
  return segment.getJoint().getType() != KDL::Joint::Fixed;
}

// What Options describe once the URDF is parsed: the chain and how p maps onto it.
struct ArmModel {
  KDL::Chain chain;
  std::vector<std::string> joint_names;
  ParameterVector nominal;
  std::vector<std::string> parameter_names;
  std::vector<int> scaling_parameter;  // per segment, index in p or −1
  int payload_parameter = -1;
};

bool BuildArm(const KdlManipulator::Options& o, ArmModel* arm, std::string* error) {
  if (o.name.empty()) {
    *error = "kdl_manipulator.name is empty: expected a system name";
    return false;
  }
  if (!o.gravity.allFinite()) {
    *error = fmt::format("kdl_manipulator.gravity = {} is invalid: expected finite numbers [m/s²]",
                         VectorText(o.gravity));
    return false;
  }
  if (!(std::isfinite(o.payload_mass) && o.payload_mass >= 0)) {
    *error = fmt::format(
        "kdl_manipulator.payload_mass = {} is invalid: expected a finite number >= 0 [kg]",
        o.payload_mass);
    return false;
  }
  if (!o.payload_offset.allFinite()) {
    *error = fmt::format(
        "kdl_manipulator.payload_offset = {} is invalid: expected finite numbers [m]",
        VectorText(o.payload_offset));
    return false;
  }
  if (o.urdf.empty()) {
    *error = "kdl_manipulator.urdf is empty: expected URDF text";
    return false;
  }
  KDL::Tree tree;
  if (!kdl_parser::treeFromString(o.urdf, tree)) {
    *error = fmt::format(
        "kdl_manipulator.urdf ({} characters, beginning \"{}\") is invalid: expected URDF text "
        "that urdfdom and kdl_parser accept (their reason is printed on stderr)",
        o.urdf.size(), o.urdf.substr(0, 40));
    return false;
  }
  const KDL::SegmentMap& segments = tree.getSegments();
  auto all_links = [&] {
    std::string names;
    for (const auto& [name, element] : segments) names += (names.empty() ? "" : ", ") + name;
    return names;
  };
  auto is_link = [&](const char* field, const std::string& link) {
    if (segments.find(link) != segments.end()) return true;
    *error = fmt::format("kdl_manipulator.{} = \"{}\" is invalid: expected a link of the URDF ({})",
                         field, link, all_links());
    return false;
  };
  if (!is_link("base_link", o.base_link) || !is_link("tip_link", o.tip_link)) return false;
  // Tree::getChain also builds chains that run up the tree and down again; the dynamics of such
  // a chain would not be the arm's, so the base must be an ancestor of the tip.
  const std::string& root_name = tree.getRootSegment()->first;
  bool base_is_ancestor = false;
  for (auto it = segments.find(o.tip_link);; it = GetTreeElementParent(it->second)) {
    if (it->first == o.base_link) {
      base_is_ancestor = true;
      break;
    }
    if (it->first == root_name) break;  // the root's parent iterator is not valid
  }
  if (!base_is_ancestor || o.base_link == o.tip_link) {
    *error = fmt::format(
        "kdl_manipulator.tip_link = \"{}\" is invalid: expected a link below base_link = \"{}\" "
        "in the URDF's tree",
        o.tip_link, o.base_link);
    return false;
  }
  if (!tree.getChain(o.base_link, o.tip_link, arm->chain)) {
    *error = fmt::format("kdl_manipulator: KDL cannot build the chain from base_link = \"{}\" to "
                         "tip_link = \"{}\"",
                         o.base_link, o.tip_link);
    return false;
  }
  const KDL::Chain& chain = arm->chain;
  const int n = static_cast<int>(chain.getNrOfJoints());
  if (n < 1 || n > kMaxPositions) {
    *error = fmt::format(
        "kdl_manipulator.tip_link = \"{}\" gives a chain of {} movable joints from base_link = "
        "\"{}\": expected 1 to {} (kMaxPositions)",
        o.tip_link, n, o.base_link, kMaxPositions);
    return false;
  }
  const int num_segments = static_cast<int>(chain.getNrOfSegments());
  arm->joint_names.clear();
  std::vector<std::string> chain_links;
  for (int i = 0; i < num_segments; ++i) {
    const KDL::Segment& s = chain.getSegment(i);
    chain_links.push_back(s.getName());
    if (IsMovable(s)) arm->joint_names.push_back(s.getJoint().getName());
  }
  auto chain_link_list = [&] {
    std::string names;
    for (const std::string& name : chain_links) names += (names.empty() ? "" : ", ") + name;
    return names;
  };

  // The links whose masses are parameters, as segment indices.
  std::vector<int> parameter_segments;
  if (o.uncertain_links.empty()) {
    for (int i = 0; i < num_segments; ++i) {
      const KDL::Segment& s = chain.getSegment(i);
      if (IsMovable(s) && s.getInertia().getMass() > 0) parameter_segments.push_back(i);
    }
  } else {
    for (std::size_t j = 0; j < o.uncertain_links.size(); ++j) {
      const std::string& link = o.uncertain_links[j];
      const auto at = std::find(chain_links.begin(), chain_links.end(), link);
      if (at == chain_links.end()) {
        *error = fmt::format(
            "kdl_manipulator.uncertain_links[{}] = \"{}\" is invalid: expected a link of the "
            "chain ({})",
            j, link, chain_link_list());
        return false;
      }
      const int segment = static_cast<int>(at - chain_links.begin());
      if (std::find(parameter_segments.begin(), parameter_segments.end(), segment) !=
          parameter_segments.end()) {
        *error = fmt::format(
            "kdl_manipulator.uncertain_links[{}] = \"{}\" is invalid: expected each link once",
            j, link);
        return false;
      }
      const double mass = chain.getSegment(segment).getInertia().getMass();
      if (!(mass > 0)) {
        *error = fmt::format(
            "kdl_manipulator.uncertain_links[{}] = \"{}\" is invalid: the URDF gives it mass {} "
            "kg, expected a link with a positive mass (its parameter scales the URDF's inertia)",
            j, link, mass);
        return false;
      }
      parameter_segments.push_back(segment);
    }
  }
  const int num_parameters =
      static_cast<int>(parameter_segments.size()) + (o.payload_is_parameter ? 1 : 0);
  if (num_parameters > kMaxParameters) {
    *error = fmt::format(
        "kdl_manipulator.uncertain_links gives {} link masses{}: expected at most {} parameters "
        "(kMaxParameters)",
        parameter_segments.size(), o.payload_is_parameter ? " and the payload" : "",
        kMaxParameters);
    return false;
  }
  arm->nominal.resize(num_parameters);
  arm->parameter_names.clear();
  arm->scaling_parameter.assign(num_segments, -1);
  for (std::size_t k = 0; k < parameter_segments.size(); ++k) {
    const KDL::Segment& s = chain.getSegment(parameter_segments[k]);
    arm->nominal[static_cast<Eigen::Index>(k)] = s.getInertia().getMass();
    arm->parameter_names.push_back("m_" + s.getName());
    arm->scaling_parameter[parameter_segments[k]] = static_cast<int>(k);
  }
  arm->payload_parameter = -1;
  if (o.payload_is_parameter) {
    if (std::find(arm->parameter_names.begin(), arm->parameter_names.end(), "m_payload") !=
        arm->parameter_names.end()) {
      *error = "kdl_manipulator.uncertain_links names a link \"payload\", whose parameter would "
               "be m_payload like the payload's: expected another link, or payload_is_parameter "
               "= false";
      return false;
    }
    arm->payload_parameter = num_parameters - 1;
    arm->nominal[num_parameters - 1] = o.payload_mass;
    arm->parameter_names.push_back("m_payload");
  }
  return true;
}

struct BuiltinPreset {
  std::string_view urdf_name;
  std::string_view base_link, tip_link;
  Eigen::Vector3d gravity;
};

// The base and tip links and the gravity of each built-in URDF (see the files' comments): the
// planar arms move in the x–y plane under gravity along −y with the project's g = 9.8 m/s², the
// PUMA stands on the x–y plane with the toolbox's g = 9.81 m/s² along −z.
const std::array<BuiltinPreset, 3>& BuiltinPresets() {
  static const std::array<BuiltinPreset, 3> presets{{
      {"puma560", "base_link", "link6", Eigen::Vector3d(0.0, 0.0, -9.81)},
      {"three_link_planar", "base_link", "tip", Eigen::Vector3d(0.0, -9.8, 0.0)},
      {"two_link", "base_link", "tip", Eigen::Vector3d(0.0, -9.8, 0.0)},
  }};
  return presets;
}

}  // namespace

// One thread's copy of the chain and the KDL solvers that refer to it. Never moved: the solvers
// hold references to `chain`.
struct KdlManipulator::Workspace {
  Workspace(std::uint64_t id, const KDL::Chain& source, const Eigen::Vector3d& gravity_vector,
            int n)
      : instance_id(id),
        chain(source),
        dynamics(chain, ToKdl(gravity_vector)),
        position_solver(chain),
        jacobian_solver(chain),
        jacobian_dot_solver(chain),
        q(n),
        qdot(n),
        coriolis(n),
        gravity(n),
        mass(n),
        jacobian(n),
        q_and_qdot(n) {}
  Workspace(const Workspace&) = delete;
  Workspace& operator=(const Workspace&) = delete;

  std::uint64_t instance_id;
  KDL::Chain chain;  // the arm's segments with the inertias of `parameters`
  KDL::ChainDynParam dynamics;
  KDL::ChainFkSolverPos_recursive position_solver;
  KDL::ChainJntToJacSolver jacobian_solver;
  KDL::ChainJntToJacDotSolver jacobian_dot_solver;  // hybrid representation (KDL's default)
  KDL::JntArray q, qdot, coriolis, gravity;
  KDL::JntSpaceInertiaMatrix mass;
  KDL::Jacobian jacobian;
  KDL::JntArrayVel q_and_qdot;
  KDL::Frame frame;
  KDL::Twist twist;
  ParameterVector parameters;  // what `chain`'s inertias were written for
  bool has_parameters = false;
};

bool KdlManipulator::Options::IsValid(std::string* error) const {
  ArmModel arm;
  return BuildArm(*this, &arm, error);
}

KdlManipulator::KdlManipulator(const Options& options)
    : options_(options), instance_id_(g_next_instance_id.fetch_add(1, std::memory_order_relaxed)) {
  ArmModel arm;
  std::string error;
  if (!BuildArm(options_, &arm, &error)) throw std::invalid_argument(error);
  chain_ = std::move(arm.chain);
  num_joints_ = static_cast<int>(chain_.getNrOfJoints());
  joint_names_ = std::move(arm.joint_names);
  nominal_ = arm.nominal;
  parameter_names_ = std::move(arm.parameter_names);
  scaling_parameter_ = std::move(arm.scaling_parameter);
  payload_parameter_ = arm.payload_parameter;
}

KdlManipulator::~KdlManipulator() = default;

std::optional<KdlManipulator::Options> KdlManipulator::BuiltinOptions(std::string_view urdf_name) {
  for (const BuiltinPreset& preset : BuiltinPresets()) {
    if (preset.urdf_name != urdf_name) continue;
    std::optional<std::string> urdf = BuiltinUrdf(urdf_name);
    if (!urdf) return std::nullopt;
    Options o;
    o.urdf = std::move(*urdf);
    o.base_link = preset.base_link;
    o.tip_link = preset.tip_link;
    o.gravity = preset.gravity;
    o.name = fmt::format("kdl_{}", urdf_name);
    return o;
  }
  return std::nullopt;
}

std::vector<std::string> KdlManipulator::link_names() const {
  std::vector<std::string> names;
  for (const KDL::Segment& s : chain_.segments) names.push_back(s.getName());
  return names;
}

KdlManipulator::Workspace& KdlManipulator::LocalWorkspace() const {
  // Most recently used first: an experiment's thread finds its arm in the first slot. A miss
  // replaces the least recently used workspace (whose arm may be long gone).
  thread_local std::array<std::unique_ptr<Workspace>, kWorkspacesPerThread> workspaces;
  if (workspaces[0] != nullptr && workspaces[0]->instance_id == instance_id_) {
    return *workspaces[0];
  }
  int slot = kWorkspacesPerThread - 1;
  for (int i = 1; i < kWorkspacesPerThread; ++i) {
    if (workspaces[i] != nullptr && workspaces[i]->instance_id == instance_id_) {
      slot = i;
      break;
    }
  }
  if (workspaces[slot] == nullptr || workspaces[slot]->instance_id != instance_id_) {
    workspaces[slot] =
        std::make_unique<Workspace>(instance_id_, chain_, options_.gravity, num_joints_);
  }
  std::rotate(workspaces.begin(), workspaces.begin() + slot, workspaces.begin() + slot + 1);
  return *workspaces[0];
}

void KdlManipulator::SetInertias(const ParameterVector& p, KDL::Chain* chain) const {
  const int last = static_cast<int>(chain_.segments.size()) - 1;
  for (int i = 0; i <= last; ++i) {
    const int k = scaling_parameter_[i];
    if (k < 0 && i != last) continue;
    const KDL::RigidBodyInertia& nominal = chain_.segments[i].getInertia();
    // A uniform density change: mass, first moment and rotational inertia all scale by p/p̄.
    KDL::RigidBodyInertia inertia = k < 0 ? nominal : (p[k] / nominal_[k]) * nominal;
    if (i == last) {  // the payload: a point mass at its offset (adding 0 kg changes nothing)
      const double payload =
          payload_parameter_ >= 0 ? p[payload_parameter_] : options_.payload_mass;
      inertia = inertia + KDL::RigidBodyInertia(payload, ToKdl(options_.payload_offset));
    }
    chain->segments[i].setInertia(inertia);
  }
}

KDL::Chain KdlManipulator::ChainWithParameters(const ParameterVector& p) const {
  if (p.size() != nominal_.size()) {
    throw std::invalid_argument(fmt::format("{}: {} parameters given, expected {}", name(),
                                            p.size(), nominal_.size()));
  }
  KDL::Chain chain = chain_;
  SetInertias(p, &chain);
  return chain;
}

void KdlManipulator::DynamicsTerms(const PositionVector& q, const PositionVector& qdot,
                                   const ParameterVector& p, MassMatrix* M,
                                   PositionVector* coriolis, PositionVector* gravity) const {
  const int n = num_joints_;
  M->resize(n, n);
  coriolis->resize(n);
  gravity->resize(n);
  auto fail = [&] {
    const double nan = std::numeric_limits<double>::quiet_NaN();
    M->setConstant(nan);
    coriolis->setConstant(nan);
    gravity->setConstant(nan);
  };
  if (q.size() != n || qdot.size() != n || p.size() != nominal_.size()) {
    fail();
    return;
  }
  Workspace& ws = LocalWorkspace();
  if (!ws.has_parameters || ws.parameters != p) {
    SetInertias(p, &ws.chain);
    ws.parameters = p;
    ws.has_parameters = true;
  }
  for (int i = 0; i < n; ++i) {
    ws.q(i) = q[i];
    ws.qdot(i) = qdot[i];
  }
  // KDL's convention (chaindynparam.cpp, chainidsolver_recursive_newton_euler.cpp): each term is
  // a joint torque of the inverse dynamics M q̈ + C q̇ + G = τ. JntToCoriolis runs Newton–Euler
  // with q̈ = 0 and no gravity, so it returns +C(q,q̇) q̇; JntToGravity runs it with q̇ = q̈ = 0
  // and the base accelerating against `gravity`, so it returns +G(q), the torque that holds the
  // arm still. Hence Q = −(C q̇ + G) in Dynamics.
  const bool ok = ws.dynamics.JntToMass(ws.q, ws.mass) == KDL::SolverI::E_NOERROR &&
                  ws.dynamics.JntToCoriolis(ws.q, ws.qdot, ws.coriolis) ==
                      KDL::SolverI::E_NOERROR &&
                  ws.dynamics.JntToGravity(ws.q, ws.gravity) == KDL::SolverI::E_NOERROR;
  if (!ok) {
    fail();
    return;
  }
  *M = ws.mass.data;
  *coriolis = ws.coriolis.data;
  *gravity = ws.gravity.data;
}

void KdlManipulator::Dynamics(double /*t*/, const PositionVector& q, const PositionVector& qdot,
                              const ParameterVector& p, MassMatrix* M,
                              PositionVector* Q) const {
  PositionVector coriolis, gravity;
  DynamicsTerms(q, qdot, p, M, &coriolis, &gravity);
  *Q = -(coriolis + gravity);
}

void KdlManipulator::Actuation(double /*t*/, const PositionVector& /*q*/, InputMatrix* B) const {
  *B = InputMatrix::Identity(num_joints_, num_joints_);
}

Eigen::Vector3d KdlManipulator::EndEffectorPosition(const PositionVector& q) const {
  Eigen::Vector3d x;
  EndEffectorKinematics(q, q, &x, nullptr, nullptr);
  return x;
}

void KdlManipulator::EndEffectorKinematics(const PositionVector& q, const PositionVector& qdot,
                                           Eigen::Vector3d* position,
                                           EndEffectorJacobian* jacobian,
                                           Eigen::Vector3d* jacobian_dot_qdot) const {
  const int n = num_joints_;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (q.size() != n || qdot.size() != n) {
    if (position) position->setConstant(nan);
    if (jacobian) jacobian->setConstant(3, n, nan);
    if (jacobian_dot_qdot) jacobian_dot_qdot->setConstant(nan);
    return;
  }
  Workspace& ws = LocalWorkspace();
  for (int i = 0; i < n; ++i) ws.q(i) = q[i];
  if (position != nullptr) {
    if (ws.position_solver.JntToCart(ws.q, ws.frame) == KDL::SolverI::E_NOERROR) {
      *position << ws.frame.p.x(), ws.frame.p.y(), ws.frame.p.z();
    } else {
      position->setConstant(nan);
    }
  }
  if (jacobian != nullptr) {
    jacobian->resize(3, n);
    if (ws.jacobian_solver.JntToJac(ws.q, ws.jacobian) == KDL::SolverI::E_NOERROR) {
      *jacobian = ws.jacobian.data.topRows<3>();  // rows 0–2: linear velocity of the tip origin
    } else {
      jacobian->setConstant(nan);
    }
  }
  if (jacobian_dot_qdot != nullptr) {
    for (int i = 0; i < n; ++i) {
      ws.q_and_qdot.q(i) = q[i];
      ws.q_and_qdot.qdot(i) = qdot[i];
    }
    if (ws.jacobian_dot_solver.JntToJacDot(ws.q_and_qdot, ws.twist) == KDL::SolverI::E_NOERROR) {
      *jacobian_dot_qdot << ws.twist.vel.x(), ws.twist.vel.y(), ws.twist.vel.z();
    } else {
      jacobian_dot_qdot->setConstant(nan);
    }
  }
}

std::optional<std::string> BuiltinUrdf(std::string_view name) {
  for (const internal::BuiltinUrdfFile& file : internal::BuiltinUrdfFiles()) {
    if (file.name == name) return std::string(file.text);
  }
  return std::nullopt;
}

std::vector<std::string> BuiltinUrdfNames() {
  std::vector<std::string> names;
  for (const internal::BuiltinUrdfFile& file : internal::BuiltinUrdfFiles()) {
    names.emplace_back(file.name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

}  // namespace tunebench
