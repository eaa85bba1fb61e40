// IFT under measurement noise (docs/simulation.md#measurement-noise, docs/ift.md#experiments-of-one-iteration): what the 3-experiment
// estimate is unbiased for, and the bias of the 2-experiment shortcut (e3 = e1).
//
// Noise enters the loop (the controller acts on the measured y, ẏ; experiment 2 injects
// r² = −s·y¹, which carries experiment 1's noise, and ṙ = Δr/T amplifies it by 1/T), so the
// expected criterion E[J](ρ) is not the noise-free J(ρ) and neither is its gradient. The right
// truth for a noisy IFT estimate is ∇E[J], not the noise-free ∇J. It is estimated here by central
// differences with common random numbers: for every seed, J(ρ ± h e_j) uses the same noise stream
// (noise.seed = seed, experiment_index = 0) as IFT's experiment 1, so the per-seed differences
// are smooth in ρ and their mean has a small standard error.
//
// IFT on the uncertain plant carries a linearisation error even without noise (≈ 11 % of ∇J at
// ρ0, IftGradient.MatchesFiniteDifferencesWithUncertainty), so noise effects are compared as
// differences from the noise-free values:
//   Δ_truth = ∇E[J] − ∇J,   Δ_IFT3 = E[IFT3] − IFT(noise-free),   Δ_IFT2 likewise.
#include <cmath>
#include <cstdint>
#include <iomanip>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <Eigen/Core>
#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/sim/cost.h"
#include "lib/sim/experiment.h"
#include "lib/sim/scenario.h"
#include "tuners/ift/ift_gradient.h"

