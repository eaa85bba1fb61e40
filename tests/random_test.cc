// Test 11: the deterministic random numbers (lib/core/random.h).
//
// SplitMix64 and xoshiro256** are checked against the published reference vectors of their
// authors' C implementations; the distributions against statistical bounds (5 sigma).
#include <cmath>
#include <cstdint>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "lib/core/random.h"

namespace tunebench {
namespace {

constexpr int kDraws = 100000;

// Reference xoshiro256** (Blackman & Vigna), written from the paper's description.
struct ReferenceXoshiro {
  std::uint64_t s[4];
  static std::uint64_t Rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t Next() {
    const std::uint64_t result = Rotl(s[1] * 5, 7) * 9;
    const std::uint64_t t = s[1] << 17;
    s[2] ^= s[0];
    s[3] ^= s[1];
    s[1] ^= s[2];
    s[0] ^= s[3];
    s[2] ^= t;
    s[3] = Rotl(s[3], 45);
    return result;
  }
};

TEST(RandomTest, SplitMix64MatchesReferenceVectors) {
  // splitmix64.c with x = 1234567.
  std::uint64_t state = 1234567;
  const std::uint64_t expected[] = {6457827717110365317ULL, 3203168211198807973ULL,
                                    9817491932198370423ULL, 4593380528125082431ULL,
                                    16408922859458223821ULL};
  for (std::uint64_t e : expected) EXPECT_EQ(SplitMix64(&state), e);
  std::uint64_t zero = 0;
  EXPECT_EQ(SplitMix64(&zero), 0xE220A8397B1DCDAFULL);
}

TEST(RandomTest, GeneratorIsXoshiro256StarStarSeededBySplitMix64) {
  // Self-check of the reference against the published vector for state {1, 2, 3, 4}.
  ReferenceXoshiro check{{1, 2, 3, 4}};
  const std::uint64_t published[] = {11520ULL, 0ULL, 1509978240ULL, 1215971899390074240ULL,
                                     1216172134540287360ULL, 607988272756665600ULL,
                                     16172922978634559625ULL, 8476171486693032832ULL,
                                     10595114339597558777ULL, 2904607092377533576ULL};
  for (std::uint64_t e : published) ASSERT_EQ(check.Next(), e);

  for (std::uint64_t seed : {0ULL, 1ULL, 7ULL, 0xDEADBEEFULL}) {
    std::uint64_t sm = seed;
    ReferenceXoshiro ref{{SplitMix64(&sm), SplitMix64(&sm), SplitMix64(&sm), SplitMix64(&sm)}};
    Random rng(seed);
    for (int i = 0; i < 1000; ++i) ASSERT_EQ(rng.NextU64(), ref.Next()) << "seed " << seed;
  }
}

TEST(RandomTest, SameSeedSameSequence) {
  Random a(42), b(42), c(43);
  bool any_differs = false;
  for (int i = 0; i < 1000; ++i) {
    const std::uint64_t x = a.NextU64();
    ASSERT_EQ(x, b.NextU64());
    any_differs |= x != c.NextU64();
  }
  EXPECT_TRUE(any_differs);
  for (int i = 0; i < 1000; ++i) {
    ASSERT_EQ(a.Uniform(), b.Uniform());
    ASSERT_EQ(a.Gaussian(), b.Gaussian());  // bit-identical, including the cached spare
  }
}

TEST(RandomTest, StreamSeedIsDeterministicAndDistinct) {
  EXPECT_EQ(StreamSeed(7, 0), StreamSeed(7, 0));
  EXPECT_EQ(StreamSeed(7, 123), StreamSeed(7, 123));
  std::set<std::uint64_t> seen;
  for (std::uint64_t seed : {0ULL, 1ULL, 7ULL}) {
    for (std::uint64_t index = 0; index < 10000; ++index) seen.insert(StreamSeed(seed, index));
  }
  EXPECT_EQ(seen.size(), 30000u) << "StreamSeed collided";
}

TEST(RandomTest, UniformIsInUnitIntervalWithCorrectMoments) {
  Random rng(StreamSeed(11, 0));
  double sum = 0.0, sum2 = 0.0;
  for (int i = 0; i < kDraws; ++i) {
    const double u = rng.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum2 += u * u;
  }
  const double mean = sum / kDraws, var = sum2 / kDraws - mean * mean;
  EXPECT_NEAR(mean, 0.5, 5 * std::sqrt(1.0 / 12 / kDraws));
  // Var of (u − ½)² is 1/180.
  EXPECT_NEAR(var, 1.0 / 12, 5 * std::sqrt(1.0 / 180 / kDraws));
  for (int i = 0; i < 1000; ++i) {
    const double x = rng.Uniform(-2.0, 3.0);
    ASSERT_GE(x, -2.0);
    ASSERT_LT(x, 3.0);
  }
}

TEST(RandomTest, GaussianHasStandardNormalMoments) {
  Random rng(StreamSeed(11, 1));
  std::vector<double> x(kDraws);
  for (double& v : x) v = rng.Gaussian();
  double mean = 0.0;
  for (double v : x) mean += v;
  mean /= kDraws;
  double m2 = 0.0, m3 = 0.0, m4 = 0.0, within_one = 0.0;
  for (double v : x) {
    const double d = v - mean;
    m2 += d * d;
    m3 += d * d * d;
    m4 += d * d * d * d;
    within_one += std::abs(v) < 1.0 ? 1.0 : 0.0;
  }
  m2 /= kDraws;
  m3 /= kDraws;
  m4 /= kDraws;
  within_one /= kDraws;
  EXPECT_NEAR(mean, 0.0, 5 / std::sqrt(kDraws));
  EXPECT_NEAR(m2, 1.0, 5 * std::sqrt(2.0 / kDraws));
  EXPECT_NEAR(m3 / std::pow(m2, 1.5), 0.0, 5 * std::sqrt(6.0 / kDraws));  // skewness
  EXPECT_NEAR(m4 / (m2 * m2), 3.0, 5 * std::sqrt(24.0 / kDraws));         // kurtosis
  const double p = std::erf(1.0 / std::sqrt(2.0));                        // P(|X| < 1)
  EXPECT_NEAR(within_one, p, 5 * std::sqrt(p * (1 - p) / kDraws));
}

TEST(RandomTest, DifferentStreamIndicesGiveIndependentStreams) {
  Random a(StreamSeed(7, 0)), b(StreamSeed(7, 1));
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  int equal = 0;
  for (int i = 0; i < kDraws; ++i) {
    const double x = a.Gaussian(), y = b.Gaussian();
    equal += x == y;
    sab += x * y;
    saa += x * x;
    sbb += y * y;
  }
  EXPECT_EQ(equal, 0);
  EXPECT_NEAR(sab / std::sqrt(saa * sbb), 0.0, 5 / std::sqrt(kDraws));
}

}  // namespace
}  // namespace tunebench
