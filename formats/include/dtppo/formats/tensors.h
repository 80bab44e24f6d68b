// The tensor set of a model config: every tensor of the blob, its name and its
// shape, in the canonical order of formats/SPEC.md (section "Tensor order").
// Freestanding, header-only: the reader validates the tensor table against it,
// the writer and the converter emit tensors in this order.
#pragma once

#include <stdint.h>

#include "dtppo/formats/model_config.h"
#include "dtppo/formats/tensor_names.h"

namespace dtppo::formats {

constexpr unsigned kNameBytes = 32;  // NUL-padded name field, at most 31 characters
constexpr unsigned kMaxDims = 4;

// What a tensor is for: the trainer initialises by role, the converter quantises by it.
enum class TensorRole : std::uint8_t {
  kNormaliser,  // observation statistics (norm.*), not trained by the optimizer
  kWeight,      // a linear map [out, in]
  kBias,
  kLnGain,
  kLnBias,
  kEmbedding  // learned tokens and positions (sp.dec, sp.exists, sp.pos, tp.pos)
};

struct TensorSpec {
  char name[kNameBytes];
  std::uint32_t ndim;
  std::uint32_t shape[kMaxDims];
  TensorRole role;
};

namespace detail {

class NameBuf {
 public:
  explicit NameBuf(TensorSpec& s) : s_(s) { s_.name[0] = '\0'; }
  NameBuf& str(const char* p) {
    while (*p != '\0' && n_ + 1 < kNameBytes) s_.name[n_++] = *p++;
    s_.name[n_] = '\0';
    return *this;
  }
  NameBuf& num(std::uint32_t v) {
    char digits[10];
    unsigned k = 0;
    do {
      digits[k++] = static_cast<char>('0' + v % 10u);
      v /= 10u;
    } while (v != 0u && k < 10u);
    while (k > 0 && n_ + 1 < kNameBytes) s_.name[n_++] = digits[--k];
    s_.name[n_] = '\0';
    return *this;
  }

