#include "experiments/studies/reproduce.h"

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <sstream>
#include <thread>

#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "experiments/io/atomic_file.h"
#include "experiments/io/figures.h"
#include "experiments/io/manifest.h"
#include "experiments/io/trace_csv.h"
#include "experiments/studies/compare_controllers.h"
#include "experiments/studies/landscape.h"
#include "experiments/tuner_registry.h"
#include "lib/control/robust_controller.h"
#include "lib/model/uncertainty.h"
#include "tuners/ift/ift_tuner.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

// The paper's reported numbers (SPEC §9).
constexpr double kPaperJ0 = 2.52, kPaperJ8 = 0.75;
constexpr double kPaperKp8 = 40.32, kPaperKd8 = 1.2;
constexpr double kPaperDeltaKp50 = 0.04, kPaperDeltaKd50 = 0.1;

GainVector Gains(double kp, double kd) {
  GainVector g(2);
  g << kp, kd;
  return g;
}

struct IftRun {
  TuneSummary summary;
  double a = 0;
  int p = 0;
};

IftRun RunIft(const Config& base, std::shared_ptr<const ExperimentRunner> runner, double lambda,
              double a, int p, int iterations) {
  Config config = base;
  config.tuner.ift.step_a = a;
  config.tuner.ift.step_p = p;
  const GainBox box = BuildGainBox(config);
  Problem problem(std::move(runner), lambda, box, config.tuner.budget);
  problem.set_noisy(config.noise.sigma_y > 0 || config.noise.sigma_ydot > 0);
  auto tuner = TunerRegistry::Global().Create("ift", config);
  TuneOptions options;
  options.max_iterations = iterations;
  options.budget = config.tuner.budget;
  IftRun run{tuner->Tune(problem, BuildInitialGains(config),
                         options),
             a, p};
  return run;
}

// How far an 8-iteration run is from the paper's reported end point: mean squared relative
// error of (ΔkP, ΔkD, J) at iteration 8.
double PaperMismatch(const TuneSummary& s) {
  if (s.trace.size() < 9) return std::numeric_limits<double>::infinity();
  const IterationInfo& it = s.trace[8];
  const double e1 = (it.rho[0] - 40.0 - (kPaperKp8 - 40.0)) / (kPaperKp8 - 40.0);
  const double e2 = (it.rho[1] - 0.1 - (kPaperKd8 - 0.1)) / (kPaperKd8 - 0.1);
  const double e3 = (it.J - kPaperJ8) / kPaperJ8;
  return (e1 * e1 + e2 * e2 + e3 * e3) / 3.0;
}

void WriteIterationsCsv(const fs::path& path, const TuneSummary& s, std::size_t rows) {
  WriteFileAtomically(path, [&](std::ostream& out) {
    out << "iteration,experiments,kp,kd,J,J_tracking,J_effort\n";
    for (std::size_t i = 0; i < std::min(rows, s.trace.size()); ++i) {
      const IterationInfo& it = s.trace[i];
      out << fmt::format("{},{},{},{},{},{},{}\n", it.iteration, it.experiments, it.rho[0],
                         it.rho[1], it.J, it.parts.tracking, it.parts.effort);
    }
  });
}

Trace RunTrace(const Experiment& e, const GainVector& rho) {
  ExperimentInput in;
  in.gains = rho;
  return e.Run(in);
}

std::string Verdict(bool holds) { return holds ? "holds" : "does not hold"; }

}  // namespace

