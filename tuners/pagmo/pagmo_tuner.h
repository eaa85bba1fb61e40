// Population-based tuners from pagmo2 (Debian libpagmo-dev 2.18): CMA-ES with IPOP restarts,
// xNES, self-adaptive differential evolution (jDE / iDE) and particle swarm optimisation, on the
// (log-)gain box (docs/tuners.md). Names "pagmo-cmaes", "pagmo-xnes", "pagmo-sade", "pagmo-pso".
//
// Search coordinates: x = log ρ for log-scale gains (GainBox::ToSearch with log_gains), ρ itself
// for the others, within [SearchLower, SearchUpper]; every individual pagmo evaluates is one
// counted Problem::Run at ρ = FromSearch(Π x).
//
// How pagmo is driven (its fitness callback cannot refuse an evaluation, and thread islands
// would make the order of experiments, hence the noise streams, depend on scheduling):
//   - one pagmo population is evolved in the calling thread by the algorithm object's evolve(),
//     no islands, no batch evaluators; each (re)start is one evolve() call with enough
//     generations to exhaust the budget;
//   - every fitness call runs one experiment; a refused experiment (budget spent), a callback
//     stop, max_iterations and the convergence test below throw a private exception out of
//     pagmo's evolve(), caught in DoTune; so the budget is used exactly and the reason is ours;
//   - generation g (1, 2, …) is the g-th block of population_size evaluations; iteration 0 is
//     the initial population. Each is reported once, with the best measured point so far
//     (ρ, J and parts of the Problem's best); a generation cut short by the budget is reported
//     too. TuneOptions::max_iterations caps the generations (default: the budget decides).
//
// What pagmo sees is a finite value for every individual:
//   - J of the experiment at the projected point Π x, times (1 + 100‖(x − Π x)/w‖²), w the box
//     width: CMA-ES and xNES sample outside the box (force_bounds off, so their covariance
//     adaptation sees the true samples); a point outside then ranks strictly behind its
//     projection (Hansen's repair-and-penalise). DE resamples and PSO clips, so they never leave;
//   - a failed experiment (J = +∞) becomes 10 × the worst finite J seen in this run (1e10 before
//     any), like NloptTuner: pagmo's rankings break on ∞ and NaN;
//   - an exception from the runner or pagmo (pagmo's own argument checks) ends the run as
//     kFailure with its message; nothing aborts.
//
// Start: CMA-ES and xNES centre their first search distribution on ρ0 (measured: iteration 0 is
// one experiment; pagmo's mean is its population's best, so the other slots are placeholders
// that the first generation overwrites and that never enter an update). jDE and PSO evaluate an
// initial population: ρ0 plus population_size − 1 points uniform in the search box.
// IPOP (Auger & Hansen 2005) for CMA-ES and xNES: when a generation's samples have collapsed
// (spread ≤ xtol in every search coordinate, or J spread ≤ ftol · |best J|), the run restarts
// from a mean uniform in the box with a doubled population (the same population when a
// generation of the doubled one does not fit in the remaining budget), up to max_restarts
// times; after that, kConverged. jDE and PSO run to the budget.
//
// Determinism: the initial population and restart means come from tunebench's Random on
// StreamSeed(TuneOptions::seed, ·); pagmo's algorithms get 32-bit seeds from the same streams.
// pagmo draws with std::mt19937 and the standard library's distributions, so runs are bitwise
// reproducible for a given build (not across standard libraries), and independent of threads.
#pragma once

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "tuners/tuner.h"

namespace tunebench {

class PagmoTuner final : public Tuner {
 public:
  enum class Algorithm { kCmaes, kXnes, kSade, kPso };
  enum class SadeAdaptation { kJde, kIde };  // Brest et al. 2006; Elsayed et al. 2011
  enum class PsoTopology { kGbest, kLbest, kVonNeumann, kAdaptiveRandom };

  struct Options {
    Algorithm algorithm = Algorithm::kCmaes;  // from the registry name ("pagmo-cmaes", ...)
    // Individuals per generation; 0 = the algorithm's rule for n gains: CMA-ES and xNES
    // 4 + ⌊3 ln n⌋ (Hansen's λ; at least 5 and 4, pagmo's minima), jDE max(10, 5n) (pagmo needs
    // >= 7), PSO max(10, 5n). IPOP doubles it at each restart.
    static constexpr int kMaxPopulationSize = 100000;
    static constexpr int kMaxRestarts = 1000;
    int population_size = 0;
    // CMA-ES / xNES: initial standard deviation as a fraction of the box width in search
    // coordinates, (0, 1]; Hansen's 0.3 of the box when the optimum's location is unknown.
    double sigma0 = 0.3;
    int max_restarts = 9;  // CMA-ES / xNES: IPOP restarts, >= 0 (0: stop at convergence)
    double xtol = 1e-6;    // convergence: sample spread in search coordinates (log units), >= 0
    double ftol = 1e-10;   // convergence: (J_max − J_min) <= ftol · |J_min| in a generation, >= 0
    bool log_gains = true;  // search log ρ for log-scale gains
    SadeAdaptation sade_adaptation = SadeAdaptation::kJde;
    PsoTopology pso_topology = PsoTopology::kLbest;  // pagmo's default (ring, 4 neighbours)
    bool IsValid(std::string* error) const;

    // Every configurable option once (the algorithm comes from the tuner's registry name).
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("population_size", &population_size,
              "individuals per generation; 0 = the algorithm's rule (CMA-ES/xNES 4 + 3 ln n, "
              "jDE/PSO max(10, 5n))");
      v.Field("sigma0", &sigma0, "CMA-ES/xNES initial step as a fraction of the box width, (0, 1]");
      v.Field("max_restarts", &max_restarts,
              "CMA-ES/xNES IPOP restarts with a doubled population, >= 0");
      v.Field("xtol", &xtol, "convergence: sample spread in search coordinates, >= 0");
      v.Field("ftol", &ftol, "convergence: relative J spread of a generation, >= 0");
      v.Field("log_gains", &log_gains, "search log ρ in the log box (log-scale gains)");
      v.Choice("sade_adaptation", &sade_adaptation,
               {{"jde", SadeAdaptation::kJde}, {"ide", SadeAdaptation::kIde}},
               "pagmo-sade's F/CR self-adaptation: \"jde\" (Brest) or \"ide\" (Elsayed)");
      v.Choice("pso_topology", &pso_topology,
               {{"gbest", PsoTopology::kGbest},
                {"lbest", PsoTopology::kLbest},
                {"von_neumann", PsoTopology::kVonNeumann},
                {"adaptive_random", PsoTopology::kAdaptiveRandom}},
               "pagmo-pso's swarm topology");
    }
  };

  explicit PagmoTuner(const Options& options);  // throws std::invalid_argument
  std::string name() const override;            // "pagmo-cmaes", "pagmo-xnes", ...
  const Options& options() const { return options_; }

  // Every algorithm with its registry name, and the reverse lookup (nullopt: not a pagmo name).
  static const std::vector<std::pair<std::string, Algorithm>>& Algorithms();
  static std::optional<Algorithm> AlgorithmFromName(const std::string& name);
  static std::string NameOf(Algorithm algorithm);
  // The population_size = 0 rule for n gains, and pagmo's minimum for the algorithm.
  static int DefaultPopulationSize(Algorithm algorithm, int n);
  static int MinimumPopulationSize(Algorithm algorithm);

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
              TuneSummary* summary) override;

 private:
  Options options_;
};

}  // namespace tunebench
