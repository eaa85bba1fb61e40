// Bayesian optimisation (tuners/bo/): the Gaussian process against closed-form posteriors and
// finite differences, and BoTuner on known functions of log ρ through the counted Problem.
//
// The ExperimentRunner stand-in follows baseline_tuners_test.cc: a one-sample trace with
// y(0) = √(2 f(ρ)) and w(0) = √(2 f_effort), so J = f(ρ) + λ f_effort, with u = log ρ − log ρ*,
// ρ* = [30, 2]:
//   quadratic:  f = 0.05 + ½ uᵀ Q u, Q = R(30°) diag(1, 10) R(30°)ᵀ;
//   Rosenbrock: f = 0.05 + (1 − a)² + 100 (b − a²)², a = u_0 + 1, b = u_1 + 1.
// J* = 0.1 at ρ* for both. `noise` > 0 multiplies y² by (1 + noise · ε), ε ~ N(0, 1) drawn from
// stream (1, experiment index), and makes the runner report noisy().
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstdio>
#include <functional>
#include <limits>
#include <memory>
#include <numbers>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <Eigen/Dense>
#include <fmt/format.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "lib/core/random.h"
#include "tuners/bo/bo_tuner.h"
#include "tuners/bo/gaussian_process.h"
#include "tests/function_runner.h"
#include "tuners/problem.h"

namespace tunebench {
namespace {

// ---------------------------------------------------------------------------------------------
// The Gaussian process.

// Matérn 5/2 written out again, independently of GaussianProcess::Matern52.
double M52(double r) {
  const double a = std::sqrt(5.0) * r;
  return (1.0 + a + a * a / 3.0) * std::exp(-a);
}

Eigen::VectorXd Theta(const std::vector<double>& length_scales, double s2, double noise) {
  Eigen::VectorXd t(static_cast<int>(length_scales.size()) + 2);
  for (std::size_t i = 0; i < length_scales.size(); ++i) {
    t[static_cast<int>(i)] = std::log(length_scales[i]);
  }
  t[t.size() - 2] = std::log(s2);
  t[t.size() - 1] = std::log(noise);
  return t;
}

GaussianProcess::Options Raw() {
  GaussianProcess::Options o;
  o.standardize = false;
  return o;
}

// Two points in 1-D, everything by hand: K = [[a, c], [c, a]], K⁻¹ = [[a, −c], [−c, a]] / det.
TEST(GaussianProcess, MatchesTheClosedFormPosteriorOnTwoPoints) {
  const double x1 = 0.2, x2 = 0.7, y1 = 1.0, y2 = -0.5;
  const double ell = 0.4, s2 = 1.5, noise = 0.01;
  GaussianProcess gp(1, Raw());
  Eigen::MatrixXd X(1, 2);
  X << x1, x2;
  Eigen::VectorXd y(2);
  y << y1, y2;
  gp.SetData(X, y);
  gp.SetHyperparameters(Theta({ell}, s2, noise));
  EXPECT_DOUBLE_EQ(gp.jitter(), 0.0);

  const double a = s2 + noise, c = s2 * M52(std::abs(x1 - x2) / ell);
  const double det = a * a - c * c;
  for (double xs : {0.4, 0.0, 0.2, 1.3}) {
    const double k1 = s2 * M52(std::abs(xs - x1) / ell), k2 = s2 * M52(std::abs(xs - x2) / ell);
    const double w1 = (a * k1 - c * k2) / det, w2 = (a * k2 - c * k1) / det;  // K⁻¹ k*
    const double mean = w1 * y1 + w2 * y2;
    const double variance = s2 - (w1 * k1 + w2 * k2);
    double m = 0.0, v = 0.0;
    Eigen::VectorXd x(1);
    x << xs;
    gp.Predict(x, &m, &v);
    EXPECT_NEAR(m, mean, 1e-13) << "x* = " << xs;
    EXPECT_NEAR(v, variance, 1e-13) << "x* = " << xs;
  }
  // log p(y) = −½ yᵀK⁻¹y − ½ log det K − log 2π.
  const double quad = (a * y1 * y1 - 2.0 * c * y1 * y2 + a * y2 * y2) / det;
  const double lml = -0.5 * quad - 0.5 * std::log(det) - std::log(2.0 * std::numbers::pi);
  EXPECT_NEAR(gp.LogMarginalLikelihood(gp.hyperparameters(), nullptr), lml, 1e-13);
}

// Three points in 2-D with standardised outputs, against the textbook formulas evaluated with a
// dense inverse: mean = ȳ + s_y k*ᵀ K⁻¹ z, variance = s_y² (s² − k*ᵀ K⁻¹ k*).
TEST(GaussianProcess, MatchesTheClosedFormPosteriorOnThreeStandardisedPoints) {
  Eigen::MatrixXd X(2, 3);
  X << 0.1, 0.5, 0.9,  //
      0.8, 0.2, 0.6;
  Eigen::VectorXd y(3);
  y << 3.0, -1.0, 2.0;
  const std::vector<double> ell = {0.3, 0.7};
  const double s2 = 0.8, noise = 1e-4;
  GaussianProcess gp(2, GaussianProcess::Options{});
  gp.SetData(X, y);
  gp.SetHyperparameters(Theta(ell, s2, noise));

  const double y_mean = y.mean();
  const double y_sd = std::sqrt((y.array() - y_mean).square().sum() / 2.0);
  EXPECT_NEAR(gp.output_mean(), y_mean, 1e-15);
  EXPECT_NEAR(gp.output_scale(), y_sd, 1e-15);
  const Eigen::VectorXd z = (y.array() - y_mean) / y_sd;
  auto k = [&](const Eigen::VectorXd& p, const Eigen::VectorXd& q) {
    const double r = std::hypot((p[0] - q[0]) / ell[0], (p[1] - q[1]) / ell[1]);
    return s2 * M52(r);
  };
  Eigen::Matrix3d K;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) K(i, j) = k(X.col(i), X.col(j)) + (i == j ? noise : 0.0);
  }
  const Eigen::Matrix3d Kinv = K.fullPivLu().inverse();
  for (const auto& [px, py] : std::vector<std::pair<double, double>>{{0.3, 0.4}, {0.5, 0.2},
                                                                     {0.0, 1.0}}) {
    Eigen::VectorXd xs(2);
    xs << px, py;
    Eigen::Vector3d ks;
    for (int i = 0; i < 3; ++i) ks[i] = k(xs, X.col(i));
    const double mean = y_mean + y_sd * ks.dot(Kinv * z);
    const double variance = y_sd * y_sd * (s2 - ks.dot(Kinv * ks));
    double m = 0.0, v = 0.0;
    gp.Predict(xs, &m, &v);
    EXPECT_NEAR(m, mean, 1e-10) << px << ", " << py;
    EXPECT_NEAR(v, variance, 1e-10) << px << ", " << py;
  }
  // At a data point with a small nugget the mean interpolates and the variance is ~noise.
  double m = 0.0, v = 0.0;
  gp.Predict(X.col(1), &m, &v);
  EXPECT_NEAR(m, y[1], 1e-3);
  EXPECT_LT(v, 2e-4 * y_sd * y_sd);
}

