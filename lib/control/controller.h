// The controller interface: one law, evaluated once per sample (digital mode) or inside the
// integrator's right-hand side (continuous mode).
//
// A controller is a const description (Drake's separation): gains ρ and controller state (ARC's
// adaptive gain α̂, ...) are passed in, so one object serves many experiments in parallel.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "lib/core/types.h"
#include "lib/model/constraint.h"

namespace tunebench {

class MechanicalSystem;

// Everything a controller may read at one evaluation. References are valid for the call only.
struct ControllerInput {
  double t;                            // time [s]
  const PositionVector& q;             // measured positions (n)
  const PositionVector& qdot;          // measured velocities (n)
  const ConstraintValues& constraint;  // f, A, c, b at (q, q̇, t)
  const ConstraintVector& y;           // measured β1 = f + v          (h)
  const ConstraintVector& ydot;        // measured β2 = A q̇ − c + v'   (h)
  const ConstraintVector& r;           // reference channel r_k        (h)
  const ConstraintVector& rdot;        // (r_k − r_{k−1}) / T          (h)
  const GainVector& gains;             // ρ (num_gains())
  const ControllerStateVector& state;  // controller state (num_states())
};

struct ControllerOutput {
  InputVector tau;  // τ = μ1 + μ2 (m)
  InputVector mu1;  // model-based part (m)
  InputVector mu2;  // feedback part (m)
  ConstraintVector w;  // the feedback signal in constraint space, u of the criterion (h)
  ControllerStateVector state_derivative;  // d(state)/dt (num_states())
};

// One tunable parameter of a controller: what a tuner may change, with the defaults a study
// starts from. The controller declares them; configs may override the box and the start.
struct GainSpec {
  std::string name;         // config and CSV name: "kp", "kd_2", "kappa"
  std::string unit;         // for documentation: "1/s²", "" when dimensionless
  std::string description;  // one line
  double value = 1.0;       // the configured value (used when the gain is not tuned)
  double lower = 0.0, upper = 0.0;              // default tuning box
  double start_lower = 0.0, start_upper = 0.0;  // default box of random starting points
  bool log_scale = true;    // tuners search log ρ (the box then needs lower > 0)
};

// A Udwadia–Kalaba law (docs/controller.md, docs/arc.md), for an experiment loop that writes the
// law out instead of calling Compute(): what it is and the constants it reads besides ρ and the
// measurements.
struct ControlLawDescription {
  enum class Kind {
    kRobust,   // τ = μ1 + K w, w_j = kP_j (r_j − β1_j) + kD_j (ṙ_j − β2_j); (kP_1, kD_1) = (ρ_0, ρ_1)
    kNominal,  // τ = μ1, w = 0
    kArc,      // Chen's ARC, ρ = [κ, k1, k2, ε] or, with tune_P, [κ, k1, k2, ε, p_1, …, p_h]
  };
  Kind kind = Kind::kNominal;
  // The nominal model M̄, Q̄ and B come from; it lives as long as the controller.
  const MechanicalSystem* model = nullptr;
  double rank_tolerance = 0.0;  // UdwadiaKalaba::Options::rank_tolerance of μ1 and K
  // kArc: v = Aᵀ P β with this P (h × h), or with P = diag(p_1, …, p_h) from ρ when tune_P.
  BoundedMatrix<kMaxConstraints, kMaxConstraints> P;
  bool tune_P = false;
};

class Controller {
 public:
  virtual ~Controller() = default;

  virtual std::string name() const = 0;
  // The tunable gains ρ, in order ({kp, kd} for the robust controller; {} for nominal).
  virtual std::vector<GainSpec> gain_specs() const = 0;
  std::vector<std::string> gain_names() const;
  // gain_specs().size(), without building the specs (ValidateGains runs before every experiment
  // and allocates nothing when the gains are valid).
  virtual int num_gains() const { return static_cast<int>(gain_specs().size()); }
  // Each spec's value: the gains a configured controller runs with when nothing is tuned.
  GainVector DefaultGains() const;
  // Empty-message contract: returns false and sets *error naming the gain and the bound.
  virtual bool ValidateGains(const GainVector& gains, std::string* error) const;

  virtual int num_states() const { return 0; }
  virtual ControllerStateVector InitialState() const { return ControllerStateVector(0); }

  // Evaluates the law. Returns false and sets *error (with time and state) when the model
  // breaks down (rank loss, Assumption 2); never throws on the hot path.
  virtual bool Compute(const ControllerInput& input, ControllerOutput* output,
                       std::string* error) const = 0;

  // What the experiment's fused loop (lib/sim/fused_two_link.h) needs to write this law out,
  // declared only when Compute() is exactly the described law, operation by operation. The
  // default, nothing, means "call Compute()"; a controller that wraps another and changes its
  // law must not forward the description.
  virtual std::optional<ControlLawDescription> law_description() const { return std::nullopt; }
};

}  // namespace tunebench
