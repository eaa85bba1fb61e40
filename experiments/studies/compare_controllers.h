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
  std::string controller;  // controller name
  std::string outcome;     // completed / diverged / model_error
  double rms_error = 0, peak_error = 0;            // |f| = |θ1 + θ2| over the period
  double rms_error_late = 0, peak_error_late = 0;  // over its last quarter
  std::vector<double> rms_tau, peak_tau;           // per joint
  double energy = 0;                               // ∫‖τ‖² dt = T Σ ‖τ_k‖² (exact under ZOH)
};

ControllerMetrics ComputeControllerMetrics(const std::string& label, const std::string& controller,
                                           const Trace& trace);

struct ComparisonResult {
  // i0 (untuned), i8 (tuned), arc, nominal_controller, i8_nominal_plant (tuned, no uncertainty)
  std::vector<ControllerMetrics> metrics;
  std::string markdown;                    // the REPORT.md section
};

// Runs the four controllers (robust at ρ_untuned and ρ_tuned, ARC with config.controller.arc,
// nominal) on config's scenario, writes trace_<label>.csv and controllers.csv into out_dir, and
// returns the metrics and the report section. Also runs the tuned controller on the nominal
// plant to show what the mass uncertainty does to "removed within one period".
ComparisonResult RunControllerComparison(const Config& config, const GainVector& rho_untuned,
                                         const GainVector& rho_tuned, const std::string& out_dir);

}  // namespace tunebench
