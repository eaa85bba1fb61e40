#include "tuners/random_search/random_search_tuner.h"

#include <cmath>
#include <stdexcept>

#include <fmt/format.h>

#include "lib/core/random.h"
#include "tuners/batch.h"

namespace tunebench {
namespace {

constexpr std::uint64_t kSampleStream = 0x524e'4453;  // "RNDS": not shared with other tuners

}  // namespace

bool RandomSearchTuner::Options::IsValid(std::string* /*error*/) const { return true; }

RandomSearchTuner::RandomSearchTuner(const Options& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
}

void RandomSearchTuner::DoTune(Problem& problem, const GainVector& rho0,
                               const TuneOptions& options, TuneSummary* summary) {
  const GainBox& box = problem.box();
  const int n = box.size();
  const GainVector lo = box.SearchLower(true);  // log ρ for log-scale gains, else ρ
  const GainVector width = box.SearchUpper(true) - lo;
  Random rng(StreamSeed(options.seed, kSampleStream));

  // The samples are known ahead of their results: run a batch at a time (problem.batch_threads()).
  BatchedPoints samples(problem, [&](int i) {
    if (i == 0 && options_.include_initial) return rho0;
    GainVector rho(n);
    for (int j = 0; j < n; ++j) {
      const double x = lo[j] + width[j] * rng.Uniform();
      rho[j] = box.is_log(j) ? std::exp(x) : x;
    }
    return GainVector(box.Project(rho));  // exp(log ub) may round just above ub
  });
  GainVector last_rho;
  for (int i = 0;; ++i) {
    GainVector rho;
    const Trace* trace = nullptr;
    if (!samples.Next(&rho, &trace)) {
      summary->reason = StopReason::kBudget;
      summary->message = fmt::format("the budget of {} experiments is spent after {} samples",
                                     problem.budget(), i);
      break;
    }
    IterationInfo info;
    info.iteration = i;
    info.experiments = samples.experiments_through();
    info.rho = rho;
    info.J = problem.Cost(*trace);
    info.parts = problem.Parts(*trace);
    if (i > 0) info.step = rho - last_rho;
    last_rho = rho;
    if (StopIfAsked(options, info, summary, "sample", i)) break;
  }
  // A random sample is not an iterate; the best one is where this search "ends".
  summary->final_rho = problem.best_rho().allFinite() ? problem.best_rho() : rho0;
}

}  // namespace tunebench