// Random data in 2-D: analytic gradients of the log marginal likelihood and of the posterior
// against central differences.
TEST(GaussianProcess, GradientsMatchFiniteDifferences) {
  Random rng(5);
  const int n = 7;
  Eigen::MatrixXd X(2, n);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    X(0, i) = rng.Uniform();
    X(1, i) = rng.Uniform();
    y[i] = std::sin(4.0 * X(0, i)) + X(1, i) * X(1, i) + 0.1 * rng.Gaussian();
  }
  GaussianProcess gp(2, GaussianProcess::Options{});
  gp.SetData(X, y);
  const Eigen::VectorXd theta = Theta({0.25, 0.6}, 1.3, 0.02);
  gp.SetHyperparameters(theta);
  Eigen::VectorXd g;
  gp.LogMarginalLikelihood(theta, &g);
  const double h = 1e-6;
  for (int j = 0; j < theta.size(); ++j) {
    Eigen::VectorXd tp = theta, tm = theta;
    tp[j] += h;
    tm[j] -= h;
    const double fd =
        (gp.LogMarginalLikelihood(tp, nullptr) - gp.LogMarginalLikelihood(tm, nullptr)) / (2 * h);
    EXPECT_NEAR(g[j], fd, 1e-6 * std::max(1.0, std::abs(fd))) << "θ_" << j;
  }
  Eigen::VectorXd x(2);
  x << 0.37, 0.61;
  double m = 0.0, v = 0.0;
  Eigen::VectorXd dm, dv;
  gp.Predict(x, &m, &v, &dm, &dv);
  for (int j = 0; j < 2; ++j) {
    Eigen::VectorXd xp = x, xm = x;
    xp[j] += h;
    xm[j] -= h;
    double mp, vp, mm, vm;
    gp.Predict(xp, &mp, &vp);
    gp.Predict(xm, &mm, &vm);
    EXPECT_NEAR(dm[j], (mp - mm) / (2 * h), 1e-6) << "∂mean/∂x_" << j;
    EXPECT_NEAR(dv[j], (vp - vm) / (2 * h), 1e-6) << "∂variance/∂x_" << j;
  }
}

// Fitting: the likelihood beats the default's, the irrelevant input gets the longer length
// scale, held-out predictions are accurate, and a learned noise variance finds the data's.
TEST(GaussianProcess, FitsHyperparametersByMaximumLikelihood) {
  Random rng(9);
  {
    const int n = 30;
    Eigen::MatrixXd X(2, n);
    Eigen::VectorXd y(n);
    auto f = [](double a, double b) { return std::sin(2.0 * std::numbers::pi * a) + 0.05 * b; };
    for (int i = 0; i < n; ++i) {
      X(0, i) = rng.Uniform();
      X(1, i) = rng.Uniform();
      y[i] = f(X(0, i), X(1, i));
    }
    GaussianProcess::Options o;
    o.learn_noise = false;
    o.noise_variance = 1e-8;
    GaussianProcess gp(2, o);
    gp.SetData(X, y);
    const double lml_default = gp.LogMarginalLikelihood(gp.DefaultHyperparameters(), nullptr);
    Random fit_rng(1);
    const double lml = gp.FitHyperparameters(fit_rng);
    EXPECT_GT(lml, lml_default);
    EXPECT_NEAR(lml, gp.LogMarginalLikelihood(gp.hyperparameters(), nullptr), 1e-9);
    const Eigen::VectorXd& t = gp.hyperparameters();
    EXPECT_GT(t[1], t[0]) << "ℓ = " << std::exp(t[0]) << ", " << std::exp(t[1]);
    EXPECT_DOUBLE_EQ(t[3], std::log(1e-8));  // the fixed noise stays fixed
    double worst = 0.0;
    for (int i = 0; i < 50; ++i) {
      Eigen::VectorXd x(2);
      x << rng.Uniform(0.05, 0.95), rng.Uniform(0.05, 0.95);
      double m = 0.0, v = 0.0;
      gp.Predict(x, &m, &v);
      worst = std::max(worst, std::abs(m - f(x[0], x[1])));
    }
    EXPECT_LT(worst, 0.05);
    std::printf("[ measured ] GP fit: ℓ = [%.3f, %.3f], s² = %.3f, held-out max error %.2e\n",
                std::exp(t[0]), std::exp(t[1]), std::exp(t[2]), worst);
  }
  {
    const int n = 80;
    const double sigma = 0.1;
    Eigen::MatrixXd X(1, n);
    Eigen::VectorXd y(n);
    for (int i = 0; i < n; ++i) {
      X(0, i) = rng.Uniform();
      y[i] = std::sin(2.0 * std::numbers::pi * X(0, i)) + sigma * rng.Gaussian();
    }
    GaussianProcess gp(1, GaussianProcess::Options{});
    gp.SetData(X, y);
    Random fit_rng(2);
    gp.FitHyperparameters(fit_rng);
    const double noise = std::exp(gp.hyperparameters()[2]) * gp.output_scale() * gp.output_scale();
    EXPECT_GT(noise, sigma * sigma / 3.0);
    EXPECT_LT(noise, sigma * sigma * 3.0);
    std::printf("[ measured ] GP learned noise variance %.4f (true %.4f)\n", noise, sigma * sigma);
  }
}

