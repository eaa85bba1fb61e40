// Deterministic random numbers whose bits do not depend on the standard library.
//
// std::normal_distribution is implementation-defined, so results drawn with it could change
// with the compiler. Every random number in tunebench comes from here instead:
// SplitMix64 to derive streams from (seed, index) pairs, xoshiro256** as the generator, and the
// Marsaglia polar method for Gaussians.
#pragma once

#include <cstdint>
#include <string_view>

namespace tunebench {

// One step of SplitMix64; a good 64-bit mixer, used to derive independent stream seeds.
std::uint64_t SplitMix64(std::uint64_t* state);

// The seed of stream `index` of a generator seeded with `seed`: experiments, repetitions and
// uncertainty draws each take their own stream, so they are independent and reproducible in
// any order and on any number of threads.
std::uint64_t StreamSeed(std::uint64_t seed, std::uint64_t index);

// FNV-1a (64 bits) of bytes, continuing from `h`: the project's one hash for names, keys and
// checksums (the same value on every machine and compiler).
inline constexpr std::uint64_t kFnvOffset = 0xcbf29ce484222325ULL;
constexpr std::uint64_t Fnv1a64(std::string_view bytes, std::uint64_t h = kFnvOffset) {
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 0x100000001b3ULL;
  }
  return h;
}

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
