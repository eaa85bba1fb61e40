// Random search: independent log-uniform samples in the gain box, one experiment each, until the
// budget is spent. The floor every tuner must beat at the same budget (docs/tuners.md).
//
//   ρ_i = exp(log lower + (log upper − log lower) ⊙ u_i),   u_i ~ U[0, 1)ⁿ
//
// Sample 0 is ρ0 itself when include_initial, so the result is never worse than the start.
// Budget-driven: TuneOptions::max_iterations is not read. Samples come from tunebench's Random
// on StreamSeed(TuneOptions::seed, ·); iteration i is sample i, reported with its measured J.
#pragma once

#include <string>

#include "tuners/tuner.h"

namespace tunebench {

class RandomSearchTuner final : public Tuner {
 public:
  struct Options {
    bool include_initial = true;  // measure ρ0 as sample 0
    bool IsValid(std::string* error) const;

    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("include_initial", &include_initial, "the first sample is ρ0");
    }
  };

  RandomSearchTuner() : RandomSearchTuner(Options{}) {}
  explicit RandomSearchTuner(const Options& options);  // throws std::invalid_argument
  std::string name() const override { return "random"; }
  const Options& options() const { return options_; }

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
              TuneSummary* summary) override;

 private:
  Options options_;
};

}  // namespace tunebench