int RunReproduce(const Config& config, const ReproduceOptions& options) {
  const fs::path out = options.out_dir;
  const int threads = options.threads > 0 ? options.threads
                                          : std::max(1u, std::thread::hardware_concurrency());
  nlohmann::json manifest = NewManifest("reproduce");
  std::cout << "tunebench reproduce: writing to " << out.string() << "\n";

  // The scenario, λ and the experiment.
  const LambdaChoice lambda = ResolveLambda(config);
  const Scenario scenario = BuildScenario(config);
  const SimulationOptions sim = BuildSimulationOptions(config);
  auto experiment = std::make_shared<const Experiment>(
      scenario, std::make_shared<RobustController>(scenario.system), sim);
  auto runner = MakeSimulatedRunner(experiment);
  const int N = experiment->num_samples();
  const GainVector rho0 = BuildInitialGains(config);

  // Step size a: the configured default, or the scan that chose it.
  double a = config.tuner.ift.step_a;
  std::string a_how = fmt::format(
      "tuner.ift.step_a = {} (the default, chosen by the scan of `tunebench reproduce "
      "--calibrate`; see calibration.csv when it was rerun)",
      a);
  if (options.calibrate) {
    std::cout << "  calibrating a: scanning 8-iteration p = 2 runs against the paper's end point\n";
    std::ostringstream csv;
    csv << "a,kp8,kd8,J8,mismatch\n";
    double best = std::numeric_limits<double>::infinity();
    for (int i = 0; i <= 30; ++i) {
      const double candidate = std::pow(10.0, -1.0 + 3.0 * i / 30.0);  // 0.1 … 100
      const IftRun run = RunIft(config, runner, lambda.value, candidate, 2, 8);
      const double m = PaperMismatch(run.summary);
      const auto& t = run.summary.trace;
      csv << fmt::format("{},{},{},{},{}\n", candidate, t.size() > 8 ? t[8].rho[0] : NAN,
                         t.size() > 8 ? t[8].rho[1] : NAN, t.size() > 8 ? t[8].J : NAN, m);
      if (m < best) {
        best = m;
        a = candidate;
      }
    }
    WriteFileAtomically(out / "calibration.csv", csv.str());
    a_how = fmt::format(
        "scanned 31 values of a on a log grid 0.1…100 (calibration.csv); a = {:.6g} minimises "
        "the mean squared relative error of (ΔkP, ΔkD, J) at iteration 8 against the paper's "
        "(0.32, 1.1, 0.75): {:.3g}",
        a, best);
  }

  // The tuning runs: p = 2 (the paper's) for 50 iterations — its first 8 are the 8-iteration
  // run, since the simulation is deterministic — and p = 1, p = 0 from the same start.
  std::cout << "  IFT runs (p = 2, 1, 0; 50 iterations each)\n";
  const IftRun p2 = RunIft(config, runner, lambda.value, a, 2, 50);
  const IftRun p1 = RunIft(config, runner, lambda.value, a, 1, 50);
  const IftRun p0 = RunIft(config, runner, lambda.value, a, 0, 50);
  WriteIterationsCsv(out / "iterations_8.csv", p2.summary, 9);
  WriteIterationsCsv(out / "iterations_50.csv", p2.summary, 51);
  WriteIterationsCsv(out / "iterations_50_p1.csv", p1.summary, 51);
  WriteIterationsCsv(out / "iterations_50_p0.csv", p0.summary, 51);

  const auto& tr = p2.summary.trace;
  const bool have8 = tr.size() > 8, have50 = tr.size() > 50;
  const GainVector rho8 = have8 ? tr[8].rho : tr.back().rho;
  const GainVector rho50 = have50 ? tr[50].rho : tr.back().rho;

  // Traces and metrics of Figs. 5 and 7–9: i = 0, i = 8, ARC, the nominal controller, and
  // i = 8 on the nominal plant (no uncertainty).
  std::cout << "  controller comparison: i = 0, i = 8, ARC, nominal\n";
  const ComparisonResult comparison = RunControllerComparison(config, rho0, rho8, out.string());
  const ControllerMetrics& m0 = comparison.metrics[0];
  const ControllerMetrics& m8 = comparison.metrics[1];
  const ControllerMetrics& m8n = comparison.metrics[4];

  // Ground truth and gradient checks.
  std::cout << fmt::format("  landscape: {} × {} grid on the gain box, {} threads\n",
                           options.grid_points, options.grid_points, threads);
  const GainBox box = BuildGainBox(config);
  const Landscape land = ComputeLandscape(*runner, lambda.value, box, options.grid_points, threads);
  WriteFileAtomically(out / "landscape.csv", [&](std::ostream& s) { WriteLandscapeCsv(land, s); });

  auto ift_estimate = [&](const GainVector& rho) {
    Trace e1, e2;
    ExperimentInput in;
    in.gains = rho;
    experiment->Run(in, &e1);
    const Eigen::MatrixXd reference = -config.tuner.ift.injection_scale * e1.y;
    in.reference = &reference;
    experiment->Run(in, &e2);
    return EstimateIftGradient(e1, e2, e1, rho, lambda.value, config.tuner.ift.injection_scale,
                               IftGradientVariant::kCorrected)
        .gradient;
  };
  const GainVector rho_end = p2.summary.final_rho;
  const Eigen::Vector2d ift_end = ift_estimate(rho_end), fd_end =
      FiniteDifferenceGradient(*runner, lambda.value, rho_end, 1e-3);
  const Eigen::Vector2d ift_0 = ift_estimate(rho0), fd_0 =
      FiniteDifferenceGradient(*runner, lambda.value, rho0, 1e-3);

  // The λ- and a-free check at the paper's own reported gains.
  const Trace paper8 = RunTrace(*experiment, Gains(kPaperKp8, kPaperKd8));
  const CostParts parts0 = ComputeCostParts(RunTrace(*experiment, rho0));
  const CostParts parts_paper8 = ComputeCostParts(paper8);
  const double ratio = parts_paper8.Total(lambda.value) / parts0.Total(lambda.value);
  const double ratio_track = parts_paper8.tracking / parts0.tracking;
  const double ratio_effort = parts_paper8.effort / parts0.effort;
  const double ratio_lo = std::min(ratio_track, ratio_effort);
  const double ratio_hi = std::max(ratio_track, ratio_effort);
  const double paper_ratio = kPaperJ8 / kPaperJ0;

  // Constraint error late in the period (last quarter).
  const double rms0 = m0.rms_error_late, peak0 = m0.peak_error_late;
  const double rms8 = m8.rms_error_late, peak8 = m8.peak_error_late;
  const double rmsn = m8n.rms_error_late, peakn = m8n.peak_error_late;
  const double initial_error = std::abs(scenario.q0.sum());

  // REPORT.md — every number below is computed in this run.
  const double J0 = have8 ? tr[0].J : NAN, J8 = have8 ? tr[8].J : NAN;
  const double J50 = have50 ? tr[50].J : NAN;
  std::ostringstream r;
  r << "# Reproduction report: IFT tuning of the robust controller (paper §5, Figs. 4–6)\n\n"
    << "Generated by `tunebench reproduce` on " << UtcNow() << " (commit "
    << BuildInfo()["git_commit"].get<std::string>()
    << "). Every number is computed by this run; nothing is hand-edited.\n\n"
    << "## Set-up\n\n"
    << fmt::format("- Scenario: `{}` (SPEC §4), T = {} s, N = {} samples, Tp = {:.6f} s, "
                   "{} control, {} integrator.\n",
                   scenario.name, sim.sample_time, N, scenario.period, ToString(sim.mode),
                   ToString(sim.integrator))
    << fmt::format("- λ = {:.6g}: {}.\n", lambda.value, lambda.how)
    << fmt::format("- a = {:.6g}: {}.\n", a, a_how)
    << fmt::format("- IFT: ρ0 = [{}, {}], γ_k = a/k^p, Gauss–Newton R, corrected gradient, "
                   "injection scale s = {}, noise-free (2 experiments per iteration), gain box "
                   "kP ∈ [{}, {}], kD ∈ [{}, {}].\n",
                   rho0[0], rho0[1], config.tuner.ift.injection_scale, box.lower[0],
                   box.upper[0], box.lower[1], box.upper[1])
    << "- The 8-iteration run is the first 8 iterations of the 50-iteration run (the "
       "simulation is deterministic).\n\n"
    << "## The paper's claims (SPEC §9)\n\n"
    << "| claim | paper | tunebench | verdict |\n|---|---|---|---|\n"
    << fmt::format("| J(ρ0) | ≈ 2.52 | {:.4f} | holds by construction (λ is calibrated to it) |\n", J0)
    << fmt::format("| J after 8 iterations | ≈ 0.75 | {:.4f} | {} (within 10 %) |\n", J8,
                   Verdict(std::abs(J8 - kPaperJ8) <= 0.1 * kPaperJ8))
    << fmt::format("| kP after 8 | 40 → 40.32 | 40 → {:.4f} | {} (ΔkP within 25 %) |\n", rho8[0],
                   Verdict(std::abs(rho8[0] - kPaperKp8) <= 0.25 * (kPaperKp8 - 40)))
    << fmt::format("| kD after 8 | 0.1 → 1.2 | 0.1 → {:.4f} | {} (ΔkD within 25 %) |\n", rho8[1],
                   Verdict(std::abs(rho8[1] - kPaperKd8) <= 0.25 * (kPaperKd8 - 0.1)))
    << fmt::format("| kP from 8 to 50 | +0.04 | {:+.4f} | {} (within 0.04) |\n",
                   rho50[0] - rho8[0], Verdict(std::abs(rho50[0] - rho8[0] - kPaperDeltaKp50) <= 0.04))
    << fmt::format("| kD from 8 to 50 | +0.1 | {:+.4f} | {} (within 0.1) |\n", rho50[1] - rho8[1],
                   Verdict(std::abs(rho50[1] - rho8[1] - kPaperDeltaKd50) <= 0.1))
    << fmt::format("| J steady after 8 | no distinct variation | J8 = {:.4f}, J50 = {:.4f} ({:+.1f} %) | {} (change below 10 %) |\n",
                   J8, J50, 100 * (J50 - J8) / J8, Verdict(std::abs(J50 - J8) <= 0.1 * J8))
    << fmt::format("| tuned controller removes the error within about one period | yes | late-period RMS of β1: i = 0 {:.3g}, i = 8 {:.3g} rad (initial {:.3g}) | {} (late RMS below 10 % of the initial error) |\n",
                   rms0, rms8, initial_error, Verdict(rms8 <= 0.1 * initial_error))
    << fmt::format("| the untuned one does not | yes | i = 0 late RMS / initial = {:.2f} | {} |\n\n",
                   rms0 / initial_error, Verdict(rms0 > 0.1 * initial_error))
    << "## A check that needs neither λ nor a\n\n"
    << fmt::format(
           "At the paper's own reported gains ρ8 = [40.32, 1.2]: J(ρ8)/J(ρ0) = {:.4f} with this λ; "
           "whatever λ is, the ratio lies between the tracking ratio {:.4f} and the effort ratio "
           "{:.4f}. The paper's 0.75/2.52 = {:.4f} is {} that interval, so the paper's J values "
           "{} consistent with its gains on the SPEC model.\n\n",
           ratio, ratio_track, ratio_effort, paper_ratio,
           (paper_ratio >= ratio_lo && paper_ratio <= ratio_hi) ? "inside" : "outside",
           (paper_ratio >= ratio_lo && paper_ratio <= ratio_hi) ? "are" : "are not")
    << "## Where IFT stops against the true optimum\n\n"
    << fmt::format("- True optimum on the box ({} × {} log grid, {} experiments, then a compass "
                   "polish in log gains): J* = {:.6g} at ρ* = [{:.6g}, {:.6g}].\n",
                   options.grid_points, options.grid_points, land.experiments, land.best_J,
                   land.best_rho[0], land.best_rho[1])
    << "\n| run | ρ after 8 | J after 8 | ρ after 50 | J after 50 | gap (J50 − J*)/(J0 − J*) |\n|---|---|---|---|---|---|\n";
  for (const IftRun* run : {&p2, &p1, &p0}) {
    const auto& t = run->summary.trace;
    if (t.size() < 51) {
      r << fmt::format("| p = {} | stopped early: {} | | | | |\n", run->p, run->summary.message);
      continue;
    }
    r << fmt::format("| p = {} | [{:.4f}, {:.4f}] | {:.4f} | [{:.4f}, {:.4f}] | {:.4f} | {:.3g} |\n",
                     run->p, t[8].rho[0], t[8].rho[1], t[8].J, t[50].rho[0], t[50].rho[1],
                     t[50].J, (t[50].J - land.best_J) / (t[0].J - land.best_J));
  }
  auto rel = [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a - b).norm() / b.norm();
  };
  r << "\n"
    << fmt::format("- p = 2 freezes: Σ a/k² = aπ²/6 bounds the total movement (misprint 4); the "
                   "last 42 iterations of p = 2 moved ρ by [{:+.4f}, {:+.4f}].\n",
                   rho50[0] - rho8[0], rho50[1] - rho8[1])
    << fmt::format("- Is IFT's end point stationary? At ρ50 (p = 2) = [{:.4f}, {:.4f}] the IFT "
                   "estimate is [{:.4g}, {:.4g}], central finite differences of J give [{:.4g}, "
                   "{:.4g}] (relative difference {:.1f} %).\n",
                   rho_end[0], rho_end[1], ift_end[0], ift_end[1], fd_end[0], fd_end[1],
                   100 * rel(ift_end, fd_end))
    << fmt::format("  The true gradient there has norm {:.3g} (at ρ0: {:.3g}), so the end point is "
                   "{}a stationary point of J: p = 2 stops because its steps shrink, not because "
                   "the gradient vanishes.\n",
                   fd_end.norm(), fd_0.norm(), fd_end.norm() < 0.01 * fd_0.norm() ? "" : "not ")
    << fmt::format("- At ρ0 the IFT estimate is [{:.4g}, {:.4g}] against finite differences "
                   "[{:.4g}, {:.4g}] ({:.1f} % apart; SPEC §6 expects 10–30 % at s = 1 with the "
                   "uncertainty).\n\n",
                   ift_0[0], ift_0[1], fd_0[0], fd_0[1], 100 * rel(ift_0, fd_0))
    << "## Constraint error late in the period (last quarter of the period)\n\n"
    << "| controller | RMS of θ1+θ2 [rad] | peak abs(θ1+θ2) [rad] |\n|---|---|---|\n"
    << fmt::format("| i = 0, ρ = [{:.4g}, {:.4g}] | {:.4g} | {:.4g} |\n", rho0[0], rho0[1], rms0, peak0)
    << fmt::format("| i = 8, ρ = [{:.4g}, {:.4g}] | {:.4g} | {:.4g} |\n", rho8[0], rho8[1], rms8, peak8)
    << fmt::format("| i = 8 on the nominal plant | {:.4g} | {:.4g} |\n\n", rmsn, peakn)
    << "Under the mass uncertainty the PD part leaves a persistent error (SPEC §3): the "
       "uncertain plant's late error against the nominal plant's shows how much of it the "
       "uncertainty causes.\n\n"
    << "## Files\n\n"
    << "`iterations_8.csv`, `iterations_50.csv` (p = 2), `iterations_50_p1.csv`, "
       "`iterations_50_p0.csv`; traces `trace_i0.csv`, `trace_i8.csv`, `trace_arc.csv`, "
       "`trace_nominal_controller.csv`, `trace_i8_nominal_plant.csv`; `controllers.csv`; "
       "`landscape.csv`; `config.toml`, `manifest.json`; figures `fig4_iterations_8.png`, "
       "`fig5_constraint_error.png`, `fig6_iterations_50.png`, `fig7_constraint_comparison.png`, "
       "`fig8_tau1.png`, `fig9_tau2.png`.\n";

  r << "\n" << comparison.markdown;

  WriteFileAtomically(out / "config.toml", ToToml(config));
  manifest["lambda"] = lambda.value;
  manifest["lambda_how"] = lambda.how;
  manifest["step_a"] = a;
  manifest["step_a_how"] = a_how;
  manifest["experiments_landscape"] = land.experiments;
  manifest["finished"] = UtcNow();

  // Figures: the same Python script users can rerun on these CSVs.
  std::string figures = "not drawn (--no-figures)";
  if (options.figures) figures = DrawFigures("plot_reproduce.py", out.string());
  manifest["figures"] = figures;
  WriteFileAtomically(out / "REPORT.md", r.str());
  WriteFileAtomically(out / "manifest.json", manifest.dump(2) + "\n");
  std::cout << fmt::format(
      "  J: {:.4f} → {:.4f} (8) → {:.4f} (50); ρ8 = [{:.4f}, {:.4f}]; J* = {:.4g} at [{:.4g}, "
      "{:.4g}]\n  figures: {}\n  report: {}\n",
      J0, J8, J50, rho8[0], rho8[1], land.best_J, land.best_rho[0], land.best_rho[1], figures,
      (out / "REPORT.md").string());
  return 0;
}

}  // namespace tunebench
