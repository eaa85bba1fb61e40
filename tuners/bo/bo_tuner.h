// Bayesian optimisation (docs/tuners.md): a Gaussian-process surrogate of the cost over the
// search coordinates, one experiment per iteration at the maximiser of an acquisition function.
// Name "bo".
//
// Coordinates: x = log ρ for log-scale gains (GainBox::ToSearch with log_gains), ρ for the
// others; the GP sees u = (x − SearchLower)/(SearchUpper − SearchLower) ∈ [0, 1]ⁿ.
//
// Output: y = log J (log_cost, the default): J spans decades over the box (docs/cost.md), and a
// stationary GP models log J far better than J; the acquisition is then computed on log J, and
// since log is monotone the minimiser is the same. y = J when !log_cost. The price: near a
// minimum J* ≪ J's range, log J is a narrow funnel, so the fitted length scales are short.
//
// Surrogate (tuners/bo/gaussian_process.h): Matérn 5/2 with one length scale per gain, signal
// variance and noise variance, on outputs scaled by their standard deviation and centred on
// their maximum: the prior mean far from the data is the worst y observed. With the usual
// centring on the mean, EI kept sampling unexplored corners (the prior there promises the
// average). Measured on the quadratic of tests/bo_tuner_test.cc (10 seeds, 60 experiments, EI),
// centring on the maximum instead of the mean took the best point's log ρ error from median
// 5.9e-3 (worst 3.7e-2) to 1.2e-3 (worst 6.1e-3), and with runs failing for kP > 200 from
// 3.2e-3 – 2.3e-2 (6–10 failed runs) to 2.6e-4 – 4.7e-3 (4–7 failed runs).
// Hyper-parameters are fitted by maximising the log marginal likelihood (NLopt LD_LBFGS,
// analytic gradients) from the previous fit (a warm start, which carries the best optimum
// forward) and hyper_starts seeded random starts: before every proposal up to 50 observations;
// beyond, when the data have grown by 10 % since the last fit (warm start alone) or by 50 % since
// the last random starts, θ kept in between — each likelihood evaluation costs O(n³), and
// refitting at every one of 300 observations took 20 s of a 300-experiment run. The noise variance is learned, floored at noise_floor, when the
// Problem is noisy (Problem::noisy()); otherwise it is fixed at noiseless_variance, a nugget
// (both in standardised units).
//
// Design: ρ0 plus a Latin hypercube of initial_points − 1 points (the best of 20 seeded
// hypercubes by their smallest distance to each other and to ρ0), initial_points = 0 meaning
// max(2n + 1, 5). Then, per iteration, the acquisition — expected improvement (default) or the
// lower confidence bound μ − κσ — is maximised over the unit cube: it is evaluated on
// `candidates` seeded uniform points plus local perturbations of the incumbent (σ = 0.1, 0.01,
// 0.001), and NLopt LD_LBFGS (analytic gradients; log EI for EI) polishes the best
// acquisition_starts of them; the best point found is the next experiment.
// EI(x) = E[max(y* − ξ s_y − f(x), 0)]: y* is the best observed y (noise-free) or the lowest
// posterior mean at an observed point (noisy); ξ = xi in output standard deviations s_y.
//
// Failed experiments (J = +∞) are crash constraints by imputation: each enters the GP at the
// worst finite y observed plus crash_margin × (range of finite y) (range 1 when there is only one
// finite value), recomputed at every refit; the surrogate then rises towards the failed region
// and the acquisition turns away from it without a second model. The default margin 0 makes a
// failed run exactly as bad as the worst successful one (and as the prior mean far from data):
// a positive margin builds a cliff at the region's edge that shortens the fitted length scales
// everywhere (on the quadratic with runs failing for kP > 200, 10 seeds, 60 experiments: best
// log-error 2.6e-4 – 4.7e-3 with margin 0, 1.9e-3 – 2.4e-2 with 0.3, 1.4e-2 – 8.8e-2 with 1;
// the number of failed runs, 4–7, hardly changes). While no experiment has succeeded the next
// point is uniform in the box.
//
// One IterationInfo per experiment: iteration i = experiment i (0 = ρ0), with its ρ and
// measured J (as random search reports its samples). Budget-driven: the run ends when the
// Problem refuses an experiment (kBudget), a callback stops it, or after
// TuneOptions::max_iterations iterations. final_rho: the Problem's best when noise-free; under
// noise, the observed point with the lowest posterior mean (the best measurement is biased low).
// Determinism: every draw (design, hyper-parameter starts, candidates) comes from tunebench's
// Random on StreamSeed(TuneOptions::seed, ·); NLopt's LBFGS is deterministic.
#pragma once

