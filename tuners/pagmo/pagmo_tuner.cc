#include "tuners/pagmo/pagmo_tuner.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <functional>
#include <limits>
#include <stdexcept>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <pagmo/algorithms/cmaes.hpp>
#include <pagmo/algorithms/pso.hpp>
#include <pagmo/algorithms/sade.hpp>
#include <pagmo/algorithms/xnes.hpp>
#include <pagmo/population.hpp>
#include <pagmo/problem.hpp>
#include <pagmo/types.hpp>

#include "lib/core/random.h"
#include "tuners/batch.h"

namespace tunebench {
namespace {

// Streams of StreamSeed(seed, ·): the initial population and IPOP means, and pagmo's own seeds
// (one per restart). Other tuners use other streams.
constexpr std::uint64_t kStartStream = 0x5041'474d;      // "PAGM"
constexpr std::uint64_t kAlgorithmStream = 0x5041'4741;  // "PAGA" + restart
constexpr double kPenaltyBeforeFiniteJ = 1e10;           // as in NloptTuner
constexpr double kPenaltyFactor = 10.0;
constexpr double kBoundaryWeight = 100.0;  // × ‖(x − Π x)/width‖²

// pagmo's constriction-PSO defaults (Clerc & Kennedy 2002), pagmo's variant 5.
constexpr double kPsoOmega = 0.7298;
constexpr double kPsoEta = 2.05;
constexpr double kPsoMaxVelocity = 0.5;
constexpr unsigned kPsoVariant = 5u;
constexpr unsigned kPsoNeighbours = 4u;
constexpr unsigned kSadeVariant = 2u;  // DE/rand/1/exp, pagmo's default

// Thrown out of pagmo's evolve() by the fitness callback and caught in DoTune. Not derived from
// std::exception, so nothing on the way can take it for an error.
struct Stop {
  StopReason reason;
};

bool DistributionBased(PagmoTuner::Algorithm a) {
  return a == PagmoTuner::Algorithm::kCmaes || a == PagmoTuner::Algorithm::kXnes;
}

std::string DisplayName(PagmoTuner::Algorithm a) {
  switch (a) {
    case PagmoTuner::Algorithm::kCmaes: return "CMA-ES";
    case PagmoTuner::Algorithm::kXnes: return "xNES";
    case PagmoTuner::Algorithm::kSade: return "SADE";
    case PagmoTuner::Algorithm::kPso: return "PSO";
  }
  return "?";
}

// One DoTune's state: the one place where a pagmo evaluation becomes a counted experiment, and
// where generations are counted and reported.
class Run {
 public:
  Problem* problem = nullptr;
  const TuneOptions* options = nullptr;
  // Tuner::StopIfAsked bound to this run: true (the summary's stop filled) when a callback
  // stopped it.
  std::function<bool(const IterationInfo&)> report;
  bool log = true;
  GainVector lo, hi, width;  // search box
  GainVector rho0, x0;  // ρ0 and its search coordinates (x0 is run at ρ0 exactly)
  double xtol = 0.0, ftol = 0.0;

  int iteration = 0;       // the generation being filled (0 = the initial population)
  int per_generation = 1;  // evaluations that complete it
  int in_generation = 0;   // evaluations so far in it
  bool test_convergence = false;
  // CMA-ES and xNES recommend their distribution's mean; DE and PSO their best measured point
  // (the Problem's default, so they never call Recommend).
  bool recommend_mean = false;

  // Prepares the next block of evaluations (the population size may change at a restart).
  void Begin(int evaluations, bool convergence) {
    per_generation = evaluations;
    test_convergence = convergence;
  }

  double Evaluate(const pagmo::vector_double& xv) {
    const int n = static_cast<int>(lo.size());
    GainVector x(n);
    for (int i = 0; i < n; ++i) x[i] = xv[static_cast<std::size_t>(i)];
    if (!x.allFinite()) {
      throw std::runtime_error("pagmo proposed a non-finite point (its search distribution "
                               "degenerated)");
    }
    if (!problem->Run(GainsOf(x), &trace_)) throw Stop{StopReason::kBudget};
    return Account(x, trace_);
  }

