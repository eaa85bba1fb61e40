// Deterministic random numbers whose bits do not depend on the standard library.
//
// std::normal_distribution is implementation-defined, so results drawn with it could change
// with the compiler. Every random number in tunebench comes from here instead:
// SplitMix64 to derive streams from (seed, index) pairs, xoshiro256** as the generator, and the
// Marsaglia polar method for Gaussians.
#pragma once

#include <cstdint>

namespace tunebench {

// One step of SplitMix64; a good 64-bit mixer, used to derive independent stream seeds.
std::uint64_t SplitMix64(std::uint64_t* state);

// The seed of stream `index` of a generator seeded with `seed`: experiments, repetitions and
// uncertainty draws each take their own stream, so they are independent and reproducible in
// any order and on any number of threads.
std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t index);

class Random {
 public:
  explicit Random(std::uint64_t seed);

  std::uint64_t NextU64();
  // Uniform in [0, 1) with 53 random bits.
  double Uniform();
  // Uniform in [lo, hi).
  double Uniform(double lo, double hi) { return lo + (hi - lo) * Uniform(); }
  // Standard normal N(0, 1).
  double Gaussian();

 private:
  std::uint64_t s_[4];
  double spare_ = 0.0;
  bool has_spare_ = false;
};

}  // namespace tunebench
