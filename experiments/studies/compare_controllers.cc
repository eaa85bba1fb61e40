#include "experiments/studies/compare_controllers.h"

#include <cmath>
#include <filesystem>
#include <sstream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "experiments/io/atomic_file.h"
#include "experiments/io/trace_csv.h"
#include "experiments/setup/setup.h"
#include "experiments/studies/verdict.h"
#include "lib/control/arc_controller.h"
#include "lib/control/robust_controller.h"

namespace tunebench {

ControllerMetrics ComputeControllerMetrics(const std::string& label, const std::string& controller,
                                           const Trace& trace) {
  ControllerMetrics m;
  m.label = label;
  m.controller = controller;
  m.outcome = ToString(trace.status.outcome);
  const int n = trace.num_recorded;
  if (n == 0) return m;
  // The constraint value f = y − noise; noise-free here, so y is f.
  const auto f = trace.y.topRows(n);
  m.rms_error = std::sqrt(f.squaredNorm() / n);
  m.peak_error = f.cwiseAbs().maxCoeff();
  const int from = trace.num_samples - trace.num_samples / 4;
  if (n > from) {
    const auto late = trace.y.middleRows(from, n - from);
    m.rms_error_late = std::sqrt(late.squaredNorm() / (n - from));
    m.peak_error_late = late.cwiseAbs().maxCoeff();
  }
  const auto tau = trace.tau.topRows(n);
  for (Eigen::Index j = 0; j < tau.cols(); ++j) {
    m.rms_tau.push_back(std::sqrt(tau.col(j).squaredNorm() / n));
    m.peak_tau.push_back(tau.col(j).cwiseAbs().maxCoeff());
  }
  m.energy = trace.sample_time * tau.squaredNorm();
  return m;
}

namespace {

// The configured scenario with another controller (and optionally no uncertainty). λ is not
// needed here (the comparison reports errors and torques, not J), so it is not calibrated.
StudySetup VariantSetup(const Config& config, const std::string& kind, bool nominal_plant) {
  Config c = config;
  c.controller.kind = kind;
  c.controller.gains.clear();
  c.controller.options.Table<RobustController::Options>("robust").layout = RobustController::Layout::kShared;
  c.tuner.gains = {};
  c.tuner.initial_gains.clear();
  c.cost.lambda = {false, 0.0};
  if (nominal_plant) c.scenario.uncertainty.kind = "none";
  return BuildSetup(c);
}

std::string Gains(const GainVector& rho) {
  std::vector<std::string> items;
  for (Eigen::Index i = 0; i < rho.size(); ++i) items.push_back(fmt::format("{:.4g}", rho[i]));
  return fmt::format("[{}]", fmt::join(items, ", "));
}

}  // namespace

ComparisonResult RunControllerComparison(const Config& config, const GainVector& rho_untuned,
                                         const TunedGains& tuned) {
  const StudySetup robust = VariantSetup(config, "robust", false);
  const StudySetup arc = VariantSetup(config, "arc", false);
  const StudySetup nominal = VariantSetup(config, "nominal", false);
  const StudySetup nominal_plant = VariantSetup(config, "robust", true);
  struct Run {
    std::string label, legend;
    const StudySetup* setup;
    GainVector gains;
  };
  const std::vector<Run> runs = {
      {"i0", "i = 0, ρ = " + Gains(rho_untuned), &robust, rho_untuned},
      {"i8", tuned.legend + ", ρ = " + Gains(tuned.rho), &robust, tuned.rho},
      {"arc", "ARC", &arc, arc.gains.all_gains},
      {"nominal_controller", "nominal controller (τ = μ1)", &nominal, GainVector(0)},
      {"i8_nominal_plant", tuned.legend + ", nominal plant", &nominal_plant, tuned.rho}};
  ComparisonResult result;
  result.position_names = robust.scenario.system->position_names();
  result.initial_value = robust.scenario.q0.sum();
  result.initial_error = std::abs(result.initial_value);
  result.rho_untuned = rho_untuned;
  result.rho_tuned = tuned.rho;
  result.tuned_how = tuned.how;
  for (const Run& run : runs) {
    ExperimentInput input;
    input.gains = run.gains;
    result.traces.push_back(run.setup->experiment->Run(input));
    result.metrics.push_back(ComputeControllerMetrics(run.label, run.setup->controller->name(),
                                                      result.traces.back()));
    result.metrics.back().legend = run.legend;
  }
  return result;
}

void WriteComparisonFiles(const ComparisonResult& result, const std::string& out_dir) {
  namespace fs = std::filesystem;
  for (std::size_t i = 0; i < result.traces.size(); ++i) {
    WriteFileAtomically(fs::path(out_dir) / ("trace_" + result.metrics[i].label + ".csv"),
                        [&](std::ostream& s) { WriteTraceCsv(result.traces[i], result.position_names, s); });
  }
  std::ostringstream csv;
  csv << "label,legend,controller,outcome,rms_error,peak_error,rms_error_late,peak_error_late";
  for (std::size_t j = 0; j < result.metrics[0].rms_tau.size(); ++j) {
    csv << fmt::format(",rms_tau{0},peak_tau{0}", j + 1);
  }
  csv << ",energy\n";
  for (const auto& m : result.metrics) {
    csv << fmt::format("{},\"{}\",{},{},{},{},{},{}", m.label, m.legend, m.controller, m.outcome,
                       m.rms_error, m.peak_error, m.rms_error_late, m.peak_error_late);
    for (std::size_t j = 0; j < m.rms_tau.size(); ++j) csv << fmt::format(",{},{}", m.rms_tau[j], m.peak_tau[j]);
    csv << fmt::format(",{}\n", m.energy);
  }
  WriteFileAtomically(fs::path(out_dir) / "controllers.csv", csv.str());
}

std::string ComparisonMarkdown(const ComparisonResult& result, const Config& config) {
  const ControllerMetrics &untuned = result.metrics[0], &tuned = result.metrics[1],
                          &arc_m = result.metrics[2], &tuned_nom = result.metrics[4];
  const double initial = result.initial_error;
  auto max_of = [](const std::vector<double>& v) { return *std::max_element(v.begin(), v.end()); };
  // The paper's claims (Figs. 7–9), each judged with a stated bound (experiments/studies/verdict.h):
  // - "much smaller than ARC's": the tuned RMS error at most half of ARC's (kMuchSmaller);
  // - "removes the error in about one period" / "ARC cannot": the late-period RMS at most / above
  //   10 % of the initial error, as for REPORT.md's claim (PaperClaims::kLateFraction);
  // - "larger torques": judged on what Figs. 8–9 show, the peak torque: the ratio of peaks above
  //   1.05 (kLarger), since two curves within 5 % of each other look the same on those figures.
  //   The energy ratio is reported beside it, not judged (the paper shows no energy).
  constexpr double kMuchSmaller = 0.5, kLarger = 1.05;
  const double late_fraction = 100 * PaperClaims::kLateFraction;
  const std::string of_initial = " % of the initial error";
  const ClaimVerdict smaller = JudgeAtMost(tuned.rms_error / arc_m.rms_error, kMuchSmaller, " × ARC's RMS");
  const ClaimVerdict removes = JudgeAtMost(100 * tuned.rms_error_late / initial, late_fraction, of_initial);
  const ClaimVerdict arc_keeps = JudgeAbove(100 * arc_m.rms_error_late / initial, late_fraction, of_initial);
  const ClaimVerdict arc_peak = JudgeAbove(max_of(arc_m.peak_tau) / max_of(tuned.peak_tau), kLarger, " × the tuned peak");
  const ClaimVerdict untuned_peak = JudgeAbove(max_of(untuned.peak_tau) / max_of(tuned.peak_tau), kLarger, " × the tuned peak");
  std::ostringstream r;
  r << "## Controller comparison (paper Figs. 7–9)\n\n"
    << fmt::format("Robust controller untuned ρ = {} and tuned ρ = {} ({}), Chen's ARC (a "
                   "reconstruction, docs/arc.md; κ = {}, k1 = {}, k2 = {}, α̂(0) = {}, ε = {}), "
                   "and the nominal Udwadia–Kalaba controller, on the same scenario. Errors are "
                   "of the constraint value θ1 + θ2 (desired 0); \"late\" is the last quarter "
                   "of the period; energy is ∫‖τ‖² dt (N²·m²·s).\n\n",
                   Gains(result.rho_untuned), Gains(result.rho_tuned), result.tuned_how,
                   config.controller.options.Table<ArcController::Options>("arc").kappa, config.controller.options.Table<ArcController::Options>("arc").k1, config.controller.options.Table<ArcController::Options>("arc").k2,
                   config.controller.options.Table<ArcController::Options>("arc").alpha0, config.controller.options.Table<ArcController::Options>("arc").epsilon)
    << "| controller | outcome | RMS err [rad] | peak err [rad] | RMS err late [rad] | peak err late [rad]";
  // One pair of torque columns per joint (the table is as wide as the arm).
  const std::size_t joints = result.metrics.empty() ? 0 : result.metrics.front().rms_tau.size();
  for (std::size_t j = 0; j < joints; ++j) r << fmt::format(" | RMS τ{0} [N·m] | peak τ{0} [N·m]", j + 1);
  r << " | energy [N²·m²·s] |\n|---|---|---|---|---|---";
  for (std::size_t j = 0; j < joints; ++j) r << "|---|---";
  r << "|---|\n";
  for (const auto& m : result.metrics) {
    r << fmt::format("| {} | {} | {:.4g} | {:.4g} | {:.4g} | {:.4g}", m.legend, m.outcome,
                     m.rms_error, m.peak_error, m.rms_error_late, m.peak_error_late);
    for (std::size_t j = 0; j < m.rms_tau.size(); ++j) r << fmt::format(" | {:.4g} | {:.4g}", m.rms_tau[j], m.peak_tau[j]);
    r << fmt::format(" | {:.4g} |\n", m.energy);
  }
  r << "\n| claim | tunebench | verdict |\n|---|---|---|\n"
    << fmt::format("| the tuned controller's error is much smaller than ARC's (at most half) | RMS {:.4g} vs {:.4g} rad | {} |\n",
                   tuned.rms_error, arc_m.rms_error, smaller.text)
    << fmt::format("| the tuned controller removes the error in about one period | late RMS {:.4g} rad, {:.0f} % of the initial {:.3g} | {} |\n",
                   tuned.rms_error_late, 100 * tuned.rms_error_late / initial, initial, removes.text)
    << fmt::format("| ARC cannot remove the error in one period | ARC late RMS {:.4g} rad ({:.0f} % of the initial) | {} |\n",
                   arc_m.rms_error_late, 100 * arc_m.rms_error_late / initial, arc_keeps.text)
    << fmt::format("| ARC's torques are larger than the tuned controller's (peak torque) | peak {:.4g} vs {:.4g} N·m; energy {:.4g} vs {:.4g} N²·m²·s ({:.3g} ×) | {} |\n",
                   max_of(arc_m.peak_tau), max_of(tuned.peak_tau), arc_m.energy, tuned.energy,
                   arc_m.energy / tuned.energy, arc_peak.text)
    << fmt::format("| the untuned controller has larger peak torques than the tuned one | {:.4g} vs {:.4g} N·m | {} |\n\n",
                   max_of(untuned.peak_tau), max_of(tuned.peak_tau), untuned_peak.text)
    << fmt::format("What the mass uncertainty does to \"removed within one period\": the tuned "
                   "controller on the nominal plant (no uncertainty) ends the period with late "
                   "RMS error {:.4g} rad against {:.4g} rad on the uncertain plant — the PD part "
                   "only bounds the error the time-varying masses cause (docs/controller.md). ARC "
                   "never sees β1, so it holds θ1 + θ2 near its initial {:.3g} (docs/arc.md).\n",
                   tuned_nom.rms_error_late, tuned.rms_error_late, result.initial_value);
  return r.str();
}

}  // namespace tunebench
