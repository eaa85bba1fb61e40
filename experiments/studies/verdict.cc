#include "experiments/studies/verdict.h"

#include <cmath>
#include <sstream>

#include <fmt/format.h>

namespace tunebench {

namespace {

std::string HoldsWord(bool holds) { return holds ? "holds" : "does not hold"; }

}  // namespace

ClaimVerdict Judge(double measured, double claimed, double rel_tol, const std::string& reference) {
  ClaimVerdict v;
  v.measured = measured;
  v.claimed = claimed;
  v.rel_tol = rel_tol;
  v.rel_error = std::abs(measured - claimed) / std::abs(claimed);
  // NaN (a run that stopped early) and ±∞ never hold; neither does a NaN tolerance.
  v.holds = std::isfinite(measured) && std::isfinite(v.rel_error) && v.rel_error <= rel_tol;
  const double signed_pct = 100 * (measured - claimed) / std::abs(claimed);
  v.text = fmt::format("{} ({:+.1f} % from {} {:.4g}; tolerance ±{:.0f} %)", HoldsWord(v.holds),
                       signed_pct, reference, claimed, 100 * rel_tol);
  return v;
}

ClaimVerdict JudgeAtMost(double measured, double bound, const std::string& unit) {
  ClaimVerdict v;
  v.measured = measured;
  v.claimed = bound;
  v.holds = std::isfinite(measured) && measured <= bound;
  v.text = fmt::format("{} ({:.3g}{} {} {:.3g}{})", HoldsWord(v.holds), measured, unit,
                       v.holds ? "≤" : ">", bound, unit);
  return v;
}

ClaimVerdict JudgeAbove(double measured, double bound, const std::string& unit) {
  ClaimVerdict v;
  v.measured = measured;
  v.claimed = bound;
  v.holds = std::isfinite(measured) && measured > bound;
  v.text = fmt::format("{} ({:.3g}{} {} {:.3g}{})", HoldsWord(v.holds), measured, unit,
                       v.holds ? ">" : "≤", bound, unit);
  return v;
}

std::string ReproductionClaimsMarkdown(const ReproductionClaimInputs& in) {
  using P = PaperClaims;
  const double late_pct_i0 = 100 * in.late_rms_i0 / in.initial_error;
  const double late_pct_i8 = 100 * in.late_rms_i8 / in.initial_error;
  const std::string of_initial = " % of the initial error";
  std::ostringstream s;
  s << "## The paper's claims (docs/reproduction.md)\n\n"
    << "Each verdict names its tolerance: relative to the paper's value for a claimed value, a "
       "bound for a claimed bound (the reasons are in experiments/studies/verdict.h).\n\n"
    << "| claim | paper | tunebench | verdict |\n|---|---|---|---|\n"
    << fmt::format("| J(ρ0) | ≈ 2.52 | {:.4f} | {}; by construction: λ is calibrated to it |\n",
                   in.J0, Judge(in.J0, P::kJ0, P::kJTol).text)
    << fmt::format("| J after 8 iterations | ≈ 0.75 | {:.4f} | {} |\n", in.J8,
                   Judge(in.J8, P::kJ8, P::kJTol).text)
    << fmt::format("| ΔkP after 8 | 40 → 40.32 (+0.32) | {:.4f} → {:.4f} ({:+.4f}) | {} |\n", in.kp0,
                   in.kp8, in.kp8 - in.kp0,
                   Judge(in.kp8 - in.kp0, P::kKp8 - P::kKp0, P::kDelta8Tol).text)
    << fmt::format("| ΔkD after 8 | 0.1 → 1.2 (+1.1) | {:.4f} → {:.4f} ({:+.4f}) | {} |\n", in.kd0,
                   in.kd8, in.kd8 - in.kd0,
                   Judge(in.kd8 - in.kd0, P::kKd8 - P::kKd0, P::kDelta8Tol).text)
    << fmt::format("| kP from 8 to 50 | +0.04 | {:+.4f} | {} |\n", in.kp50 - in.kp8,
                   Judge(in.kp50 - in.kp8, P::kDeltaKp50, P::kDelta50Tol).text)
    << fmt::format("| kD from 8 to 50 | +0.1 | {:+.4f} | {} |\n", in.kd50 - in.kd8,
                   Judge(in.kd50 - in.kd8, P::kDeltaKd50, P::kDelta50Tol).text)
    << fmt::format("| J steady after 8 | no distinct variation | J8 = {:.4f}, J50 = {:.4f} ({:+.1f} %) | {} |\n",
                   in.J8, in.J50, 100 * (in.J50 - in.J8) / in.J8,
                   Judge(in.J50, in.J8, P::kSteadyTol, "J8 =").text)
    << fmt::format("| tuned controller removes the error within about one period | yes | late-period RMS of β1: i = 0 {:.3g}, i = 8 {:.3g} rad (initial {:.3g}) | {} |\n",
                   in.late_rms_i0, in.late_rms_i8, in.initial_error,
                   JudgeAtMost(late_pct_i8, 100 * P::kLateFraction, of_initial).text)
    << fmt::format("| the untuned one does not | yes | i = 0 late RMS / initial = {:.2f} | {} |\n\n",
                   in.late_rms_i0 / in.initial_error,
                   JudgeAbove(late_pct_i0, 100 * P::kLateFraction, of_initial).text);
  return s.str();
}

}  // namespace tunebench
