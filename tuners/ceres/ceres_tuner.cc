#include "tuners/ceres/ceres_tuner.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include <ceres/ceres.h>
#include <fmt/format.h>

namespace tunebench {

std::string ToString(CeresTuner::Method method) {
  switch (method) {
    case CeresTuner::Method::kLevenbergMarquardt: return "levenberg_marquardt";
    case CeresTuner::Method::kDogleg: return "dogleg";
  }
  return "unknown";
}

bool ParseCeresMethod(const std::string& text, CeresTuner::Method* method, std::string* error) {
  for (CeresTuner::Method m : {CeresTuner::Method::kLevenbergMarquardt, CeresTuner::Method::kDogleg}) {
    if (text == ToString(m)) {
      *method = m;
      return true;
    }
  }
  *error = fmt::format(
      "tuner.ceres.method = \"{}\" is invalid: expected \"levenberg_marquardt\" or \"dogleg\"",
      text);
  return false;
}

bool CeresTuner::Options::IsValid(std::string* error) const {
  if (method != Method::kLevenbergMarquardt && method != Method::kDogleg) {
    *error = "tuner.ceres.method is invalid: expected levenberg_marquardt or dogleg";
    return false;
  }
  if (!(std::isfinite(relative_step) && relative_step > 0 && relative_step <= 0.5)) {
    *error = fmt::format("tuner.ceres.relative_step = {} is invalid: expected a number in (0, 0.5]",
                         relative_step);
    return false;
  }
  const std::pair<const char*, double> tolerances[] = {
      {"function_tolerance", function_tolerance},
      {"gradient_tolerance", gradient_tolerance},
      {"parameter_tolerance", parameter_tolerance},
  };
  for (const auto& [key, value] : tolerances) {
    if (!(std::isfinite(value) && value >= 0)) {
      *error = fmt::format("tuner.ceres.{} = {} is invalid: expected a finite number >= 0", key,
                           value);
      return false;
    }
  }
  if (!(std::isfinite(initial_trust_region_radius) && initial_trust_region_radius > 0)) {
    *error = fmt::format(
        "tuner.ceres.initial_trust_region_radius = {} is invalid: expected a finite number > 0",
        initial_trust_region_radius);
    return false;
  }
  if (max_num_consecutive_invalid_steps < 0 || max_num_consecutive_invalid_steps > 1000000) {
    *error = fmt::format(
        "tuner.ceres.max_num_consecutive_invalid_steps = {} is invalid: expected an integer in "
        "[0, 1000000]",
        max_num_consecutive_invalid_steps);
    return false;
  }
  if (num_threads < 1 || num_threads > 1024) {
    *error = fmt::format("tuner.ceres.num_threads = {} is invalid: expected an integer in [1, 1024]",
                         num_threads);
    return false;
  }
  return true;
}

namespace {

// The residuals e(x) of docs/cost.md as a Ceres cost function over the solver's coordinates x
// (x = log ρ with log_gains, else x = ρ). Each residual vector is one counted experiment.
class ExperimentResiduals final : public ceres::CostFunction {
 public:
  ExperimentResiduals(Problem& problem, const CeresTuner::Options& options,
                      CeresTuner::EvaluationCounts* counts)
      : problem_(problem), options_(options), counts_(counts), n_(problem.box().size()) {
    set_num_residuals(2 * problem.num_samples() * problem.num_outputs());
    mutable_parameter_block_sizes()->push_back(n_);
    lower_ = ToSolver(problem.box().lower);
    upper_ = ToSolver(problem.box().upper);
  }

  // One residual evaluation, with the Jacobian when asked. False when an experiment was refused
  // (budget) or did not give finite residuals: Ceres then treats the point as invalid.
  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const Eigen::Map<const Eigen::VectorXd> x(parameters[0], n_);
    const int m = num_residuals();
    const bool want_jacobian = jacobians != nullptr && jacobians[0] != nullptr;

    // The base point: reused from the last point experiment when it is the same x.
    if (options_.reuse_point_evaluation && cache_valid_ && cache_x_ == x) {
      if (want_jacobian) ++counts_->reused_points;
    } else {
      cache_valid_ = false;
      ++counts_->point_experiments;
      if (!Experiment(x, &cache_e_, &cache_parts_)) return false;
      cache_x_ = x;
      cache_valid_ = true;
      points_.push_back({cache_x_, cache_parts_, std::nullopt});
    }
    if (residuals != nullptr) Eigen::Map<Eigen::VectorXd>(residuals, m) = cache_e_;
    if (!want_jacobian) return true;

