// Small primitives every stage uses, defined once: the SplitMix64 step (the project's random streams
// are all SplitMix64, so a stream's whole state is one word a checkpoint restores exactly), FNV-1a
// (state and file fingerprints), and rounding up to an alignment (blob tensors, arenas, the trainer's
// parameter rows). Freestanding, header-only.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace dtppo::formats {

// Advances a SplitMix64 state and returns the next 64 random bits.
constexpr uint64_t splitmix64(uint64_t& state) {
  uint64_t z = (state += 0x9E3779B97F4A7C15ull);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

constexpr uint64_t kFnv1aOffset = 1469598103934665603ull;
// FNV-1a over n bytes, continuing from h (start from kFnv1aOffset).
inline uint64_t fnv1a64(uint64_t h, const void* p, size_t n) {
  const auto* b = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i) {
    h ^= b[i];
    h *= 1099511628211ull;
  }
  return h;
}

// n rounded up to a multiple of a (a power of two for the pointer form).
constexpr size_t align_up(size_t n, size_t a) {
  return (n + a - 1) / a * a;
}
template <class T>
T* align_ptr(T* p, size_t a) {
  const auto u = reinterpret_cast<uintptr_t>(p);
  return p + (a - u % a) % a / sizeof(T);
}

}  // namespace dtppo::formats
