// Known test functions behind the counted Problem: a stand-in ExperimentRunner whose one-sample
// trace makes J(ρ) = J* + f(ρ) exactly, so tuners can be checked against known minima.
//
//   y = √(2 (0.05 + f(ρ))), w = √(2 · kEffort), λ = kLambda  ⇒  J = 0.05 + f(ρ) + λ kEffort,
//
// with f ≥ 0 and f(ρ*) = 0 at ρ* = [30, 2] (inside the paper's box, away from its bounds):
//   LogQuadratic: ½ uᵀQu, u = log ρ − log ρ*, Q = R(30°) diag(1, 10) R(30°)ᵀ (condition 10);
//   LogRosenbrock: (1 − a)² + 100 (b − a²)², a = u_0 + 1, b = u_1 + 1 (minimum at u = 0).
// Shared by the baseline, pagmo and BO tuner tests.
#pragma once

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

#include "lib/core/random.h"
#include "tuners/problem.h"

namespace tunebench::testing {

inline constexpr double kLambda = 0.5;
inline constexpr double kEffort = 0.1;                      // f_effort, constant
inline constexpr double kJStar = 0.05 + kLambda * kEffort;  // J at ρ*

inline GainVector Rho(double kp, double kd) {
  GainVector rho(2);
  rho << kp, kd;
  return rho;
}
inline const GainVector kRhoStar = Rho(30.0, 2.0);
inline const GainVector kRho0 = Rho(5.0, 0.2);

inline double LogQuadratic(const GainVector& rho) {
  const double c = std::cos(std::numbers::pi / 6), s = std::sin(std::numbers::pi / 6);
  const double u0 = std::log(rho[0] / kRhoStar[0]), u1 = std::log(rho[1] / kRhoStar[1]);
  const double v0 = c * u0 + s * u1, v1 = -s * u0 + c * u1;
  return 0.5 * (v0 * v0 + 10.0 * v1 * v1);
}

inline double LogRosenbrock(const GainVector& rho) {
  const double a = std::log(rho[0] / kRhoStar[0]) + 1.0;
  const double b = std::log(rho[1] / kRhoStar[1]) + 1.0;
  return (1.0 - a) * (1.0 - a) + 100.0 * (b - a * a) * (b - a * a);
}

// The names the tuner tests use (each says `using namespace testing;`).
inline constexpr auto Quadratic = LogQuadratic;
inline constexpr auto Rosenbrock = LogRosenbrock;

// ‖log ρ − log ρ*‖∞: how far (in natural-log units) a result is from the minimum.
inline double LogError(const GainVector& rho) {
  return (rho.array().log() - kRhoStar.array().log()).abs().maxCoeff();
}

class FunctionRunner final : public ExperimentRunner {
 public:
  // `noise` > 0: the tracking part is multiplied by max(0, 1 + noise·g), g Gaussian from the
  // experiment's own stream (so the Problem's experiment index decides it).
  explicit FunctionRunner(std::function<double(const GainVector&)> excess, double noise = 0.0)
      : excess_(std::move(excess)), noise_(noise) {}
  // `diverges(ρ)`: report a diverged run there; `throws(ρ)`: throw there (a broken runner).
  std::function<bool(const GainVector&)> diverges = [](const GainVector&) { return false; };
  std::function<bool(const GainVector&)> throws = [](const GainVector&) { return false; };

  int num_samples() const override { return 1; }
  int num_outputs() const override { return 1; }
  double sample_time() const override { return 1.0; }
  bool noisy() const override { return noise_ > 0; }
  void Run(const ExperimentInput& input, Trace* trace) const override {
    const GainVector& rho = input.gains;
    if (throws(rho)) {
      throw std::runtime_error(fmt::format("test runner exploded at kP = {}", rho[0]));
    }
    trace->Resize(1, 1, 1, 1);
    trace->sample_time = 1.0;
    trace->num_samples = 1;
    trace->status = ExperimentStatus{};
    trace->status.q = PositionVector::Zero(1);
    trace->status.qdot = PositionVector::Zero(1);
    trace->t.setZero();
    trace->q.setZero();
    trace->qdot.setZero();
    trace->tau.setZero();
    trace->mu1.setZero();
    trace->mu2.setZero();
    trace->ydot.setZero();
    trace->r.setZero();
    if (diverges(rho)) {
      trace->num_recorded = 0;
      trace->status.outcome = ExperimentOutcome::kDiverged;
      trace->status.message = "test runner: diverged";
      trace->y.setConstant(std::numeric_limits<double>::quiet_NaN());
      trace->w.setConstant(std::numeric_limits<double>::quiet_NaN());
      return;
    }
    double factor = 1.0;
    if (noise_ > 0) {
      Random rng(StreamSeed(1, input.experiment_index));
      factor = std::max(0.0, 1.0 + noise_ * rng.Gaussian());
    }
    trace->num_recorded = 1;
    trace->y(0, 0) = std::sqrt(2.0 * (0.05 + excess_(rho)) * factor);
    trace->w(0, 0) = std::sqrt(2.0 * kEffort);
  }

 private:
  std::function<double(const GainVector&)> excess_;
  double noise_;
};

}  // namespace tunebench::testing
