// Derivative-free NLopt optimisers on the gain box (docs/tuners.md): one experiment (r = 0) per
// objective evaluation, J(ρ) as the objective, bounds from the Problem's box.
//
// By default the search runs over x = log ρ within [log lower, log upper]: the gains span three
// and four decades, and a relative change of a gain is what matters to the loop.
//
// What NLopt sees is not always what the Problem measured, so:
//   - a failed experiment (J = +∞) is handed to NLopt as a finite penalty, 10 × the worst finite
//     J seen so far in this run (1e10 before any finite J): NLopt's algorithms misbehave on ∞;
//   - the reported best is always the Problem's (COBYLA, for one, returns its last point);
//   - a budget refusal, a callback stop or an exception inside the objective force-stop NLopt
//     and are reported as themselves (kBudget, kCallback, kFailure with the real message), not
//     as NLopt's generic "forced stop".
//
// Budget-driven: TuneOptions::max_iterations is not read (docs/tuners.md compares tuners at equal
// budgets in experiments); opt.set_maxeval(TuneOptions::budget) caps NLopt as well as the
// Problem. One IterationInfo per evaluation, iteration = evaluation count (1, 2, …; for local
// algorithms evaluation 1 is ρ0).
//
// Stochastic algorithms (GN_CRS2_LM) use NLopt's process-global RNG, seeded per run with
// nlopt::srand(TuneOptions::seed). Runs of those algorithms hold a process-wide mutex for the
// whole optimisation so that parallel runs stay reproducible; they are therefore serialised.
#pragma once

#include <string>

#include "tuners/tuner.h"

namespace tunebench {

class NloptTuner final : public Tuner {
 public:
  struct Options {
    // One of LN_BOBYQA, LN_COBYLA, LN_NELDERMEAD, LN_SBPLX, GN_DIRECT_L, GN_CRS2_LM (any case).
    std::string algorithm = "LN_BOBYQA";
    bool log_gains = true;      // optimise over x = log ρ within the log of the box
    double initial_step = 0.1;  // initial step per coordinate = initial_step × (box width in x),
                                // in (0, 1]
    double xtol_rel = 1e-6;     // NLopt's relative x tolerance (in x), >= 0; 0 disables
    double ftol_rel = 0.0;      // NLopt's relative J tolerance, >= 0; 0 disables
    bool IsValid(std::string* error) const;

    // Every configurable option once (the algorithm comes from the tuner's registry name).
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("log_gains", &log_gains, "optimise over log ρ in the log box (log-scale gains)");
      v.Field("initial_step", &initial_step, "initial step as a fraction of the box width, (0, 1]");
      v.Field("xtol_rel", &xtol_rel, "relative x tolerance >= 0; 0 disables");
      v.Field("ftol_rel", &ftol_rel, "relative J tolerance >= 0; 0 disables");
    }
  };

  explicit NloptTuner(const Options& options);  // throws std::invalid_argument
  std::string name() const override;            // "nlopt-" + algorithm in lower case
  const Options& options() const { return options_; }

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
              TuneSummary* summary) override;

 private:
  Options options_;  // algorithm normalised to upper case
};

}  // namespace tunebench