namespace tunebench {
namespace {

constexpr double kPaperLambda = 0.4489;
constexpr int kSeeds = 200;
constexpr int kStepCheckSeeds = 50;   // seeds on which FD(h/2) is also run (stability of the step)
constexpr int kThreads = 2;           // results do not depend on it (per-seed slots, summed in order)
constexpr double kNoiseFraction = 0.05;  // σ_y = σ_ẏ = 5 % of rms(y) at ρ0, noise-free
constexpr double kStep = 1e-3;           // relative FD step h (h/2 is the stability check)
constexpr double kSmallScale = 0.1;      // a smaller injection scale s, for comparison

GainVector Rho(double kp, double kd) {
  GainVector r(2);
  r << kp, kd;
  return r;
}

std::shared_ptr<const Experiment> MakeExperiment(SimulationOptions o = {}) {
  Scenario s = PaperScenario();
  return std::make_shared<Experiment>(s, std::make_shared<RobustController>(s.system), o);
}

// Everything measured for one noise realisation (or for the noise-free loop).
struct SeedResult {
  bool ok = true;
  std::string error;
  Eigen::Vector2d fd_h, fd_h2;           // central differences of J(·, seed), steps h and h/2
                                         // (fd_h2 only when step_check)
  Eigen::Vector2d ift3_s1, ift2_s1;      // s = 1: e3 independent / e3 = e1
  Eigen::Vector2d ift3_small, ift2_small;  // s = kSmallScale
};

double J(const Experiment& e, const GainVector& rho, Trace* t, SeedResult* res) {
  e.Run({.gains = rho, .experiment_index = 0}, t);
  if (!t->status.ok()) {
    res->ok = false;
    res->error = t->status.message;
  }
  return ComputeCost(*t, kPaperLambda);
}

Eigen::Vector2d Fd(const Experiment& e, const GainVector& rho, double h, Trace* t,
                   SeedResult* res) {
  Eigen::Vector2d g;
  for (int j = 0; j < 2; ++j) {
    GainVector plus = rho, minus = rho;
    const double dj = h * rho[j];
    plus[j] += dj;
    minus[j] -= dj;
    g[j] = (J(e, plus, t, res) - J(e, minus, t, res)) / (2 * dj);
  }
  return g;
}

// e1: r = 0, index 0 (the FD centre's noise); e2: r = −s·y¹, index 1; e3: r = 0, index 2.
SeedResult Measure(const Experiment& e, const GainVector& rho, bool step_check) {
  SeedResult res;
  Trace t, e1, e2, e3;
  res.fd_h = Fd(e, rho, kStep, &t, &res);
  res.fd_h2 = step_check ? Fd(e, rho, kStep / 2, &t, &res) : res.fd_h;
  e.Run({.gains = rho, .experiment_index = 0}, &e1);
  e.Run({.gains = rho, .experiment_index = 2}, &e3);
  for (const double s : {1.0, kSmallScale}) {
    const Eigen::MatrixXd ref = -s * e1.y;
    e.Run({.gains = rho, .reference = &ref, .experiment_index = 1}, &e2);
    for (const Trace* tr : {&e1, &e2, &e3}) {
      if (!tr->status.ok()) {
        res.ok = false;
        res.error = tr->status.message;
      }
    }
    if (!res.ok) return res;
    const Eigen::Vector2d g3 =
        EstimateIftGradient(e1, e2, e3, rho, kPaperLambda, s, IftGradientVariant::kCorrected)
            .gradient;
    const Eigen::Vector2d g2 =
        EstimateIftGradient(e1, e2, e1, rho, kPaperLambda, s, IftGradientVariant::kCorrected)
            .gradient;
    (s == 1.0 ? res.ift3_s1 : res.ift3_small) = g3;
    (s == 1.0 ? res.ift2_s1 : res.ift2_small) = g2;
  }
  return res;
}

// Mean and standard error (of the mean) over seeds of a per-seed 2-vector.
struct Stat {
  Eigen::Vector2d mean, se;
};

template <class F>
Stat Stats(const std::vector<SeedResult>& r, F f) {
  const int n = static_cast<int>(r.size());
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  for (const SeedResult& x : r) sum += f(x);
  const Eigen::Vector2d mean = sum / n;
  Eigen::Vector2d ss = Eigen::Vector2d::Zero();
  for (const SeedResult& x : r) ss += (f(x) - mean).cwiseAbs2();
  return {mean, (ss / (n - 1.0) / n).cwiseSqrt()};
}

std::string Fmt(const Eigen::Vector2d& v) {
  std::ostringstream os;
  os << std::setprecision(5) << "[" << v[0] << ", " << v[1] << "]";
  return os.str();
}

TEST(IftGradient, NoiseShiftVsGradientOfExpectedCost) {
  const GainVector rho = Rho(40, 0.1);

  // Noise-free reference values (deterministic: one "seed").
  const auto clean = MakeExperiment();
  const SeedResult c = Measure(*clean, rho, true);
  ASSERT_TRUE(c.ok) << c.error;
  Trace t0 = clean->Run({.gains = rho});
  const double y_rms = std::sqrt(t0.y.squaredNorm() / static_cast<double>(t0.y.size()));
  const double sigma = kNoiseFraction * y_rms;

  // Per-seed measurements, seeds 1..kSeeds, on kThreads workers; slot i holds seed i + 1.
  std::vector<SeedResult> r(kSeeds);
  {
    std::vector<std::thread> pool;
    for (int w = 0; w < kThreads; ++w) {
      pool.emplace_back([&, w] {
        for (int i = w; i < kSeeds; i += kThreads) {
          SimulationOptions o;
          o.noise.sigma_y = o.noise.sigma_ydot = sigma;
          o.noise.seed = static_cast<std::uint64_t>(i + 1);
          r[i] = Measure(*MakeExperiment(o), rho, i < kStepCheckSeeds);
        }
      });
    }
    for (std::thread& th : pool) th.join();
  }
  for (int i = 0; i < kSeeds; ++i) ASSERT_TRUE(r[i].ok) << "seed " << i + 1 << ": " << r[i].error;

  const Stat fd = Stats(r, [](const SeedResult& x) { return x.fd_h; });
  const std::vector<SeedResult> sub(r.begin(), r.begin() + kStepCheckSeeds);
  const Stat fd_sub = Stats(sub, [](const SeedResult& x) { return x.fd_h; });
  const Stat fd2 = Stats(sub, [](const SeedResult& x) { return x.fd_h2; });
  const Stat fd_step = Stats(sub, [](const SeedResult& x) { return Eigen::Vector2d(x.fd_h - x.fd_h2); });
  const Stat i3 = Stats(r, [](const SeedResult& x) { return x.ift3_s1; });
  const Stat i2 = Stats(r, [](const SeedResult& x) { return x.ift2_s1; });
  const Stat i3s = Stats(r, [](const SeedResult& x) { return x.ift3_small; });
  const Stat i2s = Stats(r, [](const SeedResult& x) { return x.ift2_small; });

  // Δ_truth = ∇E[J] − ∇J (FD, step h); SE from the per-seed FD values.
  const Eigen::Vector2d d_truth = fd.mean - c.fd_h;
  // Paired per-seed differences (IFT_i − FD_i): the SE of Δ_IFT − Δ_truth, which accounts for
  // the correlation through the shared experiment-1 noise.
  auto paired = [&](auto ift, const Eigen::Vector2d& ift_clean) {
    Stat s = Stats(r, [&](const SeedResult& x) { return Eigen::Vector2d(ift(x) - x.fd_h); });
    s.mean -= ift_clean - c.fd_h;
    return s;
  };
  const Stat m3 = paired([](const SeedResult& x) { return x.ift3_s1; }, c.ift3_s1);
  const Stat m2 = paired([](const SeedResult& x) { return x.ift2_s1; }, c.ift3_s1);
  const Stat m3s = paired([](const SeedResult& x) { return x.ift3_small; }, c.ift3_small);
  const Stat m2s = paired([](const SeedResult& x) { return x.ift2_small; }, c.ift3_small);
  const Stat b2 = Stats(r, [](const SeedResult& x) { return Eigen::Vector2d(x.ift2_s1 - x.ift3_s1); });
  const Stat b2s =
      Stats(r, [](const SeedResult& x) { return Eigen::Vector2d(x.ift2_small - x.ift3_small); });

  std::cout << std::setprecision(5) << "rho=" << Fmt(rho) << " rms(y)=" << y_rms
            << " sigma_y=sigma_ydot=" << sigma << " seeds=" << kSeeds << "\n"
            << "  noise-free: FD(h)=" << Fmt(c.fd_h) << " FD(h/2)=" << Fmt(c.fd_h2)
            << " IFT(s=1)=" << Fmt(c.ift3_s1) << " IFT(s=" << kSmallScale
            << ")=" << Fmt(c.ift3_small) << "\n"
            << "  grad E[J]: FD(h)=" << Fmt(fd.mean) << " se " << Fmt(fd.se)
            << "\n    first " << kStepCheckSeeds << " seeds: FD(h)=" << Fmt(fd_sub.mean)
            << " FD(h/2)=" << Fmt(fd2.mean) << " se " << Fmt(fd2.se)
            << " FD(h)-FD(h/2)=" << Fmt(fd_step.mean) << " se " << Fmt(fd_step.se) << "\n"
            << "  s=1:   IFT3=" << Fmt(i3.mean) << " se " << Fmt(i3.se) << " IFT2=" << Fmt(i2.mean)
            << " se " << Fmt(i2.se) << "\n"
            << "  s=" << kSmallScale << ": IFT3=" << Fmt(i3s.mean) << " se " << Fmt(i3s.se)
            << " IFT2=" << Fmt(i2s.mean) << " se " << Fmt(i2s.se) << "\n"
            << "  D_truth=" << Fmt(d_truth) << " se " << Fmt(fd.se) << "\n"
            << "  s=1:   D_IFT3=" << Fmt(i3.mean - c.ift3_s1) << " D_IFT2=" << Fmt(i2.mean - c.ift3_s1)
            << "\n         D_IFT3-D_truth=" << Fmt(m3.mean) << " se " << Fmt(m3.se)
            << " D_IFT2-D_truth=" << Fmt(m2.mean) << " se " << Fmt(m2.se)
            << " IFT2-IFT3=" << Fmt(b2.mean) << " se " << Fmt(b2.se) << "\n"
            << "  s=" << kSmallScale << ": D_IFT3=" << Fmt(i3s.mean - c.ift3_small)
            << " D_IFT2=" << Fmt(i2s.mean - c.ift3_small)
            << "\n         D_IFT3-D_truth=" << Fmt(m3s.mean) << " se " << Fmt(m3s.se)
            << " D_IFT2-D_truth=" << Fmt(m2s.mean) << " se " << Fmt(m2s.se)
            << " IFT2-IFT3=" << Fmt(b2s.mean) << " se " << Fmt(b2s.se) << "\n";

  const double gnorm = c.fd_h.norm();
  auto z = [](const Stat& s) { return s.mean.cwiseQuotient(s.se).cwiseAbs().maxCoeff(); };
  ::testing::Test::RecordProperty("d_truth_rel", std::to_string(d_truth.norm() / gnorm));
  ::testing::Test::RecordProperty("ift3_vs_truth_z_s1", std::to_string(z(m3)));
  ::testing::Test::RecordProperty("ift3_vs_truth_rel_s1", std::to_string(m3.mean.norm() / gnorm));
  ::testing::Test::RecordProperty("ift3_vs_truth_z_small", std::to_string(z(m3s)));
  ::testing::Test::RecordProperty("shortcut_bias_kd_s1", std::to_string(b2.mean[1]));

  // (a) The FD step is stable: halving h changes ∇J and ∇E[J] by < 1e-3 relative.
  // Measured: 1.7e-4 (kP), < 1e-7 (kD), both for the noise-free and the noisy FD.
  EXPECT_LT((c.fd_h - c.fd_h2).cwiseQuotient(c.fd_h).cwiseAbs().maxCoeff(), 1e-3);
  EXPECT_LT(fd_step.mean.cwiseQuotient(fd_sub.mean).cwiseAbs().maxCoeff(), 1e-3);

  // (b) At 5 % noise the true gradient hardly moves: ∇E[J] − ∇J is within ~1 SE of zero
  // (measured [-0.0003 ± 0.0010, 0.014 ± 0.015], 0.14 % of |∇J|).
  EXPECT_LT(d_truth.norm(), 0.01 * gnorm);

  // (c) The 3-experiment estimate is NOT unbiased for ∇E[J] here, contrary to the linear-loop
  // argument of docs/ift.md: Δ_IFT3 − Δ_truth = [0.111 ± 0.010, −0.550 ± 0.067] at s = 1 (8–11 SE)
  // and [0.003 ± 0.002, 0.320 ± 0.007] at s = 0.1 (49 SE in kD). Noise changes IFT's
  // linearisation error on this nonlinear, uncertain loop (it perturbs both trajectories, and at
  // s = 1 experiment 2 is driven by −y¹'s noise differentiated by ṙ = Δr/T). Only a bound is
  // asserted: the shift is 5.6 % (s = 1) and 3.2 % (s = 0.1) of |∇J|, below the noise-free
  // linearisation error (11 % at s = 1). At 2.5 % noise (run once, not part of the test) the
  // shifts are [0.030, −0.279] (s = 1) and [0.001, 0.082] (s = 0.1), Δ_truth still ≈ 0.
  EXPECT_LT(m3.mean.norm(), 0.1 * gnorm);
  EXPECT_LT(m3s.mean.norm(), 0.1 * gnorm);

  // (d) The 2-experiment shortcut adds the bias term of experiment 1's noise appearing in both ỹ¹
  // and y² − y¹. Exactly, IFT2 − IFT3 = 1/N Σ ỹ¹ F(y³ − y¹)/s per seed, so it scales as 1/s:
  // measured (paired over seeds) kD −0.0896 ± 0.0005 at s = 1, −0.896 ± 0.005 at s = 0.1; kP
  // within 1 SE of 0 (the kP filter is low-pass, the kD filter passes white noise). The kD
  // component of the shortcut is further from Δ_truth than the 3-experiment one by > 3 SE of
  // the paired difference at both scales (unpaired, at s = 1 it is only 1.3 SE: the 3-vs-2
  // difference is hidden by the seed-to-seed spread, which is what the old test saw). At 2.5 %
  // noise the term is −0.0223 (s = 1): it scales as σ², as E[S v¹ · F(S v¹)] does.
  for (const auto& [bias, d3, d2, name] :
       {std::tuple{b2, m3, m2, "s=1"}, std::tuple{b2s, m3s, m2s, "s=small"}}) {
    EXPECT_LT(bias.mean[1], -3 * bias.se[1]) << name;
    EXPECT_GT(std::abs(d2.mean[1]) - std::abs(d3.mean[1]), 3 * bias.se[1]) << name;
    EXPECT_LT(std::abs(bias.mean[0]), 3 * bias.se[0]) << name;
  }
}

}  // namespace
}  // namespace tunebench