#include <algorithm>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lib/core/random.h"
#include "tuners/bo/gaussian_process.h"
#include "tuners/tuner.h"

namespace tunebench {

class BoTuner final : public Tuner {
 public:
  enum class Acquisition { kExpectedImprovement, kLowerConfidenceBound };

  struct Options {
    static constexpr int kMaxInitialPoints = 10000;
    static constexpr int kMaxCandidates = 1000000;
    static constexpr int kMaxAcquisitionStarts = 1000;
    static constexpr int kMaxHyperStarts = 1000;
    int initial_points = 0;  // design size including ρ0; 0 = max(2n + 1, 5); >= 1
    Acquisition acquisition = Acquisition::kExpectedImprovement;
    double xi = 0.0;     // EI margin ξ in output standard deviations, >= 0
    double kappa = 2.0;  // LCB: minimise μ − κσ, κ >= 0
    int candidates = 1000;        // uniform acquisition candidates per iteration, >= 1
    int acquisition_starts = 5;   // best candidates polished by LBFGS, >= 0
    int hyper_starts = 2;         // random starts of each hyper-parameter fit, >= 0
    bool log_cost = true;         // model y = log J (else y = J)
    double noise_floor = 1e-6;    // noisy problems: lower bound of the learned noise variance
    double noiseless_variance = 1e-8;  // noise-free problems: the fixed noise variance (nugget)
    double crash_margin = 0.0;    // failed runs enter at worst y + crash_margin × range, >= 0
    bool log_gains = true;        // search log ρ for log-scale gains
    bool IsValid(std::string* error) const;

    // Every option once (key, field, documentation).
    template <class Visitor>
    void VisitFields(Visitor& v) {
      v.Field("initial_points", &initial_points,
              "Latin-hypercube design size including ρ0; 0 = max(2n + 1, 5)");
      v.Choice("acquisition", &acquisition,
               {{"ei", Acquisition::kExpectedImprovement},
                {"lcb", Acquisition::kLowerConfidenceBound}},
               "\"ei\" (expected improvement) or \"lcb\" (μ − κσ)");
      v.Field("xi", &xi, "EI margin in output standard deviations, >= 0");
      v.Field("kappa", &kappa, "LCB κ >= 0");
      v.Field("candidates", &candidates, "random acquisition candidates per iteration, >= 1");
      v.Field("acquisition_starts", &acquisition_starts,
              "best candidates polished by LBFGS, >= 0");
      v.Field("hyper_starts", &hyper_starts,
              "random starts of each GP hyper-parameter fit (plus the previous fit), >= 0");
      v.Field("log_cost", &log_cost, "model log J (J spans decades); false: J");
      v.Field("noise_floor", &noise_floor,
              "noisy problems: lower bound of the learned noise variance (standardised), > 0");
      v.Field("noiseless_variance", &noiseless_variance,
              "noise-free problems: fixed noise variance (standardised), > 0");
      v.Field("crash_margin", &crash_margin,
              "failed runs enter the GP at worst y + margin × range of y, >= 0");
      v.Field("log_gains", &log_gains, "search log ρ in the log box (log-scale gains)");
    }
  };

