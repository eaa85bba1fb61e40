// The tuning problem: the only door through which a tuner gets data.
//
// A tuner may run an experiment at gains ρ (optionally with a reference sequence injected) and
// read its trace, compute J and its residuals from a trace, and read the gain box. The Problem
// counts every experiment, refuses the first one over budget, remembers the best ρ and J seen,
// and reports every experiment to its observers. Tuners get a Problem&, never the Experiment, so
// counting cannot be bypassed.
#pragma once

#include <limits>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lib/sim/cost.h"
#include "lib/sim/experiment.h"
#include "lib/sim/trace.h"

namespace tunebench {

// The box the gains live in (docs/ift.md: kP ∈ [1, 1000], kD ∈ [0.01, 100] by default), with the
// gains' names and scales. Tuners that search "log gains" search log ρ_i for the gains of log
// scale and ρ_i itself for the others, through ToSearch/FromSearch.
struct GainBox {
  GainVector lower, upper;
  std::vector<std::string> names;  // empty: "rho_1", "rho_2", …
  std::vector<bool> log_scale;     // empty: every gain has log scale

  static GainBox PaperDefault();   // [kp, kd] in [1, 1000] × [0.01, 100]
  int size() const { return static_cast<int>(lower.size()); }
  std::string name(int i) const;
  bool all_log() const;
  bool is_log(int i) const { return log_scale.empty() || log_scale[static_cast<std::size_t>(i)]; }
  GainVector Project(const GainVector& rho) const { return rho.cwiseMax(lower).cwiseMin(upper); }
  bool Contains(const GainVector& rho) const;
  // Names the entry, its bounds and what was expected; log-scale gains need lower > 0.
  bool IsValid(std::string* error) const;

  // Search coordinates x of ρ: x_i = log ρ_i for log-scale gains when `log`, else ρ_i.
  GainVector ToSearch(const GainVector& rho, bool log) const;
  // ρ of search coordinates, projected onto the box (exp(log upper) may round just above it).
  GainVector FromSearch(const GainVector& x, bool log) const;
  GainVector SearchLower(bool log) const { return ToSearch(lower, log); }
  GainVector SearchUpper(bool log) const { return ToSearch(upper, log); }
  // The gains of ρ within `fraction` of the box's width (in log space for log-scale gains) of a
  // bound, as "name at its lower bound 1" — a tuned result there may want a wider box.
  std::vector<std::string> NearBounds(const GainVector& rho, double fraction = 0.01) const;
};

// What produces a trace from ρ: the simulated closed loop, or a test stand-in.
class ExperimentRunner {
 public:
  virtual ~ExperimentRunner() = default;
  virtual int num_samples() const = 0;  // N
  virtual int num_outputs() const = 0;  // h: columns of y and w
  virtual double sample_time() const = 0;
  // True when experiments carry measurement noise (IFT then needs its third experiment).
  virtual bool noisy() const { return false; }
  // The standard deviation σ1 of the noise on each measured output sample (what a sensor's data
  // sheet gives), 0 when noise-free. Noise-aware tuners size difference steps and tolerances by
  // it (docs/tuners.md, "Noise").
  virtual double output_noise_sigma() const { return 0.0; }
  // Must not throw for valid inputs; failures go in trace->status.
  virtual void Run(const ExperimentInput& input, Trace* trace) const = 0;
};

// The simulated closed loop of lib/.
std::shared_ptr<const ExperimentRunner> MakeSimulatedRunner(std::shared_ptr<const Experiment> e);

// One experiment as observers see it.
struct ExperimentRecord {
  int index = 0;                 // 0-based count of experiments in this problem
  GainVector rho;
  bool injected = false;         // a reference was injected (J is then not J(ρ))
  bool ok = true;                // completed
  double J = 0.0;                // +∞ when not completed
  CostParts parts;
  double best_J = 0.0;           // best J(ρ) of un-injected experiments so far
  std::string message;           // status message when not completed
};

class ExperimentObserver {
 public:
  virtual ~ExperimentObserver() = default;
  virtual void OnExperiment(const ExperimentRecord& record) = 0;
  // The tuner's recommendation changed: the gains it would hand over now (Problem::Recommend).
  virtual void OnRecommendation(const GainVector& /*rho*/) {}
};

class Problem {
 public:
  // `budget` is the number of experiments allowed (>= 1).
  Problem(std::shared_ptr<const ExperimentRunner> runner, double lambda, GainBox box, int budget);

  // Runs one experiment at ρ (which must lie in the box) with r = 0 or the given N × h reference.
  // Returns false without running when the budget is spent; otherwise fills *trace (which may
  // report a failed run: J is then +∞).
  bool Run(const GainVector& rho, Trace* trace, const Eigen::MatrixXd* reference = nullptr);

