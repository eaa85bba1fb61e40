#include "tuners/batch.h"

#include <algorithm>
#include <mutex>
#include <stdexcept>

namespace tunebench {

void RunBatch(const ExperimentRunner& runner, const std::vector<ExperimentInput>& inputs,
              int threads, const std::function<void(std::size_t, const Trace&)>& consume) {
  ParallelForEach(inputs.size(), threads, [&](std::size_t i, Trace* trace) {
    runner.Run(inputs[i], trace);
    consume(i, *trace);
  });
}

std::vector<CostParts> BatchCostParts(const ExperimentRunner& runner,
                                      const std::vector<GainVector>& rhos, int threads,
                                      const std::function<void(int done)>& done) {
  std::vector<CostParts> parts(rhos.size());
  std::mutex mutex;
  int finished = 0;
  ParallelForEach(rhos.size(), threads, [&](std::size_t i, Trace* trace) {
    ExperimentInput input;
    input.gains = rhos[i];
    input.recording = TraceRecording::kTuning;
    runner.Run(input, trace);
    parts[i] = ComputeCostParts(*trace);
    if (done) {
      const std::lock_guard<std::mutex> lock(mutex);
      done(++finished);
    }
  });
  return parts;
}

BatchedPoints::BatchedPoints(Problem& problem, std::function<GainVector(int)> point, int count)
    : problem_(problem), point_(std::move(point)), count_(count) {
  if (!point_) throw std::invalid_argument("BatchedPoints: point is null");
  if (count_ < 0) throw std::invalid_argument("BatchedPoints: count < 0");
}

bool BatchedPoints::Next(GainVector* rho, const Trace** trace) {
  if (at_ == traces_.size()) {
    // A batch ran short of its points only when the budget ran out.
    if (traces_.size() < rhos_.size()) return false;
    const int size = std::min({BatchWorkers(problem_.batch_threads()), count_ - next_,
                               problem_.experiments_left()});
    if (size <= 0) return false;
    rhos_.clear();
    for (int i = 0; i < size; ++i) rhos_.push_back(point_(next_ + i));
    batch_start_ = problem_.experiments_used();
    problem_.RunBatch(rhos_, &traces_);
    at_ = 0;
    if (traces_.empty()) return false;
  }
  *rho = rhos_[at_];
  *trace = &traces_[at_];
  ++at_;
  ++next_;
  return true;
}

namespace {

class TuningRecordingRunner final : public ExperimentRunner {
 public:
  explicit TuningRecordingRunner(std::shared_ptr<const ExperimentRunner> runner)
      : runner_(std::move(runner)) {}
  int num_samples() const override { return runner_->num_samples(); }
  int num_outputs() const override { return runner_->num_outputs(); }
  double sample_time() const override { return runner_->sample_time(); }
  bool noisy() const override { return runner_->noisy(); }
  double output_noise_sigma() const override { return runner_->output_noise_sigma(); }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    ExperimentInput tuning = input;
    tuning.recording = TraceRecording::kTuning;
    runner_->Run(tuning, trace);
  }

 private:
  std::shared_ptr<const ExperimentRunner> runner_;
};

}  // namespace

std::shared_ptr<const ExperimentRunner> WithTuningRecording(
    std::shared_ptr<const ExperimentRunner> runner) {
  if (!runner) throw std::invalid_argument("WithTuningRecording: runner is null");
  return std::make_shared<TuningRecordingRunner>(std::move(runner));
}

}  // namespace tunebench
