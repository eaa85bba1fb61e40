// A serial manipulator read from URDF text, with Orocos KDL for its dynamics and kinematics
// (docs/model.md#serial-manipulators-from-urdf-kdl).
//
//   M(q) q̈ = Q(q, q̇) + τ,   Q = −(C(q, q̇) q̇ + G(q)),   B = I
//
// The chain runs from `base_link` to `tip_link` of the URDF; q are its movable joints in chain
// order (n ≤ kMaxPositions), named after the joints; every joint is actuated (m = n).
//
// Uncertain parameters. p = [m_<link> for each uncertain link, m_payload] (≤ kMaxParameters):
//   - a link's mass parameter scales the link's whole spatial inertia by p_i / p̄_i: its mass and
//     its rotational inertia about its centre of mass change in proportion and the centre of
//     mass stays where it is (a uniform change of density, as when a link is made of a heavier
//     material). p̄_i is the URDF's mass, so a link needs a positive mass to carry a parameter;
//   - the payload is a point mass m_payload at `payload_offset` in the tip link's frame, added to
//     the tip link's inertia. Its nominal value is `payload_mass` (which may be 0); with
//     `payload_is_parameter = false` it is a fixed part of the arm and not in p.
// The parameters enter M and Q as they stand (no ṁ terms), like every system of the project.
//
// Thread safety. KDL's solvers keep mutable scratch state and refer to their chain, and an
// Experiment calls Dynamics concurrently on one const object. Each thread therefore owns a
// workspace per manipulator — a copy of the chain with its solvers — found by the object's
// unique 64-bit id (never by its address, which a later object may reuse). After the first call
// on a thread the hot path allocates nothing, and the chain's inertias are re-written only when
// p differs from the p of the thread's previous call. A thread keeps the workspaces of the last
// few manipulators it used (kWorkspacesPerThread); the others are rebuilt when needed again.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>
#include <kdl/chain.hpp>

#include "lib/model/mechanical_system.h"

namespace tunebench {

// ∂x_ee/∂q of the end effector's position (3 × n).
using EndEffectorJacobian = BoundedMatrix<3, kMaxPositions>;

class KdlManipulator final : public MechanicalSystem {
 public:
  struct Options {
    std::string urdf;       // URDF text (BuiltinUrdf() gives the shipped ones)
    std::string base_link;  // the chain's fixed root
    std::string tip_link;   // the chain's last link; its frame's origin is the end effector
    Eigen::Vector3d gravity{0.0, -9.8, 0.0};  // gravitational acceleration in the base frame [m/s²]
    double payload_mass = 0.0;                          // nominal payload mass [kg]
    Eigen::Vector3d payload_offset = Eigen::Vector3d::Zero();  // in the tip link's frame [m]
    bool payload_is_parameter = true;  // m_payload is the last entry of p
    // Links whose masses are parameters, in this order. Empty: every link of the chain that a
    // movable joint moves and that has a positive mass, in chain order.
    std::vector<std::string> uncertain_links;
    std::string name = "kdl";  // name() of the system
    // Parses the URDF and builds the chain. Returns false and sets *error naming the field, its
    // value and what was expected.
    bool IsValid(std::string* error) const;
  };

  // Throws std::invalid_argument with IsValid()'s message.
  explicit KdlManipulator(const Options& options);
  ~KdlManipulator() override;
  // The workspaces are keyed by the object's id; a copy would need its own.
  KdlManipulator(const KdlManipulator&) = delete;
  KdlManipulator& operator=(const KdlManipulator&) = delete;

  // The options of a built-in URDF ("two_link", "three_link_planar", "puma560"): its text, base
  // and tip links, gravity and name "kdl_<name>"; nullopt for another name.
  static std::optional<Options> BuiltinOptions(std::string_view urdf_name);

  std::string name() const override { return options_.name; }
  int num_positions() const override { return num_joints_; }
  int num_inputs() const override { return num_joints_; }
  int num_parameters() const override { return static_cast<int>(nominal_.size()); }
  ParameterVector nominal_parameters() const override { return nominal_; }
  std::vector<std::string> parameter_names() const override { return parameter_names_; }
  std::vector<std::string> position_names() const override { return joint_names_; }

  void Dynamics(double t, const PositionVector& q, const PositionVector& qdot,
                const ParameterVector& p, MassMatrix* M, PositionVector* Q) const override;
  void Actuation(double t, const PositionVector& q, InputMatrix* B) const override;
  bool actuation_is_constant() const override { return true; }

  // The terms of Dynamics separately, with KDL's signs (M q̈ + C q̇ + G = τ):
  //   M from ChainDynParam::JntToMass, C q̇ from JntToCoriolis (the joint torques of the motion
  //   with q̈ = 0 and no gravity), G from JntToGravity (the torques that hold the arm still
  //   against gravity). Dynamics returns M and Q = −(C q̇ + G). p has num_parameters() entries;
  //   any other size (or a KDL error) gives NaN outputs.
  void DynamicsTerms(const PositionVector& q, const PositionVector& qdot,
                     const ParameterVector& p, MassMatrix* M, PositionVector* coriolis,
                     PositionVector* gravity) const;

  // The end effector (the tip link's origin) in the base frame [m] (ChainFkSolverPos_recursive).
  Eigen::Vector3d EndEffectorPosition(const PositionVector& q) const;
  // Its position x, the position Jacobian J = ∂x/∂q (ChainJntToJacSolver) and J̇ q̇, the
  // acceleration of the end effector when q̈ = 0 (ChainJntToJacDotSolver, hybrid
  // representation: base frame, end-effector reference point), so ẍ = J q̈ + J̇ q̇. Any pointer
  // may be null.
  void EndEffectorKinematics(const PositionVector& q, const PositionVector& qdot,
                             Eigen::Vector3d* position, EndEffectorJacobian* jacobian,
                             Eigen::Vector3d* jacobian_dot_qdot) const;

  // The chain with the inertias of parameters p (link scaling and payload applied): for tests,
  // benchmarks and potential energies. Allocates.
  KDL::Chain ChainWithParameters(const ParameterVector& p) const;

  const Options& options() const { return options_; }
  // Names of the chain's links (KDL segments) from the base's child to the tip.
  std::vector<std::string> link_names() const;
  std::uint64_t instance_id() const { return instance_id_; }

  // How many manipulators' workspaces one thread keeps.
  static constexpr int kWorkspacesPerThread = 8;

 private:
  struct Workspace;  // kdl_manipulator.cc
  Workspace& LocalWorkspace() const;
  // Writes the inertias of p into `chain` (which has this arm's segments).
  void SetInertias(const ParameterVector& p, KDL::Chain* chain) const;

  Options options_;
  std::uint64_t instance_id_;
  KDL::Chain chain_;  // nominal link inertias, without the payload
  int num_joints_ = 0;
  std::vector<std::string> joint_names_;
  ParameterVector nominal_;
  std::vector<std::string> parameter_names_;
  // Per segment: the index in p of the mass parameter that scales it, or −1.
  std::vector<int> scaling_parameter_;
  int payload_parameter_ = -1;  // index of m_payload in p, or −1 when it is fixed
};

// The URDF files of lib/model/urdf/, compiled in: the text of `name` (the file name without
// ".urdf"), or nullopt.
std::optional<std::string> BuiltinUrdf(std::string_view name);
// Their names, sorted.
std::vector<std::string> BuiltinUrdfNames();

}  // namespace tunebench
