#include "tuners/problem.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "lib/sim/batch.h"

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

std::vector<std::string> GainBox::NearBounds(const GainVector& rho, double fraction) const {
  std::vector<std::string> near;
  if (rho.size() != lower.size()) return near;
  const GainVector x = ToSearch(rho, true), lo = SearchLower(true), hi = SearchUpper(true);
  for (int i = 0; i < size(); ++i) {
    const double slack = fraction * (hi[i] - lo[i]);
    if (x[i] - lo[i] <= slack) near.push_back(fmt::format("{} at its lower bound {:.4g}", name(i), lower[i]));
    else if (hi[i] - x[i] <= slack) near.push_back(fmt::format("{} at its upper bound {:.4g}", name(i), upper[i]));
  }
  return near;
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
  double output_noise_sigma() const override { return e_->options().noise.sigma_y; }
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

double Problem::RelativeCostNoise(const Trace& trace) const {
  const double sigma = output_noise_sigma();
  const int n = trace.num_recorded;
  if (!(sigma > 0) || n <= 0 || trace.y.cols() == 0) return 0.0;
  const double count = static_cast<double>(n) * static_cast<double>(trace.y.cols());
  const double rms = std::sqrt(trace.y.topRows(n).squaredNorm() / count);
  return rms > 0 ? 2 * sigma / (rms * std::sqrt(count)) : 0.0;
}

void Problem::Recommend(const GainVector& rho) {
  if (rho.size() != box_.size() || !rho.allFinite()) {
    throw std::invalid_argument(fmt::format("Problem::Recommend: gains [{}] are not {} finite numbers",
                                            fmt::join(rho.data(), rho.data() + rho.size(), ", "),
                                            box_.size()));
  }
  recommended_ = box_.Project(rho);
  for (ExperimentObserver* o : observers_) o->OnRecommendation(recommended_);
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
  Record(rho, reference != nullptr, *trace);
  return true;
}

void Problem::Record(const GainVector& rho, bool injected, const Trace& trace) {
  ExperimentRecord record;
  record.index = used_++;
  record.rho = rho;
  record.injected = injected;
  record.ok = trace.status.ok();
  record.parts = ComputeCostParts(trace);
  record.J = record.parts.Total(lambda_);
  record.message = trace.status.message;
  if (!record.injected && record.ok && record.J < best_J_) {
    best_J_ = record.J;
    best_rho_ = rho;
  }
  record.best_J = best_J_;
  for (ExperimentObserver* o : observers_) o->OnExperiment(record);
}

void Problem::set_batch_threads(int threads) {
  if (threads < 0) {
    throw std::invalid_argument(
        fmt::format("Problem::set_batch_threads: threads = {} (expected >= 0; 0 = every core)", threads));
  }
  batch_threads_ = threads;
}

// ---- Batched experiments ----------------------------------------------------------------------

int Problem::RunBatch(const std::vector<GainVector>& rhos, std::vector<Trace>* traces, int threads) {
  for (const GainVector& rho : rhos) {
    if (!box_.Contains(rho)) {
      throw std::invalid_argument(fmt::format(
          "Problem::RunBatch: gains [{}] lie outside the gain box",
          fmt::join(rho.data(), rho.data() + rho.size(), ", ")));
    }
  }
  const int count = std::min(static_cast<int>(rhos.size()), std::max(0, budget_ - used_));
  traces->resize(static_cast<std::size_t>(count));
  std::vector<ExperimentInput> inputs(static_cast<std::size_t>(count));
  for (int i = 0; i < count; ++i) {
    ExperimentInput& input = inputs[static_cast<std::size_t>(i)];
    input.gains = rhos[static_cast<std::size_t>(i)];
    input.experiment_index = static_cast<std::uint64_t>(used_ + i);
    input.recording = TraceRecording::kTuning;
  }
  auto report = [&](int i) {
    Record(inputs[static_cast<std::size_t>(i)].gains, false, (*traces)[static_cast<std::size_t>(i)]);
  };
  if (BatchWorkers(threads) == 1) {
    // One by one, each reported before the next runs: exactly a sequence of Run calls, so a
    // runner whose observers read its state after each experiment (compare's grading) works.
    for (int i = 0; i < count; ++i) {
      runner_->Run(inputs[static_cast<std::size_t>(i)], &(*traces)[static_cast<std::size_t>(i)]);
      report(i);
    }
  } else {
    ParallelForEach(inputs.size(), threads, [&](std::size_t i, Trace* /*scratch*/) {
      runner_->Run(inputs[i], &(*traces)[i]);
    });
    for (int i = 0; i < count; ++i) report(i);
  }
  return count;
}

}  // namespace tunebench
