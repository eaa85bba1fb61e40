#include "lib/sim/scenario.h"

#include <cmath>
#include <numbers>

#include <fmt/format.h>

#include "lib/control/udwadia_kalaba.h"
#include "lib/model/two_link_constraints.h"
#include "lib/model/two_link_manipulator.h"

namespace tunebench {

bool Scenario::IsValid(std::string* error) const {
  if (!system || !constraint || !uncertainty) {
    *error = "scenario is incomplete: expected a system, a constraint and an uncertainty model";
    return false;
  }
  const int n = system->num_positions();
  if (n < 1 || n > kMaxPositions || system->num_inputs() < 1 ||
      system->num_inputs() > kMaxInputs) {
    *error = fmt::format("system '{}' has n = {}, m = {}: expected 1..{} positions and 1..{} inputs",
                         system->name(), n, system->num_inputs(), kMaxPositions, kMaxInputs);
    return false;
  }
  if (constraint->num_positions() != n) {
    *error = fmt::format("constraint '{}' is written for {} positions, expected {} (system '{}')",
                         constraint->name(), constraint->num_positions(), n, system->name());
    return false;
  }
  const int h = constraint->num_constraints();
  if (h < 1 || h > kMaxConstraints || h > n) {
    *error = fmt::format("constraint '{}' has h = {}: expected 1 <= h <= min(n = {}, {})",
                         constraint->name(), h, n, kMaxConstraints);
    return false;
  }
  if (uncertainty->num_parameters() != 0 &&
      uncertainty->num_parameters() != system->num_parameters()) {
    *error = fmt::format("uncertainty '{}' has {} terms, expected {} (parameters of '{}')",
                         uncertainty->name(), uncertainty->num_parameters(),
                         system->num_parameters(), system->name());
    return false;
  }
  if (q0.size() != n || qdot0.size() != n) {
    *error = fmt::format("scenario.initial_q / initial_qdot have sizes {} / {}, expected {}",
                         q0.size(), qdot0.size(), n);
    return false;
  }
  if (!q0.allFinite() || !qdot0.allFinite()) {
    *error = "scenario.initial_q / initial_qdot contain a non-finite value: expected finite numbers";
    return false;
  }
  if (!(std::isfinite(period) && period > 0)) {
    *error = fmt::format("scenario.period = {} is invalid: expected a finite number > 0", period);
    return false;
  }
  // The true plant over the period: p(t) must be physical (no negative masses) at every sample
  // the controller would see. 1 000 points over [0, T] cost microseconds.
  {
    const ParameterVector nominal = system->nominal_parameters();
    ParameterVector p;
    constexpr int kChecks = 1000;
    for (int k = 0; k <= kChecks; ++k) {
      const double t = period * k / kChecks;
      uncertainty->TrueParameters(t, nominal, &p);
      if (const std::string problem = system->ParameterProblem(p); !problem.empty()) {
        *error = fmt::format("scenario.uncertainty ('{}') makes the true plant unphysical at t = "
                             "{:.4g} s: {}", uncertainty->name(), t, problem);
        return false;
      }
    }
  }
  // The model at the initial state: M̄ positive definite, A of full row rank, Assumption 2.
  ConstraintValues cv;
  constraint->Evaluate(0.0, q0, qdot0, &cv);
  UdwadiaKalabaTerms terms;
  std::string why;
  UdwadiaKalaba uk(system);
  if (!uk.Compute(0.0, q0, qdot0, cv, &terms, &why)) {
    *error = "scenario '" + name + "' is ill-posed: " + why;
    return false;
  }
  return true;
}

Scenario PaperScenario() {
  Scenario s;
  s.name = "paper";
  s.system = std::make_shared<TwoLinkManipulator>();
  s.constraint = std::make_shared<LinkTwoHorizontalConstraint>();
  s.uncertainty = SinusoidalUncertainty::Paper();
  s.q0.resize(2);
  s.q0 << 0.15, -0.2;
  s.qdot0.resize(2);
  s.qdot0 << 0.0, 0.0;
  s.period = 4.0 * std::numbers::pi;
  return s;
}

}  // namespace tunebench