  // J and residuals of a trace (docs/cost.md) with this problem's λ.
  double Cost(const Trace& trace) const { return ComputeCost(trace, lambda_); }
  CostParts Parts(const Trace& trace) const { return ComputeCostParts(trace); }
  void Residuals(const Trace& trace, Eigen::VectorXd* e) const {
    ComputeResiduals(trace, lambda_, e);
  }

  const GainBox& box() const { return box_; }
  double lambda() const { return lambda_; }
  int num_samples() const { return runner_->num_samples(); }
  int num_outputs() const { return runner_->num_outputs(); }
  double sample_time() const { return runner_->sample_time(); }
  bool noisy() const { return runner_->noisy(); }  // the runner knows, not the caller
  double output_noise_sigma() const { return runner_->output_noise_sigma(); }
  // The noise of a measured J relative to J, from σ = output_noise_sigma() and a trace at the
  // gains of interest: the tracking part Σ ỹ²/N has standard deviation ≈ 2σ‖y‖/N, so relative
  // ≈ 2σ / (RMS(ỹ) √(N h)) — first order, the effort part's noise left out (docs/tuners.md,
  // "Noise"). 0 when noise-free or the trace is empty.
  double RelativeCostNoise(const Trace& trace) const;

  int budget() const { return budget_; }
  int experiments_used() const { return used_; }
  int experiments_left() const { return budget_ - used_; }
  // Lowers (never raises) the budget; tuners' options may ask for less than the problem allows.
  void LimitBudget(int budget);

  const GainVector& best_rho() const { return best_rho_; }
  double best_J() const { return best_J_; }

  // The tuner's recommendation: the point it would hand over now (its iterate for IFT, SPSA
  // and Ceres, the distribution mean for CMA-ES and xNES, the GP's posterior-mean minimiser for
  // BO). Tuners call Recommend whenever it changes (projected onto the box; observers are told).
  // A tuner that never calls it recommends its best measured point, best_rho() — the incumbent
  // of NLopt, random search, DE and PSO.
  void Recommend(const GainVector& rho);
  bool has_recommendation() const { return recommended_.size() > 0; }
  const GainVector& recommendation() const { return has_recommendation() ? recommended_ : best_rho_; }

  void AddObserver(ExperimentObserver* observer) { observers_.push_back(observer); }  // not owned

  // ---- Batched experiments (tuners/batch.h) ----------------------------------------------------
  // Runs one experiment (r = 0) at each ρ of `rhos`, spread over `threads` workers (1: one after
  // the other in this thread; 0: every core), with the effect of calling
  // Run(rhos[i], &(*traces)[i]) for i = 0, 1, … in order: experiment i takes noise stream
  // experiments_used() + i, and is counted, updates the best ρ and J and is reported to the
  // observers in input order — so budgets, observers and results do not depend on `threads`.
  // Runs as many as the budget allows (the first experiments_left()) and returns how many ran;
  // traces->size() becomes that number, each a kTuning trace (y, w, τ). Throws
  // std::invalid_argument, before running any, when a ρ lies outside the box. threads = 1 runs
  // and reports each experiment before the next, exactly as Run does. Otherwise all run first,
  // concurrently, then are reported: the simulated runners are safe to call so (Experiment::Run
  // is); a runner with per-call state, such as compare's GradingRunner (its observer reads the
  // last experiment's clean J), needs threads = 1.
  int RunBatch(const std::vector<GainVector>& rhos, std::vector<Trace>* traces, int threads);
  // The same over batch_threads() workers: what tuners call (tuners/batch.h, BatchedPoints).
  int RunBatch(const std::vector<GainVector>& rhos, std::vector<Trace>* traces) {
    return RunBatch(rhos, traces, batch_threads_);
  }
  // Workers for a tuner's batches (0: every core). 1 by default, which keeps a tuner's runs
  // exactly a sequence of Run calls; a study running one tuning run at a time (`tunebench tune`)
  // raises it, while compare and sweeps keep 1 and run whole tuning runs in parallel instead.
  // Results do not depend on it (RunBatch above).
  void set_batch_threads(int threads);
  int batch_threads() const { return batch_threads_; }

 private:
  // Counts the experiment just run at ρ, updates the best ρ and J (not for injected
  // references) and tells the observers: the one bookkeeping of Run and RunBatch.
  void Record(const GainVector& rho, bool injected, const Trace& trace);

  std::shared_ptr<const ExperimentRunner> runner_;
  double lambda_;
  GainBox box_;
  int budget_;
  int used_ = 0;
  int batch_threads_ = 1;
  GainVector best_rho_;
  GainVector recommended_;  // empty until the tuner recommends
  double best_J_ = std::numeric_limits<double>::infinity();
  std::vector<ExperimentObserver*> observers_;
};

}  // namespace tunebench
