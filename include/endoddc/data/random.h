// Seeded, portable random numbers for the data layer.
//
// Every random choice in endoddc::data (scenes, camera paths, augmentations, sparse patterns) draws
// from an Rng made from an explicit seed. The generator (xoshiro256**, seeded by splitmix64) and
// the conversions to floating point are written out here instead of using <random>'s
// distributions, whose output differs between standard libraries: the same seed gives the same
// numbers with any compiler and any number of threads.
#pragma once

#include <cstdint>

namespace endoddc::data {

/// splitmix64 finaliser: a bijective 64-bit hash with good avalanche.
uint64_t hash64(uint64_t x);
/// Combines a seed with a stream index (for per-item seeds: mix_seed(seed, index)).
uint64_t mix_seed(uint64_t seed, uint64_t stream);

class Rng {
 public:
  explicit Rng(uint64_t seed);

  uint64_t next_u64();
  /// Uniform in [0, 1) with 53 random bits.
  double uniform();
  /// Uniform in [lo, hi).
  double uniform(double lo, double hi);
  /// Log-uniform in [lo, hi], 0 < lo <= hi; lo == hi returns lo without drawing.
  double log_uniform(double lo, double hi);
  /// Standard normal (Box-Muller, one value per call).
  double normal();
  /// True with probability p.
  bool bernoulli(double p);
  /// Uniform integer in [0, n); n > 0 (unbiased, Lemire's method).
  uint64_t below(uint64_t n);

 private:
  uint64_t s_[4];
};

}  // namespace endoddc::data