    // Differences, one coordinate at a time, probes kept inside the box.
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> jac(
        jacobians[0], m, n_);
    const Eigen::VectorXd base = cache_e_;  // the cache may be overwritten by nothing below
    Eigen::VectorXd plus, minus;
    for (int j = 0; j < n_; ++j) {
      const double h = Step(x[j]);
      Eigen::VectorXd xp = x, xm = x;
      if (options_.central_differences) {
        xp[j] = std::min(x[j] + h, upper_[j]);
        xm[j] = std::max(x[j] - h, lower_[j]);
        ++counts_->probe_experiments;
        if (!Experiment(xp, &plus, nullptr)) return false;
        ++counts_->probe_experiments;
        if (!Experiment(xm, &minus, nullptr)) return false;
        jac.col(j) = (plus - minus) / (xp[j] - xm[j]);
      } else {
        // Forward unless that leaves the box; then backward (or whichever side has more room).
        if (x[j] + h <= upper_[j]) {
          xp[j] = x[j] + h;
        } else if (x[j] - h >= lower_[j]) {
          xp[j] = x[j] - h;
        } else {
          xp[j] = (upper_[j] - x[j] >= x[j] - lower_[j]) ? upper_[j] : lower_[j];
        }
        ++counts_->probe_experiments;
        if (!Experiment(xp, &plus, nullptr)) return false;
        jac.col(j) = (plus - base) / (xp[j] - x[j]);
      }
    }
    ++counts_->jacobians;
    const Eigen::VectorXd gx = jac.transpose() * base;  // ∇_x J = Jᵀe
    GainVector g(n_);
    const GainVector rho = ToRho(x);
    for (int j = 0; j < n_; ++j) g[j] = options_.log_gains ? gx[j] / rho[j] : gx[j];
    for (auto it = points_.rbegin(); it != points_.rend(); ++it) {
      if (it->x == x) {
        it->gradient = g;
        break;
      }
    }
    last_gradient_ = g;
    return true;
  }

  GainVector ToRho(const Eigen::VectorXd& x) const {
    // exp(log ρ) may land an ulp outside the box; the projection keeps Problem::Run happy.
    return problem_.box().FromSearch(x, options_.log_gains);
  }
  Eigen::VectorXd ToSolver(const GainVector& rho) const {
    return problem_.box().ToSearch(rho, options_.log_gains);
  }
  const Eigen::VectorXd& lower() const { return lower_; }
  const Eigen::VectorXd& upper() const { return upper_; }
  bool budget_spent() const { return budget_spent_; }
  const std::optional<GainVector>& last_gradient() const { return last_gradient_; }

  // What was measured at exactly x (NaN parts / no gradient when x was never a point).
  CostParts PartsAt(const Eigen::VectorXd& x) const {
    for (auto it = points_.rbegin(); it != points_.rend(); ++it) {
      if (it->x == x) return it->parts;
    }
    const double nan = std::numeric_limits<double>::quiet_NaN();
    return CostParts{nan, nan};
  }
  std::optional<GainVector> GradientAt(const Eigen::VectorXd& x) const {
    for (auto it = points_.rbegin(); it != points_.rend(); ++it) {
      if (it->x == x && it->gradient) return it->gradient;
    }
    return std::nullopt;
  }

 private:
  struct PointRecord {
    Eigen::VectorXd x;
    CostParts parts;
    std::optional<GainVector> gradient;  // ∇_ρ J when a Jacobian was taken here
  };

  // The configured step, raised under measurement noise to balance the noise's error in a
  // forward difference (≈ √2 σ/h relative to the residuals' scale RMS(y)) against truncation
  // (≈ h/2): h = √(2√2 σ/RMS(y)) ≈ 1.7 √(σ/RMS(y)), at most 0.5 (docs/tuners.md, "Noise").
  double Step(double xj) const {
    const double h = std::max(options_.relative_step, noise_step_);
    return options_.log_gains ? h : h * std::abs(xj);
  }

 public:
  double noise_step() const { return noise_step_; }
  double relative_cost_noise() const { return relative_cost_noise_; }

 private:

  bool Experiment(const Eigen::VectorXd& x, Eigen::VectorXd* e, CostParts* parts) const {
    if (!problem_.Run(ToRho(x), &trace_)) {
      budget_spent_ = true;
      return false;
    }
    if (parts != nullptr) *parts = problem_.Parts(trace_);
    if (!trace_.status.ok()) return false;
    if (noise_step_ == 0 && problem_.output_noise_sigma() > 0 && trace_.num_recorded > 0) {
      const int n = trace_.num_recorded;
      const double rms = std::sqrt(trace_.y.topRows(n).squaredNorm() / (n * trace_.y.cols()));
      if (rms > 0) noise_step_ = std::min(0.5, 1.7 * std::sqrt(problem_.output_noise_sigma() / rms));
      relative_cost_noise_ = problem_.RelativeCostNoise(trace_);
    }
    problem_.Residuals(trace_, e);
    return e->size() == num_residuals() && e->allFinite();
  }

