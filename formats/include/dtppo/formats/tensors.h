// The tensor set of a model config: every tensor of the blob, its name and its
// shape, in the canonical order of formats/SPEC.md (section "Tensor order").
// Freestanding, header-only: the reader validates the tensor table against it,
// the writer and the converter emit tensors in this order.
#pragma once

#include <stdint.h>

#include "dtppo/formats/model_config.h"

namespace dtppo::formats {

constexpr unsigned kNameBytes = 32;  // NUL-padded name field, at most 31 characters
constexpr unsigned kMaxDims = 4;

struct TensorSpec {
  char name[kNameBytes];
  std::uint32_t ndim;
  std::uint32_t shape[kMaxDims];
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

template <class F>
struct Emitter {
  F& f;
  std::uint32_t index = 0;
  TensorSpec spec{};
  void emit(const char* prefix, std::uint32_t layer, bool with_layer, const char* suffix, std::uint32_t ndim,
            std::uint32_t d0, std::uint32_t d1 = 0) {
    NameBuf nb(spec);
    nb.str(prefix);
    if (with_layer) nb.str("blk").num(layer).str(".");
    nb.str(suffix);
    spec.ndim = ndim;
    spec.shape[0] = d0;
    spec.shape[1] = ndim > 1 ? d1 : 0;
    spec.shape[2] = 0;
    spec.shape[3] = 0;
    f(index++, static_cast<const TensorSpec&>(spec));
  }
  void v(const char* name, std::uint32_t d0) { emit(name, 0, false, "", 1, d0); }
  void m(const char* name, std::uint32_t d0, std::uint32_t d1) { emit(name, 0, false, "", 2, d0, d1); }
  void block(const char* prefix, std::uint32_t j, std::uint32_t w, std::uint32_t inner,
             std::uint32_t hidden) {
    emit(prefix, j, true, "ln1.g", 1, w);
    emit(prefix, j, true, "ln1.b", 1, w);
    emit(prefix, j, true, "attn.wq", 2, inner, w);
    emit(prefix, j, true, "attn.bq", 1, inner);
    emit(prefix, j, true, "attn.wk", 2, inner, w);
    emit(prefix, j, true, "attn.bk", 1, inner);
    emit(prefix, j, true, "attn.wv", 2, inner, w);
    emit(prefix, j, true, "attn.bv", 1, inner);
    emit(prefix, j, true, "attn.wo", 2, w, inner);
    emit(prefix, j, true, "attn.bo", 1, w);
    emit(prefix, j, true, "ln2.g", 1, w);
    emit(prefix, j, true, "ln2.b", 1, w);
    emit(prefix, j, true, "mlp.w1", 2, hidden, w);
    emit(prefix, j, true, "mlp.b1", 1, hidden);
    emit(prefix, j, true, "mlp.w2", 2, w, hidden);
    emit(prefix, j, true, "mlp.b2", 1, w);
  }
};

}  // namespace detail

// Calls f(index, const TensorSpec&) for every tensor of the blob of config c,
// in canonical order; returns the number of tensors. c must have passed
// validate_config().
template <class F>
std::uint32_t for_each_tensor(const ModelConfig& c, F&& f) {
  detail::Emitter<F> e{f};
  const std::uint32_t fd = feat_dim(c), d = c.d_model, dt = c.d_temporal, in = inner_dim(c);
  e.v("norm.mean", fd);
  e.v("norm.var", fd);
  if (has_spatial(c)) {
    e.v("sp.dec", d);
    e.m("sp.in_o.w", d, fd);
    e.v("sp.in_o.b", d);
    e.m("sp.in_a.w", d, c.act_dim);
    e.v("sp.in_a.b", d);
    e.m("sp.in_r.w", d, 1);
    e.v("sp.in_r.b", d);
    e.m("sp.exists", 2, d);
    e.m("sp.pos", n_tokens(c), d);
    for (std::uint32_t j = 0; j < c.n_spatial_layers; ++j) e.block("sp.", j, d, in, c.mlp_ratio * d);
    e.v("sp.lnf.g", d);
    e.v("sp.lnf.b", d);
  } else if (c.encoder == DTPPO_ENCODER_NO_SPATIAL) {
    e.m("ns.in.w", d, concat_dim(c));
    e.v("ns.in.b", d);
  } else {  // mlp
    e.m("mlp_enc.w1", d, concat_dim(c));
    e.v("mlp_enc.b1", d);
    e.m("mlp_enc.w2", dt, d);
    e.v("mlp_enc.b2", dt);
  }
  if (has_temporal_transformer(c)) {
    e.m("tp.in.w", dt, d);
    e.v("tp.in.b", dt);
    e.m("tp.pos", c.window, dt);
    for (std::uint32_t j = 0; j < c.n_temporal_layers; ++j) e.block("tp.", j, dt, in, c.mlp_ratio * dt);
    e.v("tp.lnf.g", dt);
    e.v("tp.lnf.b", dt);
  } else if (c.encoder == DTPPO_ENCODER_GRU_TEMPORAL) {
    e.m("gru.w_ih", 3 * dt, d);
    e.v("gru.b_ih", 3 * dt);
    e.m("gru.w_hh", 3 * dt, dt);
    e.v("gru.b_hh", 3 * dt);
  }
  if (c.residual != 0u) {
    e.m("res.w", dt, c.obs_dim);
    e.v("res.b", dt);
  }
  e.m("actor.w1", c.head_hidden, dt);
  e.v("actor.b1", c.head_hidden);
  e.m("actor.w2", c.act_dim, c.head_hidden);
  e.v("actor.b2", c.act_dim);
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

inline bool name_starts(const char* name, const char* prefix) {
  while (*prefix != '\0')
    if (*name++ != *prefix++) return false;
  return true;
}
inline bool name_is(const char* a, const char* b) {
  while (*a != '\0' && *a == *b) {
    ++a;
    ++b;
  }
  return *a == *b;
}
// dtype of a canonical tensor in a fixed-point blob (0 f32, 1 i8, 3 i32);
// a weight matrix (1) may also be stored as i16 (2).
inline std::uint32_t fixed_dtype(const TensorSpec& s) {
  if (name_starts(s.name, "norm.")) return 0u;
  if (s.ndim == 2 && !name_is(s.name, "sp.pos") && !name_is(s.name, "tp.pos") &&
      !name_is(s.name, "sp.exists"))
    return 1u;
  return 3u;
}

inline std::uint32_t spec_numel(const TensorSpec& s) {
  std::uint32_t n = 1;
  for (std::uint32_t i = 0; i < s.ndim; ++i) n *= s.shape[i];
  return n;
}

}  // namespace dtppo::formats
