// The trainer's random numbers: SplitMix64 (dtppo/formats/primitives.h) -> uniform -> Box-Muller, fully
// specified so the same seed gives the same numbers on every standard library. The state is one word:
// a checkpoint restores a stream exactly, and Box-Muller keeps no cached second value.
#pragma once

#include <cmath>
#include <cstdint>

#include "dtppo/formats/primitives.h"

namespace dtppo::trainer {

// Uniform in (0, 1): 53 random bits, centred in their interval (never 0, so log() is finite).
inline double next_uniform(std::uint64_t& s) {
  return (static_cast<double>(formats::splitmix64(s) >> 11) + 0.5) * 0x1.0p-53;
}
inline double next_normal(std::uint64_t& s) {
  const double u1 = next_uniform(s), u2 = next_uniform(s);
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(6.283185307179586 * u2);
}

}  // namespace dtppo::trainer
