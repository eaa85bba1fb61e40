// Test 7: determinism and measurement noise (docs/simulation.md).
//
// Same inputs → bit-identical traces: repeated runs, separate Experiment objects, reused trace
// buffers and concurrent runs on two threads. With noise, the trace depends only on
// (seed, experiment_index), and the injected noise has the configured mean and spread.
#include <cmath>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "lib/control/robust_controller.h"
#include "lib/sim/experiment.h"
#include "tests/test_util.h"

namespace tunebench {
namespace {

using testing::BitIdentical;
using testing::Gains;
using testing::Input;

std::shared_ptr<const Controller> Robust(const Scenario& s) {
  return std::make_shared<RobustController>(s.system);
}

SimulationOptions Noisy(std::uint64_t seed = 7) {
  SimulationOptions o;
  o.noise.sigma_y = 1e-3;
  o.noise.sigma_ydot = 1e-3;
  o.noise.seed = seed;
  return o;
}

TEST(DeterminismTest, RepeatedRunsAndSeparateExperimentsAreBitIdentical) {
  const Scenario s = PaperScenario();
  const Experiment e1(s, Robust(s), SimulationOptions{});
  const Experiment e2(PaperScenario(), Robust(s), SimulationOptions{});
  const Trace a = e1.Run(Input(Gains(40, 0.1)));
  ASSERT_TRUE(a.status.ok()) << a.status.message;
  const Trace b = e1.Run(Input(Gains(40, 0.1)));
  const Trace c = e2.Run(Input(Gains(40, 0.1)));
  EXPECT_TRUE(BitIdentical(a, b));
  EXPECT_TRUE(BitIdentical(a, c));
  EXPECT_TRUE(a.y == c.y && a.w == c.w && a.q == c.q && a.tau == c.tau);  // whole matrices

  // A reused buffer (last filled by different gains, then by a failed run) gives the same bits.
  Trace reused;
  e1.Run(Input(Gains(100, 5)), &reused);
  {
    SimulationOptions coarse;
    coarse.sample_time = 1e-2;
    const Experiment diverging(s, Robust(s), coarse);
    diverging.Run(Input(Gains(1e9, 0.1)), &reused);
    ASSERT_FALSE(reused.status.ok());
  }
  e1.Run(Input(Gains(40, 0.1)), &reused);
  EXPECT_TRUE(BitIdentical(a, reused));

  // Different gains do change the trace (the comparison is not vacuous).
  const Trace d = e1.Run(Input(Gains(40.32, 1.2)));
  EXPECT_FALSE(d.y == a.y);
}

TEST(DeterminismTest, ConcurrentRunsOnTwoThreadsAreBitIdentical) {
  const Scenario s = PaperScenario();
  const Experiment shared(s, Robust(s), Noisy());
  const std::vector<GainVector> gains = {Gains(40, 0.1), Gains(40.32, 1.2), Gains(100, 3),
                                         Gains(10, 0.5)};
  // Sequential references.
  std::vector<Trace> reference;
  for (std::size_t i = 0; i < gains.size(); ++i) reference.push_back(shared.Run(Input(gains[i], i)));

  // Both threads run every experiment on the same Experiment object, in opposite orders.
  std::vector<Trace> forward(gains.size()), backward(gains.size());
  std::thread t1([&] {
    for (std::size_t i = 0; i < gains.size(); ++i) shared.Run(Input(gains[i], i), &forward[i]);
  });
  std::thread t2([&] {
    for (std::size_t j = gains.size(); j-- > 0;) shared.Run(Input(gains[j], j), &backward[j]);
  });
  t1.join();
  t2.join();
  for (std::size_t i = 0; i < gains.size(); ++i) {
    ASSERT_TRUE(reference[i].status.ok()) << reference[i].status.message;
    EXPECT_TRUE(BitIdentical(reference[i], forward[i])) << "experiment " << i;
    EXPECT_TRUE(BitIdentical(reference[i], backward[i])) << "experiment " << i;
  }
}

TEST(DeterminismTest, NoisyTraceDependsOnlyOnSeedAndExperimentIndex) {
  const Scenario s = PaperScenario();
  const Experiment e1(s, Robust(s), Noisy(7));
  const Experiment e2(s, Robust(s), Noisy(7));
  const Experiment other_seed(s, Robust(s), Noisy(8));
  const GainVector rho = Gains(40, 0.1);

  const Trace a0 = e1.Run(Input(rho, 0));
  ASSERT_TRUE(a0.status.ok()) << a0.status.message;
  const Trace a1 = e1.Run(Input(rho, 1));
  // Order does not matter: index 0 again after index 1, and on another object.
  EXPECT_TRUE(BitIdentical(a0, e1.Run(Input(rho, 0))));
  EXPECT_TRUE(BitIdentical(a0, e2.Run(Input(rho, 0))));
  EXPECT_TRUE(BitIdentical(a1, e2.Run(Input(rho, 1))));
  // A different index or seed gives a different noise realisation.
  EXPECT_FALSE(a0.y == a1.y);
  EXPECT_FALSE(a0.ydot == a1.ydot);
  EXPECT_FALSE(a0.y == other_seed.Run(Input(rho, 0)).y);
  // Noise-free runs ignore the index.
  const Experiment clean(s, Robust(s), SimulationOptions{});
  EXPECT_TRUE(BitIdentical(clean.Run(Input(rho, 0)), clean.Run(Input(rho, 5))));
}

struct Moments {
  double mean = 0.0, std = 0.0;
};
Moments MomentsOf(const std::vector<double>& v) {
  Moments m;
  for (double x : v) m.mean += x;
  m.mean /= static_cast<double>(v.size());
  for (double x : v) m.std += (x - m.mean) * (x - m.mean);
  m.std = std::sqrt(m.std / static_cast<double>(v.size() - 1));
  return m;
}
double Correlation(const std::vector<double>& a, const std::vector<double>& b) {
  const Moments ma = MomentsOf(a), mb = MomentsOf(b);
  double s = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) s += (a[i] - ma.mean) * (b[i] - mb.mean);
  return s / (static_cast<double>(a.size() - 1) * ma.std * mb.std);
}

// v_k = y_k − β1(q_k) and v'_k = ẏ_k − β2(q_k, q̇_k), with β from the recorded true state.
TEST(DeterminismTest, MeasurementNoiseHasConfiguredMeanAndStandardDeviation) {
  const Scenario s = PaperScenario();
  const double sigma = 1e-3;
  const Experiment e(s, Robust(s), Noisy(7));
  std::vector<std::vector<double>> v(2), vdot(2);
  for (std::uint64_t index : {0u, 1u}) {
    const Trace trace = e.Run(Input(Gains(40, 0.1), index));
    ASSERT_TRUE(trace.status.ok()) << trace.status.message;
    for (int k = 0; k < trace.num_samples; ++k) {
      // θ1 + θ2 = 0: β1 = θ1 + θ2, β2 = θ̇1 + θ̇2.
      v[index].push_back(trace.y(k, 0) - (trace.q(k, 0) + trace.q(k, 1)));
      vdot[index].push_back(trace.ydot(k, 0) - (trace.qdot(k, 0) + trace.qdot(k, 1)));
    }
  }
  const double N = static_cast<double>(v[0].size());
  // 5-sigma bounds: mean ± 5 σ/√N, sample std ± 5 σ/√(2N), correlations ± 5/√N.
  const double mean_bound = 5 * sigma / std::sqrt(N);
  const double std_bound = 5 * sigma / std::sqrt(2 * N);
  const double corr_bound = 5 / std::sqrt(N);
  for (int index = 0; index < 2; ++index) {
    for (const auto* series : {&v[index], &vdot[index]}) {
      const Moments m = MomentsOf(*series);
      EXPECT_NEAR(m.mean, 0.0, mean_bound) << "experiment " << index;
      EXPECT_NEAR(m.std, sigma, std_bound) << "experiment " << index;
      // Independent from one sample to the next (lag-1 autocorrelation).
      const std::vector<double> head(series->begin(), series->end() - 1);
      const std::vector<double> tail(series->begin() + 1, series->end());
      EXPECT_NEAR(Correlation(head, tail), 0.0, corr_bound) << "experiment " << index;
    }
    EXPECT_NEAR(Correlation(v[index], vdot[index]), 0.0, corr_bound) << "v and v' correlated";
  }
  EXPECT_NEAR(Correlation(v[0], v[1]), 0.0, corr_bound) << "streams 0 and 1 are correlated";
  EXPECT_NEAR(Correlation(vdot[0], vdot[1]), 0.0, corr_bound);
}

TEST(DeterminismTest, NoiseFreeMeasurementIsTheTrueConstraintError) {
  const Scenario s = PaperScenario();
  const Experiment e(s, Robust(s), SimulationOptions{});
  const Trace trace = e.Run(Input(Gains(40, 0.1)));
  ASSERT_TRUE(trace.status.ok());
  for (int k = 0; k < trace.num_samples; ++k) {
    ASSERT_NEAR(trace.y(k, 0), trace.q(k, 0) + trace.q(k, 1), 1e-15) << "k = " << k;
    ASSERT_NEAR(trace.ydot(k, 0), trace.qdot(k, 0) + trace.qdot(k, 1), 1e-14) << "k = " << k;
  }
  EXPECT_NEAR(trace.y(0, 0), -0.05, 1e-16);
}

}  // namespace
}  // namespace tunebench
