// What the float32 core (core.cpp) and the fixed-point core (fixed.cpp) lay out alike in the caller's
// arena: the bump allocator and the scratch geometry of a model config.
#pragma once

#include <stddef.h>
#include <stdint.h>

#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/model_config.h"
#include "dtppo/formats/primitives.h"

namespace dtppo::rt {

inline uint32_t max_u(uint32_t a, uint32_t b) {
  return a > b ? a : b;
}

inline bool causal(const formats::ModelConfig& c) {
  return formats::has_temporal_transformer(c) && c.temporal_mode == DTPPO_TEMPORAL_CAUSAL;
}

// Hands out DTPPO_RT_ARENA_ALIGN-aligned pieces of the arena; with base == nullptr it only counts.
struct Bump {
  uint8_t* base;
  size_t off = 0;
  template <class T>
  T* take(size_t n) {
    off = formats::align_up(off, DTPPO_RT_ARENA_ALIGN);
    T* p = base != nullptr ? reinterpret_cast<T*>(base + off) : nullptr;
    off += n * sizeof(T);
    return p;
  }
  size_t bytes() const { return formats::align_up(off, DTPPO_RT_ARENA_ALIGN); }
};

// Scratch geometry: the most tokens any attention sees, the widest row, the heads' width, the MLP row
// stride, and the ring's row width (transformer window: the projected inputs; GRU: W_ih h + b_ih).
struct Geometry {
  uint32_t T, W, inner, hid, ring_w;
};
inline Geometry geometry(const formats::ModelConfig& m) {
  using formats::has_spatial;
  using formats::has_temporal_transformer;
  Geometry g{};
  g.T = max_u(max_u(has_spatial(m) ? formats::n_tokens(m) : 1u, has_temporal_transformer(m) ? m.window : 1u),
              1u);
  g.W = max_u(m.d_model, m.d_temporal);
  g.inner = formats::inner_dim(m);
  g.hid = max_u(m.mlp_ratio * g.W, 1u);
  g.ring_w = m.encoder == DTPPO_ENCODER_GRU_TEMPORAL       ? 3 * m.d_temporal
             : (has_temporal_transformer(m) && !causal(m)) ? m.d_temporal
                                                           : 0u;
  return g;
}

}  // namespace dtppo::rt
