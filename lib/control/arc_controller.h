// Chen's adaptive robust controller (ARC), the paper's baseline (docs/arc.md).
//
// RECONSTRUCTION. The paper compares with "the ARC method in Reference 17" (Chen and Zhang,
// J. Franklin Inst. 347 (2010) 69–86), whose full text was not available. This is the Chen-type
// ARC in its standard structure, with a Lyapunov argument that closes for exactly this form
// (docs/arc.md); a user with the original can change the constants in Options. It is checked in
// tests/arc_test.cc: the Lyapunov function decreases outside the proof's bound, β stays in a small
// band, α̂ stays positive and bounded, and continuous and digital modes agree in character.
//
// With β = A q̇ − c (first order only: ARC never sees β1), P = Pᵀ > 0 (h × h), v = Aᵀ P β (n):
//   p1 = Aᵀ (A M̄⁻¹ Aᵀ)⁻¹ (b − A M̄⁻¹ Q̄)         the Udwadia–Kalaba force (τ part: μ1 = B⁺ p1)
//   p2 = −κ M̄ v
//   Π̂  = (1 + ‖q̇‖)²,  Π = α̂ Π̂,  μ = v Π
//   γ  = 1/‖μ‖ if ‖μ‖ > ε, else 1/ε              (boundary layer)
//   p3 = −γ M̄ μ Π
//   τ  = B⁺ (p1 + p2 + p3)
//   dα̂/dt = k1 Π̂ ‖v‖ − k2 α̂                     (leakage; α̂ is the controller's one state)
//
// Gains ρ = [κ, k1, k2, ε] arrive per experiment (ExperimentInput::gains), so ARC can be tuned.
//
// Trace conventions: mu1 = B⁺ p1, mu2 = B⁺ (p2 + p3), and w = A M̄⁻¹ B mu2, the constraint-space
// command of the feedback part (for the robust controller the same formula gives its w).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lib/control/controller.h"
#include "lib/control/udwadia_kalaba.h"

namespace tunebench {

class ArcController final : public Controller {
 public:
  // κ, k1, k2 and ε are the controller's gains ρ = [κ, k1, k2, ε] (what a tuner changes); the
  // values here are their configured defaults. α̂(0) and P are fixed design choices.
  struct Options {
    std::vector<double> P;  // h × h row-major, symmetric positive definite; empty means identity
    double kappa = 5.0;     // κ > 0
    double k1 = 1.0;        // adaptation gain > 0
    double k2 = 0.1;        // leakage > 0
    double alpha0 = 0.1;    // α̂(0) > 0
    double epsilon = 0.1;   // boundary layer ε > 0 (≤ 0.01 is unstable when sampled at 1 ms)
    // Default tuning box: each gain in [value / box_factor, value × box_factor] (ε's lower end
    // reaches the sampled boundary layer's diverging region), starts within a factor 2.
    double box_factor = 10.0;
    // Also tune P's diagonal: ρ = [κ, k1, k2, ε, p_1, …, p_h] with P = diag(p) (P, when given,
    // must then be diagonal; its diagonal is the default).
    bool tune_P = false;
    // Names the field, the value and the bound; `h` is the number of constraints.
    bool IsValid(int h, std::string* error) const;
    // Everything but P's size against h (what a config can check before the task is built).
    bool IsValid(std::string* error) const;
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("P", &P, "P (h × h, row-major, symmetric positive definite); [] = I");
      v.Field("kappa", &kappa, "κ > 0 (gain)");
      v.Field("k1", &k1, "adaptation gain k1 > 0 (gain)");
      v.Field("k2", &k2, "leakage k2 > 0 (gain)");
      v.Field("alpha0", &alpha0, "α̂(0) > 0 (fixed)");
      v.Field("epsilon", &epsilon,
              "boundary layer ε > 0 (gain; ≤ 0.01 is unstable when sampled at T = 1e-3)");
      v.Field("box_factor", &box_factor,
              "default tuning box of each gain: [value / f, value × f], f > 1");
      v.Field("tune_P", &tune_P,
              "also tune P's diagonal: gains p_1 … p_h (P then diagonal, its diagonal the default)");
    }
  };

  // Throws std::invalid_argument when the options are invalid for h constraints.
  ArcController(std::shared_ptr<const MechanicalSystem> system, int num_constraints,
                Options options);

  std::string name() const override { return "arc"; }
  std::vector<GainSpec> gain_specs() const override;
  int num_gains() const override { return 4 + (options_.tune_P ? h_ : 0); }  // κ, k1, k2, ε[, p]
  int num_states() const override { return 1; }
  ControllerStateVector InitialState() const override;
  bool Compute(const ControllerInput& input, ControllerOutput* output,
               std::string* error) const override;
  // kArc over uk()'s model with P(): the experiment's fused loop writes this law out.
  std::optional<ControlLawDescription> law_description() const override;
  const Options& options() const { return options_; }
  const UdwadiaKalaba& uk() const { return uk_; }  // the nominal model and its options
  const BoundedMatrix<kMaxConstraints, kMaxConstraints>& P() const { return P_; }  // h × h

 private:
  UdwadiaKalaba uk_;
  Options options_;
  int h_ = 1;
  BoundedMatrix<kMaxConstraints, kMaxConstraints> P_;
  // For a constant B (factored once): B, B⁺, and whether B = I (then B⁺ x = x).
  bool constant_actuation_ = false;
  bool identity_actuation_ = false;
  InputMatrix B_;
  BoundedMatrix<kMaxInputs, kMaxPositions> B_pinv_;
};

}  // namespace tunebench