// Coincident points with a tiny nugget: the Cholesky needs jitter, and gets it.
TEST(GaussianProcess, JitterRescuesACoincidentDesign) {
  GaussianProcess::Options o;
  o.learn_noise = false;
  o.noise_variance = 1e-14;
  GaussianProcess gp(1, o);
  Eigen::MatrixXd X(1, 4);
  X << 0.3, 0.3, 0.3 + 1e-12, 0.8;
  Eigen::VectorXd y(4);
  y << 1.0, 1.0, 1.0, 2.0;
  gp.SetData(X, y);
  gp.SetHyperparameters(Theta({5.0}, 50.0, 1e-14));
  EXPECT_GT(gp.jitter(), 0.0);
  double m = 0.0, v = 0.0;
  Eigen::VectorXd x(1);
  x << 0.5;
  gp.Predict(x, &m, &v);
  EXPECT_TRUE(std::isfinite(m));
  EXPECT_TRUE(std::isfinite(v));
  EXPECT_GE(v, 0.0);
}

// Appending observations at an unchanged θ borders the Cholesky factor (O(n²) a point) instead
// of refactorising: the posterior must be the fresh factorisation's to rounding, and a point
// that makes a pivot fail (a repeat of an observation under a tiny nugget) must fall back to
// the full factorisation, which adds jitter.
TEST(GaussianProcess, AppendedObservationsGiveTheFreshFactorisationsPosterior) {
  GaussianProcess::Options o;
  o.learn_noise = false;
  o.noise_variance = 1e-8;
  Random rng(StreamSeed(5, 0));
  Eigen::MatrixXd X(2, 40);
  Eigen::VectorXd y(40);
  for (int i = 0; i < 40; ++i) {
    X(0, i) = rng.Uniform();
    X(1, i) = rng.Uniform();
    y[i] = std::sin(3.0 * X(0, i)) + X(1, i) * X(1, i);
  }
  const Eigen::VectorXd theta = Theta({0.2, 0.4}, 1.5, 1e-8);
  GaussianProcess grown(2, o);
  grown.SetData(X.leftCols(10), y.head(10));
  grown.SetHyperparameters(theta);
  for (int n = 11; n <= 40; n += 3) grown.SetData(X.leftCols(n), y.head(n));  // 1–3 at a time
  grown.SetData(X, y);
  EXPECT_EQ(grown.factorizations(), 2);  // the first SetData and SetHyperparameters only
  GaussianProcess fresh(2, o);
  fresh.SetData(X, y);
  fresh.SetHyperparameters(theta);
  Eigen::MatrixXd U(2, 50);
  for (int c = 0; c < 50; ++c) U.col(c) << rng.Uniform(), rng.Uniform();
  Eigen::VectorXd m1, v1, m2, v2;
  grown.PredictBatch(U, &m1, &v1);
  fresh.PredictBatch(U, &m2, &v2);
  const double scale = fresh.output_scale() * fresh.output_scale() * 1.5;
  for (int c = 0; c < 50; ++c) {
    EXPECT_NEAR(m1[c], m2[c], 1e-9 * fresh.output_scale()) << c;
    EXPECT_NEAR(v1[c], v2[c], 1e-9 * scale) << c;
  }
  EXPECT_EQ(grown.jitter(), 0.0);

  // A repeated point: the bordered pivot is σ² ≈ 1e-8 · s² minus rounding — under a nugget of
  // 1e-14 it fails the pivot test and the full factorisation adds jitter.
  o.noise_variance = 1e-14;
  GaussianProcess repeated(2, o);
  repeated.SetData(X.leftCols(5), y.head(5));
  repeated.SetHyperparameters(Theta({0.2, 0.4}, 1.5, 1e-14));
  ASSERT_EQ(repeated.jitter(), 0.0);
  Eigen::MatrixXd X6(2, 6);
  X6 << X.leftCols(5), X.col(2);
  Eigen::VectorXd y6(6);
  y6 << y.head(5), y[2];
  repeated.SetData(X6, y6);
  EXPECT_EQ(repeated.factorizations(), 3);
  EXPECT_GT(repeated.jitter(), 0.0);
  double m = 0.0, v = 0.0;
  repeated.Predict(X.col(2), &m, &v);
  EXPECT_NEAR(m, y[2], 1e-3);
}