  Problem& problem_;
  const CeresTuner::Options& options_;
  CeresTuner::EvaluationCounts* counts_;
  const int n_;
  Eigen::VectorXd lower_, upper_;  // the box in solver coordinates

  // Ceres calls Evaluate through a const method; the experiment state is ours (one thread).
  mutable Trace trace_;
  mutable bool budget_spent_ = false;
  mutable bool cache_valid_ = false;
  mutable Eigen::VectorXd cache_x_, cache_e_;
  mutable CostParts cache_parts_;
  mutable std::vector<PointRecord> points_;
  mutable std::optional<GainVector> last_gradient_;
  mutable double noise_step_ = 0.0;           // set from the first completed experiment
  mutable double relative_cost_noise_ = 0.0;  // σ_J/J there
};

// Ceres' per-iteration callback: reports each iteration (the callbacks' stop through
// `stop_if_asked`, Tuner::StopIfAsked bound to the run) and ends the solve for reasons of ours
// — the budget, a callback, the step tolerance — which Ceres would only call USER_SUCCESS.
class IterationReporter final : public ceres::IterationCallback {
 public:
  IterationReporter(Problem& problem, const ExperimentResiduals& residuals,
                    const Eigen::VectorXd& x, double step_tolerance, TuneSummary* summary,
                    std::function<bool(const IterationInfo&)> stop_if_asked)
      : problem_(problem),
        residuals_(residuals),
        x_(x),
        step_tolerance_(step_tolerance),
        summary_(summary),
        stop_if_asked_(std::move(stop_if_asked)) {}