 private:
  TensorSpec& s_;
  unsigned n_ = 0;
};

// The name of tensor `suffix` of block j of a stack (tn::kSpBlocks or tn::kTpBlocks). Out of line: the
// runtime's binders call it once per block tensor, and inlined 16 to 20 times it costs a Cortex-M image
// about 3 KB of flash.
__attribute__((noinline)) inline void block_tensor_name(TensorSpec& s, const char* stack, std::uint32_t j,
                                                        const char* suffix) {
  NameBuf(s).str(stack).num(j).str(".").str(suffix);
}

template <class F>
struct Emitter {
  F& f;
  std::uint32_t index = 0;
  TensorSpec spec{};
  void done(TensorRole role, std::uint32_t ndim, std::uint32_t d0, std::uint32_t d1) {
    spec.ndim = ndim;
    spec.shape[0] = d0;
    spec.shape[1] = ndim > 1 ? d1 : 0;
    spec.shape[2] = 0;
    spec.shape[3] = 0;
    spec.role = role;
    f(index++, static_cast<const TensorSpec&>(spec));
  }
  void v(const char* name, std::uint32_t d0, TensorRole role = TensorRole::kBias) {
    NameBuf(spec).str(name);
    done(role, 1, d0, 0);
  }
  void m(const char* name, std::uint32_t d0, std::uint32_t d1, TensorRole role = TensorRole::kWeight) {
    NameBuf(spec).str(name);
    done(role, 2, d0, d1);
  }
  void bv(const char* stack, std::uint32_t j, const char* suffix, std::uint32_t d0, TensorRole role) {
    block_tensor_name(spec, stack, j, suffix);
    done(role, 1, d0, 0);
  }
  void bm(const char* stack, std::uint32_t j, const char* suffix, std::uint32_t d0, std::uint32_t d1) {
    block_tensor_name(spec, stack, j, suffix);
    done(TensorRole::kWeight, 2, d0, d1);
  }
  void block(const char* stack, std::uint32_t j, std::uint32_t w, std::uint32_t inner, std::uint32_t hidden) {
    bv(stack, j, tn::kLn1G, w, TensorRole::kLnGain);
    bv(stack, j, tn::kLn1B, w, TensorRole::kLnBias);
    bm(stack, j, tn::kAttnWq, inner, w);
    bv(stack, j, tn::kAttnBq, inner, TensorRole::kBias);
    bm(stack, j, tn::kAttnWk, inner, w);
    bv(stack, j, tn::kAttnBk, inner, TensorRole::kBias);
    bm(stack, j, tn::kAttnWv, inner, w);
    bv(stack, j, tn::kAttnBv, inner, TensorRole::kBias);
    bm(stack, j, tn::kAttnWo, w, inner);
    bv(stack, j, tn::kAttnBo, w, TensorRole::kBias);
    bv(stack, j, tn::kLn2G, w, TensorRole::kLnGain);
    bv(stack, j, tn::kLn2B, w, TensorRole::kLnBias);
    bm(stack, j, tn::kMlpW1, hidden, w);
    bv(stack, j, tn::kMlpB1, hidden, TensorRole::kBias);
    bm(stack, j, tn::kMlpW2, w, hidden);
    bv(stack, j, tn::kMlpB2, w, TensorRole::kBias);
  }
};

}  // namespace detail

// Calls f(index, const TensorSpec&) for every tensor of the blob of config c,
// in canonical order; returns the number of tensors. c must have passed
// validate_config().
template <class F>
std::uint32_t for_each_tensor(const ModelConfig& c, F&& f) {
  using R = TensorRole;
  detail::Emitter<F> e{f};
  const std::uint32_t fd = feat_dim(c), d = c.d_model, dt = c.d_temporal, in = inner_dim(c);
  e.v(tn::kNormMean, fd, R::kNormaliser);
  e.v(tn::kNormVar, fd, R::kNormaliser);
  if (has_spatial(c)) {
    e.v(tn::kSpDec, d, R::kEmbedding);
    e.m(tn::kSpInOW, d, fd);
    e.v(tn::kSpInOB, d);
    e.m(tn::kSpInAW, d, c.act_dim);
    e.v(tn::kSpInAB, d);
    e.m(tn::kSpInRW, d, 1);
    e.v(tn::kSpInRB, d);
    e.m(tn::kSpExists, 2, d, R::kEmbedding);
    e.m(tn::kSpPos, n_tokens(c), d, R::kEmbedding);
    for (std::uint32_t j = 0; j < c.n_spatial_layers; ++j) e.block(tn::kSpBlocks, j, d, in, c.mlp_ratio * d);
    e.v(tn::kSpLnfG, d, R::kLnGain);
    e.v(tn::kSpLnfB, d, R::kLnBias);
  } else if (c.encoder == DTPPO_ENCODER_NO_SPATIAL) {
    e.m(tn::kNsInW, d, concat_dim(c));
    e.v(tn::kNsInB, d);
  } else {  // mlp
    e.m(tn::kMlpEncW1, d, concat_dim(c));
    e.v(tn::kMlpEncB1, d);
    e.m(tn::kMlpEncW2, dt, d);
    e.v(tn::kMlpEncB2, dt);
  }
  if (has_temporal_transformer(c)) {
    e.m(tn::kTpInW, dt, d);
    e.v(tn::kTpInB, dt);
    e.m(tn::kTpPos, c.window, dt, R::kEmbedding);
    for (std::uint32_t j = 0; j < c.n_temporal_layers; ++j)
      e.block(tn::kTpBlocks, j, dt, in, c.mlp_ratio * dt);
    e.v(tn::kTpLnfG, dt, R::kLnGain);
    e.v(tn::kTpLnfB, dt, R::kLnBias);
  } else if (c.encoder == DTPPO_ENCODER_GRU_TEMPORAL) {
    e.m(tn::kGruWIh, 3 * dt, d);
    e.v(tn::kGruBIh, 3 * dt);
    e.m(tn::kGruWHh, 3 * dt, dt);
    e.v(tn::kGruBHh, 3 * dt);
  }
  if (c.residual != 0u) {
    e.m(tn::kResW, dt, c.obs_dim);
    e.v(tn::kResB, dt);
  }
  e.m(tn::kActorW1, c.head_hidden, dt);
  e.v(tn::kActorB1, c.head_hidden);
  e.m(tn::kActorW2, c.act_dim, c.head_hidden);
  e.v(tn::kActorB2, c.act_dim);
  return e.index;
}

inline std::uint32_t tensor_count(const ModelConfig& c) {
  return for_each_tensor(c, [](std::uint32_t, const TensorSpec&) {});
}

// Fixed-point blobs (format version 3, flag bit 0): every canonical tensor
// keeps its name and shape; 2-D weight matrices are int8 or int16 (the
// converter chooses per tensor) with per-output-channel
// scale records, norm.* stay float32 (bundle truth, unused by the integer step),
// everything else (vectors, sp.pos, tp.pos, sp.exists) is int32 with one
// per-tensor record; then one extra tensor "fx.params" (int32) at the end.
enum FxSite : std::uint32_t {
  kFxIn = 0,
  kFxSpX,
  kFxSpLn,
  kFxSpQ,
  kFxSpK,
  kFxSpV,
  kFxSpHid,
  kFxH,
  kFxTpX,
  kFxTpLn,
  kFxTpQ,
  kFxTpK,
  kFxTpV,
  kFxTpHid,
  kFxY,
  kFxMlpHid,
  kFxGru,
  kFxZ,
  kFxA1,
  kFxMu,
  kFxInA,  // the previous actions (input of sp.in_a)
  kFxInR,  // the previous rewards (input of sp.in_r)
  kFxSites
};
constexpr const char* kFxParamsName = "fx.params";
constexpr std::uint32_t kFxParamsVersion = 2;
// The residual streams (sites kFxSpX, kFxTpX) are int32 with 8..30
// fractional bits; every other site is int16 with 0..15.
inline bool fx_site_is_stream(std::uint32_t site) {
  return site == kFxSpX || site == kFxTpX;
}
// fx.params: [version, frac of each site (kFxSites), then per feature f:
// mean (Q16.16), inv_std multiplier m, inv_std exponent e (inv_std = m 2^-e)].
inline std::uint32_t fx_params_len(const ModelConfig& c) {
  return 1u + kFxSites + 3u * feat_dim(c);
}

// dtype of a canonical tensor in a fixed-point blob (0 f32, 1 i8, 3 i32);
// a weight matrix (1) may also be stored as i16 (2).
inline std::uint32_t fixed_dtype(const TensorSpec& s) {
  if (s.role == TensorRole::kNormaliser) return 0u;
  if (s.role == TensorRole::kWeight) return 1u;
  return 3u;
}

inline std::uint32_t spec_numel(const TensorSpec& s) {
  std::uint32_t n = 1;
  for (std::uint32_t i = 0; i < s.ndim; ++i) n *= s.shape[i];
  return n;
}

}  // namespace dtppo::formats