// The acquisition solves only the candidates whose variance bound could put them among the
// best; that is exact only if the bound is one. Against the full posterior variance, at random
// points, next to observations and on them, with a fitted and a short-length-scale θ: never
// below it, and informative (well under the prior variance) next to the data.
TEST(GaussianProcess, VarianceBoundIsNeverBelowTheVariance) {
  GaussianProcess::Options o;
  o.learn_noise = false;
  o.noise_variance = 1e-8;
  Random rng(StreamSeed(11, 0));
  const int n = 120;
  Eigen::MatrixXd X(2, n);
  Eigen::VectorXd y(n);
  for (int i = 0; i < n; ++i) {
    // Clustered as BO's data are: half near (0.3, 0.6).
    const double spread = i % 2 == 0 ? 1.0 : 0.05;
    X(0, i) = std::clamp(0.3 + spread * (rng.Uniform() - 0.5), 0.0, 1.0);
    X(1, i) = std::clamp(0.6 + spread * (rng.Uniform() - 0.5), 0.0, 1.0);
    y[i] = std::log(0.1 + (X(0, i) - 0.3) * (X(0, i) - 0.3) + 3.0 * (X(1, i) - 0.6) * (X(1, i) - 0.6));
  }
  GaussianProcess gp(2, o);
  gp.SetData(X, y);
  gp.FitHyperparameters(rng);
  for (const Eigen::VectorXd& theta :
       {Eigen::VectorXd(gp.hyperparameters()), Theta({0.03, 0.05}, 2.0, 1e-8)}) {
    gp.SetHyperparameters(theta);
    const int m = 600;
    Eigen::MatrixXd U(2, m);
    for (int c = 0; c < m; ++c) {
      if (c < 200) {
        U.col(c) << rng.Uniform(), rng.Uniform();
      } else if (c < 500) {
        U.col(c) = (X.col(c % n).array() + 1e-3 * (rng.Uniform() - 0.5)).cwiseMax(0.0).cwiseMin(1.0);
      } else {
        U.col(c) = X.col(c % n);
      }
    }
    Eigen::VectorXd mean, variance, bound, mean_alone;
    gp.PredictBatch(U, &mean, &variance, &bound);
    gp.PredictBatch(U, &mean_alone, nullptr);
    const double prior = gp.output_scale() * gp.output_scale() * std::exp(theta[2]);
    int informative = 0;
    for (int c = 0; c < m; ++c) {
      EXPECT_GE(bound[c], variance[c]) << "candidate " << c;
      EXPECT_EQ(mean[c], mean_alone[c]);
      if (c >= 200 && bound[c] < 0.1 * prior) ++informative;
    }
    EXPECT_GT(informative, 300) << "the bound should be far below the prior next to the data";
  }
}

// ---------------------------------------------------------------------------------------------
// BoTuner on the counted Problem.

using namespace testing;  // tests/function_runner.h

// Counts experiments; remembers the first within `tolerance` of ρ* (in log ρ) and the first
// whose normalised gap (J − J*)/(J0 − J*) is at most `gap` (J0: the first experiment's, ρ0's).
struct Recorder final : ExperimentObserver {
  explicit Recorder(double tolerance, double gap = 1e-3) : tolerance(tolerance), gap(gap) {}
  double tolerance, gap;
  int count = 0, failed = 0;
  int first_within = -1;  // 1-based experiment count, −1: never
  int first_gap = -1;
  double J0 = 0.0;
  std::vector<GainVector> rhos;
  void OnExperiment(const ExperimentRecord& record) override {
    ++count;
    failed += record.ok ? 0 : 1;
    rhos.push_back(record.rho);
    if (count == 1) J0 = record.J;
    if (first_within < 0 && record.ok && LogError(record.rho) < tolerance) first_within = count;
    if (first_gap < 0 && record.ok && record.J - kJStar <= gap * (J0 - kJStar)) first_gap = count;
  }
};

TuneSummary RunOn(Tuner& tuner, std::shared_ptr<const ExperimentRunner> runner, int budget,
                  std::uint64_t seed = 7, const GainVector& rho0 = kRho0,
                  int problem_budget = 100000, std::vector<ExperimentObserver*> observers = {}) {
  Problem problem(std::move(runner), kLambda, GainBox::PaperDefault(), problem_budget);
  TuneOptions options;
  options.budget = budget;
  options.seed = seed;
  options.observers = std::move(observers);
  return tuner.Tune(problem, rho0, options);
}

TEST(BoTuner, NameAndOptionsAreChecked) {
  EXPECT_EQ(BoTuner().name(), "bo");
  EXPECT_EQ(BoTuner::DefaultInitialPoints(2), 5);
  EXPECT_EQ(BoTuner::DefaultInitialPoints(4), 9);
  auto expect_invalid = [](BoTuner::Options o, const std::string& key) {
    try {
      BoTuner t(o);
      FAIL() << key << " was accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("tuner.bo." + key), std::string::npos) << e.what();
    }
  };
  BoTuner::Options o;
  o.initial_points = -1;
  expect_invalid(o, "initial_points");
  o = {};
  o.xi = -0.1;
  expect_invalid(o, "xi");
  o = {};
  o.kappa = std::numeric_limits<double>::infinity();
  expect_invalid(o, "kappa");
  o = {};
  o.candidates = 0;
  expect_invalid(o, "candidates");
  o = {};
  o.acquisition_starts = -1;
  expect_invalid(o, "acquisition_starts");
  o = {};
  o.hyper_starts = -2;
  expect_invalid(o, "hyper_starts");
  o = {};
  o.noise_floor = 0.0;
  expect_invalid(o, "noise_floor");
  o = {};
  o.noiseless_variance = 2.0;
  expect_invalid(o, "noiseless_variance");
  o = {};
  o.crash_margin = -1.0;
  expect_invalid(o, "crash_margin");
}

