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
  box.names = {"kp", "kd"};
  return box;
}

std::string GainBox::name(int i) const {
  return i < static_cast<int>(names.size()) ? names[static_cast<std::size_t>(i)]
                                            : fmt::format("rho_{}", i + 1);
}

bool GainBox::all_log() const {
  for (bool b : log_scale) {
    if (!b) return false;
  }
  return true;
}

// All-log boxes take Eigen's array log/exp, the tuners' original arithmetic, so their bits do
// not depend on whether a box declares its scales.
GainVector GainBox::ToSearch(const GainVector& rho, bool log) const {
  if (!log) return rho;
  if (all_log()) return rho.array().log().matrix();
  GainVector x = rho;
  for (int i = 0; i < x.size(); ++i) {
    if (is_log(i)) x[i] = std::log(rho[i]);
  }
  return x;
}

GainVector GainBox::FromSearch(const GainVector& x, bool log) const {
  if (!log) return Project(x);
  if (all_log()) return Project(x.array().exp().matrix());
  GainVector rho = x;
  for (int i = 0; i < x.size(); ++i) {
    if (is_log(i)) rho[i] = std::exp(x[i]);
  }
  return Project(rho);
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
  if ((!names.empty() && names.size() != static_cast<std::size_t>(lower.size())) ||
      (!log_scale.empty() && log_scale.size() != static_cast<std::size_t>(lower.size()))) {
    *error = fmt::format("gain box of {} gains has {} names and {} scales: expected {} of each "
                         "(or none)",
                         lower.size(), names.size(), log_scale.size(), lower.size());
    return false;
  }
  for (int i = 0; i < size(); ++i) {
    const bool log = is_log(i);
    if (!(std::isfinite(lower[i]) && std::isfinite(upper[i]) && lower[i] < upper[i] &&
          (!log || lower[i] > 0))) {
      *error = fmt::format("gain box of {} = [{}, {}] is invalid: expected finite bounds with "
                           "{}lower < upper",
                           name(i), lower[i], upper[i], log ? "0 < " : "");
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
  bool noisy() const override { return e_->options().noise.enabled(); }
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