  ceres::CallbackReturnType operator()(const ceres::IterationSummary& s) override {
    if (residuals_.budget_spent()) {
      ours_ = StopReason::kBudget;
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    IterationInfo info;
    info.iteration = s.iteration;
    info.experiments = problem_.experiments_used();
    info.rho = residuals_.ToRho(x_);  // update_state_every_iteration: x is Ceres' current point
    info.J = s.cost;
    info.parts = residuals_.PartsAt(x_);
    if (s.iteration > 0) {
      info.step = info.rho - previous_rho_;
      info.gradient = residuals_.GradientAt(residuals_.ToSolver(previous_rho_));
    }
    const GainVector before = previous_rho_;
    previous_rho_ = info.rho;
    summary_->final_rho = info.rho;
    problem_.Recommend(info.rho);  // Ceres hands over its current point
    if (stop_if_asked_(info)) {
      ours_ = StopReason::kCallback;
      message_ = summary_->message;
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    const double tol = step_tolerance_;
    if (s.iteration > 0 && s.step_is_successful && tol > 0 &&
        info.step.norm() <= tol * (before.norm() + tol)) {
      ours_ = StopReason::kStepTolerance;
      message_ = fmt::format("the step at iteration {} was below step_tolerance {}", s.iteration,
                             tol);
      return ceres::SOLVER_TERMINATE_SUCCESSFULLY;
    }
    return ceres::SOLVER_CONTINUE;
  }

  // Why the solve stopped when it was us, and the message saying so (empty for the budget).
  const std::optional<StopReason>& reason() const { return ours_; }
  const std::string& message() const { return message_; }

 private:
  Problem& problem_;
  const ExperimentResiduals& residuals_;
  const Eigen::VectorXd& x_;  // the parameter block Ceres updates in place
  const double step_tolerance_;
  TuneSummary* summary_;
  std::function<bool(const IterationInfo&)> stop_if_asked_;
  std::optional<StopReason> ours_;
  std::string message_;
  GainVector previous_rho_;
};

ceres::Solver::Options SolverOptions(const CeresTuner::Options& options, int max_iterations) {
  ceres::Solver::Options so;
  so.minimizer_type = ceres::TRUST_REGION;
  so.trust_region_strategy_type = options.method == CeresTuner::Method::kDogleg
                                      ? ceres::DOGLEG
                                      : ceres::LEVENBERG_MARQUARDT;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = max_iterations;
  so.function_tolerance = options.function_tolerance;
  so.gradient_tolerance = options.gradient_tolerance;
  so.parameter_tolerance = options.parameter_tolerance;
  so.initial_trust_region_radius = options.initial_trust_region_radius;
  so.max_num_consecutive_invalid_steps = options.max_num_consecutive_invalid_steps;
  so.num_threads = options.num_threads;
  so.logging_type = ceres::SILENT;
  so.minimizer_progress_to_stdout = false;
  so.update_state_every_iteration = true;  // IterationReporter reads x
  return so;
}

// The summary's reason and message after the solve: our own stop when there was one (the
// budget also when Ceres gave up first), else Ceres' termination; both with Ceres' account.
void DescribeStop(const Problem& problem, const CeresTuner::Options& options,
                  const CeresTuner::EvaluationCounts& counts, const ExperimentResiduals& residuals,
                  const IterationReporter& reporter, const ceres::Solver::Summary& cs,
                  TuneSummary* summary) {
  const std::string ceres_part = fmt::format(
      "Ceres {}: {} ({} point + {} probe experiments, {} Jacobians, {} bases reused)",
      ceres::TerminationTypeToString(cs.termination_type), cs.message, counts.point_experiments,
      counts.probe_experiments, counts.jacobians, counts.reused_points);
  const std::string noise_part =
      residuals.noise_step() > 0
          ? fmt::format("; difference step {:.3g} for output noise σ = {:.3g}",
                        std::max(options.relative_step, residuals.noise_step()),
                        problem.output_noise_sigma())
          : std::string();
  if (residuals.budget_spent() || reporter.reason()) {
    summary->reason = residuals.budget_spent() ? StopReason::kBudget : *reporter.reason();
    const std::string our_message =
        summary->reason == StopReason::kBudget
            ? fmt::format("the budget of {} experiments is spent", problem.budget())
            : reporter.message();
    summary->message = our_message + "; " + ceres_part + noise_part;
    return;
  }
  switch (cs.termination_type) {
    case ceres::CONVERGENCE: summary->reason = StopReason::kConverged; break;
    case ceres::NO_CONVERGENCE: summary->reason = StopReason::kIterations; break;
    case ceres::USER_SUCCESS: summary->reason = StopReason::kCallback; break;
    case ceres::FAILURE:
    case ceres::USER_FAILURE:
    default: summary->reason = StopReason::kFailure; break;
  }
  summary->message = ceres_part + noise_part;
  if (summary->reason == StopReason::kConverged && problem.noisy()) {
    summary->message += fmt::format(
        "; under measurement noise (σ_J/J ≈ {:.2g}) Ceres' tolerances compare noisy values, so "
        "this convergence may be the noise's, not an optimum's",
        residuals.relative_cost_noise());
  }
}

}  // namespace

CeresTuner::CeresTuner(const Options& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
}

std::string CeresTuner::name() const {
  return options_.method == Method::kDogleg ? "ceres-dogleg" : "ceres-lm";
}

std::optional<GainVector> CeresTuner::MeasureGradient(Problem& problem,
                                                      const GainVector& rho) const {
  EvaluationCounts counts;
  ExperimentResiduals f(problem, options_, &counts);
  const Eigen::VectorXd x = f.ToSolver(rho);
  Eigen::VectorXd e(f.num_residuals());
  std::vector<double> jac(static_cast<size_t>(f.num_residuals()) * rho.size());
  const double* parameters[] = {x.data()};
  double* jacobians[] = {jac.data()};
  if (!f.Evaluate(parameters, e.data(), jacobians)) return std::nullopt;
  return f.last_gradient();
}

void CeresTuner::DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
                        TuneSummary* summary) {
  counts_ = {};
  ExperimentResiduals residuals(problem, options_, &counts_);
  Eigen::VectorXd x = residuals.ToSolver(rho0);
  const int n = static_cast<int>(x.size());

  ceres::Problem::Options problem_options;
  problem_options.cost_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem ceres_problem(problem_options);
  ceres_problem.AddResidualBlock(&residuals, nullptr, x.data());
  for (int j = 0; j < n; ++j) {
    ceres_problem.SetParameterLowerBound(x.data(), j, residuals.lower()[j]);
    ceres_problem.SetParameterUpperBound(x.data(), j, residuals.upper()[j]);
  }

  IterationReporter reporter(problem, residuals, x, options.step_tolerance, summary,
                             [&](const IterationInfo& info) {
                               return StopIfAsked(options, info, summary, "iteration",
                                                  info.iteration);
                             });
  ceres::Solver::Options so = SolverOptions(options_, options.max_iterations);
  so.callbacks.push_back(&reporter);
  ceres::Solver::Summary cs;
  ceres::Solve(so, &ceres_problem, &cs);
  summary->final_rho = residuals.ToRho(x);
  DescribeStop(problem, options_, counts_, residuals, reporter, cs, summary);
}

}  // namespace tunebench