  // The gains search point x stands for: clamped to the box, and ρ0 exactly at x0.
  GainVector GainsOf(const GainVector& x) const {
    const GainVector xp = x.cwiseMax(lo).cwiseMin(hi);
    return xp == x0 ? rho0 : problem->box().FromSearch(xp, log);
  }

  // Counts the experiment just run at GainsOf(x) with this trace into the generation and returns
  // the value pagmo gets (J, a penalty for a failed run, plus the out-of-box term).
  double Account(const GainVector& x, const Trace& trace) {
    const GainVector xp = x.cwiseMax(lo).cwiseMin(hi);
    const GainVector rho = GainsOf(x);
    ++in_generation;
    const double J = problem->Cost(trace);
    double value;
    if (std::isfinite(J)) {
      worst_finite_J_ = std::max(worst_finite_J_, J);
      if (J < best_J_) {
        best_J_ = J;
        best_rho_ = rho;
        best_parts_ = problem->Parts(trace);
      }
      value = J;
    } else {
      value = Penalty();
    }
    const double d2 = (x - xp).cwiseQuotient(width).squaredNorm();
    if (d2 > 0) {
      value += (std::abs(value) + std::numeric_limits<double>::min()) * kBoundaryWeight * d2;
    }
    gen_x_.push_back(x);
    gen_f_.push_back(value);
    if (in_generation == per_generation) EndGeneration();
    return value;
  }

  // Reports the generation being filled (the best point so far) without the stop tests: for a
  // generation cut short by the budget.
  void ReportPartial() {
    if (in_generation > 0) Report();
  }

  bool has_best() const { return std::isfinite(best_J_); }
  const GainVector& best_rho() const { return best_rho_; }

 private:
  double Penalty() const {
    if (!std::isfinite(worst_finite_J_)) return kPenaltyBeforeFiniteJ;
    return kPenaltyFactor * std::max(worst_finite_J_, 0.0) + std::numeric_limits<double>::min();
  }

  bool Report() {
    IterationInfo info;
    info.iteration = iteration;
    info.experiments = problem->experiments_used();
    if (has_best()) {
      info.rho = best_rho_;
      info.J = best_J_;
      info.parts = best_parts_;
    } else {  // every experiment so far failed
      info.rho = rho0;
      info.J = std::numeric_limits<double>::infinity();
      info.parts = {info.J, info.J};
    }
    if (reported_) info.step = info.rho - last_rho_;
    last_rho_ = info.rho;
    reported_ = true;
    return report(info);
  }

  // Sample spread of this generation ≤ xtol in every coordinate, or its value spread ≤ ftol ·
  // |best value|; needs two samples.
  bool Converged() const {
    if (!test_convergence || gen_x_.size() < 2) return false;
    const auto best = static_cast<std::size_t>(
        std::min_element(gen_f_.begin(), gen_f_.end()) - gen_f_.begin());
    double dx = 0.0;
    for (const GainVector& x : gen_x_) dx = std::max(dx, (x - gen_x_[best]).cwiseAbs().maxCoeff());
    const double f_min = gen_f_[best];
    const double f_max = *std::max_element(gen_f_.begin(), gen_f_.end());
    return (xtol > 0 && dx <= xtol) || (ftol > 0 && f_max - f_min <= ftol * std::abs(f_min));
  }

