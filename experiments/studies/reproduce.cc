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
#include "experiments/suite/truth.h"
#include "lib/sim/batch.h"
#include "experiments/studies/verdict.h"
#include "experiments/setup/setup.h"
#include "experiments/setup/threads.h"
#include "tuners/registry.h"
#include "tuners/ift/ift_tuner.h"
#include "lib/control/robust_controller.h"

namespace tunebench {
namespace {

namespace fs = std::filesystem;

// The paper's reported numbers (docs/reproduction.md).
constexpr double kPaperJ0 = 2.52, kPaperJ8 = 0.75;
constexpr double kPaperKp8 = 40.32, kPaperKd8 = 1.2;
constexpr double kPaperDeltaKp50 = 0.04, kPaperDeltaKd50 = 0.1;

GainVector Gains(double kp, double kd) {
  GainVector g(2);
  g << kp, kd;
  return g;
}

IftRun RunIft(const StudySetup& setup, double a, int p, int iterations) {
  IftTuner::Options o = setup.config.tuner.options.Table<IftTuner::Options>("ift");
  o.step_a = a;
  o.step_p = p;
  Problem problem = setup.MakeProblem(setup.config.tuner.budget);
  TuneOptions options;
  options.max_iterations = iterations;
  options.budget = setup.config.tuner.budget;
  return IftRun{IftTuner(o).Tune(problem, setup.gains.initial, options), a, p};
}

// How far an 8-iteration run is from the paper's reported end point: mean squared relative
// error of (ΔkP, ΔkD, J) at iteration 8. The run's steps are from its own ρ0 (the configured
// one), the paper's from the paper's ρ0.
double PaperMismatch(const TuneSummary& s) {
  if (s.trace.size() < 9) return std::numeric_limits<double>::infinity();
  const IterationInfo& it = s.trace[8];
  const GainVector& rho0 = s.trace[0].rho;
  const double paper_dkp = kPaperKp8 - PaperClaims::kKp0, paper_dkd = kPaperKd8 - PaperClaims::kKd0;
  const double e1 = (it.rho[0] - rho0[0] - paper_dkp) / paper_dkp;
  const double e2 = (it.rho[1] - rho0[1] - paper_dkd) / paper_dkd;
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

double Rel(const GainVector& a, const GainVector& b) { return (a - b).norm() / b.norm(); }

// The step size a: the configured default, or the scan that chose it (writes calibration.csv).
void ChooseStepSize(const StudySetup& setup, const ReproduceOptions& options, ReproductionResult* r) {
  r->a = setup.config.tuner.options.Table<IftTuner::Options>("ift").step_a;
  r->a_how = fmt::format(
      "tuner.ift.step_a = {} (the default, chosen by the scan of `tunebench reproduce "
      "--calibrate`; see calibration.csv when it was rerun)",
      r->a);
  if (!options.calibrate) return;
  std::cout << "  calibrating a: scanning 8-iteration p = 2 runs against the paper's end point\n";
  std::ostringstream csv;
  csv << "a,kp8,kd8,J8,mismatch\n";
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i <= 30; ++i) {
    const double candidate = std::pow(10.0, -1.0 + 3.0 * i / 30.0);  // 0.1 … 100
    const IftRun run = RunIft(setup, candidate, 2, 8);
    const double m = PaperMismatch(run.summary);
    const auto& t = run.summary.trace;
    csv << fmt::format("{},{},{},{},{}\n", candidate, t.size() > 8 ? t[8].rho[0] : NAN,
                       t.size() > 8 ? t[8].rho[1] : NAN, t.size() > 8 ? t[8].J : NAN, m);
    if (m < best) {
      best = m;
      r->a = candidate;
    }
  }
  r->calibration_csv = csv.str();
  r->a_how = fmt::format(
      "scanned 31 values of a on a log grid 0.1…100 (calibration.csv); a = {:.6g} minimises "
      "the mean squared relative error of (ΔkP, ΔkD, J) at iteration 8 against the paper's "
      "(0.32, 1.1, 0.75): {:.3g}",
      r->a, best);
}

// IFT's 2-experiment estimate at ρ (noise-free) against central finite differences.
void GradientCheck(const StudySetup& setup, const GainVector& rho, GainVector* ift, GainVector* fd) {
  const double s = setup.config.tuner.options.Table<IftTuner::Options>("ift").injection_scale;
  Trace e1, e2;
  ExperimentInput in;
  in.gains = rho;
  setup.clean_runner->Run(in, &e1);
  const Eigen::MatrixXd reference = -s * e1.y;
  in.reference = &reference;
  setup.clean_runner->Run(in, &e2);
  *ift = EstimateIftGradient(e1, e2, e1, rho, setup.lambda.value, s, IftGradientVariant::kCorrected)
             .gradient;
  *fd = FiniteDifferenceGradient(*setup.clean_runner, setup.lambda.value, rho, 1e-3);
}

// The λ- and a-free check at the paper's own reported gains.
void PaperGainsCheck(const StudySetup& setup, ReproductionResult* r) {
  const CostParts parts0 = ComputeCostParts(setup.RunClean(setup.gains.initial));
  const CostParts parts8 = ComputeCostParts(setup.RunClean(Gains(kPaperKp8, kPaperKd8)));
  r->ratio = parts8.Total(setup.lambda.value) / parts0.Total(setup.lambda.value);
  r->ratio_tracking = parts8.tracking / parts0.tracking;
  r->ratio_effort = parts8.effort / parts0.effort;
}

// The set-up line of REPORT.md, from the effective configuration.
std::string IftSetupLine(const StudySetup& setup) {
  const auto& ift = setup.config.tuner.options.Table<IftTuner::Options>("ift");
  const GainBox& box = setup.gains.box;
  const bool third = ift.third_experiment == IftTuner::ThirdExperiment::kAlways ||
                     (ift.third_experiment == IftTuner::ThirdExperiment::kAuto && setup.noisy());
  const std::string noise =
      setup.noisy() ? fmt::format("measurement noise σ1 = {}, σ2 = {} (seed {})", setup.config.noise.sigma_y,
                                  setup.config.noise.sigma_ydot, setup.config.noise.seed)
                    : std::string("noise-free");
  return fmt::format(
      "- IFT: ρ0 = [{}, {}], γ_k = a/k^p, {}{}, {} gradient, injection scale s = {}, {} ({} "
      "experiments per iteration), gain box kP ∈ [{}, {}], kD ∈ [{}, {}].\n",
      setup.gains.initial[0], setup.gains.initial[1],
      ift.gauss_newton ? "Gauss–Newton R" : "R = I (plain gradient)",
      ift.regularization > 0 ? fmt::format(" + {}·I", ift.regularization) : "",
      ift.gradient == IftGradientVariant::kCorrected ? "corrected" : "paper's printed (40)–(41)",
      ift.injection_scale, noise, third ? 3 : 2, box.lower[0], box.upper[0], box.lower[1],
      box.upper[1]);
}

}  // namespace

ReproductionResult ComputeReproduction(const Config& config, const ReproduceOptions& options) {
  if (config.controller.kind != "robust" || config.controller.options.Table<RobustController::Options>("robust").layout != RobustController::Layout::kShared ||
      !config.tuner.gains.names.empty()) {
    throw ConfigError(fmt::format(
        "reproduce tunes the paper's robust controller [kp, kd]: controller.kind = \"robust\", "
        "controller.robust.layout = \"shared\" and tuner.gains.names = [] expected, got \"{}\", "
        "\"{}\" and {} names",
        config.controller.kind, ToString(config.controller.options.Table<RobustController::Options>("robust").layout), config.tuner.gains.names.size()));
  }
  ReproductionResult r;
  r.setup = std::make_shared<const StudySetup>(BuildSetup(config));
  const StudySetup& setup = *r.setup;
  r.threads = ResolveThreads(options.threads, "reproduce");  // the rule of every command
  r.grid_points = options.grid_points;
  ChooseStepSize(setup, options, &r);

  // p = 2 (the paper's) for 50 iterations — its first 8 are the 8-iteration run, since the
  // simulation is deterministic — and p = 1, p = 0 from the same start.
  // The three runs are independent: one per worker (the same bits on any number of threads).
  std::cout << "  IFT runs (p = 2, 1, 0; 50 iterations each)\n";
  r.runs.resize(3);
  ParallelForEach(3, r.threads, [&](std::size_t i, Trace* /*scratch*/) {
    r.runs[i] = RunIft(setup, r.a, 2 - static_cast<int>(i), 50);
  });
  const auto& tr = r.runs[0].summary.trace;
  r.rho8 = tr.size() > 8 ? tr[8].rho : tr.back().rho;
  r.rho50 = tr.size() > 50 ? tr[50].rho : tr.back().rho;

  std::cout << "  controller comparison: i = 0, i = 8, ARC, nominal\n";
  r.comparison = RunControllerComparison(config, setup.gains.initial, TunedGains{r.rho8});

  // The landscape is the problem's ground truth: read from the truth cache when it holds a
  // valid one (its experiments rerun to the same bits), else computed and cached.
  std::string note;
  bool cached = false;
  r.landscape = CachedLandscape(setup, options.grid_points, options.truth_dir, r.threads,
                                /*refresh=*/false, &note, ReportProgress("landscape"), &cached);
  if (!note.empty()) std::cout << "  " << note << "\n";
  std::cout << fmt::format("  landscape: {} × {} grid on the gain box, {}\n", options.grid_points,
                           options.grid_points,
                           cached ? fmt::format("from the cache in {}", options.truth_dir)
                                  : fmt::format("computed on {} threads", r.threads));
  r.rho_end = r.runs[0].summary.final_rho;
  GradientCheck(setup, r.rho_end, &r.ift_end, &r.fd_end);
  GradientCheck(setup, setup.gains.initial, &r.ift_0, &r.fd_0);
  PaperGainsCheck(setup, &r);
  return r;
}

namespace {

std::string ClaimsSection(const ReproductionResult& r) {
  // The verdicts and their tolerances live in experiments/studies/verdict.h (tested with
  // synthetic results in tests/golden_test.cc); the paper's numbers used elsewhere in this file
  // must be the ones judged there.
  static_assert(kPaperJ0 == PaperClaims::kJ0 && kPaperJ8 == PaperClaims::kJ8 &&
                kPaperKp8 == PaperClaims::kKp8 && kPaperKd8 == PaperClaims::kKd8 &&
                kPaperDeltaKp50 == PaperClaims::kDeltaKp50 &&
                kPaperDeltaKd50 == PaperClaims::kDeltaKd50);
  const auto& tr = r.runs[0].summary.trace;
  const bool have8 = tr.size() > 8, have50 = tr.size() > 50;
  ReproductionClaimInputs in;
  in.J0 = have8 ? tr[0].J : NAN;
  in.J8 = have8 ? tr[8].J : NAN;
  in.J50 = have50 ? tr[50].J : NAN;
  in.kp0 = r.setup->gains.initial[0];
  in.kd0 = r.setup->gains.initial[1];
  in.kp8 = r.rho8[0];
  in.kd8 = r.rho8[1];
  in.kp50 = r.rho50[0];
  in.kd50 = r.rho50[1];
  in.late_rms_i0 = r.comparison.metrics[0].rms_error_late;
  in.late_rms_i8 = r.comparison.metrics[1].rms_error_late;
  in.initial_error = r.comparison.initial_error;
  return ReproductionClaimsMarkdown(in);
}

std::string OptimumSection(const ReproductionResult& r) {
  const Landscape& land = r.landscape;
  const double paper_ratio = kPaperJ8 / kPaperJ0;
  const double lo = std::min(r.ratio_tracking, r.ratio_effort), hi = std::max(r.ratio_tracking, r.ratio_effort);
  const bool inside = paper_ratio >= lo && paper_ratio <= hi;
  std::ostringstream s;
  s << "## A check that needs neither λ nor a\n\n"
    << fmt::format(
           "At the paper's own reported gains ρ8 = [40.32, 1.2]: J(ρ8)/J(ρ0) = {:.4f} with this λ; "
           "whatever λ is, the ratio lies between the tracking ratio {:.4f} and the effort ratio "
           "{:.4f}. The paper's 0.75/2.52 = {:.4f} is {} that interval, so the paper's J values "
           "{} consistent with its gains on the model of docs/model.md.\n\n",
           r.ratio, r.ratio_tracking, r.ratio_effort, paper_ratio, inside ? "inside" : "outside",
           inside ? "are" : "are not")
    << "## Where IFT stops against the true optimum\n\n"
    << fmt::format("- True optimum on the box ({} × {} log grid, {} experiments, then a compass "
                   "polish in log gains): J* = {:.6g} at ρ* = [{:.6g}, {:.6g}].\n",
                   r.grid_points, r.grid_points, land.experiments, land.best_J,
                   land.best_rho[0], land.best_rho[1])
    << "\n| run | ρ after 8 | J after 8 | ρ after 50 | J after 50 | gap (J50 − J*)/(J0 − J*) |\n|---|---|---|---|---|---|\n";
  for (const IftRun& run : r.runs) {
    const auto& t = run.summary.trace;
    if (t.size() < 51) {
      s << fmt::format("| p = {} | stopped early: {} | | | | |\n", run.p, run.summary.message);
      continue;
    }
    s << fmt::format("| p = {} | [{:.4f}, {:.4f}] | {:.4f} | [{:.4f}, {:.4f}] | {:.4f} | {:.3g} |\n",
                     run.p, t[8].rho[0], t[8].rho[1], t[8].J, t[50].rho[0], t[50].rho[1],
                     t[50].J, (t[50].J - land.best_J) / (t[0].J - land.best_J));
  }
  s << "\n"
    << fmt::format("- p = 2 freezes: Σ a/k² = aπ²/6 bounds the total movement (misprint 4); the "
                   "last 42 iterations of p = 2 moved ρ by [{:+.4f}, {:+.4f}].\n",
                   r.rho50[0] - r.rho8[0], r.rho50[1] - r.rho8[1])
    << fmt::format("- Is IFT's end point stationary? At ρ50 (p = 2) = [{:.4f}, {:.4f}] the IFT "
                   "estimate is [{:.4g}, {:.4g}], central finite differences of J give [{:.4g}, "
                   "{:.4g}] (relative difference {:.1f} %).\n",
                   r.rho_end[0], r.rho_end[1], r.ift_end[0], r.ift_end[1], r.fd_end[0], r.fd_end[1],
                   100 * Rel(r.ift_end, r.fd_end))
    << fmt::format("  The true gradient there has norm {:.3g} (at ρ0: {:.3g}), so the end point is "
                   "{}a stationary point of J: p = 2 stops because its steps shrink, not because "
                   "the gradient vanishes.\n",
                   r.fd_end.norm(), r.fd_0.norm(), r.fd_end.norm() < 0.01 * r.fd_0.norm() ? "" : "not ")
    << fmt::format("- At ρ0 the IFT estimate is [{:.4g}, {:.4g}] against finite differences "
                   "[{:.4g}, {:.4g}] ({:.1f} % apart; docs/ift.md expects 10–30 % at s = 1 with the "
                   "uncertainty).\n\n",
                   r.ift_0[0], r.ift_0[1], r.fd_0[0], r.fd_0[1], 100 * Rel(r.ift_0, r.fd_0));
  return s.str();
}

std::string LateErrorSection(const ReproductionResult& r) {
  const ControllerMetrics& m0 = r.comparison.metrics[0];
  const ControllerMetrics& m8 = r.comparison.metrics[1];
  const ControllerMetrics& m8n = r.comparison.metrics[4];
  const GainVector& rho0 = r.setup->gains.initial;
  std::ostringstream s;
  s << "## Constraint error late in the period (last quarter of the period)\n\n"
    << "| controller | RMS of θ1+θ2 [rad] | peak abs(θ1+θ2) [rad] |\n|---|---|---|\n"
    << fmt::format("| i = 0, ρ = [{:.4g}, {:.4g}] | {:.4g} | {:.4g} |\n", rho0[0], rho0[1],
                   m0.rms_error_late, m0.peak_error_late)
    << fmt::format("| i = 8, ρ = [{:.4g}, {:.4g}] | {:.4g} | {:.4g} |\n", r.rho8[0], r.rho8[1],
                   m8.rms_error_late, m8.peak_error_late)
    << fmt::format("| i = 8 on the nominal plant | {:.4g} | {:.4g} |\n\n", m8n.rms_error_late,
                   m8n.peak_error_late)
    << "Under the mass uncertainty the PD part leaves a persistent error (docs/controller.md): the "
       "uncertain plant's late error against the nominal plant's shows how much of it the "
       "uncertainty causes.\n\n"
    << "## Files\n\n"
    << "`iterations_8.csv`, `iterations_50.csv` (p = 2), `iterations_50_p1.csv`, "
       "`iterations_50_p0.csv`; traces `trace_i0.csv`, `trace_i8.csv`, `trace_arc.csv`, "
       "`trace_nominal_controller.csv`, `trace_i8_nominal_plant.csv`; `controllers.csv`; "
       "`landscape.csv`; `config.toml`, `manifest.json`; figures, each as `.pdf` and 300 dpi "
       "`.png`: `fig4_iterations_8`, `fig5_constraint_error`, `fig6_iterations_50`, "
       "`fig7_constraint_comparison`, `fig8_torques`, `landscape` (drawn by "
       "`notebooks-data/plot_reproduce.py`).\n\n"
       "## Figures\n\n"
       "- `fig4_iterations_8`: IFT's first 8 iterations from ρ0 with the p = 2 schedule: "
       "(a) J(ρi), (b) kP and (c) kD against the iteration i (the paper's Fig. 4).\n"
       "- `fig5_constraint_error`: the constraint error θ1 + θ2 over one period with the untuned "
       "gains (i = 0), the tuned gains (i = 8), and the tuned gains on the plant without mass "
       "uncertainty; the desired value is 0 (Fig. 5).\n"
       "- `fig6_iterations_50`: as `fig4_iterations_8`, over 50 iterations (Fig. 6).\n"
       "- `fig7_constraint_comparison`: θ1 + θ2 of the tuned robust controller against Chen's ARC "
       "(docs/arc.md) (Fig. 7).\n"
       "- `fig8_torques`: the input torques (a) τ1 and (b) τ2 of the untuned and the tuned robust "
       "controller and of ARC (Figs. 8 and 9 in one figure). The robust controller gives τ1 = τ2 "
       "on this task: with B = I and the single constraint A = [1 1], its gain is K = Aᵀ/g = "
       "[1, 1]ᵀ/g with the scalar g = A M̄⁻¹ Aᵀ, and τ = μ1 + μ2 = K (b − A M̄⁻¹ Q̄ + w) is a "
       "multiple of K (docs/controller.md). ARC's feedback −M̄(κ v + γ Π μ) is not along [1, 1]ᵀ "
       "(M̄ couples the joints; docs/arc.md), so its two torques differ.\n"
       "- `landscape`: J on the log grid of the gain box (`--grid` points per axis) on a log "
       "colour scale, the grid's minimum ρ*, and the paths of the three 50-iteration IFT runs "
       "(p = 2, 1, 0) from ρ0 (open circle) to their last iterate.\n";
  return s.str();
}

}  // namespace

std::string ReproductionReport(const ReproductionResult& r) {
  const StudySetup& setup = *r.setup;
  const SimulationOptions& sim = setup.simulation;
  std::ostringstream s;
  s << "# Reproduction report: IFT tuning of the robust controller (paper §5, Figs. 4–6)\n\n"
    << "Generated by `tunebench reproduce` on " << UtcNow() << " (commit "
    << BuildInfo()["git_commit"].get<std::string>()
    << "). Every number is computed by this run; nothing is hand-edited.\n\n"
    << "## Set-up\n\n"
    << fmt::format("- Scenario: `{}` (docs/model.md), T = {} s, N = {} samples, Tp = {:.6f} s, "
                   "{} control, {} integrator.\n",
                   setup.scenario.name, sim.sample_time, setup.experiment->num_samples(),
                   setup.scenario.period, ToString(sim.mode), ToString(sim.integrator))
    << fmt::format("- λ = {:.6g}: {}.\n", setup.lambda.value, setup.lambda.how)
    << fmt::format("- a = {:.6g}: {}.\n", r.a, r.a_how) << IftSetupLine(setup)
    << "- The 8-iteration run is the first 8 iterations of the 50-iteration run (the "
       "simulation is deterministic).\n\n"
    << ClaimsSection(r) << OptimumSection(r) << LateErrorSection(r) << "\n"
    << ComparisonMarkdown(r.comparison, setup.config);
  return s.str();
}

namespace {

// Why the result is no reproduction ("" when it is one): the p = 2 run must reach iterations 8
// and 50 with finite J, and the landscape's optimum must be finite — else the report would print
// "nan" as if it were a number.
std::string ReproductionFailure(const ReproductionResult& r) {
  if (r.runs.empty()) return "no IFT run was made";
  const TuneSummary& s = r.runs[0].summary;
  const auto& tr = s.trace;
  const Config& c = r.setup->config;
  const std::string limits = fmt::format(
      "tuner.budget = {} experiments, tuner.max_iterations = {}; the paper's study needs 50 "
      "iterations of about 3 experiments each", c.tuner.budget, c.tuner.max_iterations);
  if (tr.size() <= 50) {
    return fmt::format("the p = 2 IFT run stopped after {} iteration{} ({}: {}), so J at iteration "
                       "{} is not defined ({})",
                       tr.empty() ? 0 : tr.size() - 1, tr.size() == 2 ? "" : "s",
                       ToString(s.reason), ShortenForMessage(s.message),
                       tr.size() <= 8 ? 8 : 50, limits);
  }
  for (std::size_t i : {std::size_t{0}, std::size_t{8}, std::size_t{50}}) {
    if (!std::isfinite(tr[i].J)) {
      return fmt::format("J at iteration {} of the p = 2 IFT run is {} (the experiment did not "
                         "complete)", i, tr[i].J);
    }
  }
  if (!std::isfinite(r.landscape.best_J)) return "the landscape's optimum J* is not finite";
  return "";
}

}  // namespace

void WriteReproduction(const ReproductionResult& r, const ReproduceOptions& options) {
  const fs::path out = options.out_dir;
  const std::string failure = ReproductionFailure(r);
  if (!r.calibration_csv.empty()) WriteFileAtomically(out / "calibration.csv", r.calibration_csv);
  WriteIterationsCsv(out / "iterations_8.csv", r.runs[0].summary, 9);
  WriteIterationsCsv(out / "iterations_50.csv", r.runs[0].summary, 51);
  WriteIterationsCsv(out / "iterations_50_p1.csv", r.runs[1].summary, 51);
  WriteIterationsCsv(out / "iterations_50_p0.csv", r.runs[2].summary, 51);
  WriteComparisonFiles(r.comparison, out.string());
  WriteFileAtomically(out / "landscape.csv", [&](std::ostream& s) { WriteLandscapeCsv(r.landscape, s); });
  WriteFileAtomically(out / "config.toml", ToToml(r.setup->config));
  nlohmann::json manifest = NewManifest("reproduce");
  manifest["lambda"] = r.setup->lambda.value;
  manifest["lambda_how"] = r.setup->lambda.how;
  manifest["step_a"] = r.a;
  manifest["step_a_how"] = r.a_how;
  manifest["experiments_landscape"] = r.landscape.experiments;
  // Figures: the same Python script users can rerun on these CSVs.
  // Figures of the same CSVs are reused from the cache beside the ground truth.
  const std::string figures =
      options.figures ? DrawFigures("plot_reproduce.py", out.string(),
                                    (fs::path(options.truth_dir) / "figures").string())
                      : "not drawn (--no-figures)";
  manifest["figures"] = figures;
  std::string report = ReproductionReport(r);
  if (!failure.empty()) {
    const std::size_t title_end = report.find("\n\n");
    const std::string notice = fmt::format(
        "**FAILED: this run is no reproduction.** {}. Its numbers below are not results.\n\n", failure);
    report.insert(title_end == std::string::npos ? 0 : title_end + 2, notice);
  }
  WriteFileAtomically(out / "REPORT.md", report);
  manifest["status"] = failure.empty() ? "complete" : "failed";
  if (!failure.empty()) manifest["failure"] = failure;
  manifest["finished"] = UtcNow();
  WriteFileAtomically(out / "manifest.json", manifest.dump(2) + "\n");
  const auto& tr = r.runs[0].summary.trace;
  std::cout << fmt::format(
      "  J: {:.4f} → {:.4f} (8) → {:.4f} (50); ρ8 = [{:.4f}, {:.4f}]; J* = {:.4g} at [{:.4g}, "
      "{:.4g}]\n{}  REPORT.md: {}\n",
      tr[0].J, tr.size() > 8 ? tr[8].J : NAN, tr.size() > 50 ? tr[50].J : NAN, r.rho8[0],
      r.rho8[1], r.landscape.best_J, r.landscape.best_rho[0], r.landscape.best_rho[1],
      // The plotting script has said what it drew; only a failure to draw is repeated here.
      figures == "drawn" || !options.figures ? "" : "  figures " + figures + "\n",
      (out / "REPORT.md").string());
  // Last, so the page holds every file above; the script prints "report: <path>".
  if (options.figures) {
    const std::string html = WriteHtmlReport(out.string());
    if (html != "written") std::cout << "  report.html: " << html << "\n";
  }
}

int RunReproduce(const Config& config, const ReproduceOptions& options) {
  std::cout << "tunebench reproduce: writing to " << options.out_dir << "\n";
  const ReproductionResult r = ComputeReproduction(config, options);
  WriteReproduction(r, options);
  if (const std::string failure = ReproductionFailure(r); !failure.empty()) {
    std::cerr << "tunebench reproduce: error: " << failure << " (REPORT.md says so)\n";
    return 1;  // kExitRunFailed
  }
  return 0;
}

}  // namespace tunebench
