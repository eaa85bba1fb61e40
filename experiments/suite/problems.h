// The benchmark suite: named tuning problems, each in seeded instances, the way COCO/BBOB and
// IOHprofiler organise test functions.
//
// A problem = scenario + controller + gain space + cost (λ rule) + noise level + start box; an
// instance changes what a tuner cannot know in advance (the uncertainty draw, the task, the
// initial state, and a shift of the gain box in log space that moves the optimum relative to the
// box). Instance i of a problem is the same on every machine: it is a pure function of (problem
// name, i). Instance 1 of `paper` is the paper's exact set-up.
//
// Every instance is a Config, so everything else (experiments/setup, tuners, sweeps) needs no
// knowledge of the suite.
#pragma once

#include <string>
#include <vector>

#include "experiments/config/config.h"

namespace tunebench {

struct BenchmarkProblem {
  std::string name;         // "paper", "arc-noise-low", ...
  std::string base;         // the noise-free problem it is a noisy version of ("paper", ...)
  std::string description;  // one line
  int dimension = 0;        // number of tuned gains
  // Measurement noise, one σ for every instance, in physical units: σ on each constraint
  // error y [rad] and on its rate ẏ [rad/s]. Chosen once as noise_fraction × RMS(y) of instance
  // 1 at its ρ0, rounded to two digits (a test recomputes it); 0: noise-free.
  double noise_fraction = 0;
  double noise_sigma = 0;
  // Declared (in its name, "-bound", and description): some coordinate of ρ* lies on a bound in
  // many instances, so the problem also tests bound handling (docs/tuners.md#interior-optima).
  bool optimum_on_bound = false;
};

// Every problem of the suite, in a fixed order (noise-free problems first).
const std::vector<BenchmarkProblem>& BenchmarkProblems();
// Throws ConfigError naming the unknown name and listing the known ones.
const BenchmarkProblem& FindProblem(const std::string& name);
// A problem's stable number (IOHprofiler's funcId): its place in BenchmarkProblems(), from 1;
// problems are only ever appended, so an id never changes. 0 for the configuration's own problem.
int ProblemId(const std::string& name);

// The noise-free configuration of instance `instance` (>= 1) of a problem: noise is added by
// InstanceConfig. λ is calibrated on instance 1 (noise-free) and fixed for every instance.
Config BaseInstanceConfig(const BenchmarkProblem& problem, int instance);
// The instance as tuners meet it: with the problem's noise (its fixed σ) and λ fixed to the
// problem's calibration. `lambda` < 0 computes it (one experiment).
Config InstanceConfig(const BenchmarkProblem& problem, int instance, double lambda = -1);
// λ of a problem: calibrated once on instance 1, noise-free (docs/cost.md#calibrating-lambda).
double ProblemLambda(const BenchmarkProblem& problem);

// Named suites: "default" (every problem, instances 1–5, budget 50 × dimension), "quick" (the
// noise-free problems, instance 1: a smoke test), "paper" (the paper's problem and its noisy
// versions, instances 1–5).
struct SuiteSelection {
  std::vector<std::string> problems;
  std::vector<int> instances;
  int repetitions = 0, budget = 0;  // the suite's own (used unless --repetitions / --budget)
  // > 0: each problem's budget is this × its dimension (COCO scales budgets with the
  // dimension); `budget` then is the largest, for the tables' columns.
  int budget_per_gain = 0;
};
SuiteSelection FindSuite(const std::string& name);
std::vector<std::string> SuiteNames();
// "1-5", "1,3,7", "2" → instances (each >= 1, at most 1000); ConfigError otherwise.
std::vector<int> ParseInstances(const std::string& text);

}  // namespace tunebench
