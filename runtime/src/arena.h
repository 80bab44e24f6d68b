// What the float32 core (core.cpp) and the fixed-point core (fixed.cpp) lay out alike in the caller's
// arena: the bump allocator, the scratch geometry of a model config, and the buffers both cores have.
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
  // p = n elements of p's own type
  template <class T>
  void put(T*& p, size_t n) {
    p = take<T>(n);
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

// The arena of a core C (Core or fx::QCore): C at the start, then the buffers both cores have, each of
// C's own element type (float, or int16/int32 in fixed point), then own(a, *c), what only C has. Returns
// the bytes; with base == nullptr it only counts, else it assigns C's pointers. (Every piece starts
// aligned, so the total does not depend on the order of the pieces.)
template <class C, class Own>
size_t lay_out(const formats::ModelConfig& m, uint8_t* base, Own own) {
  using formats::has_spatial;
  using formats::has_temporal_transformer;
  Bump a{base};
  C* c = a.take<C>(1);
  C tmp{};
  if (c == nullptr) c = &tmp;
  const uint32_t fd = formats::feat_dim(m), na = formats::n_agents(m), dt = m.d_temporal;
  const Geometry g = geometry(m);
  c->T = g.T;
  c->W = g.W;
  c->inner = g.inner;
  c->hid = g.hid;
  c->ring_w = g.ring_w;
  a.put(c->sp_blk, has_spatial(m) ? m.n_spatial_layers : 0u);
  a.put(c->tp_blk, has_temporal_transformer(m) ? m.n_temporal_layers : 0u);
  a.put(c->kv, causal(m) ? static_cast<size_t>(m.n_temporal_layers) * 2u * m.window * c->inner : 0u);
  a.put(c->x, static_cast<size_t>(na) * fd);
  a.put(c->ain, static_cast<size_t>(na) * m.act_dim);
  a.put(c->rin, na);
  a.put(c->ex, na);
  const bool needs_concat = m.encoder == DTPPO_ENCODER_MLP || m.encoder == DTPPO_ENCODER_NO_SPATIAL;
  a.put(c->concat, needs_concat ? formats::concat_dim(m) : 0u);
  const bool attn = has_spatial(m) || has_temporal_transformer(m);
  const size_t T = c->T;
  a.put(c->X, T * c->W);
  a.put(c->Y, T * c->W);
  a.put(c->Q, attn ? T * c->inner : 0u);
  a.put(c->K, attn ? T * c->inner : 0u);
  a.put(c->V, attn ? T * c->inner : 0u);
  a.put(c->O, attn ? T * c->inner : 0u);
  a.put(c->H, attn ? T * c->hid : 0u);
  a.put(c->mask, T);
  a.put(c->h, max_u(m.d_model, 1u));
  a.put(c->y, dt);
  a.put(c->z, dt);
  a.put(c->tmp3, 3u * dt);
  a.put(c->ah, max_u(m.head_hidden, m.d_model));
  own(a, *c);
  return a.bytes();
}

}  // namespace dtppo::rt
