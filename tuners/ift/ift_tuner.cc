#include "tuners/ift/ift_tuner.h"

#include <cmath>
#include <limits>
#include <optional>
#include <stdexcept>
#include <utility>

#include <Eigen/Cholesky>
#include <fmt/format.h>
#include <fmt/ranges.h>

namespace tunebench {

std::string ToString(IftTuner::ThirdExperiment mode) {
  switch (mode) {
    case IftTuner::ThirdExperiment::kAuto: return "auto";
    case IftTuner::ThirdExperiment::kAlways: return "always";
    case IftTuner::ThirdExperiment::kNever: return "never";
  }
  return "unknown";
}

bool IftTuner::Options::IsValid(std::string* error) const {
  if (!(std::isfinite(step_a) && step_a > 0)) {
    *error = fmt::format("tuner.ift.step_a = {} is invalid: expected a finite number > 0", step_a);
    return false;
  }
  if (step_p < 0 || step_p > 2) {
    *error = fmt::format("tuner.ift.step_p = {} is invalid: expected 0, 1 or 2", step_p);
    return false;
  }
  if (!(std::isfinite(regularization) && regularization >= 0)) {
    *error = fmt::format("tuner.ift.regularization = {} is invalid: expected a finite number >= 0",
                         regularization);
    return false;
  }
  if (!(std::isfinite(injection_scale) && injection_scale > 0)) {
    *error = fmt::format("tuner.ift.injection_scale = {} is invalid: expected a finite number > 0",
                         injection_scale);
    return false;
  }
  if (!(std::isfinite(lm_mu) && lm_mu > 0)) {
    *error = fmt::format("tuner.ift.lm_mu = {} is invalid: expected a finite number > 0", lm_mu);
    return false;
  }
  if (max_backtracks < 1 || max_backtracks > 1000) {
    *error = fmt::format("tuner.ift.max_backtracks = {} is invalid: expected an integer in [1, 1000]",
                         max_backtracks);
    return false;
  }
  return true;
}

IftTuner::IftTuner(const Options& options, std::string name)
    : options_(options), name_(std::move(name)) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
}

IftTuner::Options IftTuner::P1Variant(Options base) {
  base.step_p = 1;
  base.step_a = 10.0;
  return base;
}

IftTuner::Options IftTuner::LmVariant(Options base) {
  base.damping = Damping::kLevenbergMarquardt;
  base.step_p = 0;
  base.step_a = 1.0;
  return base;
}

bool IftTuner::Accepts(const GainBox& box, std::string* error) const {
  const bool pd = box.size() == 2 && (box.names.empty() ||
                                      (box.names[0] == "kp" && box.names[1] == "kd"));
  if (!pd) {
    std::vector<std::string> names;
    for (int i = 0; i < box.size(); ++i) names.push_back(box.name(i));
    *error = fmt::format("IFT's gradient filters are those of the PD law w = kp (r − β1) + kd "
                         "(ṙ − β2), so it tunes exactly the gains [kp, kd]; this problem has [{}] "
                         "(use a derivative-free tuner, e.g. nlopt-ln_bobyqa)",
                         fmt::join(names, ", "));
    return false;
  }
  return true;
}

double IftTuner::StepSize(int k) const {
  return options_.step_a / std::pow(static_cast<double>(k), options_.step_p);
}

bool IftTuner::EstimateAt(Problem& problem, const GainVector& rho, const Trace& e1, int iteration,
                          IftGradientEstimate* est, TuneSummary* summary) const {
  const bool third = options_.third_experiment == ThirdExperiment::kAlways ||
                     (options_.third_experiment == ThirdExperiment::kAuto && problem.noisy());
  const double s = options_.injection_scale;
  const double sign = options_.gradient == IftGradientVariant::kCorrected ? -1.0 : 1.0;
  // Experiment 2: r² = −s·y¹ (corrected) or +s·y¹ (paper); experiment 3 when noisy.
  const Eigen::MatrixXd reference = sign * s * e1.y;
  Trace e2, e3;
  auto refused = [&] {
    summary->reason = StopReason::kBudget;
    summary->message = fmt::format("the budget of {} experiments is spent inside iteration {}",
                                   problem.budget(), iteration);
    return false;
  };
  if (!problem.Run(rho, &e2, &reference)) return refused();
  const Trace* y3 = &e1;
  if (third) {
    if (!problem.Run(rho, &e3)) return refused();
    y3 = &e3;
  }
  for (const Trace* t : {static_cast<const Trace*>(&e2), y3}) {
    if (!t->status.ok()) {
      summary->reason = StopReason::kFailure;
      summary->message = fmt::format(
          "a gradient experiment at iteration {} did not complete ({}); a smaller "
          "tuner.ift.injection_scale keeps experiment 2 closer to experiment 1",
          iteration, t->status.message);
      return false;
    }
  }
  *est = EstimateIftGradient(e1, e2, *y3, rho, problem.lambda(), s, options_.gradient);
  return true;
}

bool IftTuner::Step(const Problem& problem, const GainVector& rho, const IftGradientEstimate& est,
                    double gamma, double mu, int iteration, GainVector* next,
                    TuneSummary* summary) const {
  Eigen::Vector2d direction = est.gradient;
  if (options_.gauss_newton) {
    Eigen::Matrix2d R = est.R + options_.regularization * Eigen::Matrix2d::Identity();
    R.diagonal() *= 1.0 + mu;  // Marquardt: R + μ diag R
    const Eigen::LDLT<Eigen::Matrix2d> ldlt(R);
    if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) {
      summary->reason = StopReason::kFailure;
      summary->message = fmt::format(
          "the Gauss–Newton matrix R at iteration {} is singular; set tuner.ift.regularization > 0",
          iteration);
      return false;
    }
    direction = ldlt.solve(est.gradient);
  }
  *next = problem.box().Project(rho - gamma * GainVector(direction));
  if (!next->allFinite()) {
    summary->reason = StopReason::kFailure;
    summary->message = fmt::format("the IFT step at iteration {} is not finite", iteration);
    return false;
  }
  return true;
}

