// The paper's controller comparison (Figs. 7–9): the untuned and tuned robust controller, Chen's
// ARC and the nominal Udwadia–Kalaba controller on the same scenario, with the same metrics.
#pragma once

#include <string>
#include <vector>

#include "experiments/config/config.h"
#include "lib/sim/trace.h"

namespace tunebench {

struct ControllerMetrics {
  std::string label;       // "i0" (untuned), "i8" (tuned), "arc", "nominal_controller", ...
  std::string legend;      // what figures and tables call it ("i = 8", "your gains", ...)
  std::string controller;  // controller name
  std::string outcome;     // completed / diverged / model_error
  double rms_error = 0, peak_error = 0;            // |f| = |θ1 + θ2| over the period
  double rms_error_late = 0, peak_error_late = 0;  // over its last quarter
  std::vector<double> rms_tau, peak_tau;           // per joint
  double energy = 0;                               // ∫‖τ‖² dt = T Σ ‖τ_k‖² (exact under ZOH)
};

ControllerMetrics ComputeControllerMetrics(const std::string& label, const std::string& controller,
                                           const Trace& trace);

// What the tuned gains are, for legends and the report: "i = 8" (IFT's iteration 8, the
// paper's), or the user's own.
struct TunedGains {
  GainVector rho;
  std::string legend = "i = 8";       // figure legends and table rows
  std::string how = "IFT iteration 8";  // one phrase for the report
};

struct ComparisonResult {
  // i0 (untuned), i8 (tuned), arc, nominal_controller, i8_nominal_plant (tuned, no uncertainty)
  std::vector<ControllerMetrics> metrics;
  std::vector<Trace> traces;  // in the same order
  std::vector<std::string> position_names;
  double initial_value = 0;   // θ1 + θ2 at t = 0 (f(q0) of the paper's task)
  double initial_error = 0;   // |f(q0)|
  GainVector rho_untuned, rho_tuned;
  std::string tuned_how;
};

// Runs the robust controller at ρ_untuned and at the tuned gains, ARC (at its configured gains),
// the nominal controller, and the tuned controller on the nominal plant (what the mass
// uncertainty does to "removed within one period"), all on config's scenario.
ComparisonResult RunControllerComparison(const Config& config, const GainVector& rho_untuned,
                                         const TunedGains& tuned);
// trace_<label>.csv and controllers.csv into out_dir.
void WriteComparisonFiles(const ComparisonResult& result, const std::string& out_dir);
// The REPORT.md / COMPARISON.md section: the table and the paper's claims with verdicts.
std::string ComparisonMarkdown(const ComparisonResult& result, const Config& config);

}  // namespace tunebench