  explicit BoTuner(const Options& options);  // throws std::invalid_argument
  BoTuner() : BoTuner(Options{}) {}
  std::string name() const override { return "bo"; }
  const Options& options() const { return options_; }
  // initial_points = 0's rule for n gains.
  static int DefaultInitialPoints(int n) { return std::max(2 * n + 1, 5); }

 protected:
  void DoTune(Problem& problem, const GainVector& rho0, const TuneOptions& options,
              TuneSummary* summary) override;

 private:
  Options options_;
};

// The model and the proposal step of BoTuner on the unit cube, without the Problem: observations
// in, the next point out. Public for the benchmark (bench/bo_benchmark.cc) and the tests.
class BayesianOptimizer {
 public:
  BayesianOptimizer(const BoTuner::Options& options, int dim, bool noisy, std::uint64_t seed);

  // An observation at u ∈ [0, 1]ⁿ; J = +∞ for a failed experiment.
  void Add(const Eigen::VectorXd& u, double J);
  int size() const { return static_cast<int>(J_.size()); }
  int dim() const { return dim_; }

  // Refits the GP to every observation and returns the maximiser of the acquisition in the unit
  // cube (uniform in the cube while no observation is finite).
  Eigen::VectorXd Propose();

  // ρ0's u, then points − 1 Latin-hypercube points: the best of 20 by their smallest pairwise
  // distance (ρ0 included).
  std::vector<Eigen::VectorXd> InitialDesign(const Eigen::VectorXd& u0, int points);

  // The observed finite point with the lowest posterior mean (refits when needed); −1 if none.
  int BestPosteriorIndex();
  // The minimiser of the GP's posterior mean over the unit box (the recommendation): L-BFGS
  // from the three observations of lowest posterior mean, the best kept. Fits the GP first.
  // Empty when nothing finite was observed.
  Eigen::VectorXd MinimizePosteriorMean();
  const Eigen::VectorXd& point(int i) const { return U_[static_cast<std::size_t>(i)]; }

  const GaussianProcess& gp() const { return gp_; }
  // How many hyper-parameter fits have run (the schedule in bo_tuner.cc decides when).
  int hyperparameter_fits() const { return hyperparameter_fits_; }
  // The acquisition (to maximise: log EI, or −(μ − κσ)) at u with its gradient, after
  // Propose() fitted the GP.
  double Acquisition(const Eigen::VectorXd& u, Eigen::VectorXd* gradient) const;

 private:
  struct CandidateSet;  // candidates with their acquisition, solved lazily (bo_tuner.cc)
  // Propose's steps: the candidates (uniform, and around the incumbent; drawn from rng_), the
  // L-BFGS polish of the best of them, and whether u repeats an observation.
  std::vector<Eigen::VectorXd> DrawCandidates(const Eigen::VectorXd& incumbent);
  Eigen::VectorXd PolishBest(const CandidateSet& candidates,
                             const std::vector<std::size_t>& order) const;
  bool Observed(const Eigen::VectorXd& u) const;

  // The acquisition from the posterior mean and variance (and their gradients when given).
  double AcquisitionValue(double mu, double var, const Eigen::VectorXd* dmu,
                          const Eigen::VectorXd* dvar, Eigen::VectorXd* gradient) const;
  void Fit();  // SetData with imputed crashes, then the hyper-parameter fit
  Eigen::VectorXd Targets() const;

  BoTuner::Options options_;
  int dim_;
  bool noisy_;
  Random rng_;
  GaussianProcess gp_;
  std::vector<Eigen::VectorXd> U_;
  std::vector<double> J_;
  int fitted_size_ = -1;  // observations in the current fit
  int last_fit_size_ = 0;      // observations when the hyper-parameters were last fitted
  int last_restart_size_ = 0;  // ... with random starts
  int hyperparameter_fits_ = 0;
  double incumbent_ = 0.0;  // y* of EI
};

}  // namespace tunebench