// The design: ρ0 first, then a Latin hypercube (each of the 4 strata of each coordinate once).
TEST(BoTuner, InitialDesignIsRho0AndALatinHypercube) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  BoTuner tuner;
  Recorder recorder(1e-3);
  const TuneSummary s = RunOn(tuner, runner, 5, 7, kRho0, 100000, {&recorder});
  ASSERT_EQ(recorder.rhos.size(), 5u);
  EXPECT_EQ(recorder.rhos[0], kRho0);
  const GainBox box = GainBox::PaperDefault();
  const GainVector lo = box.SearchLower(true), width = box.SearchUpper(true) - lo;
  for (int j = 0; j < 2; ++j) {
    std::vector<int> strata(4, 0);
    for (std::size_t i = 1; i < 5; ++i) {
      const double u = (std::log(recorder.rhos[i][j]) - lo[j]) / width[j];
      ++strata[static_cast<std::size_t>(std::min(3, static_cast<int>(u * 4)))];
    }
    for (int c : strata) EXPECT_EQ(c, 1) << "coordinate " << j;
  }
  EXPECT_EQ(s.reason, StopReason::kBudget);
}

// Budgets and targets from BoTuner.DISABLED_MeasureExperimentsToTheMinimum (seeds 1–10, EI):
//   quadratic:  ‖log ρ − log ρ*‖∞ < 1e-2 after median 46, worst 51 experiments; normalised gap
//               (J − J*)/(J0 − J*) <= 1e-4 after median 29, worst 48;
//   Rosenbrock: gap <= 1e-3 after median 46 experiments (not every seed within 100); the curved
//               valley is hard for a stationary GP, the best point stays ~0.5 from ρ* in log ρ.
// The assertions (seed 7) leave a margin on those.
TEST(BoTuner, ReachesTheMinimumOfKnownFunctions) {
  struct Target {
    const char* label;
    std::function<double(const GainVector&)> f;
    int budget;
    double log_tolerance;  // on the best point
    double gap;            // on the best J
  };
  const std::vector<Target> targets = {
      {"quadratic", Quadratic, 60, 1e-2, 1e-4},
      {"rosenbrock", Rosenbrock, 100, 1.0, 1e-2},
  };
  for (const Target& t : targets) {
    auto runner = std::make_shared<FunctionRunner>(t.f);
    BoTuner tuner;
    Recorder recorder(t.log_tolerance, t.gap);
    const TuneSummary s = RunOn(tuner, runner, t.budget, 7, kRho0, 100000, {&recorder});
    EXPECT_EQ(s.reason, StopReason::kBudget) << t.label << ": " << s.message;
    EXPECT_EQ(s.experiments, t.budget) << t.label;
    EXPECT_EQ(recorder.count, t.budget) << t.label;
    EXPECT_EQ(static_cast<int>(s.trace.size()), t.budget) << t.label;
    EXPECT_LT(LogError(s.best_rho), t.log_tolerance) << t.label << ": " << s.message;
    EXPECT_LE(s.best_J - kJStar, t.gap * (recorder.J0 - kJStar)) << t.label;
    EXPECT_EQ(s.final_rho, s.best_rho) << t.label;
    std::printf("[ measured ] bo %-10s log-error < %.0e after %3d experiments, gap <= %.0e after "
                "%3d; best log-error %.2e, J-J* %.2e after %d; %.2f s\n",
                t.label, t.log_tolerance, recorder.first_within, t.gap, recorder.first_gap,
                LogError(s.best_rho), s.best_J - kJStar, s.experiments, s.wall_seconds);
  }
}

TEST(BoTuner, LowerConfidenceBoundAlsoConverges) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  BoTuner::Options o;
  o.acquisition = BoTuner::Acquisition::kLowerConfidenceBound;
  BoTuner tuner(o);
  Recorder recorder(1e-3);
  const TuneSummary s = RunOn(tuner, runner, 50, 7, kRho0, 100000, {&recorder});
  // Measured: within 1e-3 after at most 38 experiments for seeds 1–10 in one build, 2.2e-3 after
  // 50 for seed 7 in the full tree's build (the GP's LBFGS fits differ in the last bits).
  EXPECT_LT(LogError(s.best_rho), 5e-3) << s.message;
  std::printf("[ measured ] bo lcb quadratic within 1e-3 after %d experiments; best log-error "
              "%.2e after %d\n",
              recorder.first_within, LogError(s.best_rho), s.experiments);
}