  // The mean after a generation: the weighted recombination of its best μ = ⌊λ/2⌋ samples with
  // w_i ∝ ln(μ + ½) − ln i — exactly pagmo's CMA-ES update of its mean, and xNES's up to its
  // utility shift — clamped to the box.
  GainVector RecombinedMean() const {
    std::vector<std::size_t> order(gen_x_.size());
    for (std::size_t i = 0; i < order.size(); ++i) order[i] = i;
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return gen_f_[a] < gen_f_[b]; });
    const std::size_t mu = std::max<std::size_t>(1, gen_x_.size() / 2);
    GainVector mean = GainVector::Zero(lo.size());
    double total = 0.0;
    for (std::size_t i = 0; i < mu; ++i) {
      const double w = std::log(static_cast<double>(mu) + 0.5) - std::log(static_cast<double>(i) + 1.0);
      mean += w * gen_x_[order[i]];
      total += w;
    }
    return (mean / total).cwiseMax(lo).cwiseMin(hi);
  }

  void EndGeneration() {
    if (recommend_mean) {
      problem->Recommend(test_convergence && gen_x_.size() >= 2
                             ? problem->box().FromSearch(RecombinedMean(), log)
                             : rho0);
    }
    const bool stop = Report();
    const bool converged = Converged();
    const int done = iteration++;
    in_generation = 0;
    gen_x_.clear();
    gen_f_.clear();
    if (stop) throw Stop{StopReason::kCallback};
    if (done >= options->max_iterations) throw Stop{StopReason::kIterations};
    if (converged) throw Stop{StopReason::kConverged};
  }

  Trace trace_;
  double worst_finite_J_ = -std::numeric_limits<double>::infinity();
  double best_J_ = std::numeric_limits<double>::infinity();
  GainVector best_rho_;
  CostParts best_parts_;
  GainVector last_rho_;
  bool reported_ = false;
  std::vector<GainVector> gen_x_;
  std::vector<double> gen_f_;
};

// pagmo's user-defined problem: every fitness call is one experiment through Run. Copies (pagmo
// copies problems into populations) share the Run.
struct Udp {
  Run* run = nullptr;
  pagmo::vector_double lb, ub;
  pagmo::vector_double fitness(const pagmo::vector_double& x) const { return {run->Evaluate(x)}; }
  std::pair<pagmo::vector_double, pagmo::vector_double> get_bounds() const { return {lb, ub}; }
  std::string get_name() const { return "tunebench Problem"; }
};

pagmo::vector_double ToPagmo(const GainVector& x) {
  return pagmo::vector_double(x.data(), x.data() + x.size());
}

unsigned AlgorithmSeed(std::uint64_t seed, int restart) {
  return static_cast<unsigned>(
      StreamSeed(seed, kAlgorithmStream + static_cast<std::uint64_t>(restart)) >> 32);
}

