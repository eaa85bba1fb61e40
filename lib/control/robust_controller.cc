#include "lib/control/robust_controller.h"

#include <stdexcept>
#include <type_traits>

#include <cmath>
#include <utility>

#include <fmt/format.h>

namespace tunebench {

std::string ToString(RobustController::Layout layout) {
  return layout == RobustController::Layout::kShared ? "shared" : "per_constraint";
}

RobustController::RobustController(std::shared_ptr<const MechanicalSystem> system,
                                   const Gains& gains, const UdwadiaKalaba::Options& options)
    : uk_(std::move(system), options), gains_(gains) {
  if (gains_.layout == Layout::kPerConstraint && gains_.num_constraints < 1) {
    throw std::invalid_argument(fmt::format(
        "RobustController: per-constraint gains need num_constraints >= 1, got {}",
        gains_.num_constraints));
  }
}

bool RobustController::Options::IsValid(std::string* error) const {
  for (const auto& [key, v] : {std::pair{"kp", kp}, std::pair{"kd", kd}}) {
    if (!(std::isfinite(v) && v > 0)) {
      *error = fmt::format("{} = {} is invalid: expected a finite number > 0", key, v);
      return false;
    }
  }
  return true;
}

namespace {

RobustController::Gains GainsOf(const RobustController::Options& o, int num_constraints) {
  std::string error;
  if (!o.IsValid(&error)) throw std::invalid_argument(error);
  RobustController::Gains g;
  g.layout = o.layout;
  g.num_constraints = num_constraints;
  g.kp = o.kp;
  g.kd = o.kd;
  return g;
}

}  // namespace

RobustController::RobustController(std::shared_ptr<const MechanicalSystem> system,
                                   const Options& options, int num_constraints)
    : RobustController(std::move(system), GainsOf(options, num_constraints)) {}

std::vector<GainSpec> RobustController::gain_specs() const {
  const Gains& g = gains_;
  auto kp = [&](const std::string& suffix, const std::string& of) {
    return GainSpec{"kp" + suffix, "1/s²", "proportional gain on β1" + of, g.kp, g.kp_lower,
                    g.kp_upper, g.kp_start_lower, g.kp_start_upper, true};
  };
  auto kd = [&](const std::string& suffix, const std::string& of) {
    return GainSpec{"kd" + suffix, "1/s", "derivative gain on β2" + of, g.kd, g.kd_lower,
                    g.kd_upper, g.kd_start_lower, g.kd_start_upper, true};
  };
  if (g.layout == Layout::kShared) return {kp("", ""), kd("", "")};
  std::vector<GainSpec> specs;
  for (int j = 1; j <= g.num_constraints; ++j) {
    const std::string of = fmt::format(" of constraint {}", j);
    specs.push_back(kp(fmt::format("_{}", j), of));
    specs.push_back(kd(fmt::format("_{}", j), of));
  }
  return specs;
}

bool RobustController::Compute(const ControllerInput& in, ControllerOutput* out,
                               std::string* error) const {
  UdwadiaKalabaTerms terms;
  if (!uk_.Compute(in.t, in.q, in.qdot, in.constraint, &terms, error)) return false;
  // Plain loops over h and m rather than Eigen expressions: these are 1- and 2-element vectors
  // on the hot path, where each dynamic-size expression's size dispatch costs more than its
  // arithmetic. K w sums over j in Eigen's order (sequential for the h ≤ 3 of practice).
  const int h = static_cast<int>(in.y.size()), m = static_cast<int>(terms.mu1.size());
  out->w.resize(h);
  // Shared gains: ρ = [kp, kd] (stride 0); per constraint: ρ = [kp_1, kd_1, kp_2, …] (stride 2).
  const int stride = gains_.layout == Layout::kShared ? 0 : 2;
  if (stride * h > in.gains.size()) {
    *error = fmt::format("the robust controller has per-constraint gains for {} constraints, "
                         "the task has {}",
                         gains_.num_constraints, h);
    return false;
  }
  for (int j = 0; j < h; ++j) {
    const double kp = in.gains[stride * j], kd = in.gains[stride * j + 1];
    out->w[j] = kp * (in.r[j] - in.y[j]) + kd * (in.rdot[j] - in.ydot[j]);
  }
  out->mu1.resize(m);
  out->mu2.resize(m);
  out->tau.resize(m);
  for (int i = 0; i < m; ++i) {
    double Kw = 0.0;
    for (int j = 0; j < h; ++j) Kw += terms.K(i, j) * out->w[j];
    out->mu1[i] = terms.mu1[i];
    out->mu2[i] = Kw;
    out->tau[i] = terms.mu1[i] + Kw;
  }
  out->state_derivative.resize(0);
  return true;
}

// A subclass would inherit law_description() while it could change Compute, and the fused loop
// would then run the wrong law.
static_assert(std::is_final_v<RobustController> && std::is_final_v<NominalController>,
              "the robust and nominal controllers describe their laws to the fused loop: keep "
              "them final");

std::optional<ControlLawDescription> RobustController::law_description() const {
  ControlLawDescription law;
  law.kind = ControlLawDescription::Kind::kRobust;
  law.model = &uk_.system();
  law.rank_tolerance = uk_.options().rank_tolerance;
  return law;
}

std::optional<ControlLawDescription> NominalController::law_description() const {
  ControlLawDescription law;
  law.kind = ControlLawDescription::Kind::kNominal;
  law.model = &uk_.system();
  law.rank_tolerance = uk_.options().rank_tolerance;
  return law;
}

bool NominalController::Compute(const ControllerInput& in, ControllerOutput* out,
                                std::string* error) const {
  UdwadiaKalabaTerms terms;
  if (!uk_.Compute(in.t, in.q, in.qdot, in.constraint, &terms, error)) return false;
  out->w = ConstraintVector::Zero(in.constraint.f.size());
  out->mu1 = terms.mu1;
  out->mu2 = InputVector::Zero(terms.mu1.size());
  out->tau = out->mu1;
  out->state_derivative.resize(0);
  return true;
}

}  // namespace tunebench