// The budget is the Problem's or the options': exactly that many experiments, also when it ends
// inside the initial design.
TEST(BoTuner, RespectsTheBudgetExactly) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  BoTuner tuner;
  for (int budget : {1, 3, 6, 17}) {
    Recorder by_options_recorder(1e-3);
    const TuneSummary by_options =
        RunOn(tuner, runner, budget, 7, kRho0, 100000, {&by_options_recorder});
    EXPECT_EQ(by_options.reason, StopReason::kBudget) << by_options.message;
    EXPECT_EQ(by_options.experiments, budget);
    EXPECT_EQ(by_options_recorder.count, budget);
    EXPECT_EQ(static_cast<int>(by_options.trace.size()), budget);
    const TuneSummary by_problem = RunOn(tuner, runner, 1000, 7, kRho0, budget);
    EXPECT_EQ(by_problem.reason, StopReason::kBudget) << by_problem.message;
    EXPECT_EQ(by_problem.experiments, budget);
  }
  const TuneSummary one = RunOn(tuner, runner, 1);
  EXPECT_EQ(one.best_rho, kRho0);
}

TEST(BoTuner, SameSeedSameResultDifferentSeedDifferentResult) {
  auto runner = std::make_shared<FunctionRunner>(Rosenbrock);
  BoTuner tuner;
  Recorder a(1e-3), b(1e-3), c(1e-3);
  const TuneSummary s1 = RunOn(tuner, runner, 20, 11, kRho0, 100000, {&a});
  const TuneSummary s2 = RunOn(tuner, runner, 20, 11, kRho0, 100000, {&b});
  const TuneSummary s3 = RunOn(tuner, runner, 20, 12, kRho0, 100000, {&c});
  EXPECT_EQ(a.rhos, b.rhos);  // bitwise, experiment by experiment
  EXPECT_EQ(s1.best_rho, s2.best_rho);
  EXPECT_EQ(s1.best_J, s2.best_J);
  EXPECT_EQ(s1.message, s2.message);
  EXPECT_EQ(a.rhos[0], c.rhos[0]);  // ρ0 either way
  EXPECT_NE(a.rhos[1], c.rhos[1]);  // the design depends on the seed
  EXPECT_NE(s1.best_rho, s3.best_rho);
}

// No shared state: concurrent runs give the sequential runs' experiments bit for bit.
TEST(BoTuner, ConcurrentRunsMatchSequentialOnes) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  BoTuner tuner;
  std::vector<Recorder> sequential(3, Recorder(1e-3)), concurrent(3, Recorder(1e-3));
  for (std::size_t i = 0; i < 3; ++i) {
    RunOn(tuner, runner, 20, i, kRho0, 100000, {&sequential[i]});
  }
  std::vector<std::thread> threads;
  for (std::size_t i = 0; i < 3; ++i) {
    threads.emplace_back([&, i] { RunOn(tuner, runner, 20, i, kRho0, 100000, {&concurrent[i]}); });
  }
  for (std::thread& t : threads) t.join();
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(concurrent[i].rhos, sequential[i].rhos) << i;
}

// Runs fail for kP > 200 (J = +∞), ρ0 next to the region: they enter the GP as crashes, the run
// goes on and still finds the minimum; then a runner that fails everywhere.
TEST(BoTuner, FailedExperimentsAreCrashConstraints) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  runner->diverges = [](const GainVector& rho) { return rho[0] > 200.0; };
  BoTuner tuner;
  Recorder recorder(1e-2);
  const TuneSummary s = RunOn(tuner, runner, 60, 7, Rho(150.0, 1.0), 100000, {&recorder});
  EXPECT_EQ(s.reason, StopReason::kBudget) << s.message;
  EXPECT_TRUE(std::isfinite(s.best_J));
  EXPECT_LE(s.best_rho[0], 200.0);
  EXPECT_GT(recorder.failed, 0) << "the design should reach the failed region";
  EXPECT_LT(recorder.failed, 10) << "the surrogate should steer away from it";
  // Measured 2.6e-4 … 4.7e-3 in one build, 1.96e-2 for seed 7 in the full tree's build.
  EXPECT_LT(LogError(s.best_rho), 3e-2) << s.message;
  std::printf("[ measured ] bo with failures: %d of %d experiments failed; within 1e-2 after %d; "
              "best log-error %.2e\n",
              recorder.failed, s.experiments, recorder.first_within, LogError(s.best_rho));

  auto broken = std::make_shared<FunctionRunner>(Quadratic);
  broken->diverges = [](const GainVector&) { return true; };
  const TuneSummary all = RunOn(tuner, broken, 12);
  EXPECT_EQ(all.reason, StopReason::kBudget) << all.message;
  EXPECT_EQ(all.experiments, 12);
  EXPECT_FALSE(std::isfinite(all.best_J));
  EXPECT_EQ(all.final_rho, kRho0);
}

TEST(BoTuner, ThrowingRunnerEndsWithItsMessage) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  runner->throws = [](const GainVector& rho) { return rho[0] > 200.0; };
  BoTuner tuner;
  const TuneSummary s = RunOn(tuner, runner, 30, 7, Rho(150.0, 1.0));
  EXPECT_EQ(s.reason, StopReason::kFailure) << s.message;
  EXPECT_NE(s.message.find("test runner exploded at kP"), std::string::npos) << s.message;
}

