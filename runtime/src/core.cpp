#include "core.h"

#include "arena.h"
#include "dtppo/formats/tensors.h"
#include "kernels.h"

namespace dtppo::rt {

namespace {

using formats::concat_dim;
using formats::feat_dim;
using formats::has_spatial;
using formats::has_temporal_transformer;
using formats::inner_dim;
using formats::n_agents;
using formats::n_tokens;

inline void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
                   uint32_t rows, uint32_t out, uint32_t in, Epilogue epi = kEpiNone) {
  opt::linear_ex(W, in, b, X, ldx, Y, ldy, rows, out, in, epi);
}
inline void layernorm(const float* X, size_t ldx, const float* g, const float* b, float* Y, size_t ldy,
                      uint32_t rows, uint32_t n) {
  opt::layernorm_rows(X, ldx, g, b, Y, ldy, rows, n);
}

using namespace formats;  // fx site ids

void observe_site(const Core& c, uint32_t site, uint32_t layer, const float* v, uint32_t n) {
  if (c.observe != nullptr) c.observe(c.observe_user, site, layer, v, nullptr, nullptr, -1, n);
}
void observe_rows(const Core& c, uint32_t site, uint32_t layer, const float* v, uint32_t ld, uint32_t r0,
                  uint32_t r1, uint32_t n) {
  if (c.observe == nullptr) return;
  for (uint32_t r = r0; r < r1; ++r) observe_site(c, site, layer, v + r * ld, n);
}

struct Sites {
  uint32_t X, Ln, Q, K, V, Hid;
};
constexpr Sites kSp{kFxSpX, kFxSpLn, kFxSpQ, kFxSpK, kFxSpV, kFxSpHid};
constexpr Sites kTp{kFxTpX, kFxTpLn, kFxTpQ, kFxTpK, kFxTpV, kFxTpHid};

void attend(const Core& c, const float* Q, const float* K, const float* V, size_t ldk, uint32_t nq,
            uint32_t nkeys, const uint8_t* mask, float* O) {
  opt::attention(Q, c.inner, K, V, ldk, nq, nkeys, mask, c.cfg.n_heads, c.cfg.head_dim, c.attn_scale, O,
                 c.inner, c.P);
}

// The second half of a pre-LN block for rows [q0, q1): X += W2 GELU(W1 LN2(X) + b1) + b2.
void block_mlp(const Core& c, const Block& B, const Sites& s, uint32_t layer, float* X, uint32_t w,
               uint32_t q0, uint32_t q1) {
  const uint32_t ld = c.W, hidden = c.cfg.mlp_ratio * w, rows = q1 - q0;
  layernorm(X + q0 * ld, ld, B.ln2g, B.ln2b, c.Y + q0 * ld, ld, rows, w);
  observe_rows(c, s.Ln, layer, c.Y, ld, q0, q1, w);
  float* H = c.H + q0 * c.hid;
  if (c.observe == nullptr) {
    linear(B.w1, B.b1, c.Y + q0 * ld, ld, H, c.hid, rows, hidden, w, kEpiGelu);
  } else {  // the observer sees the pre-activation (same values as the fused path)
    linear(B.w1, B.b1, c.Y + q0 * ld, ld, H, c.hid, rows, hidden, w);
    observe_rows(c, s.Hid, layer, c.H, c.hid, q0, q1, hidden);
    for (uint32_t r = 0; r < rows; ++r) opt::gelu_inplace(H + r * c.hid, hidden);
  }
  linear(B.w2, B.b2, H, c.hid, X + q0 * ld, ld, rows, w, hidden, kEpiAccum);
  observe_rows(c, s.X, layer, X, ld, q0, q1, w);
}

// A pre-LN block over T tokens where only rows [q0, q1) are needed afterwards
// (the others are keys only). Keys with mask 0 are never attended.
void block(const Core& c, const Block& B, const Sites& s, uint32_t layer, float* X, uint32_t T, uint32_t w,
           const uint8_t* mask, uint32_t q0, uint32_t q1) {
  const uint32_t ld = c.W, in = c.inner;
  layernorm(X, ld, B.ln1g, B.ln1b, c.Y, ld, T, w);
  observe_rows(c, s.Ln, layer, c.Y, ld, 0, T, w);
  linear(B.wq, B.bq, c.Y + q0 * ld, ld, c.Q + q0 * in, in, q1 - q0, in, w);
  observe_rows(c, s.Q, layer, c.Q, in, q0, q1, in);
  if (q1 - q0 == 1u && T >= 2u && c.observe == nullptr) {
    // One query (the last layer of a stack): the key and value projections folded into it, so K and
    // V of the T rows are never formed (2 (hd + T) w multiply-adds per head instead of 2 T hd w).
    // Scratch: 2 w floats of H (T hid >= 2 w for T >= 2) and the score rows. The observer sees every
    // K and V row, so with one the rows are projected.
    opt::attention_folded(c.Q + q0 * in, B.wk, B.wv, B.bv, c.Y, ld, T, mask, c.cfg.n_heads, c.cfg.head_dim, w,
                          c.attn_scale, c.O + q0 * in, c.H, c.P);
  } else {
    linear(B.wk, B.bk, c.Y, ld, c.K, in, T, in, w);
    linear(B.wv, B.bv, c.Y, ld, c.V, in, T, in, w);
    observe_rows(c, s.K, layer, c.K, in, 0, T, in);
    observe_rows(c, s.V, layer, c.V, in, 0, T, in);
    attend(c, c.Q + q0 * in, c.K, c.V, in, q1 - q0, T, mask, c.O + q0 * in);
  }
  linear(B.wo, B.bo, c.O + q0 * in, in, X + q0 * ld, ld, q1 - q0, w, in, kEpiAccum);
  observe_rows(c, s.X, layer, X, ld, q0, q1, w);
  block_mlp(c, B, s, layer, X, w, q0, q1);
}

// Causal block for the one new token in X[0], with the per-layer KV cache.
void block_causal(const Core& c, const Block& B, uint32_t layer, float* X) {
  const uint32_t w = c.cfg.d_temporal, in = c.inner, L = c.cfg.window;
  float* Kc = c.kv + static_cast<size_t>(layer) * 2u * L * in;
  float* Vc = Kc + static_cast<size_t>(L) * in;
  layernorm(X, 0, B.ln1g, B.ln1b, c.Y, 0, 1, w);
  observe_site(c, kTp.Ln, layer, c.Y, w);
  linear(B.wq, B.bq, c.Y, 0, c.Q, 0, 1, in, w);
  linear(B.wk, B.bk, c.Y, 0, Kc + c.slot * in, 0, 1, in, w);
  linear(B.wv, B.bv, c.Y, 0, Vc + c.slot * in, 0, 1, in, w);
  observe_site(c, kTp.Q, layer, c.Q, in);
  observe_site(c, kTp.K, layer, Kc + c.slot * in, in);
  observe_site(c, kTp.V, layer, Vc + c.slot * in, in);
  const uint32_t nkeys = c.filled < L ? c.filled + 1u : L;  // slots 0..t while filling, then all L
  attend(c, c.Q, Kc, Vc, in, 1, nkeys, nullptr, c.O);
  linear(B.wo, B.bo, c.O, 0, X, 0, 1, w, in, kEpiAccum);
  observe_site(c, kTp.X, layer, X, w);
  block_mlp(c, B, kTp, layer, X, w, 0, 1);
}

float clip10(float v) {
  return v > 10.0f ? 10.0f : (v < -10.0f ? -10.0f : v);
}

void gather_inputs(Core& c, const dtppo_rt_agent* self, const dtppo_rt_agent* nb, uint32_t n_nb) {
  const ModelConfig& m = c.cfg;
  const uint32_t fd = feat_dim(m), na = n_agents(m), ad = m.act_dim;
  for (uint32_t k = 0; k < na; ++k) {
    float* x = c.x + k * fd;
    const dtppo_rt_agent* a = k == 0 ? self : (k - 1 < n_nb ? &nb[k - 1] : nullptr);
    if (a == nullptr) {
      for (uint32_t i = 0; i < fd; ++i) x[i] = 0.0f;
      for (uint32_t i = 0; i < ad; ++i) c.ain[k * ad + i] = 0.0f;
      c.rin[k] = 0.0f;
      c.ex[k] = 0;
      continue;
    }
    for (uint32_t i = 0; i < m.obs_dim; ++i) x[i] = clip10((a->obs[i] - c.mean[i]) * c.inv_std[i]);
    for (uint32_t i = 0; i < 3; ++i) {
      const uint32_t p = m.obs_dim + i, v = m.obs_dim + 3 + i;
      x[p] = k == 0 ? 0.0f : clip10((a->rel_pos[i] - c.mean[p]) * c.inv_std[p]);
      x[v] = k == 0 ? 0.0f : clip10((a->rel_vel[i] - c.mean[v]) * c.inv_std[v]);
    }
    for (uint32_t i = 0; i < ad; ++i) c.ain[k * ad + i] = a->prev_action[i];
    c.rin[k] = a->prev_reward;
    c.ex[k] = 1;
  }
}

void build_concat(Core& c) {
  const ModelConfig& m = c.cfg;
  const uint32_t fd = feat_dim(m), ad = m.act_dim;
  float* p = c.concat;
  for (uint32_t k = 0; k < n_agents(m); ++k) {
    for (uint32_t i = 0; i < fd; ++i) *p++ = c.x[k * fd + i];
    for (uint32_t i = 0; i < ad; ++i) *p++ = c.ain[k * ad + i];
    *p++ = c.rin[k];
    *p++ = c.ex[k] != 0 ? 1.0f : 0.0f;
  }
}

void spatial(Core& c) {
  const ModelConfig& m = c.cfg;
  const uint32_t d = m.d_model, ld = c.W, fd = feat_dim(m);
  // Present agents come first (gather_inputs). The tokens of absent neighbours
  // are masked keys in every layer and never the output query, so nothing
  // depends on them: they are skipped, unless an observer wants every row.
  uint32_t na = n_agents(m);
  if (c.observe == nullptr) {
    uint32_t present = 0;
    while (present < na && c.ex[present] != 0) ++present;
    na = present;
  }
  const uint32_t T = 1u + 3u * na;  // n_tokens(m) with every agent
  float* X = c.X;
  for (uint32_t i = 0; i < d; ++i) X[i] = c.sp_dec[i] + c.sp_pos[i];
  linear(c.sp_in_o_w, c.sp_in_o_b, c.x, fd, X + 1 * ld, 3 * ld, na, d, fd);
  linear(c.sp_in_a_w, c.sp_in_a_b, c.ain, m.act_dim, X + 2 * ld, 3 * ld, na, d, m.act_dim);
  linear(c.sp_in_r_w, c.sp_in_r_b, c.rin, 1, X + 3 * ld, 3 * ld, na, d, 1);
  c.mask[0] = 1;
  for (uint32_t k = 0; k < na; ++k) {
    const float* E = c.sp_exists + (c.ex[k] != 0 ? d : 0u);
    for (uint32_t t = 0; t < 3; ++t) {
      const uint32_t row = 1 + 3 * k + t;
      c.mask[row] = c.ex[k];
      float* xr = X + row * ld;
      const float* pr = c.sp_pos + row * d;
      for (uint32_t i = 0; i < d; ++i) xr[i] += pr[i] + (t < 2 ? E[i] : 0.0f);
    }
  }
  observe_rows(c, kFxSpX, 0, X, ld, 0, T, d);
  for (uint32_t j = 0; j < m.n_spatial_layers; ++j) {
    const bool last = j + 1 == m.n_spatial_layers;
    block(c, c.sp_blk[j], kSp, j, X, T, d, c.mask, 0, last ? 1u : T);
  }
  layernorm(X, 0, c.sp_lnf_g, c.sp_lnf_b, c.h, 0, 1, d);
  observe_site(c, kFxH, 0, c.h, d);
}

}  // namespace