// One run's state from iteration to iteration.
struct IftTuner::Run {
  GainVector rho, last_step;  // ρ_i and ρ_i − ρ_{i−1}
  std::optional<GainVector> last_gradient;
  bool step_converged = false;
  Trace e1;       // experiment 1 at ρ_i
  double J = 0.0;  // J(ρ_i) from it
  // The gradient estimate the next step uses (under damping: the accepted point's).
  IftGradientEstimate estimate;
  // Under damping: the accepted point, its J, μ and the retries so far.
  GainVector accepted;
  double accepted_J = std::numeric_limits<double>::infinity();
  double mu = 0.0;
  int backtracks = 0;
};

void IftTuner::DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
                      TuneSummary* summary) {
  const bool damped = options_.damping == Damping::kLevenbergMarquardt;
  Run run;
  run.rho = rho0;
  run.mu = options_.lm_mu;
  for (int i = 0;; ++i) {
    if (!MeasureIterate(problem, options, i, &run, summary)) return;
    // Damped: a trial that does not lower the measured J (or does not complete) is retried from
    // the accepted point with 10× the damping; the gradient there is not re-estimated.
    const bool rejected = damped && i > 0 && !(run.e1.status.ok() && run.J < run.accepted_J);
    if (Finished(problem, options, i, rejected, &run, summary)) return;
    if (!Advance(problem, options, i, rejected, &run, summary)) return;
  }
}

bool IftTuner::MeasureIterate(Problem& problem, const TuneOptions& options, int i, Run* run,
                              TuneSummary* summary) const {
  summary->final_rho = run->rho;
  if (options_.damping != Damping::kLevenbergMarquardt) {
    problem.Recommend(run->rho);  // the iterate is what IFT hands over
  }
  // Experiment 1: J(ρ_i) and y¹.
  if (!problem.Run(run->rho, &run->e1)) {
    summary->reason = StopReason::kBudget;
    summary->message = fmt::format("the budget of {} experiments is spent", problem.budget());
    return false;
  }
  IterationInfo info;
  info.iteration = i;
  info.experiments = problem.experiments_used();
  info.rho = run->rho;
  info.parts = problem.Parts(run->e1);
  info.J = problem.Cost(run->e1);
  info.step = run->last_step;
  info.gradient = run->last_gradient;
  run->J = info.J;
  return !StopIfAsked(options, info, summary, "iteration", i);
}

bool IftTuner::Finished(const Problem& problem, const TuneOptions& options, int i,
                        bool rejected, Run* run, TuneSummary* summary) const {
  if (!run->e1.status.ok() && !rejected) {
    summary->reason = StopReason::kFailure;
    summary->message = fmt::format("experiment 1 at iteration {} did not complete: {}", i,
                                   run->e1.status.message);
    return true;
  }
  if (run->step_converged && !rejected) {
    summary->reason = StopReason::kStepTolerance;
    summary->message = fmt::format("the step at iteration {} was below step_tolerance {}", i,
                                   options.step_tolerance);
    return true;
  }
  if (rejected && ++run->backtracks > options_.max_backtracks) {
    summary->final_rho = run->accepted;
    summary->reason = StopReason::kConverged;
    summary->message = fmt::format(
        "{} damped steps in a row (μ up to {:.3g}) did not lower the measured J = {:.6g}{}",
        options_.max_backtracks, run->mu, run->accepted_J,
        problem.noisy() ? "; under measurement noise this may be the noise, not an optimum" : "");
    return true;
  }
  if (i >= options.max_iterations) {
    if (rejected) summary->final_rho = run->accepted;
    summary->reason = StopReason::kIterations;
    summary->message = fmt::format("reached max_iterations = {}", options.max_iterations);
    return true;
  }
  return false;
}

bool IftTuner::Advance(Problem& problem, const TuneOptions& options, int i, bool rejected,
                       Run* run, TuneSummary* summary) const {
  const bool damped = options_.damping == Damping::kLevenbergMarquardt;
  if (rejected) {
    run->mu *= 10;
  } else {
    if (damped) {
      if (i > 0) run->mu = std::max(run->mu / 10, options_.lm_mu);  // μ0 is also the floor
      run->accepted = run->rho;
      run->accepted_J = run->J;
      run->backtracks = 0;
      problem.Recommend(run->accepted);
    }
    if (!EstimateAt(problem, run->rho, run->e1, i + 1, &run->estimate, summary)) return false;
  }
  const GainVector& from = damped ? run->accepted : run->rho;
  GainVector next;
  if (!Step(problem, from, run->estimate, StepSize(i + 1), damped ? run->mu : 0.0, i + 1, &next,
            summary)) {
    return false;
  }
  run->last_step = next - run->rho;
  run->last_gradient = GainVector(run->estimate.gradient);
  run->step_converged = options.step_tolerance > 0 &&
                        (next - from).norm() <=
                            options.step_tolerance * (from.norm() + options.step_tolerance);
  run->rho = next;
  return true;
}

}  // namespace tunebench
