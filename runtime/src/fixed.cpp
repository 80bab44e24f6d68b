#include "fixed.h"

#include "arena.h"
#include "fixed_kernels.h"

namespace dtppo::rt::fx {

namespace {

using namespace formats;

void observe_site(const QCore& c, uint32_t site, uint32_t layer, const int16_t* q, uint32_t n) {
  if (c.observe != nullptr) c.observe(c.observe_user, site, layer, nullptr, q, nullptr, c.fr[site], n);
}
void observe_site32(const QCore& c, uint32_t site, uint32_t layer, const int32_t* q, uint32_t n) {
  if (c.observe != nullptr) c.observe(c.observe_user, site, layer, nullptr, nullptr, q, c.fr[site], n);
}
void observe_rows(const QCore& c, uint32_t site, uint32_t layer, const int16_t* q, uint32_t ld, uint32_t r0,
                  uint32_t r1, uint32_t n) {
  if (c.observe == nullptr) return;
  for (uint32_t r = r0; r < r1; ++r) observe_site(c, site, layer, q + r * ld, n);
}
void obs_rows32(const QCore& c, uint32_t site, uint32_t layer, const int32_t* q, uint32_t ld, uint32_t r0,
                uint32_t r1, uint32_t n) {
  if (c.observe == nullptr) return;
  for (uint32_t r = r0; r < r1; ++r) observe_site32(c, site, layer, q + r * ld, n);
}

// int16 outputs
inline void lin(const QLin& L, const int16_t* X, uint32_t ldx, int fx, int16_t* Y, uint32_t ldy, int fy,
                uint32_t rows, uint32_t out, uint32_t in) {
  if (L.w16 == nullptr)
    opt::qlinear(L.w, L.rec, L.b, L.fb, X, ldx, fx, Y, ldy, fy, rows, out, in);
  else
    opt::qlinear_g(nullptr, L.w16, L.rec, L.b, L.fb, X, ldx, fx, Y, nullptr, false, ldy, fy, rows, out, in);
}
// int32 outputs (the residual streams): stored, or added to them when acc
inline void lin32(const QLin& L, const int16_t* X, uint32_t ldx, int fx, int32_t* Y, uint32_t ldy, int fy,
                  uint32_t rows, uint32_t out, uint32_t in, bool acc) {
  opt::qlinear_g(L.w, L.w16, L.rec, L.b, L.fb, X, ldx, fx, nullptr, Y, acc, ldy, fy, rows, out, in);
}

struct Sites {
  uint32_t X, Ln, Q, K, V, Hid;
};
constexpr Sites kSp{kFxSpX, kFxSpLn, kFxSpQ, kFxSpK, kFxSpV, kFxSpHid};
constexpr Sites kTp{kFxTpX, kFxTpLn, kFxTpQ, kFxTpK, kFxTpV, kFxTpHid};

void block_mlp(const QCore& c, const QBlock& B, const Sites& s, uint32_t layer, int32_t* X, uint32_t w,
               uint32_t q0, uint32_t q1) {
  const uint32_t ld = c.W, hidden = c.cfg.mlp_ratio * w, rows = q1 - q0;
  const int fX = c.fr[s.X], fL = c.fr[s.Ln], fH = c.fr[s.Hid];
  opt::qlayernorm32(X + q0 * ld, ld, rows, w, fX, B.ln2g.v, B.ln2g.f, B.ln2b.v, B.ln2b.f, c.Y + q0 * ld, ld,
                    fL);
  observe_rows(c, s.Ln, layer, c.Y, ld, q0, q1, w);
  lin(B.w1, c.Y + q0 * ld, ld, fL, c.H + q0 * c.hid, c.hid, fH, rows, hidden, w);
  observe_rows(c, s.Hid, layer, c.H, c.hid, q0, q1, hidden);
  for (uint32_t r = q0; r < q1; ++r) opt::gelu_inplace(c.H + r * c.hid, hidden, fH);
  lin32(B.w2, c.H + q0 * c.hid, c.hid, fH, X + q0 * ld, ld, fX, rows, w, hidden, true);
  obs_rows32(c, s.X, layer, X, ld, q0, q1, w);
}

void block(const QCore& c, const QBlock& B, const Sites& s, uint32_t layer, int32_t* X, uint32_t T,
           uint32_t w, const uint8_t* mask, uint32_t q0, uint32_t q1) {
  const uint32_t ld = c.W, in = c.inner;
  const int fX = c.fr[s.X], fL = c.fr[s.Ln], fQ = c.fr[s.Q], fK = c.fr[s.K], fV = c.fr[s.V];
  opt::qlayernorm32(X, ld, T, w, fX, B.ln1g.v, B.ln1g.f, B.ln1b.v, B.ln1b.f, c.Y, ld, fL);
  observe_rows(c, s.Ln, layer, c.Y, ld, 0, T, w);
  lin(B.q, c.Y + q0 * ld, ld, fL, c.Q + q0 * in, in, fQ, q1 - q0, in, w);
  lin(B.k, c.Y, ld, fL, c.K, in, fK, T, in, w);
  lin(B.v, c.Y, ld, fL, c.V, in, fV, T, in, w);
  observe_rows(c, s.Q, layer, c.Q, in, q0, q1, in);
  observe_rows(c, s.K, layer, c.K, in, 0, T, in);
  observe_rows(c, s.V, layer, c.V, in, 0, T, in);
  for (uint32_t r = q0; r < q1; ++r)
    opt::qattend(c.Q + r * in, fQ, c.K, fK, c.V, in, T, mask, c.cfg.n_heads, c.cfg.head_dim, c.score_m, c.P,
                 c.O + r * in);
  lin32(B.o, c.O + q0 * in, in, fV, X + q0 * ld, ld, fX, q1 - q0, w, in, true);
  obs_rows32(c, s.X, layer, X, ld, q0, q1, w);
  block_mlp(c, B, s, layer, X, w, q0, q1);
}

void block_causal(const QCore& c, const QBlock& B, uint32_t layer, int32_t* X) {
  const uint32_t w = c.cfg.d_temporal, in = c.inner, L = c.cfg.window;
  const Sites& s = kTp;
  const int fX = c.fr[s.X], fL = c.fr[s.Ln], fQ = c.fr[s.Q], fK = c.fr[s.K], fV = c.fr[s.V];
  int16_t* Kc = c.kv + static_cast<size_t>(layer) * 2u * L * in;
  int16_t* Vc = Kc + static_cast<size_t>(L) * in;
  opt::qlayernorm32(X, 0, 1, w, fX, B.ln1g.v, B.ln1g.f, B.ln1b.v, B.ln1b.f, c.Y, 0, fL);
  observe_site(c, s.Ln, layer, c.Y, w);
  lin(B.q, c.Y, 0, fL, c.Q, 0, fQ, 1, in, w);
  lin(B.k, c.Y, 0, fL, Kc + c.slot * in, 0, fK, 1, in, w);
  lin(B.v, c.Y, 0, fL, Vc + c.slot * in, 0, fV, 1, in, w);
  observe_site(c, s.Q, layer, c.Q, in);
  observe_site(c, s.K, layer, Kc + c.slot * in, in);
  observe_site(c, s.V, layer, Vc + c.slot * in, in);
  const uint32_t nkeys = c.filled < L ? c.filled + 1u : L;
  opt::qattend(c.Q, fQ, Kc, fK, Vc, in, nkeys, nullptr, c.cfg.n_heads, c.cfg.head_dim, c.score_m, c.P, c.O);
  lin32(B.o, c.O, 0, fV, X, 0, fX, 1, w, in, true);
  observe_site32(c, s.X, layer, X, w);
  block_mlp(c, B, s, layer, X, w, 0, 1);
}

int16_t clip_in(int64_t v, int f) {
  const int64_t lim = int64_t{10} << f;  // MODEL.md: clip to [-10, 10]
  return sat16(v > lim ? lim : (v < -lim ? -lim : v));
}

void gather(QCore& c, const dtppo_rt_agent_q16* self, const dtppo_rt_agent_q16* nb, uint32_t n_nb) {
  const ModelConfig& m = c.cfg;
  const uint32_t fd = feat_dim(m), na = n_agents(m), ad = m.act_dim;
  const int fi = c.fr[kFxIn], fA = c.fr[kFxInA], fR = c.fr[kFxInR];
  auto norm = [&](int32_t raw, uint32_t i) {
    const int32_t* p = c.norm + 3 * i;
    return clip_in(shift_round((static_cast<int64_t>(raw) - p[0]) * p[1], p[2] + 16 - fi), fi);
  };
  for (uint32_t k = 0; k < na; ++k) {
    int16_t* x = c.x + k * fd;
    const dtppo_rt_agent_q16* a = k == 0 ? self : (k - 1 < n_nb ? &nb[k - 1] : nullptr);
    if (a == nullptr) {
      for (uint32_t i = 0; i < fd; ++i) x[i] = 0;
      for (uint32_t i = 0; i < ad; ++i) c.ain[k * ad + i] = 0;
      c.rin[k] = 0;
      c.ex[k] = 0;
      continue;
    }
    for (uint32_t i = 0; i < m.obs_dim; ++i) x[i] = norm(a->obs[i], i);
    for (uint32_t i = 0; i < 3; ++i) {
      const uint32_t p = m.obs_dim + i, v = m.obs_dim + 3 + i;
      x[p] = k == 0 ? int16_t{0} : norm(a->rel_pos[i], p);
      x[v] = k == 0 ? int16_t{0} : norm(a->rel_vel[i], v);
    }
    for (uint32_t i = 0; i < ad; ++i) c.ain[k * ad + i] = sat16(rescale(a->prev_action[i], 16, fA));
    c.rin[k] = sat16(rescale(a->prev_reward, 16, fR));
    c.ex[k] = 1;
  }
}

void build_concat(QCore& c) {
  const ModelConfig& m = c.cfg;
  const uint32_t fd = feat_dim(m), ad = m.act_dim;
  const int16_t one = sat16(int64_t{1} << c.fr[kFxIn]);
  int16_t* p = c.concat;
  for (uint32_t k = 0; k < n_agents(m); ++k) {
    for (uint32_t i = 0; i < fd; ++i) *p++ = c.x[k * fd + i];
    for (uint32_t i = 0; i < ad; ++i) *p++ = sat16(rescale(c.ain[k * ad + i], c.fr[kFxInA], c.fr[kFxIn]));
    *p++ = sat16(rescale(c.rin[k], c.fr[kFxInR], c.fr[kFxIn]));
    *p++ = c.ex[k] != 0 ? one : int16_t{0};
  }
}

int32_t vec_at(const QVec& v, uint32_t i, int f) {
  return sat32(rescale(v.v[i], v.f, f));
}
inline int32_t add32(int32_t a, int32_t b) {
  return sat32(static_cast<int64_t>(a) + b);
}

void spatial(QCore& c) {
  const ModelConfig& m = c.cfg;
  const uint32_t d = m.d_model, ld = c.W, na = n_agents(m), T = n_tokens(m), fd = feat_dim(m);
  const int fi = c.fr[kFxIn], fX = c.fr[kFxSpX];
  int32_t* X = c.X;
  for (uint32_t i = 0; i < d; ++i) X[i] = add32(vec_at(c.sp_dec, i, fX), vec_at(c.sp_pos, i, fX));
  lin32(c.sp_in_o, c.x, fd, fi, X + 1 * ld, 3 * ld, fX, na, d, fd, false);
  lin32(c.sp_in_a, c.ain, m.act_dim, c.fr[kFxInA], X + 2 * ld, 3 * ld, fX, na, d, m.act_dim, false);
  lin32(c.sp_in_r, c.rin, 1, c.fr[kFxInR], X + 3 * ld, 3 * ld, fX, na, d, 1, false);
  c.mask[0] = 1;
  for (uint32_t k = 0; k < na; ++k) {
    const uint32_t erow = c.ex[k] != 0 ? d : 0u;
    for (uint32_t t = 0; t < 3; ++t) {
      const uint32_t row = 1 + 3 * k + t;
      c.mask[row] = c.ex[k];
      int32_t* xr = X + row * ld;
      for (uint32_t i = 0; i < d; ++i) {
        int64_t v = static_cast<int64_t>(xr[i]) + vec_at(c.sp_pos, row * d + i, fX);
        if (t < 2) v += vec_at(c.sp_exists, erow + i, fX);
        xr[i] = sat32(v);
      }
    }
  }
  obs_rows32(c, kFxSpX, 0, X, ld, 0, T, d);
  for (uint32_t j = 0; j < m.n_spatial_layers; ++j) {
    const bool last = j + 1 == m.n_spatial_layers;
    block(c, c.sp_blk[j], kSp, j, X, T, d, c.mask, 0, last ? 1u : T);
  }
  opt::qlayernorm32(X, 0, 1, d, fX, c.sp_lnf_g.v, c.sp_lnf_g.f, c.sp_lnf_b.v, c.sp_lnf_b.f, c.h, 0,
                    c.fr[kFxH]);
  observe_site(c, kFxH, 0, c.h, d);
}

QLin get_lin(const BlobView& v, const char* w, const char* b, bool* ok) {
  BlobTensor tw{}, tb{};
  const bool fw = v.find(w, &tw), fb = v.find(b, &tb);
  *ok = *ok && fw && fb && (tw.dtype == DTPPO_DTYPE_I8 || tw.dtype == DTPPO_DTYPE_I16) &&
        tb.dtype == DTPPO_DTYPE_I32;
  if (!*ok) return QLin{nullptr, nullptr, nullptr, nullptr, 0};
  const bool w16 = tw.dtype == DTPPO_DTYPE_I16;
  return QLin{w16 ? nullptr : static_cast<const int8_t*>(tw.data),
              w16 ? static_cast<const int16_t*>(tw.data) : nullptr, tw.scales,
              static_cast<const int32_t*>(tb.data), tb.scales[1]};
}
QVec get_vec(const BlobView& v, const char* n, bool* ok) {
  BlobTensor t{};
  *ok = *ok && v.find(n, &t) && t.dtype == DTPPO_DTYPE_I32 && t.scales != nullptr;
  if (!*ok) return QVec{nullptr, 0};
  return QVec{static_cast<const int32_t*>(t.data), t.scales[1]};
}

void bind_block(const BlobView& v, const char* prefix, uint32_t j, QBlock* B, bool* ok) {
  TensorSpec s1{}, s2{};
  auto nm = [&](TensorSpec& s, const char* suffix) {
    detail::block_tensor_name(s, prefix, j, suffix);
    return s.name;
  };
  B->ln1g = get_vec(v, nm(s1, tn::kLn1G), ok);
  B->ln1b = get_vec(v, nm(s1, tn::kLn1B), ok);
  B->q = get_lin(v, nm(s1, tn::kAttnWq), nm(s2, tn::kAttnBq), ok);
  B->k = get_lin(v, nm(s1, tn::kAttnWk), nm(s2, tn::kAttnBk), ok);
  B->v = get_lin(v, nm(s1, tn::kAttnWv), nm(s2, tn::kAttnBv), ok);
  B->o = get_lin(v, nm(s1, tn::kAttnWo), nm(s2, tn::kAttnBo), ok);
  B->ln2g = get_vec(v, nm(s1, tn::kLn2G), ok);
  B->ln2b = get_vec(v, nm(s1, tn::kLn2B), ok);
  B->w1 = get_lin(v, nm(s1, tn::kMlpW1), nm(s2, tn::kMlpB1), ok);
  B->w2 = get_lin(v, nm(s1, tn::kMlpW2), nm(s2, tn::kMlpB2), ok);
}

}  // namespace

size_t layout(const ModelConfig& m, uint8_t* base) {
  return lay_out<QCore>(m, base, [&m](Bump& a, QCore& c) {
    const bool gru = m.encoder == DTPPO_ENCODER_GRU_TEMPORAL;
    a.put(c.ring, gru ? static_cast<size_t>(c.ring_w) * m.window : 0u);
    a.put(c.ring32, gru ? 0u : static_cast<size_t>(c.ring_w) * m.window);
    a.put(c.P, c.T);
    a.put(c.g14, m.d_temporal);
    a.put(c.g16, m.d_temporal);
    a.put(c.in_q16, static_cast<size_t>(n_agents(m)) * m.obs_dim);
  });
}

bool bind(QCore* c, const BlobView& v) {
  const ModelConfig& m = c->cfg;
  bool ok = true;
  BlobTensor p{};
  ok = v.find(kFxParamsName, &p) && p.dtype == DTPPO_DTYPE_I32;
  if (!ok) return false;
  const auto* params = static_cast<const int32_t*>(p.data);
  for (uint32_t i = 0; i < kFxSites; ++i) c->fr[i] = params[1 + i];
  c->norm = params + 1 + kFxSites;
  // floor(2^30 / sqrt(head_dim)) = floor(sqrt(2^60 / head_dim))
  c->score_m = m.head_dim != 0u ? static_cast<int64_t>(isqrt((uint64_t{1} << 60) / m.head_dim)) : 0;
  if (has_spatial(m)) {
    c->sp_dec = get_vec(v, tn::kSpDec, &ok);
    c->sp_in_o = get_lin(v, tn::kSpInOW, tn::kSpInOB, &ok);
    c->sp_in_a = get_lin(v, tn::kSpInAW, tn::kSpInAB, &ok);
    c->sp_in_r = get_lin(v, tn::kSpInRW, tn::kSpInRB, &ok);
    c->sp_exists = get_vec(v, tn::kSpExists, &ok);
    c->sp_pos = get_vec(v, tn::kSpPos, &ok);
    for (uint32_t j = 0; j < m.n_spatial_layers; ++j) bind_block(v, tn::kSpBlocks, j, &c->sp_blk[j], &ok);
    c->sp_lnf_g = get_vec(v, tn::kSpLnfG, &ok);
    c->sp_lnf_b = get_vec(v, tn::kSpLnfB, &ok);
  } else if (m.encoder == DTPPO_ENCODER_NO_SPATIAL) {
    c->ns = get_lin(v, tn::kNsInW, tn::kNsInB, &ok);
  } else {
    c->mlp1 = get_lin(v, tn::kMlpEncW1, tn::kMlpEncB1, &ok);
    c->mlp2 = get_lin(v, tn::kMlpEncW2, tn::kMlpEncB2, &ok);
  }
  if (has_temporal_transformer(m)) {
    c->tp_in = get_lin(v, tn::kTpInW, tn::kTpInB, &ok);
    c->tp_pos = get_vec(v, tn::kTpPos, &ok);
    for (uint32_t j = 0; j < m.n_temporal_layers; ++j) bind_block(v, tn::kTpBlocks, j, &c->tp_blk[j], &ok);
    c->tp_lnf_g = get_vec(v, tn::kTpLnfG, &ok);
    c->tp_lnf_b = get_vec(v, tn::kTpLnfB, &ok);
  } else if (m.encoder == DTPPO_ENCODER_GRU_TEMPORAL) {
    c->gru_ih = get_lin(v, tn::kGruWIh, tn::kGruBIh, &ok);
    c->gru_hh = get_lin(v, tn::kGruWHh, tn::kGruBHh, &ok);
  }
  if (m.residual != 0u) c->res = get_lin(v, tn::kResW, tn::kResB, &ok);
  c->act1 = get_lin(v, tn::kActorW1, tn::kActorB1, &ok);
  c->act2 = get_lin(v, tn::kActorW2, tn::kActorB2, &ok);
  return ok;
}

void reset(QCore* c) {
  c->steps = 0;
  c->slot = 0;
  c->filled = 0;
  const size_t ring = static_cast<size_t>(c->ring_w) * c->cfg.window;
  if (c->cfg.encoder == DTPPO_ENCODER_GRU_TEMPORAL)
    for (size_t i = 0; i < ring; ++i) c->ring[i] = 0;
  else
    for (size_t i = 0; i < ring; ++i) c->ring32[i] = 0;
  if (causal(c->cfg)) {
    const size_t kv = static_cast<size_t>(c->cfg.n_temporal_layers) * 2u * c->cfg.window * c->inner;
    for (size_t i = 0; i < kv; ++i) c->kv[i] = 0;
  }
}

void step(QCore* cp, const dtppo_rt_agent_q16* self, const dtppo_rt_agent_q16* nb, uint32_t n_nb,
          int32_t* action) {
  QCore& c = *cp;
  const ModelConfig& m = c.cfg;
  const uint32_t L = m.window, dt = m.d_temporal, ld = c.W;
  const int fi = c.fr[kFxIn], fH = c.fr[kFxH], fY = c.fr[kFxY], fZ = c.fr[kFxZ];
  gather(c, self, nb, n_nb);

  if (m.encoder == DTPPO_ENCODER_MLP) {
    build_concat(c);
    const int fM = c.fr[kFxMlpHid];
    lin(c.mlp1, c.concat, 0, fi, c.ah, 0, fM, 1, m.d_model, concat_dim(m));
    observe_site(c, kFxMlpHid, 0, c.ah, m.d_model);
    opt::gelu_inplace(c.ah, m.d_model, fM);
    lin(c.mlp2, c.ah, 0, fM, c.y, 0, fY, 1, dt, m.d_model);
  } else {
    if (m.encoder == DTPPO_ENCODER_NO_SPATIAL) {
      build_concat(c);
      lin(c.ns, c.concat, 0, fi, c.h, 0, fH, 1, m.d_model, concat_dim(m));
      observe_site(c, kFxH, 0, c.h, m.d_model);
    } else {
      spatial(c);
    }
    if (m.encoder == DTPPO_ENCODER_GRU_TEMPORAL) {
      const int fG = c.fr[kFxGru];
      int16_t* gi_new = c.ring + c.slot * c.ring_w;
      lin(c.gru_ih, c.h, 0, fH, gi_new, 0, fG, 1, 3 * dt, m.d_model);
      observe_site(c, kFxGru, 0, gi_new, 3 * dt);
      const uint32_t n = c.filled < L ? c.filled + 1u : L;
      for (uint32_t i = 0; i < dt; ++i) {
        c.g16[i] = 0;
        c.g14[i] = 0;
      }
      for (uint32_t i = 0; i < n; ++i) {
        const uint32_t s = (c.slot + L - (n - 1u - i)) % L;
        const int16_t* gi = c.ring + s * c.ring_w;
        lin(c.gru_hh, c.g14, 0, 14, c.tmp3, 0, fG, 1, 3 * dt, dt);
        observe_site(c, kFxGru, 1, c.tmp3, 3 * dt);
        for (uint32_t k = 0; k < dt; ++k) {
          const int64_t r = opt::sigmoid_q16(static_cast<int64_t>(gi[k]) + c.tmp3[k], fG);
          const int64_t zg = opt::sigmoid_q16(static_cast<int64_t>(gi[dt + k]) + c.tmp3[dt + k], fG);
          const int64_t pre = static_cast<int64_t>(gi[2 * dt + k]) + shift_round(r * c.tmp3[2 * dt + k], 16);
          const int64_t nn = opt::tanh_q16(pre, fG);
          c.g16[k] = static_cast<int32_t>(shift_round((65536 - zg) * nn + zg * c.g16[k], 16));
          c.g14[k] = sat16(rescale(c.g16[k], 16, 14));
        }
      }
      for (uint32_t i = 0; i < dt; ++i) c.y[i] = sat16(rescale(c.g16[i], 16, fY));
    } else if (has_temporal_transformer(m) && m.temporal_mode == DTPPO_TEMPORAL_CAUSAL) {
      int32_t* X = c.X;
      const int fX = c.fr[kFxTpX];
      lin32(c.tp_in, c.h, 0, fH, X, 0, fX, 1, dt, m.d_model, false);
      for (uint32_t i = 0; i < dt; ++i) X[i] = add32(X[i], vec_at(c.tp_pos, c.slot * dt + i, fX));
      observe_site32(c, kFxTpX, 0, X, dt);
      for (uint32_t j = 0; j < m.n_temporal_layers; ++j) block_causal(c, c.tp_blk[j], j, X);
      opt::qlayernorm32(X, 0, 1, dt, fX, c.tp_lnf_g.v, c.tp_lnf_g.f, c.tp_lnf_b.v, c.tp_lnf_b.f, c.y, 0, fY);
    } else {
      const int fX = c.fr[kFxTpX];
      lin32(c.tp_in, c.h, 0, fH, c.ring32 + c.slot * c.ring_w, 0, fX, 1, dt, m.d_model, false);
      const uint32_t n = c.filled < L ? c.filled + 1u : L;
      int32_t* X = c.X;
      for (uint32_t i = 0; i < n; ++i) {
        const uint32_t s = (c.slot + L - (n - 1u - i)) % L;
        const int32_t* u = c.ring32 + s * c.ring_w;
        for (uint32_t k = 0; k < dt; ++k)
          X[i * ld + k] = add32(u[k], vec_at(c.tp_pos, (L - n + i) * dt + k, fX));
      }
      obs_rows32(c, kFxTpX, 0, X, ld, 0, n, dt);
      for (uint32_t j = 0; j < m.n_temporal_layers; ++j) {
        const bool last = j + 1 == m.n_temporal_layers;
        block(c, c.tp_blk[j], kTp, j, X, n, dt, nullptr, last ? n - 1u : 0u, n);
      }
      opt::qlayernorm32(X + (n - 1u) * ld, 0, 1, dt, fX, c.tp_lnf_g.v, c.tp_lnf_g.f, c.tp_lnf_b.v,
                        c.tp_lnf_b.f, c.y, 0, fY);
    }
  }
  observe_site(c, kFxY, 0, c.y, dt);

  if (m.residual != 0u) {
    lin(c.res, c.x, 0, fi, c.z, 0, fZ, 1, dt, m.obs_dim);
    observe_site(c, kFxZ, 0, c.z, dt);
    for (uint32_t i = 0; i < dt; ++i) c.z[i] = sat16(static_cast<int64_t>(c.z[i]) + rescale(c.y[i], fY, fZ));
  } else {
    for (uint32_t i = 0; i < dt; ++i) c.z[i] = sat16(rescale(c.y[i], fY, fZ));
  }
  observe_site(c, kFxZ, 1, c.z, dt);
  const int fA = c.fr[kFxA1], fMu = c.fr[kFxMu];
  lin(c.act1, c.z, 0, fZ, c.ah, 0, fA, 1, m.head_hidden, dt);
  observe_site(c, kFxA1, 0, c.ah, m.head_hidden);
  for (uint32_t i = 0; i < m.head_hidden; ++i) c.ah[i] = sat16(rescale(opt::tanh_q16(c.ah[i], fA), 16, 14));
  int16_t mu[DTPPO_RT_ACT_DIM];
  lin(c.act2, c.ah, 0, 14, mu, 0, fMu, 1, DTPPO_RT_ACT_DIM, m.head_hidden);
  observe_site(c, kFxMu, 0, mu, DTPPO_RT_ACT_DIM);
  for (uint32_t i = 0; i < DTPPO_RT_ACT_DIM; ++i) {
    const int64_t a = rescale(mu[i], fMu, 16);
    action[i] = static_cast<int32_t>(a > 65536 ? 65536 : (a < -65536 ? -65536 : a));
  }
  c.slot = c.slot + 1u == L ? 0u : c.slot + 1u;
  if (c.filled < L) ++c.filled;
  if (c.steps != 0xFFFFFFFFu) ++c.steps;
}

}  // namespace dtppo::rt::fx
