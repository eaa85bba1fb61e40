// Simultaneous perturbation stochastic approximation (Spall 1998), the classic model-free
// baseline (docs/tuners.md), in log-gain coordinates θ = log ρ:
//
//   ĝ_k,i  = (J(θ⁺) − J(θ⁻)) / (θ⁺_i − θ⁻_i),   θ± = Π(θ_k ± c_k Δ_k),  Δ_k,i = ±1 (Bernoulli)
//   θ_k+1  = Π(θ_k − clip(a_k ĝ_k)),             a_k = a/(k+1+A)^α,  c_k = c/(k+1)^γ
//
// Π projects onto the log of the gain box; with no projection active θ⁺_i − θ⁻_i = 2 c_k Δ_k,i
// (Spall's estimate), at a bound it is the perturbation that was actually applied.
//
// Two experiments per iteration (three with measure_J). Budget-driven: TuneOptions::max_iterations
// is not read; the run ends when the Problem refuses an experiment (kBudget) or a callback stops
// it. Each iteration k ≥ 1 is reported at θ_k with J = NaN unless measure_J; the best ρ comes from
// the Problem (the best of all θ± measured). A failed experiment (J = +∞) enters ĝ as 10 × the
// worst finite J seen (so the step leads away from it), and clip bounds each coordinate of the
// step to ±max_log_step. Δ comes from tunebench's Random on StreamSeed(TuneOptions::seed, ·).
#pragma once

#include <string>

#include "tuners/tuner.h"

namespace tunebench {

class SpsaTuner final : public Tuner {
 public:
  struct Options {
    // a of a_k; <= 0 chooses it after the first gradient estimate so that the first step moves
    // about first_step log units per coordinate: a = first_step · (1 + A)^α / mean_i |ĝ_0,i|.
    double a = 0.0;
    double first_step = 0.5;   // [log units] target first step of the a <= 0 rule, > 0 (0.5
                               // converged far faster than Spall's 0.1 in the tests)
    double c = 0.1;            // [log units] c of c_k, > 0
    double A = -1.0;           // stability constant; < 0: 10 % of the expected iterations,
                               // 0.1 × (budget / 2) (budget / 3 with measure_J)
    double alpha = 0.602;      // α ∈ (0, 1]
    double gamma = 0.101;      // γ ∈ [0, 1)
    double max_log_step = 1.0; // [log units] per-coordinate cap on |a_k ĝ_k,i|, > 0
    bool measure_J = false;    // run one more experiment at each θ_k to report J(θ_k)
    bool IsValid(std::string* error) const;

    // Every option once (key, field, documentation).
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("a", &a, "a of a_k; <= 0 chooses it so the first step is about first_step");
      v.Field("first_step", &first_step, "first step in log units, > 0");
      v.Field("c", &c, "perturbation size c in log units, > 0");
      v.Field("A", &A, "stability constant A; < 0: 0.1 × budget/2");
      v.Field("alpha", &alpha, "α ∈ (0, 1]");
      v.Field("gamma", &gamma, "γ ∈ [0, 1)");
      v.Field("max_log_step", &max_log_step, "cap on each step coordinate, > 0");
      v.Field("measure_J", &measure_J, "also measure J at each iterate (1 more experiment)");
    }
  };

  explicit SpsaTuner(const Options& options);  // throws std::invalid_argument
  std::string name() const override { return "spsa"; }
  const Options& options() const { return options_; }

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
              TuneSummary* summary) override;

 private:
  struct Run;  // one run's state (spsa_tuner.cc)
  // Measures J(θ_k) when measure_J and reports the iteration; false when the run ends (budget
  // or a callback).
  bool ReportIterate(Run& run, IterationInfo info) const;
  // Draws Δ_k and measures J(θ±): ĝ_k in *g; false when the budget is spent.
  bool EstimateGradient(Run& run, int k, GainVector* g) const;
  // −clip(a_k ĝ_k), choosing a at k = 0 when options_.a <= 0.
  GainVector Step(Run& run, int k, const GainVector& g) const;

  Options options_;
};

}  // namespace tunebench