// Noisy J (5 % multiplicative): the noise variance is learned, the result is near ρ*.
TEST(BoTuner, LearnsTheNoiseOfANoisyProblem) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic, 0.05);
  BoTuner tuner;
  Problem problem(runner, kLambda, GainBox::PaperDefault(), 100000);
  ASSERT_TRUE(problem.noisy());
  TuneOptions options;
  options.budget = 50;
  const TuneSummary s = tuner.Tune(problem, kRho0, options);
  EXPECT_EQ(s.reason, StopReason::kBudget) << s.message;
  EXPECT_LT(LogError(s.final_rho), 0.3) << s.message;
  EXPECT_LT(Quadratic(s.final_rho), 0.05);
  std::printf("[ measured ] bo noisy quadratic: final log-error %.2e, best-measured log-error "
              "%.2e\n",
              LogError(s.final_rho), LogError(s.best_rho));

  // The model itself: on noisy observations the learned noise is above the floor.
  BoTuner::Options o;
  BayesianOptimizer bo(o, 2, /*noisy=*/true, 3);
  Random rng(4);
  for (int i = 0; i < 30; ++i) {
    Eigen::VectorXd u(2);
    u << rng.Uniform(), rng.Uniform();
    bo.Add(u, std::exp(u[0] + 0.3 * rng.Gaussian()));
  }
  bo.Propose();
  const double noise = std::exp(bo.gp().hyperparameters()[3]);
  EXPECT_GT(noise, 100 * o.noise_floor);
}

TEST(BoTuner, CallbackAndMaxIterationsStop) {
  struct StopAt final : IterationCallback {
    int at;
    explicit StopAt(int at) : at(at) {}
    CallbackResult operator()(const IterationInfo& info) override {
      return info.iteration >= at ? CallbackResult::kStop : CallbackResult::kContinue;
    }
  };
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  BoTuner tuner;
  {
    StopAt stop(7);
    Problem problem(runner, kLambda, GainBox::PaperDefault(), 1000);
    TuneOptions options;
    options.callbacks = {&stop};
    const TuneSummary s = tuner.Tune(problem, kRho0, options);
    EXPECT_EQ(s.reason, StopReason::kCallback) << s.message;
    EXPECT_EQ(s.iterations, 7);
    EXPECT_EQ(s.experiments, 8);
  }
  {
    Problem problem(runner, kLambda, GainBox::PaperDefault(), 1000);
    TuneOptions options;
    options.max_iterations = 9;
    const TuneSummary s = tuner.Tune(problem, kRho0, options);
    EXPECT_EQ(s.reason, StopReason::kIterations) << s.message;
    EXPECT_EQ(s.experiments, 10);
  }
}

// The hyper-parameter schedule: a fit at every observation up to 50, then only when the data have
// grown by 10 % since the last fit (θ kept in between), with random starts at 50 % growth.
TEST(BoTuner, HyperparametersAreRefittedOnAGeometricScheduleBeyondFifty) {
  BoTuner::Options o;
  BayesianOptimizer bo(o, 2, false, 1);
  Random rng(4);
  auto add = [&] {
    Eigen::VectorXd u(2);
    u << rng.Uniform(), rng.Uniform();
    bo.Add(u, 0.1 + (u[0] - 0.4) * (u[0] - 0.4) + 3 * (u[1] - 0.6) * (u[1] - 0.6));
  };
  std::vector<int> fitted;  // observation counts at which a fit ran
  for (int n = 1; n <= 90; ++n) {
    add();
    if (n < 5) continue;
    const int fits = bo.hyperparameter_fits();
    const Eigen::VectorXd theta = bo.gp().hyperparameters();
    bo.Propose();
    if (bo.hyperparameter_fits() > fits) {
      fitted.push_back(n);
    } else {
      EXPECT_EQ(bo.gp().hyperparameters(), theta) << "θ kept at n = " << n;
    }
  }
  // Beyond 50 only at 55, 61 (≥ 60.5), 68 (≥ 67.1), 75 (random starts: ≥ 1.5 · 50) and 83.
  const std::vector<int> late(std::find_if(fitted.begin(), fitted.end(), [](int n) { return n > 50; }),
                              fitted.end());
  EXPECT_THAT(late, ::testing::ElementsAre(55, 61, 68, 75, 83));
  EXPECT_EQ(fitted.size() - late.size(), 46u);  // every n from 5 to 50
}

// The acquisition's analytic gradient (log EI and LCB) against central differences.
TEST(BoTuner, AcquisitionGradientsMatchFiniteDifferences) {
  for (auto acquisition : {BoTuner::Acquisition::kExpectedImprovement,
                           BoTuner::Acquisition::kLowerConfidenceBound}) {
    BoTuner::Options o;
    o.acquisition = acquisition;
    BayesianOptimizer bo(o, 2, false, 1);
    Random rng(8);
    for (int i = 0; i < 12; ++i) {
      Eigen::VectorXd u(2);
      u << rng.Uniform(), rng.Uniform();
      bo.Add(u, 0.1 + (u[0] - 0.4) * (u[0] - 0.4) + 3 * (u[1] - 0.6) * (u[1] - 0.6));
    }
    bo.Propose();
    for (int t = 0; t < 5; ++t) {
      Eigen::VectorXd u(2);
      u << rng.Uniform(0.1, 0.9), rng.Uniform(0.1, 0.9);
      Eigen::VectorXd g;
      const double a = bo.Acquisition(u, &g);
      if (a <= -1e99) continue;  // EI exactly 0
      const double h = 1e-6;
      for (int j = 0; j < 2; ++j) {
        Eigen::VectorXd up = u, um = u;
        up[j] += h;
        um[j] -= h;
        const double fd = (bo.Acquisition(up, nullptr) - bo.Acquisition(um, nullptr)) / (2 * h);
        EXPECT_NEAR(g[j], fd, 1e-3 * std::max(1.0, std::abs(fd)))
            << (acquisition == BoTuner::Acquisition::kExpectedImprovement ? "log EI" : "LCB")
            << " at " << u.transpose();
      }
    }
  }
}

