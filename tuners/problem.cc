#include "tuners/problem.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

namespace tunebench {

GainBox GainBox::PaperDefault() {
  GainBox box;
  box.lower.resize(2);
  box.upper.resize(2);
  box.lower << 1.0, 0.01;
  box.upper << 1000.0, 100.0;
  return box;
}

bool GainBox::Contains(const GainVector& rho) const {
  return rho.size() == lower.size() && (rho.array() >= lower.array()).all() &&
         (rho.array() <= upper.array()).all();
}

bool GainBox::IsValid(std::string* error) const {
  if (lower.size() != upper.size() || lower.size() == 0) {
    *error = fmt::format("gain box has {} lower and {} upper bounds: expected equal, non-zero sizes",
                         lower.size(), upper.size());
    return false;
  }
  for (Eigen::Index i = 0; i < lower.size(); ++i) {
    if (!(std::isfinite(lower[i]) && std::isfinite(upper[i]) && lower[i] > 0 &&
          lower[i] < upper[i])) {
      *error = fmt::format("gain box [{}] = [{}, {}] is invalid: expected 0 < lower < upper, finite",
                           i, lower[i], upper[i]);
      return false;
    }
  }
  return true;
}

namespace {

class SimulatedRunner final : public ExperimentRunner {
 public:
  explicit SimulatedRunner(std::shared_ptr<const Experiment> e) : e_(std::move(e)) {}
  int num_samples() const override { return e_->num_samples(); }
  int num_outputs() const override { return e_->num_constraints(); }
  double sample_time() const override { return e_->options().sample_time; }
  void Run(const ExperimentInput& input, Trace* trace) const override { e_->Run(input, trace); }

 private:
  std::shared_ptr<const Experiment> e_;
};

}  // namespace

std::shared_ptr<const ExperimentRunner> MakeSimulatedRunner(std::shared_ptr<const Experiment> e) {
  if (!e) throw std::invalid_argument("MakeSimulatedRunner: experiment is null");
  return std::make_shared<SimulatedRunner>(std::move(e));
}

Problem::Problem(std::shared_ptr<const ExperimentRunner> runner, double lambda, GainBox box,
                 int budget)
    : runner_(std::move(runner)), lambda_(lambda), box_(std::move(box)), budget_(budget) {
  if (!runner_) throw std::invalid_argument("Problem: runner is null");
  if (!(std::isfinite(lambda) && lambda >= 0)) {
    throw std::invalid_argument(
        fmt::format("cost.lambda = {} is invalid: expected a finite number >= 0", lambda));
  }
  std::string error;
  if (!box_.IsValid(&error)) throw std::invalid_argument(error);
  if (budget < 1) {
    throw std::invalid_argument(
        fmt::format("budget = {} is invalid: expected at least 1 experiment", budget));
  }
  best_rho_ = GainVector::Constant(box_.size(), std::numeric_limits<double>::quiet_NaN());
}

void Problem::LimitBudget(int budget) { budget_ = std::max(used_, std::min(budget_, budget)); }

bool Problem::Run(const GainVector& rho, Trace* trace, const Eigen::MatrixXd* reference) {
  if (used_ >= budget_) return false;
  if (!box_.Contains(rho)) {
    throw std::invalid_argument(fmt::format("Problem::Run: gains [{}] lie outside the gain box",
                                            fmt::join(rho.data(), rho.data() + rho.size(), ", ")));
  }
  ExperimentInput input;
  input.gains = rho;
  input.reference = reference;
  input.experiment_index = static_cast<std::uint64_t>(used_);
  runner_->Run(input, trace);

  ExperimentRecord record;
  record.index = used_++;
  record.rho = rho;
  record.injected = reference != nullptr;
  record.ok = trace->status.ok();
  record.parts = ComputeCostParts(*trace);
  record.J = record.parts.Total(lambda_);
  record.message = trace->status.message;
  if (!record.injected && record.ok && record.J < best_J_) {
    best_J_ = record.J;
    best_rho_ = rho;
  }
  record.best_J = best_J_;
  for (ExperimentObserver* o : observers_) o->OnExperiment(record);
  return true;
}

}  // namespace tunebench