// Enough generations to spend what is left; the budget (or a stop) ends the run first.
unsigned Generations(int experiments_left, int population) {
  return static_cast<unsigned>(std::min(experiments_left / population + 2, 1'000'000'000));
}

// One DoTune's evolution over Run: pagmo's problem, the stream of uniform start points, and the
// population size and IPOP restarts so far. Evolve* return with reason and message set when pagmo
// ends on its own, and throw Stop for Run's stops (Explain turns those into reason and message).
class Evolution {
 public:
  Evolution(Run& run, const PagmoTuner::Options& options, const TuneOptions& tune)
      : run_(run),
        options_(options),
        tune_(tune),
        problem_(*run.problem),
        prob_(Udp{&run, ToPagmo(run.lo), ToPagmo(run.hi)}),
        rng_(StreamSeed(tune.seed, kStartStream)),
        population_(options.population_size > 0
                        ? options.population_size
                        : PagmoTuner::DefaultPopulationSize(options.algorithm,
                                                            problem_.box().size())),
        display_(DisplayName(options.algorithm)) {}

  // CMA-ES or xNES: ρ0 as the first mean (iteration 0), then IPOP restarts from uniform means
  // while a run converges and max_restarts allows.
  void EvolveDistribution() {
    run_.Begin(1, false);
    GainVector mean = run_.x0;
    double mean_value = run_.Evaluate(ToPagmo(run_.x0));
    for (;;) {
      // pagmo centres CMA-ES and xNES on the population's best individual: the mean, with
      // placeholders (never evaluated, overwritten by the first generation) filling the rest.
      pagmo::population pop(prob_, 0u, AlgorithmSeed(tune_.seed, restarts_));
      pop.push_back(ToPagmo(mean), {mean_value});
      for (int i = 1; i < population_; ++i) {
        pop.push_back(ToPagmo(mean), {std::numeric_limits<double>::max()});
      }
      run_.Begin(population_, true);
      const unsigned generations = Generations(problem_.experiments_left(), population_);
      const unsigned seed = AlgorithmSeed(tune_.seed, restarts_);
      try {
        // ftol = xtol = 0 switch pagmo's own exit tests off: Run's convergence test decides.
        if (options_.algorithm == PagmoTuner::Algorithm::kCmaes) {
          const pagmo::cmaes uda(generations, -1, -1, -1, -1, options_.sigma0, 0.0, 0.0,
                                 /*memory=*/false, /*force_bounds=*/false, seed);
          uda.evolve(pop);
        } else {
          const pagmo::xnes uda(generations, -1, -1, -1, options_.sigma0, 0.0, 0.0,
                                /*memory=*/false, /*force_bounds=*/false, seed);
          uda.evolve(pop);
        }
        reason = StopReason::kConverged;
        message = fmt::format("pagmo {} ended its {} generations{}", display_, generations,
                              RestartNote());
        return;
      } catch (const Stop& stop) {
        if (stop.reason != StopReason::kConverged) throw;
        if (restarts_ < options_.max_restarts && problem_.experiments_left() > 0) {
          ++restarts_;
          // IPOP doubles the population when a generation of the doubled one fits in what is
          // left; otherwise the restart keeps the size and the budget ends it.
          if (problem_.experiments_left() >= 2 * population_) population_ *= 2;
          mean = UniformPoint();  // a new start anywhere in the box
          mean_value = std::numeric_limits<double>::lowest();  // placeholder: the best
          continue;
        }
        reason = StopReason::kConverged;
        message = fmt::format(
            "pagmo {} converged at generation {} (samples within xtol = {} or ftol = {}){}; "
            "max_restarts = {} reached",
            display_, run_.iteration - 1, options_.xtol, options_.ftol, RestartNote(),
            options_.max_restarts);
        return;
      }
    }
  }

  // SADE or PSO: the initial population (iteration 0: ρ0 and uniform points, every one an
  // experiment), then pagmo's generations.
  void EvolvePopulation() {
    pagmo::population pop(prob_, 0u, AlgorithmSeed(tune_.seed, 0));
    run_.Begin(population_, false);
    std::vector<GainVector> initial = {run_.x0};
    for (int i = 1; i < population_; ++i) initial.push_back(UniformPoint());
    // Known ahead of their results: run a batch at a time (problem.batch_threads()). The
    // generations that follow are pagmo's, which evaluates them one at a time.
    BatchedPoints initial_runs(
        problem_, [&](int i) { return run_.GainsOf(initial[static_cast<std::size_t>(i)]); },
        population_);
    for (const GainVector& x : initial) {
      GainVector rho;
      const Trace* trace = nullptr;
      if (!initial_runs.Next(&rho, &trace)) throw Stop{StopReason::kBudget};
      pop.push_back(ToPagmo(x), {run_.Account(x, *trace)});
    }
    const unsigned generations = Generations(problem_.experiments_left(), population_);
    const unsigned seed = AlgorithmSeed(tune_.seed, 0);
    if (options_.algorithm == PagmoTuner::Algorithm::kSade) {
      const unsigned adaptation =
          options_.sade_adaptation == PagmoTuner::SadeAdaptation::kJde ? 1u : 2u;
      const pagmo::sade uda(generations, kSadeVariant, adaptation, 0.0, 0.0, /*memory=*/false,
                            seed);
      uda.evolve(pop);
    } else {
      const pagmo::pso uda(generations, kPsoOmega, kPsoEta, kPsoEta, kPsoMaxVelocity,
                           kPsoVariant, PsoTopologyCode(options_.pso_topology), kPsoNeighbours,
                           /*memory=*/false, seed);
      uda.evolve(pop);
    }
    reason = StopReason::kConverged;
    message = fmt::format("pagmo {} ended its {} generations", display_, generations);
  }

  // Reason and message for one of Run's stops; `callback_message` is StopIfAsked's.
  void Explain(const Stop& stop, const std::string& callback_message) {
    reason = stop.reason;
    switch (stop.reason) {
      case StopReason::kBudget:
        if (run_.iteration == 0 && population_ > 1 && !DistributionBased(options_.algorithm)) {
          message = fmt::format(
              "the budget of {} experiments is spent before the initial population of {} was "
              "complete ({} evaluated); a smaller tuner.pagmo.population_size fits it",
              problem_.budget(), population_, run_.in_generation);
        } else {
          message = fmt::format("the budget of {} experiments is spent in generation {} ({} of "
                                "{} individuals evaluated){}",
                                problem_.budget(), run_.iteration, run_.in_generation,
                                run_.per_generation, RestartNote());
        }
        run_.ReportPartial();
        break;
      case StopReason::kCallback:
        message = callback_message;
        break;
      case StopReason::kIterations:
        message = fmt::format("reached max_iterations = {} generations{}", tune_.max_iterations,
                              RestartNote());
        break;
      default:
        message = fmt::format("pagmo {} stopped ({})", display_, ToString(stop.reason));
        break;
    }
  }

  const std::string& display() const { return display_; }

  StopReason reason = StopReason::kFailure;
  std::string message;

 private:
  GainVector UniformPoint() {
    const int n = static_cast<int>(run_.lo.size());
    GainVector x(n);
    for (int i = 0; i < n; ++i) x[i] = run_.lo[i] + run_.width[i] * rng_.Uniform();
    return x;
  }

  std::string RestartNote() const {
    return DistributionBased(options_.algorithm)
               ? fmt::format(" ({} IPOP restart{}, population {})", restarts_,
                             restarts_ == 1 ? "" : "s", population_)
               : std::string();
  }

  static unsigned PsoTopologyCode(PagmoTuner::PsoTopology topology) {
    switch (topology) {
      case PagmoTuner::PsoTopology::kGbest: return 1u;
      case PagmoTuner::PsoTopology::kLbest: return 2u;
      case PagmoTuner::PsoTopology::kVonNeumann: return 3u;
      case PagmoTuner::PsoTopology::kAdaptiveRandom: return 4u;
    }
    return 2u;
  }

  Run& run_;
  const PagmoTuner::Options& options_;
  const TuneOptions& tune_;
  Problem& problem_;
  const pagmo::problem prob_;
  Random rng_;
  int population_;
  int restarts_ = 0;
  const std::string display_;
};

}  // namespace

const std::vector<std::pair<std::string, PagmoTuner::Algorithm>>& PagmoTuner::Algorithms() {
  static const std::vector<std::pair<std::string, Algorithm>> algorithms = {
      {"pagmo-cmaes", Algorithm::kCmaes},
      {"pagmo-xnes", Algorithm::kXnes},
      {"pagmo-sade", Algorithm::kSade},
      {"pagmo-pso", Algorithm::kPso},
  };
  return algorithms;
}

std::optional<PagmoTuner::Algorithm> PagmoTuner::AlgorithmFromName(const std::string& name) {
  for (const auto& [n, a] : Algorithms()) {
    if (n == name) return a;
  }
  return std::nullopt;
}

std::string PagmoTuner::NameOf(Algorithm algorithm) {
  for (const auto& [n, a] : Algorithms()) {
    if (a == algorithm) return n;
  }
  return "pagmo-?";
}

int PagmoTuner::DefaultPopulationSize(Algorithm algorithm, int n) {
  const int hansen = 4 + static_cast<int>(std::floor(3.0 * std::log(static_cast<double>(n))));
  switch (algorithm) {
    case Algorithm::kCmaes: return std::max(hansen, MinimumPopulationSize(algorithm));
    case Algorithm::kXnes: return std::max(hansen, MinimumPopulationSize(algorithm));
    case Algorithm::kSade: return std::max(10, 5 * n);
    case Algorithm::kPso: return std::max(10, 5 * n);
  }
  return 10;
}

int PagmoTuner::MinimumPopulationSize(Algorithm algorithm) {
  switch (algorithm) {
    case Algorithm::kCmaes: return 5;  // pagmo::cmaes throws below
    case Algorithm::kXnes: return 4;   // pagmo::xnes throws below
    case Algorithm::kSade: return 7;   // pagmo::sade draws 7 distinct individuals
    case Algorithm::kPso: return 4;    // the lbest ring of 4 neighbours needs them
  }
  return 1;
}

bool PagmoTuner::Options::IsValid(std::string* error) const {
  auto bad = [error](const char* key, const std::string& value, const std::string& expected) {
    *error = fmt::format("tuner.pagmo.{} = {} is invalid: expected {}", key, value, expected);
    return false;
  };
  const int minimum = MinimumPopulationSize(algorithm);
  if ((population_size != 0 && population_size < minimum) || population_size > kMaxPopulationSize) {
    return bad("population_size", std::to_string(population_size),
               fmt::format("0 (the algorithm's rule) or an integer in [{}, {}] for {} (a "
                           "population is held in memory whole)",
                           minimum, kMaxPopulationSize, NameOf(algorithm)));
  }
  if (!(std::isfinite(sigma0) && sigma0 > 0 && sigma0 <= 1)) {
    return bad("sigma0", fmt::format("{}", sigma0), "a number in (0, 1]");
  }
  if (max_restarts < 0 || max_restarts > kMaxRestarts) {
    return bad("max_restarts", std::to_string(max_restarts),
               fmt::format("an integer in [0, {}]", kMaxRestarts));
  }
  if (!(std::isfinite(xtol) && xtol >= 0)) {
    return bad("xtol", fmt::format("{}", xtol), "a finite number >= 0");
  }
  if (!(std::isfinite(ftol) && ftol >= 0)) {
    return bad("ftol", fmt::format("{}", ftol), "a finite number >= 0");
  }
  return true;
}

PagmoTuner::PagmoTuner(const Options& options) : options_(options) {
  std::string error;
  if (!options_.IsValid(&error)) throw std::invalid_argument(error);
}

std::string PagmoTuner::name() const { return NameOf(options_.algorithm); }

void PagmoTuner::DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
                        TuneSummary* summary) {
  const GainBox& box = problem.box();
  const bool log = options_.log_gains;
  Run run;
  run.problem = &problem;
  run.options = &options;
  run.report = [&](const IterationInfo& info) {
    return StopIfAsked(options, info, summary, "generation", info.iteration);
  };
  run.log = log;
  run.lo = box.SearchLower(log);
  run.hi = box.SearchUpper(log);
  run.width = run.hi - run.lo;
  run.rho0 = rho0;
  run.xtol = options_.xtol;
  run.ftol = options_.ftol;
  run.x0 = box.ToSearch(rho0, log).cwiseMax(run.lo).cwiseMin(run.hi);
  run.recommend_mean = DistributionBased(options_.algorithm);

  Evolution evolution(run, options_, options);
  try {
    if (DistributionBased(options_.algorithm)) {
      evolution.EvolveDistribution();
    } else {
      evolution.EvolvePopulation();
    }
  } catch (const Stop& stop) {
    evolution.Explain(stop, summary->message);
  } catch (const std::exception& e) {
    evolution.reason = StopReason::kFailure;
    evolution.message = fmt::format("pagmo {} failed in generation {}: {}", evolution.display(),
                                    run.iteration, e.what());
  }

  summary->reason = evolution.reason;
  summary->message = evolution.message;
  summary->final_rho = run.has_best() ? run.best_rho() : rho0;
}

}  // namespace tunebench