// Four gains, one of them on a linear scale: the design has max(2·4 + 1, 5) = 9 points and the
// GP works in 4-D; the best point improves far beyond the design's.
TEST(BoTuner, FourGainsWithALinearOne) {
  GainBox box;
  box.lower = GainVector::Constant(4, 0.1);
  box.upper = GainVector::Constant(4, 10.0);
  box.lower[3] = -1.0;
  box.upper[3] = 2.0;
  box.log_scale = {true, true, true, false};
  auto f = [](const GainVector& rho) {
    double v = (rho[3] - 0.5) * (rho[3] - 0.5);
    for (int i = 0; i < 3; ++i) v += std::pow(std::log(rho[i] / (0.5 + i)), 2);
    return v;
  };
  auto runner = std::make_shared<FunctionRunner>(f);
  GainVector rho0 = GainVector::Constant(4, 5.0);
  rho0[3] = 1.5;
  BoTuner tuner;
  Problem problem(runner, kLambda, box, 100000);
  TuneOptions options;
  options.budget = 60;
  const TuneSummary s = tuner.Tune(problem, rho0, options);
  EXPECT_EQ(s.reason, StopReason::kBudget) << s.message;
  EXPECT_EQ(s.experiments, 60);
  EXPECT_TRUE(box.Contains(s.best_rho));
  double design_best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < 9; ++i) design_best = std::min(design_best, s.trace[i].J);
  EXPECT_LT(s.best_J - kJStar, 0.1 * (design_best - kJStar));
  EXPECT_LT(s.best_J - kJStar, 0.05);
  std::printf("[ measured ] bo 4 gains: J-J* %.2e after 60 experiments (design best %.2e), "
              "%.2f s\n",
              s.best_J - kJStar, design_best - kJStar, s.wall_seconds);
}

// The measurements behind the budgets above, by hand:
//   tunebench_tests --gtest_also_run_disabled_tests --gtest_filter='BoTuner.DISABLED_*'
// (BO_BUDGET, BO_XI and BO_MARGIN override the budget, xi and crash_margin.)
TEST(BoTuner, DISABLED_MeasureExperimentsToTheMinimum) {
  const int budget = std::getenv("BO_BUDGET") ? std::atoi(std::getenv("BO_BUDGET")) : 60;
  for (const auto& [label, f] :
       std::vector<std::pair<const char*, std::function<double(const GainVector&)>>>{
           {"quadratic", Quadratic}, {"rosenbrock", Rosenbrock}}) {
    auto runner = std::make_shared<FunctionRunner>(f);
    for (auto acquisition : {BoTuner::Acquisition::kExpectedImprovement,
                             BoTuner::Acquisition::kLowerConfidenceBound}) {
      BoTuner::Options o;
      o.acquisition = acquisition;
      if (const char* xi = std::getenv("BO_XI")) o.xi = std::atof(xi);
      BoTuner tuner(o);
      std::vector<int> n2, n3, g3, g4;
      std::vector<double> err;
      double seconds = 0;
      for (std::uint64_t seed = 1; seed <= 10; ++seed) {
        Recorder r2(1e-2, 1e-3), r3(1e-3, 1e-4);
        const TuneSummary s = RunOn(tuner, runner, budget, seed, kRho0, 100000, {&r2, &r3});
        n2.push_back(r2.first_within < 0 ? 9999 : r2.first_within);
        n3.push_back(r3.first_within < 0 ? 9999 : r3.first_within);
        g3.push_back(r2.first_gap < 0 ? 9999 : r2.first_gap);
        g4.push_back(r3.first_gap < 0 ? 9999 : r3.first_gap);
        err.push_back(LogError(s.best_rho));
        seconds += s.wall_seconds;
      }
      for (auto* v : {&n2, &n3, &g3, &g4}) std::sort(v->begin(), v->end());
      std::sort(err.begin(), err.end());
      std::printf("[ measured ] %-10s %s: log-error 1e-2 median %4d worst %4d, 1e-3 median %4d "
                  "worst %4d; gap 1e-3 median %4d worst %4d, 1e-4 median %4d worst %4d; final "
                  "log-error median %.1e worst %.1e; %.2f s per run\n",
                  label, acquisition == BoTuner::Acquisition::kExpectedImprovement ? "ei " : "lcb",
                  n2[5], n2[9], n3[5], n3[9], g3[5], g3[9], g4[5], g4[9], err[5], err[9],
                  seconds / 10);
    }
  }
}

// Runs failing for kP > 200 from ρ0 = [150, 1] (the crash_margin comparison of bo_tuner.h).
TEST(BoTuner, DISABLED_MeasureWithFailures) {
  auto runner = std::make_shared<FunctionRunner>(Quadratic);
  runner->diverges = [](const GainVector& rho) { return rho[0] > 200.0; };
  BoTuner::Options o;
  if (const char* m = std::getenv("BO_MARGIN")) o.crash_margin = std::atof(m);
  BoTuner tuner(o);
  for (std::uint64_t seed = 1; seed <= 10; ++seed) {
    Recorder r2(1e-2, 1e-4);
    const TuneSummary s = RunOn(tuner, runner, 60, seed, Rho(150.0, 1.0), 100000, {&r2});
    std::printf("[ measured ] failures seed %2d: %2d failed, log-error 1e-2 after %3d, gap 1e-4 "
                "after %3d, final log-error %.2e\n",
                static_cast<int>(seed), r2.failed, r2.first_within, r2.first_gap,
                LogError(s.best_rho));
  }
}

}  // namespace
}  // namespace tunebench