size_t layout(const ModelConfig& m, uint8_t* base) {
  return lay_out<Core>(m, base, [&m](Bump& a, Core& c) {
    a.put(c.inv_std, feat_dim(m));
    a.put(c.ring, static_cast<size_t>(c.ring_w) * m.window);
    a.put(c.P, attention_scratch(c.T, c.T));
    a.put(c.g, m.d_temporal);
  });
}

size_t arena_bytes(const ModelConfig& cfg) {
  return layout(cfg, nullptr);
}

bool bind(Core* c, const formats::BlobView& blob) {
  const ModelConfig& m = c->cfg;
  bool ok = true;
  auto get = [&](const char* name) {
    const float* p = blob.find_f32(name);
    ok = ok && p != nullptr;
    return p;
  };
  auto get_blk = [&](const char* prefix, uint32_t j, Block* B) {
    formats::TensorSpec s{};
    auto name = [&](const char* suffix) {
      formats::detail::block_tensor_name(s, prefix, j, suffix);
      return get(s.name);
    };
    B->ln1g = name(formats::tn::kLn1G);
    B->ln1b = name(formats::tn::kLn1B);
    B->wq = name(formats::tn::kAttnWq);
    B->bq = name(formats::tn::kAttnBq);
    B->wk = name(formats::tn::kAttnWk);
    B->bk = name(formats::tn::kAttnBk);
    B->wv = name(formats::tn::kAttnWv);
    B->bv = name(formats::tn::kAttnBv);
    B->wo = name(formats::tn::kAttnWo);
    B->bo = name(formats::tn::kAttnBo);
    B->ln2g = name(formats::tn::kLn2G);
    B->ln2b = name(formats::tn::kLn2B);
    B->w1 = name(formats::tn::kMlpW1);
    B->b1 = name(formats::tn::kMlpB1);
    B->w2 = name(formats::tn::kMlpW2);
    B->b2 = name(formats::tn::kMlpB2);
  };
  c->mean = get(formats::tn::kNormMean);
  c->var = get(formats::tn::kNormVar);
  if (has_spatial(m)) {
    c->sp_dec = get(formats::tn::kSpDec);
    c->sp_in_o_w = get(formats::tn::kSpInOW);
    c->sp_in_o_b = get(formats::tn::kSpInOB);
    c->sp_in_a_w = get(formats::tn::kSpInAW);
    c->sp_in_a_b = get(formats::tn::kSpInAB);
    c->sp_in_r_w = get(formats::tn::kSpInRW);
    c->sp_in_r_b = get(formats::tn::kSpInRB);
    c->sp_exists = get(formats::tn::kSpExists);
    c->sp_pos = get(formats::tn::kSpPos);
    for (uint32_t j = 0; j < m.n_spatial_layers; ++j) get_blk(formats::tn::kSpBlocks, j, &c->sp_blk[j]);
    c->sp_lnf_g = get(formats::tn::kSpLnfG);
    c->sp_lnf_b = get(formats::tn::kSpLnfB);
  } else if (m.encoder == DTPPO_ENCODER_NO_SPATIAL) {
    c->ns_w = get(formats::tn::kNsInW);
    c->ns_b = get(formats::tn::kNsInB);
  } else {
    c->mlp_w1 = get(formats::tn::kMlpEncW1);
    c->mlp_b1 = get(formats::tn::kMlpEncB1);
    c->mlp_w2 = get(formats::tn::kMlpEncW2);
    c->mlp_b2 = get(formats::tn::kMlpEncB2);
  }
  if (has_temporal_transformer(m)) {
    c->tp_in_w = get(formats::tn::kTpInW);
    c->tp_in_b = get(formats::tn::kTpInB);
    c->tp_pos = get(formats::tn::kTpPos);
    for (uint32_t j = 0; j < m.n_temporal_layers; ++j) get_blk(formats::tn::kTpBlocks, j, &c->tp_blk[j]);
    c->tp_lnf_g = get(formats::tn::kTpLnfG);
    c->tp_lnf_b = get(formats::tn::kTpLnfB);
  } else if (m.encoder == DTPPO_ENCODER_GRU_TEMPORAL) {
    c->gru_w_ih = get(formats::tn::kGruWIh);
    c->gru_b_ih = get(formats::tn::kGruBIh);
    c->gru_w_hh = get(formats::tn::kGruWHh);
    c->gru_b_hh = get(formats::tn::kGruBHh);
  }
  if (m.residual != 0u) {
    c->res_w = get(formats::tn::kResW);
    c->res_b = get(formats::tn::kResB);
  }
  c->act_w1 = get(formats::tn::kActorW1);
  c->act_b1 = get(formats::tn::kActorB1);
  c->act_w2 = get(formats::tn::kActorW2);
  c->act_b2 = get(formats::tn::kActorB2);
  if (!ok) return false;
  for (uint32_t i = 0; i < feat_dim(m); ++i) c->inv_std[i] = 1.0f / __builtin_sqrtf(c->var[i] + 1e-8f);
  c->attn_scale = m.head_dim != 0u ? 1.0f / __builtin_sqrtf(static_cast<float>(m.head_dim)) : 0.0f;
  return true;
}

