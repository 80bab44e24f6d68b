// Pre-LN transformer block (MODEL.md): X = X + MHA(LN1(X)); X = X + W2 GELU(W1 LN2(X) + b1) + b2.
// Forward keeps what backward needs in a BlockCache; the scratch buffers of backward are shared by all
// blocks of a stack (BlockScratch). Buffers only grow (no per-call allocation at a steady batch shape).
#pragma once

#include <stdexcept>
#include <vector>

#include "aligned.h"
#include "folded_attention.h"
#include "layers.h"
#include "parallel.h"
#include "shared_rows_qkv.h"

namespace dtppo::trainer {

template <class T>
struct BlockWeights {  // views into the flat parameter (or gradient) buffer
  T* ln1g;
  T* ln1b;
  T* wqkv;
  T* bqkv;
  T* wo;
  T* bo;
  T* ln2g;
  T* ln2b;
  T* w1;
  T* b1;
  T* w2;
  T* b2;
};

struct AttnMask {  // per query row: key range [kbeg, kend); per key row: key_ok (may be null)
  const int* kbeg = nullptr;
  const int* kend = nullptr;
  const std::uint8_t* key_ok = nullptr;
  int maxk = 0;
  const int* splits = nullptr;  // n_splits + 1 row boundaries no key range crosses (attention_splits)
  int n_splits = 1;
};

struct BlockDims {
  int w = 0;  // token width
  int n_heads = 0;
  int head_dim = 0;
  int hid = 0;  // mlp_ratio * w
  int inner() const { return n_heads * head_dim; }
};

// hgrad holds GELU'(pre-activation) of the MLP (kept instead of the pre-activation: backward is one
// multiply, no second tanh). lnq, qq: the gathered LN1 rows and their queries of the "output rows only"
// variant; qt, lbar: its folded attention (folded_attention.h).
template <class T>
struct BlockCache {
  AVec<T> x, ln1, m1, r1, qkv, probs, ao, xm, ln2, m2, r2, hgrad, hact, lnq, qq, qt, lbar;
  SharedRowsCache<T> shared;  // block_forward with shared input rows (ln1 is then not written)
  // n input rows; n_out rows whose output is computed (the "output rows only" last block, which forms no
  // qkv rows; -1: all n).
  void reserve(int n, const BlockDims& d, int maxk, int n_out = -1) {
    const std::size_t N = static_cast<std::size_t>(n);
    const std::size_t R = n_out < 0 ? N : static_cast<std::size_t>(n_out);
    grow(x, N * d.w);
    grow(ln1, N * d.w);
    grow(m1, N);
    grow(r1, N);
    if (n_out < 0) grow(qkv, N * 3 * d.inner());
    grow(probs, R * d.n_heads * maxk);
    grow(ao, R * d.inner());
    grow(xm, R * d.w);
    grow(ln2, R * d.w);
    grow(m2, R);
    grow(r2, R);
    grow(hgrad, R * d.hid);
    grow(hact, R * d.hid);
  }
};

template <class T>
struct BlockScratch {
  AVec<T> dh, dln, dao, dqkv, dxm, lnred, dqq, dlnq, dqt, dlbar;
  SharedRowsScratch<T> shared;
  void reserve(int n, const BlockDims& d) {
    const std::size_t N = static_cast<std::size_t>(n);
    grow(dh, N * d.hid);
    grow(dln, N * d.w);
    grow(dao, N * d.inner());
    grow(dqkv, N * 3 * d.inner());
    grow(dxm, N * d.w);
  }
};

// Attention over the row chunks of m.splits, one task per chunk.
template <class T>
void par_attention_forward(ThreadPool* pool, T* out, T* probs, const T* qkv, const AttnMask& m, int n,
                           const BlockDims& d) {
  if (pool == nullptr || m.splits == nullptr || m.n_splits <= 1)
    return layers::attention_forward(out, probs, qkv, m.kbeg, m.kend, m.key_ok, n, d.n_heads, d.head_dim,
                                     m.maxk);
  pool->parallel_for(m.n_splits, [&](int t) {
    layers::attention_forward(out, probs, qkv, m.kbeg, m.kend, m.key_ok, n, d.n_heads, d.head_dim, m.maxk,
                              m.splits[t], m.splits[t + 1]);
  });
}
template <class T>
void par_attention_backward(ThreadPool* pool, T* dqkv, const T* dout, const T* probs, const T* qkv,
                            const AttnMask& m, int n, const BlockDims& d) {
  if (pool == nullptr || m.splits == nullptr || m.n_splits <= 1)
    return layers::attention_backward(dqkv, dout, probs, qkv, m.kbeg, m.kend, n, d.n_heads, d.head_dim,
                                      m.maxk);
  pool->parallel_for(m.n_splits, [&](int t) {
    layers::attention_backward(dqkv, dout, probs, qkv, m.kbeg, m.kend, n, d.n_heads, d.head_dim, m.maxk,
                               m.splits[t], m.splits[t + 1]);
  });
}

// c.x must hold the block input [n, w] (the caller writes it there); y [n, w] receives the output
// (y may be the next block's c.x). pool may be null (single-threaded). sr (may be null): c.x's rows are
// sums of shared rows (shared_rows_qkv.h), which LN1 + QKV then exploit.
template <class T>
void block_forward(ThreadPool* pool, T* y, BlockCache<T>& c, const BlockWeights<const T>& p,
                   const BlockDims& d, const AttnMask& m, int n, const SharedRows<T>* sr = nullptr) {
  using namespace layers;
  const int w = d.w, I = d.inner();
  c.reserve(n, d, m.maxk);
  if (sr != nullptr) {
    shared_rows_qkv_forward(pool, c.qkv.data(), c.m1.data(), c.r1.data(), c.shared, c.x.data(), *sr, p.ln1g,
                            p.ln1b, p.wqkv, p.bqkv, n, w, 3 * I);
  } else {
    par_layernorm_forward(pool, c.ln1.data(), c.m1.data(), c.r1.data(), c.x.data(), p.ln1g, p.ln1b, n, w);
    par_linear_forward(pool, c.qkv.data(), c.ln1.data(), p.wqkv, p.bqkv, n, w, 3 * I);
  }
  par_attention_forward(pool, c.ao.data(), c.probs.data(), c.qkv.data(), m, n, d);
  const std::size_t nw = static_cast<std::size_t>(n) * w;
  std::copy(c.x.data(), c.x.data() + nw, c.xm.data());
  par_linear_forward(pool, c.xm.data(), c.ao.data(), p.wo, p.bo, n, I, w, /*accumulate=*/true);
  par_layernorm_forward(pool, c.ln2.data(), c.m2.data(), c.r2.data(), c.xm.data(), p.ln2g, p.ln2b, n, w);
  par_linear_forward(pool, c.hgrad.data(), c.ln2.data(), p.w1, p.b1, n, w, d.hid);
  par_elementwise<T>(pool, static_cast<std::size_t>(n) * d.hid, [&](std::size_t a, std::size_t k) {
    gelu_forward_grad(c.hact.data() + a, c.hgrad.data() + a, c.hgrad.data() + a, k);
  });
  std::copy(c.xm.data(), c.xm.data() + nw, y);
  par_linear_forward(pool, y, c.hact.data(), p.w2, p.b2, n, d.hid, w, /*accumulate=*/true);
}

// dy [n, w]: gradient into the block output. dx [n, w] receives the gradient into the block input
// (dx may equal dy). Parameter gradients accumulate into g. With shared input rows (sr, as in the
// forward pass) the gradient through LN1's centring and the QKV product ACCUMULATES into du [nu, w] and
// dv [nv, w] instead: the input row x_r = u[iu[r]] + v[iv[r]] then gets dx_r + du[iu[r]] + dv[iv[r]].
template <class T>
void block_backward(ThreadPool* pool, T* dx, BlockScratch<T>& s, const BlockWeights<T>& g,
                    const BlockCache<T>& c, const BlockWeights<const T>& p, const BlockDims& d,
                    const AttnMask& m, const T* dy, int n, const SharedRows<T>* sr = nullptr, T* du = nullptr,
                    T* dv = nullptr) {
  using namespace layers;
  const int w = d.w, I = d.inner();
  s.reserve(n, d);
  const std::size_t nw = static_cast<std::size_t>(n) * w;
  T* dxm = s.dxm.data();
  std::copy(dy, dy + nw, dxm);
  // MLP branch.
  par_linear_backward(pool, s.dh.data(), g.w2, g.b2, dy, c.hact.data(), p.w2, n, d.hid, w);
  par_elementwise<T>(pool, static_cast<std::size_t>(n) * d.hid, [&](std::size_t a, std::size_t k) {
    mul_backward(s.dh.data() + a, s.dh.data() + a, c.hgrad.data() + a, k);
  });
  par_linear_backward(pool, s.dln.data(), g.w1, g.b1, s.dh.data(), c.ln2.data(), p.w1, n, w, d.hid);
  par_layernorm_backward(pool, s.lnred, dxm, g.ln2g, g.ln2b, s.dln.data(), c.xm.data(), c.m2.data(),
                         c.r2.data(), p.ln2g, n, w, true);
  // Attention branch.
  par_linear_backward(pool, s.dao.data(), g.wo, g.bo, dxm, c.ao.data(), p.wo, n, I, w);
  const std::size_t nq = static_cast<std::size_t>(n) * 3 * I;
  par_elementwise<T>(pool, nq, [&](std::size_t a, std::size_t k) {
    std::fill(s.dqkv.data() + a, s.dqkv.data() + a + k, T(0));
  });
  par_attention_backward(pool, s.dqkv.data(), s.dao.data(), c.probs.data(), c.qkv.data(), m, n, d);
  if (sr != nullptr) {
    if (dx != dxm) std::copy(dxm, dxm + nw, dx);
    shared_rows_qkv_backward(pool, dx, du, dv, g.ln1g, g.ln1b, g.wqkv, g.bqkv, s.shared, s.dqkv.data(),
                             c.shared, c.x.data(), c.m1.data(), c.r1.data(), *sr, p.ln1g, p.ln1b, p.wqkv, n,
                             w, 3 * I);
    return;
  }
  par_linear_backward(pool, s.dln.data(), g.wqkv, g.bqkv, s.dqkv.data(), c.ln1.data(), p.wqkv, n, w, 3 * I);
  if (dx != dxm) std::copy(dxm, dxm + nw, dx);
  par_layernorm_backward(pool, s.lnred, dx, g.ln1g, g.ln1b, s.dln.data(), c.x.data(), c.m1.data(),
                         c.r1.data(), p.ln1g, n, w, true);
}

// The last block of a stack when only the rows `rows[0..nr)` of its output are needed (the spatial decision
// tokens, the temporal output tokens): LN1 runs on every row (the keys), the Q projection, the attention
// (folded_attention.h: no K|V rows are formed), the output projection, LN2 and the MLP only on the nr query
// rows. c.x holds the full input [n, w]; y [nr, w]. The caches ao, probs, xm, ln2, m2, r2, hgrad, hact, lnq,
// qq, qt, lbar hold nr rows. The mask must not use key_ok.
template <class T>
void block_forward_rows(ThreadPool* pool, T* y, BlockCache<T>& c, const BlockWeights<const T>& p,
                        const BlockDims& d, const AttnMask& m, int n, const int* rows, int nr) {
  using namespace layers;
  const int w = d.w, I = d.inner();
  const FoldedDims fd{w, d.n_heads, d.head_dim, m.maxk};
  if (m.key_ok != nullptr) throw std::invalid_argument("block_forward_rows: key_ok masks are not supported");
  c.reserve(n, d, m.maxk, nr);
  grow(c.lnq, static_cast<std::size_t>(nr) * w);
  grow(c.qq, static_cast<std::size_t>(nr) * I);
  grow(c.qt, static_cast<std::size_t>(nr) * fd.hw());
  grow(c.lbar, static_cast<std::size_t>(nr) * fd.hw());
  par_layernorm_forward(pool, c.ln1.data(), c.m1.data(), c.r1.data(), c.x.data(), p.ln1g, p.ln1b, n, w);
  for (int q = 0; q < nr; ++q)
    std::copy(c.ln1.data() + static_cast<std::size_t>(rows[q]) * w,
              c.ln1.data() + static_cast<std::size_t>(rows[q] + 1) * w,
              c.lnq.data() + static_cast<std::size_t>(q) * w);
  par_linear_forward(pool, c.qq.data(), c.lnq.data(), p.wqkv, p.bqkv, nr, w, I);
  const std::size_t wk = static_cast<std::size_t>(I) * w;  // W_k, W_v: rows [I, 2I), [2I, 3I) of wqkv
  par_folded_attention_forward(pool, c.ao.data(), c.qt.data(), c.probs.data(), c.lbar.data(), c.qq.data(),
                               c.ln1.data(), p.wqkv + wk, p.wqkv + 2 * wk, p.bqkv + 2 * I, m.kbeg, m.kend,
                               rows, fd, nr);
  for (int q = 0; q < nr; ++q)
    std::copy(c.x.data() + static_cast<std::size_t>(rows[q]) * w,
              c.x.data() + static_cast<std::size_t>(rows[q] + 1) * w,
              c.xm.data() + static_cast<std::size_t>(q) * w);
  par_linear_forward(pool, c.xm.data(), c.ao.data(), p.wo, p.bo, nr, I, w, true);
  par_layernorm_forward(pool, c.ln2.data(), c.m2.data(), c.r2.data(), c.xm.data(), p.ln2g, p.ln2b, nr, w);
  par_linear_forward(pool, c.hgrad.data(), c.ln2.data(), p.w1, p.b1, nr, w, d.hid);
  gelu_forward_grad(c.hact.data(), c.hgrad.data(), c.hgrad.data(), static_cast<std::size_t>(nr) * d.hid);
  std::copy(c.xm.data(), c.xm.data() + static_cast<std::size_t>(nr) * w, y);
  par_linear_forward(pool, y, c.hact.data(), p.w2, p.b2, nr, d.hid, w, true);
}

// Backward of block_forward_rows: dy [nr, w] (not modified), dx [n, w] receives the full input gradient.
template <class T>
void block_backward_rows(ThreadPool* pool, T* dx, BlockScratch<T>& s, const BlockWeights<T>& g,
                         const BlockCache<T>& c, const BlockWeights<const T>& p, const BlockDims& d,
                         const AttnMask& m, const T* dy, int n, const int* rows, int nr) {
  using namespace layers;
  const int w = d.w, I = d.inner();
  s.reserve(n, d);
  grow(s.dqq, static_cast<std::size_t>(nr) * I);
  grow(s.dlnq, static_cast<std::size_t>(nr) * w);
  const std::size_t nrw = static_cast<std::size_t>(nr) * w;
  T* dxm = s.dxm.data();
  std::copy(dy, dy + nrw, dxm);
  par_linear_backward(pool, s.dh.data(), g.w2, g.b2, dy, c.hact.data(), p.w2, nr, d.hid, w);
  mul_backward(s.dh.data(), s.dh.data(), c.hgrad.data(), static_cast<std::size_t>(nr) * d.hid);
  par_linear_backward(pool, s.dln.data(), g.w1, g.b1, s.dh.data(), c.ln2.data(), p.w1, nr, w, d.hid);
  par_layernorm_backward(pool, s.lnred, dxm, g.ln2g, g.ln2b, s.dln.data(), c.xm.data(), c.m2.data(),
                         c.r2.data(), p.ln2g, nr, w, true);
  par_linear_backward(pool, s.dao.data(), g.wo, g.bo, dxm, c.ao.data(), p.wo, nr, I, w);
  // The folded attention: dK|dV never exist; the key rows' LN1 gradient accumulates into dln.
  const FoldedDims fd{w, d.n_heads, d.head_dim, m.maxk};
  grow(s.dqt, static_cast<std::size_t>(nr) * fd.hw());
  grow(s.dlbar, static_cast<std::size_t>(nr) * fd.hw());
  std::fill(s.dln.data(), s.dln.data() + static_cast<std::size_t>(n) * w, T(0));
  const std::size_t wk = static_cast<std::size_t>(I) * w;
  folded_attention_backward(pool, s.dln.data(), s.dqq.data(), g.wqkv + wk, g.wqkv + 2 * wk, g.bqkv + 2 * I,
                            s.dqt.data(), s.dlbar.data(), s.dao.data(), c.qt.data(), c.probs.data(),
                            c.lbar.data(), c.qq.data(), c.ln1.data(), p.wqkv + wk, p.wqkv + 2 * wk, m.kbeg,
                            m.kend, rows, fd, nr);
  // Q projection over the query rows.
  par_linear_backward(pool, s.dlnq.data(), g.wqkv, g.bqkv, s.dqq.data(), c.lnq.data(), p.wqkv, nr, w, I);
  for (int q = 0; q < nr; ++q)
    MapR<T>(s.dln.data() + static_cast<std::size_t>(rows[q]) * w, w) +=
        CMapR<T>(s.dlnq.data() + static_cast<std::size_t>(q) * w, w);
  par_layernorm_backward(pool, s.lnred, dx, g.ln1g, g.ln1b, s.dln.data(), c.x.data(), c.m1.data(),
                         c.r1.data(), p.ln1g, n, w, false);
  for (int q = 0; q < nr; ++q)  // the residual path of the query rows
    MapR<T>(dx + static_cast<std::size_t>(rows[q]) * w, w) +=
        CMapR<T>(dxm + static_cast<std::size_t>(q) * w, w);
}

}  // namespace dtppo::trainer
