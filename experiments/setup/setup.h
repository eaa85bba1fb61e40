// The one builder: a validated Config becomes everything a command or study needs — scenario,
// controller (by controller.kind), experiments with and without noise, runners in the tuned
// gains' coordinates, λ (resolved once, noise-free), the gain space, ρ0 and a ready Problem.
//
//   const StudySetup setup = BuildSetup(config);
//   Problem problem = setup.MakeProblem(config.tuner.budget);
//   tuner->Tune(problem, setup.gains.initial, options);
//
// No other file constructs a component or resolves λ, so every command honours every key the
// same way. The components come from their registries (lib/components/components.h,
// tuners/registry.h): adding one touches nothing here.
#pragma once

#include <cmath>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "experiments/config/config.h"
#include "lib/control/controller.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "tuners/problem.h"
#include "tuners/tuner.h"

namespace tunebench {

// λ of the criterion: the configured number, or the calibrated value.
struct LambdaChoice {
  double value = 0.0;
  bool calibrated = false;
  double tracking = 0.0, effort = 0.0;  // parts of J at the calibration gains (when calibrated)
  std::string how;                      // one sentence for reports
};

// The gains a tuner works on: a subset of the controller's, in the controller's order, with the
// box, scales, ρ0 and the start box of random starts. The untuned gains keep their values.
struct GainSpace {
  std::vector<std::string> names;  // tuned gains
  std::vector<std::string> units;
  GainBox box;                     // with names and scales
  GainVector initial;              // ρ0
  GainBox start;                   // random starts: log-uniform (log scale) or uniform in it
  std::vector<int> index;          // tuned gain i is the controller's gain index[i]
  GainVector all_gains;            // the controller's gains when nothing is tuned

  int size() const { return static_cast<int>(names.size()); }
  // The controller's full gain vector for tuned gains ρ.
  GainVector Full(const GainVector& tuned) const;
  // A random start in the start box from a uniform generator (one draw per gain, in order).
  template <class Rng>
  GainVector DrawStart(Rng& rng) const;
};

struct StudySetup {
  Config config;  // the validated configuration the rest was built from
  Scenario scenario;
  std::shared_ptr<const Controller> controller;
  SimulationOptions simulation;                          // with the configured noise
  std::shared_ptr<const Experiment> experiment;          // configured noise
  std::shared_ptr<const Experiment> clean_experiment;    // the same without noise
  std::shared_ptr<const ExperimentRunner> runner;        // tuned gains → experiment
  std::shared_ptr<const ExperimentRunner> clean_runner;  // tuned gains → noise-free experiment
  LambdaChoice lambda;
  GainSpace gains;

  bool noisy() const { return simulation.noise.enabled(); }
  // A counted problem on `runner` (noisy exactly when the runner is) with λ and the gain box.
  Problem MakeProblem(int budget) const;
  // The runner with another noise seed (independent repetitions of a noisy study).
  std::shared_ptr<const ExperimentRunner> RunnerWithNoiseSeed(std::uint64_t seed) const;
  // A noise-free experiment at tuned gains ρ (ρ0 when empty).
  Trace RunClean(const GainVector& tuned = GainVector()) const;
  // J(ρ) of a noise-free experiment: what benchmarks grade; +∞ when it did not complete.
  double CleanJ(const GainVector& tuned) const;
};

// Everything but the experiments: scenario, controller and gain space; throws ConfigError
// naming the key, the value and what was expected. Cheap: study files check every run with it.
void CheckSetup(const Config& config);
StudySetup BuildSetup(const Config& config);

// The pieces, for the few callers that need one alone.
Scenario BuildScenario(const Config& config);
SimulationOptions BuildSimulationOptions(const Config& config);
std::shared_ptr<const Controller> BuildController(const Config& config, const Scenario& scenario);
GainSpace BuildGainSpace(const Config& config, const Controller& controller);
// The tuner `name` with its table's options from `config` (ConfigError naming the key when they
// are invalid; `key` is where the name came from, for the message of an unknown one);
// MakeTunerFor also checks that it accepts the gain space (dimension, names).
std::unique_ptr<Tuner> MakeTuner(const std::string& name, const Config& config,
                                 const std::string& key = "tuner.kind");
std::unique_ptr<Tuner> MakeTunerFor(const std::string& name, const Config& config, const GainBox& box,
                                    const std::string& key = "tuner.kind");
// cost.lambda, or the calibrated value from one noise-free experiment of the paper's robust
// controller at cost.calibration_gains (the criterion is the scenario's, whatever is tuned).
LambdaChoice ResolveLambda(const Config& config);

template <class Rng>
GainVector GainSpace::DrawStart(Rng& rng) const {
  GainVector rho(size());
  for (int i = 0; i < size(); ++i) {
    const bool log = start.is_log(i);
    const double lo = log ? std::log(start.lower[i]) : start.lower[i];
    const double hi = log ? std::log(start.upper[i]) : start.upper[i];
    const double x = rng.Uniform(lo, hi);
    rho[i] = log ? std::exp(x) : x;
  }
  return box.Project(rho);
}

}  // namespace tunebench