void reset(Core* c) {
  c->steps = 0;
  c->slot = 0;
  c->filled = 0;
  const size_t ring = static_cast<size_t>(c->ring_w) * c->cfg.window;
  for (size_t i = 0; i < ring; ++i) c->ring[i] = 0.0f;
  if (causal(c->cfg)) {
    const size_t kv = static_cast<size_t>(c->cfg.n_temporal_layers) * 2u * c->cfg.window * c->inner;
    for (size_t i = 0; i < kv; ++i) c->kv[i] = 0.0f;
  }
}

void step(Core* cp, const dtppo_rt_agent* self, const dtppo_rt_agent* nb, uint32_t n_nb, float* action) {
  Core& c = *cp;
  const ModelConfig& m = c.cfg;
  const uint32_t L = m.window, dt = m.d_temporal, ld = c.W;
  gather_inputs(c, self, nb, n_nb);

  // Encoder: y (d').
  if (m.encoder == DTPPO_ENCODER_MLP) {
    build_concat(c);
    linear(c.mlp_w1, c.mlp_b1, c.concat, 0, c.ah, 0, 1, m.d_model, concat_dim(m));
    observe_site(c, kFxMlpHid, 0, c.ah, m.d_model);
    opt::gelu_inplace(c.ah, m.d_model);
    linear(c.mlp_w2, c.mlp_b2, c.ah, 0, c.y, 0, 1, dt, m.d_model);
  } else {
    if (m.encoder == DTPPO_ENCODER_NO_SPATIAL) {
      build_concat(c);
      linear(c.ns_w, c.ns_b, c.concat, 0, c.h, 0, 1, m.d_model, concat_dim(m));
      observe_site(c, kFxH, 0, c.h, m.d_model);
    } else {
      spatial(c);
    }
    if (m.encoder == DTPPO_ENCODER_GRU_TEMPORAL) {
      linear(c.gru_w_ih, c.gru_b_ih, c.h, 0, c.ring + c.slot * c.ring_w, 0, 1, 3 * dt, m.d_model);
      observe_site(c, kFxGru, 0, c.ring + c.slot * c.ring_w, 3 * dt);
      const uint32_t n = c.filled < L ? c.filled + 1u : L;
      for (uint32_t i = 0; i < dt; ++i) c.g[i] = 0.0f;
      for (uint32_t i = 0; i < n; ++i) {
        const uint32_t s = (c.slot + L - (n - 1u - i)) % L;
        const float* gi = c.ring + s * c.ring_w;
        linear(c.gru_w_hh, c.gru_b_hh, c.g, 0, c.tmp3, 0, 1, 3 * dt, dt);
        observe_site(c, kFxGru, 1, c.tmp3, 3 * dt);
        for (uint32_t k = 0; k < dt; ++k) {
          const float r = sigmoid(gi[k] + c.tmp3[k]);
          const float zg = sigmoid(gi[dt + k] + c.tmp3[dt + k]);
          const float nn = tanh_f(gi[2 * dt + k] + r * c.tmp3[2 * dt + k]);
          c.g[k] = (1.0f - zg) * nn + zg * c.g[k];
        }
      }
      for (uint32_t i = 0; i < dt; ++i) c.y[i] = c.g[i];
    } else if (causal(m)) {
      float* X = c.X;
      linear(c.tp_in_w, c.tp_in_b, c.h, 0, X, 0, 1, dt, m.d_model);
      for (uint32_t i = 0; i < dt; ++i) X[i] += c.tp_pos[c.slot * dt + i];
      observe_site(c, kFxTpX, 0, X, dt);
      for (uint32_t j = 0; j < m.n_temporal_layers; ++j) block_causal(c, c.tp_blk[j], j, X);
      layernorm(X, 0, c.tp_lnf_g, c.tp_lnf_b, c.y, 0, 1, dt);
    } else {
      linear(c.tp_in_w, c.tp_in_b, c.h, 0, c.ring + c.slot * c.ring_w, 0, 1, dt, m.d_model);
      const uint32_t n = c.filled < L ? c.filled + 1u : L;
      float* X = c.X;
      for (uint32_t i = 0; i < n; ++i) {
        const uint32_t s = (c.slot + L - (n - 1u - i)) % L;
        const float* u = c.ring + s * c.ring_w;
        const float* p = c.tp_pos + (L - n + i) * dt;
        for (uint32_t k = 0; k < dt; ++k) X[i * ld + k] = u[k] + p[k];
      }
      observe_rows(c, kFxTpX, 0, X, ld, 0, n, dt);
      for (uint32_t j = 0; j < m.n_temporal_layers; ++j) {
        const bool last = j + 1 == m.n_temporal_layers;
        block(c, c.tp_blk[j], kTp, j, X, n, dt, nullptr, last ? n - 1u : 0u, n);
      }
      layernorm(X + (n - 1u) * ld, 0, c.tp_lnf_g, c.tp_lnf_b, c.y, 0, 1, dt);
    }
  }

  // Residual link and actor.
  observe_site(c, kFxY, 0, c.y, dt);
  if (m.residual != 0u) {
    linear(c.res_w, c.res_b, c.x, 0, c.z, 0, 1, dt, m.obs_dim);
    observe_site(c, kFxZ, 0, c.z, dt);
    for (uint32_t i = 0; i < dt; ++i) c.z[i] += c.y[i];
  } else {
    for (uint32_t i = 0; i < dt; ++i) c.z[i] = c.y[i];
  }
  observe_site(c, kFxZ, 1, c.z, dt);
  if (c.observe == nullptr) {
    linear(c.act_w1, c.act_b1, c.z, 0, c.ah, 0, 1, m.head_hidden, dt, kEpiTanh);
  } else {
    linear(c.act_w1, c.act_b1, c.z, 0, c.ah, 0, 1, m.head_hidden, dt);
    observe_site(c, kFxA1, 0, c.ah, m.head_hidden);
    opt::tanh_inplace(c.ah, m.head_hidden);
  }
  float mu[DTPPO_RT_ACT_DIM];
  linear(c.act_w2, c.act_b2, c.ah, 0, mu, 0, 1, DTPPO_RT_ACT_DIM, m.head_hidden);
  observe_site(c, kFxMu, 0, mu, DTPPO_RT_ACT_DIM);
  const float lim = c.bundle.action_clip;
  for (uint32_t i = 0; i < DTPPO_RT_ACT_DIM; ++i)
    action[i] = mu[i] > lim ? lim : (mu[i] < -lim ? -lim : mu[i]);

  if (L != 0u) {
    c.slot = c.slot + 1u == L ? 0u : c.slot + 1u;
    if (c.filled < L) ++c.filled;
  }
  if (c.steps != 0xFFFFFFFFu) ++c.steps;
}

}  // namespace dtppo::rt
