#include "tuners/ift/ift_tuner.h"

#include <cmath>
#include <limits>
#include <stdexcept>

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
  return true;
}

IftTuner::IftTuner(const Options& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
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

void IftTuner::DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
                      TuneSummary* summary) {
  const bool third = options_.third_experiment == ThirdExperiment::kAlways ||
                     (options_.third_experiment == ThirdExperiment::kAuto && problem.noisy());
  const double s = options_.injection_scale;
  const double sign = options_.gradient == IftGradientVariant::kCorrected ? -1.0 : 1.0;

  GainVector rho = rho0;
  GainVector last_step;
  std::optional<GainVector> last_gradient;
  bool step_converged = false;
  Trace e1, e2, e3;
  Eigen::MatrixXd reference;

  for (int i = 0;; ++i) {
    summary->final_rho = rho;
    // Experiment 1: J(ρ_i) and y¹.
    if (!problem.Run(rho, &e1)) {
      summary->reason = StopReason::kBudget;
      summary->message = fmt::format("the budget of {} experiments is spent", problem.budget());
      return;
    }
    IterationInfo info;
    info.iteration = i;
    info.experiments = problem.experiments_used();
    info.rho = rho;
    info.parts = problem.Parts(e1);
    info.J = problem.Cost(e1);
    info.step = last_step;
    info.gradient = last_gradient;
    if (ReportIteration(options, info, summary)) {
      summary->reason = StopReason::kCallback;
      summary->message = fmt::format("a callback stopped the run at iteration {}", i);
      return;
    }
    if (!e1.status.ok()) {
      summary->reason = StopReason::kFailure;
      summary->message = fmt::format("experiment 1 at iteration {} did not complete: {}", i,
                                     e1.status.message);
      return;
    }
    if (step_converged) {
      summary->reason = StopReason::kStepTolerance;
      summary->message = fmt::format("the step at iteration {} was below step_tolerance {}", i,
                                     options.step_tolerance);
      return;
    }
    if (i >= options.max_iterations) {
      summary->reason = StopReason::kIterations;
      summary->message = fmt::format("reached max_iterations = {}", options.max_iterations);
      return;
    }

    // Experiment 2: r² = −s·y¹ (corrected) or +s·y¹ (paper); experiment 3 when noisy.
    reference = sign * s * e1.y;
    auto refused = [&] {
      summary->reason = StopReason::kBudget;
      summary->message = fmt::format("the budget of {} experiments is spent inside iteration {}",
                                     problem.budget(), i + 1);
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
            i + 1, t->status.message);
        return;
      }
    }
    const IftGradientEstimate est = EstimateIftGradient(e1, e2, *y3, rho, problem.lambda(), s,
                                                        options_.gradient);
    Eigen::Vector2d direction;
    if (options_.gauss_newton) {
      const Eigen::Matrix2d R = est.R + options_.regularization * Eigen::Matrix2d::Identity();
      const Eigen::LDLT<Eigen::Matrix2d> ldlt(R);
      if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0)) {
        summary->reason = StopReason::kFailure;
        summary->message = fmt::format(
            "the Gauss–Newton matrix R at iteration {} is singular; set tuner.ift.regularization "
            "> 0",
            i + 1);
        return;
      }
      direction = ldlt.solve(est.gradient);
    } else {
      direction = est.gradient;
    }
    const GainVector next = problem.box().Project(rho - StepSize(i + 1) * GainVector(direction));
    if (!next.allFinite()) {
      summary->reason = StopReason::kFailure;
      summary->message = fmt::format("the IFT step at iteration {} is not finite", i + 1);
      return;
    }
    last_step = next - rho;
    last_gradient = GainVector(est.gradient);
    step_converged = options.step_tolerance > 0 &&
                     last_step.norm() <= options.step_tolerance * (rho.norm() + options.step_tolerance);
    rho = next;
  }
}

}  // namespace tunebench
