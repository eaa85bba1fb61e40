// Verdicts on the paper's claims (REPORT.md, COMPARISON.md): each claim is judged against a
// stated tolerance, and the verdict text names it, so a reader sees what "holds" meant.
//
//   Judge(0.0076, 0.1, 0.5)  → does not hold: "+0.0076 is 92 % off the paper's +0.1 (tolerance ±50 %)"
//   JudgeAtMost(0.8, 10.0, "% of the initial error")  → holds
//
// A claim of a value holds when |measured − claimed| ≤ rel_tol · |claimed|; a claim of a bound
// (“below 10 %”, “larger than”) when the measured value lies on the claimed side of the bound.
// Each tolerance is chosen once, with its reason, in the table of claims below
// (ReproductionClaimsMarkdown) or beside the comparison's verdicts (compare_controllers.cc).
#pragma once

#include <string>

namespace tunebench {

struct ClaimVerdict {
  bool holds = false;
  double measured = 0, claimed = 0;  // for a bound: claimed is the bound
  double rel_tol = 0;                // value claims only
  double rel_error = 0;              // |measured − claimed| / |claimed| (value claims only)
  std::string text;                  // "holds (… ; tolerance ±50 %)" / "does not hold (…)"
};

// A claimed value: holds iff |measured − claimed| ≤ rel_tol·|claimed| (rel_tol ≥ 0, claimed ≠ 0;
// a non-finite measured value never holds). The text gives the relative difference and the
// tolerance in per cent; `reference` names the claimed value in it ("the paper's", "J8 =").
ClaimVerdict Judge(double measured, double claimed, double rel_tol,
                   const std::string& reference = "the paper's");

// A claimed bound: holds iff measured ≤ bound (AtMost) or measured > bound (Above). `unit` is
// appended to both numbers in the text (e.g. " % of the initial error"). Non-finite never holds.
ClaimVerdict JudgeAtMost(double measured, double bound, const std::string& unit);
ClaimVerdict JudgeAbove(double measured, double bound, const std::string& unit);

// What the claims table of REPORT.md is made of (p = 2 run of IFT and the controller comparison).
struct ReproductionClaimInputs {
  double J0 = 0, J8 = 0, J50 = 0;     // J at iterations 0, 8, 50 (NaN when the run stopped early)
  double kp0 = 40, kd0 = 0.1;         // ρ0
  double kp8 = 0, kd8 = 0;            // ρ after 8 iterations
  double kp50 = 0, kd50 = 0;          // ρ after 50 iterations
  double late_rms_i0 = 0, late_rms_i8 = 0;  // late-period RMS of β1 untuned / tuned [rad]
  double initial_error = 0;                 // |β1(0)| [rad]
};

// The paper's numbers (docs/reproduction.md) and the tolerance each claim is judged with.
struct PaperClaims {
  static constexpr double kJ0 = 2.52, kJ8 = 0.75;
  static constexpr double kKp0 = 40, kKd0 = 0.1;     // the paper's ρ0
  static constexpr double kKp8 = 40.32, kKd8 = 1.2;  // from ρ0 = [40, 0.1]
  static constexpr double kDeltaKp50 = 0.04, kDeltaKd50 = 0.1;  // from iteration 8 to 50

  // J(ρ0) and J(ρ8) are read off the paper's Fig. 4 and printed with two significant digits
  // ("about 2.52", "about 0.75"): 10 % relative covers the reading and says "the same J".
  static constexpr double kJTol = 0.10;
  // ΔkP = 0.32 and ΔkD = 1.1 over 8 iterations are printed as end values (40.32, 1.2), but a
  // reproduction cannot match them closely: λ and a are not stated, and a is calibrated here to
  // all three of (ΔkP, ΔkD, J8) at once. 25 % relative of the change (not of the gain, whose 40
  // would hide any ΔkP) asks for the same size of move.
  static constexpr double kDelta8Tol = 0.25;
  // "rises by about 0.04 / about 0.1 more by iteration 50": one significant digit and "about",
  // so 50 % relative of the claimed change: ΔkP ∈ [0.02, 0.06], ΔkD ∈ [0.05, 0.15]. A gain that
  // barely moves (ΔkD = +0.0076) does not hold; 0 never does.
  static constexpr double kDelta50Tol = 0.50;
  // "J changes little after iteration 8" (Fig. 6, no distinct variation): |J50 − J8| ≤ 10 % of J8,
  // the same reading tolerance as for J itself.
  static constexpr double kSteadyTol = 0.10;
  // "The error is essentially gone within one period": the RMS of β1 over the last quarter of
  // the period at most 10 % of the initial error |β1(0)| (and, for the untuned controller's "it
  // is not", above 10 %). Fig. 5 shows the tuned error within a few per cent of its start.
  static constexpr double kLateFraction = 0.10;
};

// The "## The paper's claims" section of REPORT.md: one row per claim with the paper's value,
// ours and the verdict naming its tolerance.
std::string ReproductionClaimsMarkdown(const ReproductionClaimInputs& in);

}  // namespace tunebench
