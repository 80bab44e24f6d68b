// A small deterministic RNG (SplitMix64, dtppo/formats/primitives.h). The standard distributions are
// implementation-defined, so maps would differ between standard libraries;
// this one gives the same numbers everywhere ("same seed, same map, bit for bit").
#pragma once

#include <cstdint>

#include "dtppo/formats/primitives.h"

namespace dtppo::sim {

class Rng {
 public:
  explicit Rng(std::uint64_t seed = 0) : state_(seed) {}
  std::uint64_t next() { return formats::splitmix64(state_); }
  // Uniform in [0, 1) with 53 random bits.
  double uniform() { return static_cast<double>(next() >> 11) * (1.0 / 9007199254740992.0); }
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Uniform integer in [0, n).
  std::uint64_t below(std::uint64_t n) { return n == 0 ? 0 : next() % n; }

 private:
  std::uint64_t state_;
};

}  // namespace dtppo::sim
