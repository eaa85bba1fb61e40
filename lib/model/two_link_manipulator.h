// The paper's two-link rotational manipulator (Fig. 3, Table 1; docs/model.md).
//
// Point masses at the link tips, angles measured from the horizontal, q = [θ1, θ2] [rad],
// τ = [τ1, τ2] [N·m], B = I₂, parameters p = [m1, m2] [kg].
#pragma once

#include "lib/model/mechanical_system.h"

namespace tunebench {

class TwoLinkManipulator final : public MechanicalSystem {
 public:
  struct Options {
    double l1 = 1.0;         // length of link 1 [m]
    double l2 = 2.0;         // length of link 2 [m]
    double g = 9.8;          // gravitational acceleration [m/s²]
    double m1_nominal = 1.0; // nominal tip mass of link 1 [kg]
    double m2_nominal = 0.5; // nominal tip mass of link 2 [kg]
    // Empty when valid; otherwise names the field, the value and the bound.
    bool IsValid(std::string* error) const;
  };

  TwoLinkManipulator() : TwoLinkManipulator(Options{}) {}
  explicit TwoLinkManipulator(const Options& options);  // throws std::invalid_argument

  std::string name() const override { return "two_link"; }
  int num_positions() const override { return 2; }
  int num_inputs() const override { return 2; }
  int num_parameters() const override { return 2; }
  ParameterVector nominal_parameters() const override;
  std::vector<std::string> parameter_names() const override { return {"m1", "m2"}; }
  std::vector<std::string> position_names() const override { return {"theta1", "theta2"}; }

  void Dynamics(double t, const PositionVector& q, const PositionVector& qdot,
                const ParameterVector& p, MassMatrix* M, PositionVector* Q) const override;
  void Actuation(double t, const PositionVector& q, InputMatrix* B) const override;
  bool actuation_is_constant() const override { return true; }

  const Options& options() const { return options_; }

 private:
  Options options_;
  // Length products of M (see Dynamics): l1², l2², l1·l2, 2·l1·l2.
  double l1_squared_, l2_squared_, l1_l2_, two_l1_l2_;
};

}  // namespace tunebench
