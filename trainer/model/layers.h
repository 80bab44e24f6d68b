// One function per layer, forward and backward, batched over rows, templated on the scalar (double for the
// gradient checks, float for training), in the style of llm.c. Every tensor is a row-major block of a flat
// buffer: activations [rows, width], weights [out, in] (y = x W^T + b, PyTorch's nn.Linear).
// Backward functions ACCUMULATE into parameter gradients (dw += ...), and write or accumulate the input
// gradient as documented. No allocation happens inside any of these functions.
#pragma once

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace dtppo::trainer::layers {

template <class T>
using MatR = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
template <class T>
using MapM = Eigen::Map<MatR<T>>;
template <class T>
using CMapM = Eigen::Map<const MatR<T>>;
template <class T>
using RowV = Eigen::Matrix<T, 1, Eigen::Dynamic>;
template <class T>
using MapR = Eigen::Map<RowV<T>>;
template <class T>
using CMapR = Eigen::Map<const RowV<T>>;
template <class T>
using MapA = Eigen::Map<Eigen::Array<T, Eigen::Dynamic, 1>>;
template <class T>
using CMapA = Eigen::Map<const Eigen::Array<T, Eigen::Dynamic, 1>>;

// ---------------------------------------------------------------------------------------------------------
// Linear: y[n,out] = x[n,in] w[out,in]^T + b[out] (b may be null). accumulate: y += instead of y =.
// ldy: row stride of y (0 = out), so y may be a column block of a wider matrix (e.g. the K|V part of qkv).
template <class T>
using MapMS = Eigen::Map<MatR<T>, 0, Eigen::OuterStride<>>;
template <class T>
using CMapMS = Eigen::Map<const MatR<T>, 0, Eigen::OuterStride<>>;

template <class T>
void linear_forward(T* y, const T* x, const T* w, const T* b, int n, int in, int out, bool accumulate = false,
                    int ldy = 0) {
  if (n <= 0) return;
  MapMS<T> Y(y, n, out, Eigen::OuterStride<>(ldy > 0 ? ldy : out));
  CMapM<T> X(x, n, in), W(w, out, in);
  if (accumulate) {
    Y.noalias() += X * W.transpose();
    if (b != nullptr) Y.rowwise() += CMapR<T>(b, out);
  } else if (b != nullptr) {  // start from the bias: saves Eigen's zero-fill of Y and a second pass
    Y.rowwise() = CMapR<T>(b, out);
    Y.noalias() += X * W.transpose();
  } else {
    Y.noalias() = X * W.transpose();
  }
}

// dw += dy^T x; db += sum over rows of dy; dx = dy w (dx += dy w when accumulate_dx). Null pointers skip.
// ldy: row stride of dy (0 = out).
template <class T>
void linear_backward(T* dx, T* dw, T* db, const T* dy, const T* x, const T* w, int n, int in, int out,
                     bool accumulate_dx = false, int ldy = 0) {
  if (n <= 0) return;
  CMapMS<T> dY(dy, n, out, Eigen::OuterStride<>(ldy > 0 ? ldy : out));
  if (dw != nullptr) MapM<T>(dw, out, in).noalias() += dY.transpose() * CMapM<T>(x, n, in);
  if (db != nullptr) MapR<T>(db, out) += dY.colwise().sum();
  if (dx != nullptr) {
    MapM<T> dX(dx, n, in);
    if (accumulate_dx)
      dX.noalias() += dY * CMapM<T>(w, out, in);
    else
      dX.noalias() = dY * CMapM<T>(w, out, in);
  }
}

// ---------------------------------------------------------------------------------------------------------
// Embedding lookup: y[r] (+)= table[idx[r]] (table [rows_of_table, w]).
template <class T>
void embedding_forward(T* y, const T* table, const int* idx, int n, int w, bool accumulate) {
  for (int r = 0; r < n; ++r) {
    MapR<T> Y(y + static_cast<std::size_t>(r) * w, w);
    CMapR<T> E(table + static_cast<std::size_t>(idx[r]) * w, w);
    if (accumulate)
      Y += E;
    else
      Y = E;
  }
}
// dtable[idx[r]] += dy[r].
template <class T>
void embedding_backward(T* dtable, const T* dy, const int* idx, int n, int w) {
  for (int r = 0; r < n; ++r)
    MapR<T>(dtable + static_cast<std::size_t>(idx[r]) * w, w) +=
        CMapR<T>(dy + static_cast<std::size_t>(r) * w, w);
}

// ---------------------------------------------------------------------------------------------------------
// LayerNorm over each row: y = g * (x - mean) * rstd + b, rstd = 1/sqrt(var + 1e-5), biased variance.
// mean, rstd [n] are kept for backward.
template <class T>
void layernorm_forward(T* y, T* mean, T* rstd, const T* x, const T* g, const T* b, int n, int w) {
  CMapR<T> G(g, w), B(b, w);
  for (int r = 0; r < n; ++r) {
    CMapR<T> X(x + static_cast<std::size_t>(r) * w, w);
    const T m = X.mean();
    const T v = (X.array() - m).square().mean();
    const T rs = T(1) / std::sqrt(v + T(1e-5));
    mean[r] = m;
    rstd[r] = rs;
    MapR<T>(y + static_cast<std::size_t>(r) * w, w) = ((X.array() - m) * rs * G.array() + B.array()).matrix();
  }
}
// dg += sum dy*xhat; db += sum dy; dx (+)= rstd * (dxhat - mean(dxhat) - xhat * mean(dxhat*xhat)), dxhat =
// dy*g. dx must not alias dy.
template <class T>
void layernorm_backward(T* dx, T* dg, T* db, const T* dy, const T* x, const T* mean, const T* rstd,
                        const T* g, int n, int w, bool accumulate_dx) {
  CMapR<T> G(g, w);
  MapR<T> dG(dg, w), dB(db, w);
  for (int r = 0; r < n; ++r) {
    const std::size_t o = static_cast<std::size_t>(r) * w;
    CMapR<T> X(x + o, w), dY(dy + o, w);
    const auto xhat = (X.array() - mean[r]) * rstd[r];
    dG.array() += dY.array() * xhat;
    dB += dY;
    const auto dxhat = dY.array() * G.array();
    const T m1 = dxhat.mean();
    const T m2 = (dxhat * xhat).mean();
    MapR<T> dX(dx + o, w);
    if (accumulate_dx)
      dX.array() += rstd[r] * (dxhat - m1 - xhat * m2);
    else
      dX.array() = rstd[r] * (dxhat - m1 - xhat * m2);
  }
}

// ---------------------------------------------------------------------------------------------------------
// GELU, tanh form: 0.5 x (1 + tanh(sqrt(2/pi) (x + 0.044715 x^3))).
template <class T>
void gelu_forward(T* y, const T* x, std::size_t n) {
  const T c = T(0.7978845608028654);
  CMapA<T> X(x, static_cast<Eigen::Index>(n));
  MapA<T>(y, static_cast<Eigen::Index>(n)) = T(0.5) * X * (T(1) + (c * (X + T(0.044715) * X.cube())).tanh());
}
// dx = dy * gelu'(x). dx may alias dy.
template <class T>
void gelu_backward(T* dx, const T* dy, const T* x, std::size_t n) {
  const T c = T(0.7978845608028654);
  const auto N = static_cast<Eigen::Index>(n);
  CMapA<T> X(x, N);
  const auto t = (c * (X + T(0.044715) * X.cube())).tanh().eval();
  MapA<T>(dx, N) = CMapA<T>(dy, N) * (T(0.5) * (T(1) + t) + T(0.5) * X * (T(1) - t.square()) * c *
                                                                (T(1) + T(3 * 0.044715) * X.square()));
}

// GELU forward that also keeps the derivative: y = gelu(x), dydx = gelu'(x) (one tanh per element; the
// backward is then dx = dy * dydx). dydx may alias x (the pre-activation is not needed afterwards).
template <class T>
void gelu_forward_grad(T* y, T* dydx, const T* x, std::size_t n) {
  const T c = T(0.7978845608028654);
  constexpr std::size_t kChunk = 512;
  alignas(64) T tb[kChunk];
  for (std::size_t a = 0; a < n; a += kChunk) {
    const auto k = static_cast<Eigen::Index>(std::min(kChunk, n - a));
    CMapA<T> X(x + a, k);
    MapA<T> t(tb, k);
    t = (c * (X + T(0.044715) * X.cube())).tanh();
    MapA<T>(y + a, k) = T(0.5) * X * (T(1) + t);
    MapA<T>(dydx + a, k) =
        T(0.5) * (T(1) + t) + T(0.5) * X * (T(1) - t.square()) * c * (T(1) + T(3 * 0.044715) * X.square());
  }
}
// dx = dy * dydx (dx may alias dy).
template <class T>
void mul_backward(T* dx, const T* dy, const T* dydx, std::size_t n) {
  const auto N = static_cast<Eigen::Index>(n);
  MapA<T>(dx, N) = CMapA<T>(dy, N) * CMapA<T>(dydx, N);
}

// tanh activation and its backward from the output: dx = dy * (1 - y^2) (dx may alias dy).
template <class T>
void tanh_forward(T* y, const T* x, std::size_t n) {
  const auto N = static_cast<Eigen::Index>(n);
  MapA<T>(y, N) = CMapA<T>(x, N).tanh();
}
template <class T>
void tanh_backward(T* dx, const T* dy, const T* y, std::size_t n) {
  const auto N = static_cast<Eigen::Index>(n);
  MapA<T>(dx, N) = CMapA<T>(dy, N) * (T(1) - CMapA<T>(y, N).square());
}

// ---------------------------------------------------------------------------------------------------------
// Multi-head attention core. qkv [n, 3*inner]: row i = [q_i | k_i | v_i], head h at columns
// [h*head_dim, (h+1)*head_dim) of each part. Query row i attends to key rows j in [kbeg[i], kend[i]) whose
// key_ok[j] != 0 (key_ok may be null = all keys allowed). This one form covers the three masks of
// MODEL.md: full attention over a group of rows with masked absent-agent keys (spatial), a right-aligned
// window whose empty slots are a masked prefix (kbeg = first present slot), and banded causal attention
// (kbeg = max(i - L + 1, episode start), kend = i + 1).
// out [n, inner] = concat_h softmax(q_h k_h^T / sqrt(head_dim)) v_h; probs [n, n_heads, maxk] keeps the
// softmax (entry j - kbeg[i]); maxk >= max(kend - kbeg). Rows [r0, r1) only (default: all).
// qrows (optional): compute only the query rows qrows[r0..r1) (out, probs and dout are then indexed by the
// position in qrows; keys and dq stay indexed by row) — the last block of a stack needs few outputs.
template <class T, int HD>
using VecH = Eigen::Map<Eigen::Matrix<T, 1, HD>>;  // one head's slice of a row (HD = head_dim or Dynamic)
template <class T, int HD>
using CVecH = Eigen::Map<const Eigen::Matrix<T, 1, HD>>;

template <class T, int HD>
void attention_forward_reference_hd(T* out, T* probs, const T* qkv, const int* kbeg, const int* kend,
                                    const std::uint8_t* key_ok, int n, int n_heads, int head_dim, int maxk,
                                    int r0, int r1, const int* qrows) {
  if (r1 < 0) r1 = n;
  const int inner = n_heads * head_dim, stride = 3 * inner;
  const T scale = T(1) / std::sqrt(T(head_dim));
  for (int qi = r0; qi < r1; ++qi) {
    const int i = qrows != nullptr ? qrows[qi] : qi;
    const int kb = kbeg[i], ke = kend[i];
    for (int h = 0; h < n_heads; ++h) {
      CVecH<T, HD> q(qkv + static_cast<std::size_t>(i) * stride + h * head_dim, head_dim);
      T* p = probs + (static_cast<std::size_t>(qi) * n_heads + h) * maxk;
      T mx = -std::numeric_limits<T>::infinity();
      for (int j = kb; j < ke; ++j) {
        if (key_ok != nullptr && key_ok[j] == 0) {
          p[j - kb] = -std::numeric_limits<T>::infinity();
          continue;
        }
        CVecH<T, HD> k(qkv + static_cast<std::size_t>(j) * stride + inner + h * head_dim, head_dim);
        const T s = q.dot(k) * scale;
        p[j - kb] = s;
        mx = std::max(mx, s);
      }
      VecH<T, HD> o(out + static_cast<std::size_t>(qi) * inner + h * head_dim, head_dim);
      o.setZero();
      if (mx == -std::numeric_limits<T>::infinity()) {  // no allowed key: output 0, probs 0
        for (int j = kb; j < ke; ++j) p[j - kb] = T(0);
        continue;
      }
      T sum = T(0);
      for (int j = kb; j < ke; ++j) {
        const T e = (p[j - kb] == -std::numeric_limits<T>::infinity()) ? T(0) : std::exp(p[j - kb] - mx);
        p[j - kb] = e;
        sum += e;
      }
      const T inv = T(1) / sum;
      for (int j = kb; j < ke; ++j) {
        p[j - kb] *= inv;
        if (p[j - kb] != T(0))
          o += p[j - kb] *
               CVecH<T, HD>(qkv + static_cast<std::size_t>(j) * stride + 2 * inner + h * head_dim, head_dim);
      }
    }
  }
}

// dqkv += d(attention)/d(qkv) . dout, for query rows [r0, r1). dK and dV land on the key rows, so the caller
// zeroes dqkv first and, when splitting rows over threads, splits at boundaries no key range crosses.
template <class T, int HD>
void attention_backward_k(T* dqkv, const T* dout, const T* probs, const T* qkv, const int* kbeg,
                          const int* kend, int n, int n_heads, int head_dim, int maxk, int r0, int r1,
                          const int* qrows) {
  if (r1 < 0) r1 = n;
  const int inner = n_heads * head_dim, stride = 3 * inner;
  const T scale = T(1) / std::sqrt(T(head_dim));
  T dp[1024];
  for (int qi = r0; qi < r1; ++qi) {
    const int i = qrows != nullptr ? qrows[qi] : qi;
    const int kb = kbeg[i], ke = kend[i];
    for (int h = 0; h < n_heads; ++h) {
      const T* p = probs + (static_cast<std::size_t>(qi) * n_heads + h) * maxk;
      CVecH<T, HD> dO(dout + static_cast<std::size_t>(qi) * inner + h * head_dim, head_dim);
      CVecH<T, HD> q(qkv + static_cast<std::size_t>(i) * stride + h * head_dim, head_dim);
      VecH<T, HD> dq(dqkv + static_cast<std::size_t>(i) * stride + h * head_dim, head_dim);
      T dot = T(0);
      for (int j = kb; j < ke; ++j) {
        if (p[j - kb] == T(0)) {
          dp[j - kb] = T(0);
          continue;
        }
        const std::size_t rj = static_cast<std::size_t>(j) * stride;
        dp[j - kb] = dO.dot(CVecH<T, HD>(qkv + rj + 2 * inner + h * head_dim, head_dim));
        dot += p[j - kb] * dp[j - kb];
        VecH<T, HD>(dqkv + rj + 2 * inner + h * head_dim, head_dim) += p[j - kb] * dO;  // dV
      }
      for (int j = kb; j < ke; ++j) {
        if (p[j - kb] == T(0)) continue;
        const T ds = p[j - kb] * (dp[j - kb] - dot) * scale;
        const std::size_t rj = static_cast<std::size_t>(j) * stride;
        dq += ds * CVecH<T, HD>(qkv + rj + inner + h * head_dim, head_dim);
        VecH<T, HD>(dqkv + rj + inner + h * head_dim, head_dim) += ds * q;  // dK
      }
    }
  }
}

// Dispatch on head_dim: fixed-size kernels for the preset head widths (16: quick/mcu, 25: paper),
// a dynamic-size kernel otherwise. This per-(query, key) form is the reference the chunked kernels below
// are tested against, and their fallback for key spans or head widths beyond their buffers.
template <class T>
void attention_forward_reference(T* out, T* probs, const T* qkv, const int* kbeg, const int* kend,
                                 const std::uint8_t* key_ok, int n, int n_heads, int head_dim, int maxk,
                                 int r0 = 0, int r1 = -1, const int* qrows = nullptr) {
  if (head_dim == 16)
    attention_forward_reference_hd<T, 16>(out, probs, qkv, kbeg, kend, key_ok, n, n_heads, head_dim, maxk, r0,
                                          r1, qrows);
  else if (head_dim == 25)
    attention_forward_reference_hd<T, 25>(out, probs, qkv, kbeg, kend, key_ok, n, n_heads, head_dim, maxk, r0,
                                          r1, qrows);
  else
    attention_forward_reference_hd<T, Eigen::Dynamic>(out, probs, qkv, kbeg, kend, key_ok, n, n_heads,
                                                      head_dim, maxk, r0, r1, qrows);
}
template <class T>
void attention_backward_ref(T* dqkv, const T* dout, const T* probs, const T* qkv, const int* kbeg,
                            const int* kend, int n, int n_heads, int head_dim, int maxk, int r0 = 0,
                            int r1 = -1, const int* qrows = nullptr) {
  if (head_dim == 16)
    attention_backward_k<T, 16>(dqkv, dout, probs, qkv, kbeg, kend, n, n_heads, head_dim, maxk, r0, r1,
                                qrows);
  else if (head_dim == 25)
    attention_backward_k<T, 25>(dqkv, dout, probs, qkv, kbeg, kend, n, n_heads, head_dim, maxk, r0, r1,
                                qrows);
  else
    attention_backward_k<T, Eigen::Dynamic>(dqkv, dout, probs, qkv, kbeg, kend, n, n_heads, head_dim, maxk,
                                            r0, r1, qrows);
}

// Chunked kernels (what the model runs). Consecutive query rows whose key ranges fit in one span of at most
// kAttnSpan key rows form a chunk (a spatial drone-step, a temporal window, a stretch of the causal band);
// per head, the span's keys (forward) or values (backward) are transposed once into a [head_dim, span]
// buffer, so each query's scores q.k_j (and dO.v_j) are one vector loop over its keys instead of a
// horizontal dot product per key; the softmax uses Eigen's vectorised exp. Same function as the reference
// kernels (masked keys get probability exactly 0), rounding differs only in the order of sums.
constexpr int kAttnSpan = 64;    // max key rows of a chunk
constexpr int kAttnMaxHd = 64;   // max head_dim of the chunked kernels
constexpr int kAttnChunkQ = 32;  // max query rows of a chunk

// The chunk starting at query position qi: [qi, qe) and its key span [ub, ue); qe == qi when the query's own
// range does not fit (the caller then uses the reference kernel for that one query).
inline void attention_chunk(const int* kbeg, const int* kend, const int* qrows, int qi, int r1, int& qe,
                            int& ub, int& ue) {
  const int i0 = qrows != nullptr ? qrows[qi] : qi;
  ub = kbeg[i0];
  ue = kend[i0];
  qe = qi;
  if (ue - ub > kAttnSpan) return;
  qe = qi + 1;
  while (qe < r1 && qe - qi < kAttnChunkQ) {
    const int i = qrows != nullptr ? qrows[qe] : qe;
    const int nb = std::min(ub, kbeg[i]), ne = std::max(ue, kend[i]);
    if (ne - nb > kAttnSpan) break;
    ub = nb;
    ue = ne;
    ++qe;
  }
}

// Scores of one query against keys [jb, jb + nk) of a transposed span kt [hd][ldk] (padded with zeros so
// that whole blocks of 8 can be read): s[j] = sum_e qs[e] kt[e][jb + j], j < round_up(nk, 8).
template <class T, int HD>
inline void attention_scores(T* s, const T* qs, const T* kt, int ldk, int jb, int nk, int hd_rt) {
  const int hd = HD > 0 ? HD : hd_rt;
  using R8 = Eigen::Matrix<T, 1, 8>;
  for (int j0 = 0; j0 < nk; j0 += 8) {
    R8 acc = R8::Zero();
    const T* kr = kt + jb + j0;
    for (int e = 0; e < hd; ++e) acc += qs[e] * Eigen::Map<const R8>(kr + static_cast<std::size_t>(e) * ldk);
    Eigen::Map<R8>(s + j0) = acc;
  }
}

// Transpose rows [ub, ub + span) of one head's column block (offset col) of qkv into kt [hd][ldk],
// zero-padded.
template <class T>
inline void attention_transpose(T* kt, int ldk, const T* qkv, int stride, int col, int ub, int span, int hd) {
  for (int e = 0; e < hd; ++e)
    for (int j = span; j < ldk; ++j) kt[static_cast<std::size_t>(e) * ldk + j] = T(0);
  for (int j = 0; j < span; ++j) {
    const T* k = qkv + static_cast<std::size_t>(ub + j) * stride + col;
    for (int e = 0; e < hd; ++e) kt[static_cast<std::size_t>(e) * ldk + j] = k[e];
  }
}

template <class T, int HD>
void attention_forward_chunked(T* out, T* probs, const T* qkv, const int* kbeg, const int* kend,
                               const std::uint8_t* key_ok, int n, int n_heads, int head_dim, int maxk, int r0,
                               int r1, const int* qrows) {
  if (r1 < 0) r1 = n;
  const int hd = HD > 0 ? HD : head_dim;
  const int inner = n_heads * hd, stride = 3 * inner;
  const T scale = T(1) / std::sqrt(T(hd));
  const T ninf = -std::numeric_limits<T>::infinity();
  using MapH = Eigen::Map<Eigen::Matrix<T, 1, (HD > 0 ? HD : Eigen::Dynamic)>>;
  using CMapH = Eigen::Map<const Eigen::Matrix<T, 1, (HD > 0 ? HD : Eigen::Dynamic)>>;
  constexpr int kLd = kAttnSpan + 16;
  alignas(64) T kt[kLd * kAttnMaxHd];
  alignas(64) T sc[kAttnSpan + 8];
  alignas(64) T qs[kAttnMaxHd];
  alignas(64) T acc[kAttnMaxHd];
  int qi = r0;
  while (qi < r1) {
    int qe, ub, ue;
    attention_chunk(kbeg, kend, qrows, qi, r1, qe, ub, ue);
    if (qe == qi) {
      attention_forward_reference(out, probs, qkv, kbeg, kend, key_ok, n, n_heads, hd, maxk, qi, qi + 1,
                                  qrows);
      ++qi;
      continue;
    }
    const int span = ue - ub, ldk = (span + 15) / 8 * 8;  // room for a block of 8 from any start
    for (int h = 0; h < n_heads; ++h) {
      attention_transpose(kt, ldk, qkv, stride, inner + h * hd, ub, span, hd);
      for (int q = qi; q < qe; ++q) {
        const int i = qrows != nullptr ? qrows[q] : q;
        const int kb = kbeg[i], nk = kend[i] - kb, nk8 = (nk + 7) / 8 * 8;
        T* p = probs + (static_cast<std::size_t>(q) * n_heads + h) * maxk;
        T* o = out + static_cast<std::size_t>(q) * inner + h * hd;
        const T* qv = qkv + static_cast<std::size_t>(i) * stride + h * hd;
        for (int e = 0; e < hd; ++e) qs[e] = qv[e] * scale;
        attention_scores<T, HD>(sc, qs, kt, ldk, kb - ub, nk, hd);
        for (int j = nk; j < nk8; ++j) sc[j] = ninf;
        if (key_ok != nullptr)
          for (int j = 0; j < nk; ++j)
            if (key_ok[kb + j] == 0) sc[j] = ninf;
        T mx = ninf;
        for (int j = 0; j < nk; ++j) mx = std::max(mx, sc[j]);
        if (mx == ninf) {  // no allowed key: output 0, probs 0
          for (int j = 0; j < nk; ++j) p[j] = T(0);
          for (int e = 0; e < hd; ++e) o[e] = T(0);
          continue;
        }
        MapA<T> S(sc, nk8);
        S = (S - mx).exp();
        for (int j = nk; j < nk8; ++j) sc[j] = T(0);  // Eigen's exp clamps: exp(-inf) is ~1e-38 there, not 0
        if (key_ok != nullptr)
          for (int j = 0; j < nk; ++j)
            if (key_ok[kb + j] == 0) sc[j] = T(0);
        S *= T(1) / S.sum();
        MapH A(acc, hd);  // Eigen maps: packet code whatever the compiler can prove about aliasing
        A.setZero();
        for (int j = 0; j < nk; ++j) {
          const T pj = sc[j];
          p[j] = pj;
          A += pj * CMapH(qkv + static_cast<std::size_t>(kb + j) * stride + 2 * inner + h * hd, hd);
        }
        MapH(o, hd) = A;
      }
    }
    qi = qe;
  }
}

template <class T, int HD>
void attention_backward_c(T* dqkv, const T* dout, const T* probs, const T* qkv, const int* kbeg,
                          const int* kend, int n, int n_heads, int head_dim, int maxk, int r0, int r1,
                          const int* qrows) {
  if (r1 < 0) r1 = n;
  const int hd = HD > 0 ? HD : head_dim;
  const int inner = n_heads * hd, stride = 3 * inner;
  const T scale = T(1) / std::sqrt(T(hd));
  using MapH = Eigen::Map<Eigen::Matrix<T, 1, (HD > 0 ? HD : Eigen::Dynamic)>>;
  using CMapH = Eigen::Map<const Eigen::Matrix<T, 1, (HD > 0 ? HD : Eigen::Dynamic)>>;
  constexpr int kLd = kAttnSpan + 16;
  alignas(64) T vt[kLd * kAttnMaxHd];
  alignas(64) T dp[kAttnSpan + 8];
  alignas(64) T dq[kAttnMaxHd];
  alignas(64) T go[kAttnMaxHd];
  alignas(64) T qc[kAttnMaxHd];
  int qi = r0;
  while (qi < r1) {
    int qe, ub, ue;
    attention_chunk(kbeg, kend, qrows, qi, r1, qe, ub, ue);
    if (qe == qi) {
      attention_backward_ref(dqkv, dout, probs, qkv, kbeg, kend, n, n_heads, hd, maxk, qi, qi + 1, qrows);
      ++qi;
      continue;
    }
    const int span = ue - ub, ldk = (span + 15) / 8 * 8;
    for (int h = 0; h < n_heads; ++h) {
      attention_transpose(vt, ldk, qkv, stride, 2 * inner + h * hd, ub, span, hd);
      for (int q = qi; q < qe; ++q) {
        const int i = qrows != nullptr ? qrows[q] : q;
        const int kb = kbeg[i], nk = kend[i] - kb;
        const T* p = probs + (static_cast<std::size_t>(q) * n_heads + h) * maxk;
        const T* dO = dout + static_cast<std::size_t>(q) * inner + h * hd;
        const T* qv = qkv + static_cast<std::size_t>(i) * stride + h * hd;
        MapH GO(go, hd), QC(qc, hd), DQ(dq, hd);
        GO = CMapH(dO, hd);
        QC = CMapH(qv, hd);
        DQ.setZero();
        attention_scores<T, HD>(dp, go, vt, ldk, kb - ub, nk, hd);  // dp[j] = dO . v_j
        T dot = T(0);
        for (int j = 0; j < nk; ++j) dot += p[j] * dp[j];
        for (int j = 0; j < nk; ++j) {
          const T pj = p[j], sj = pj * (dp[j] - dot) * scale;  // d score
          const std::size_t rj = static_cast<std::size_t>(kb + j) * stride + h * hd;
          DQ += sj * CMapH(qkv + rj + inner, hd);
          MapH(dqkv + rj + inner, hd) += sj * QC;      // dK
          MapH(dqkv + rj + 2 * inner, hd) += pj * GO;  // dV
        }
        MapH(dqkv + static_cast<std::size_t>(i) * stride + h * hd, hd) += DQ;
      }
    }
    qi = qe;
  }
}

// What the model calls: the chunked kernels (fixed-size for head_dim 16 and 25), the reference kernels for
// head widths above kAttnMaxHd.
template <class T>
void attention_forward(T* out, T* probs, const T* qkv, const int* kbeg, const int* kend,
                       const std::uint8_t* key_ok, int n, int n_heads, int head_dim, int maxk, int r0 = 0,
                       int r1 = -1, const int* qrows = nullptr) {
  if (head_dim == 16)
    attention_forward_chunked<T, 16>(out, probs, qkv, kbeg, kend, key_ok, n, n_heads, head_dim, maxk, r0, r1,
                                     qrows);
  else if (head_dim == 25)
    attention_forward_chunked<T, 25>(out, probs, qkv, kbeg, kend, key_ok, n, n_heads, head_dim, maxk, r0, r1,
                                     qrows);
  else if (head_dim <= kAttnMaxHd)
    attention_forward_chunked<T, 0>(out, probs, qkv, kbeg, kend, key_ok, n, n_heads, head_dim, maxk, r0, r1,
                                    qrows);
  else
    attention_forward_reference(out, probs, qkv, kbeg, kend, key_ok, n, n_heads, head_dim, maxk, r0, r1,
                                qrows);
}
template <class T>
void attention_backward(T* dqkv, const T* dout, const T* probs, const T* qkv, const int* kbeg,
                        const int* kend, int n, int n_heads, int head_dim, int maxk, int r0 = 0, int r1 = -1,
                        const int* qrows = nullptr) {
  if (head_dim == 16)
    attention_backward_c<T, 16>(dqkv, dout, probs, qkv, kbeg, kend, n, n_heads, head_dim, maxk, r0, r1,
                                qrows);
  else if (head_dim == 25)
    attention_backward_c<T, 25>(dqkv, dout, probs, qkv, kbeg, kend, n, n_heads, head_dim, maxk, r0, r1,
                                qrows);
  else if (head_dim <= kAttnMaxHd)
    attention_backward_c<T, 0>(dqkv, dout, probs, qkv, kbeg, kend, n, n_heads, head_dim, maxk, r0, r1, qrows);
  else
    attention_backward_ref(dqkv, dout, probs, qkv, kbeg, kend, n, n_heads, head_dim, maxk, r0, r1, qrows);
}

// ---------------------------------------------------------------------------------------------------------
// Two-layer MLP heads: out = W2 act(W1 x + b1) + b2 with act = tanh (actor, critic) or GELU (predictor,
// mlp encoder). hpre / hact [n, hid] are kept for backward (hpre unused for tanh).
enum class Act { Tanh, Gelu };

template <class T>
void mlp2_forward(T* out, T* hpre, T* hact, const T* x, const T* w1, const T* b1, const T* w2, const T* b2,
                  int n, int in, int hid, int nout, Act act) {
  linear_forward(hpre, x, w1, b1, n, in, hid);
  const std::size_t m = static_cast<std::size_t>(n) * hid;
  if (act == Act::Tanh)
    tanh_forward(hact, hpre, m);
  else
    gelu_forward(hact, hpre, m);
  linear_forward(out, hact, w2, b2, n, hid, nout);
}
// dh [n, hid] is scratch. dx (+)= as in linear_backward (dx may be null).
template <class T>
void mlp2_backward(T* dx, T* dw1, T* db1, T* dw2, T* db2, T* dh, const T* dout, const T* x, const T* hpre,
                   const T* hact, const T* w1, const T* w2, int n, int in, int hid, int nout, Act act,
                   bool accumulate_dx) {
  linear_backward(dh, dw2, db2, dout, hact, w2, n, hid, nout);
  const std::size_t m = static_cast<std::size_t>(n) * hid;
  if (act == Act::Tanh)
    tanh_backward(dh, dh, hact, m);
  else
    gelu_backward(dh, dh, hpre, m);
  linear_backward(dx, dw1, db1, dh, x, w1, n, in, hid, accumulate_dx);
}

// ---------------------------------------------------------------------------------------------------------
// Gaussian policy with state-independent log_std [act_dim]:
// log_prob = sum_j -0.5 ((a_j - mu_j)/sigma_j)^2 - log sigma_j - 0.5 log(2 pi); entropy = sum_j 0.5 + 0.5
// log(2 pi) + log sigma_j. Rows are act_dim wide; `dims` (default all) = how many leading components form
// the distribution (an action component the drone does not fly is not part of the policy's likelihood).
template <class T>
void gaussian_log_prob(T* logp, const T* mu, const T* log_std, const T* a, int n, int act_dim,
                       int dims = -1) {
  const T half_log_2pi = T(0.9189385332046727);
  if (dims < 0) dims = act_dim;
  for (int i = 0; i < n; ++i) {
    T s = T(0);
    for (int j = 0; j < dims; ++j) {
      const T z = (a[i * act_dim + j] - mu[i * act_dim + j]) * std::exp(-log_std[j]);
      s += T(-0.5) * z * z - log_std[j] - half_log_2pi;
    }
    logp[i] = s;
  }
}
// dmu += dlogp * (a - mu)/sigma^2; dlog_std += dlogp * (z^2 - 1).
template <class T>
void gaussian_log_prob_backward(T* dmu, T* dlog_std, const T* dlogp, const T* mu, const T* log_std,
                                const T* a, int n, int act_dim, int dims = -1) {
  if (dims < 0) dims = act_dim;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < dims; ++j) {
      const T is = std::exp(-log_std[j]);
      const T z = (a[i * act_dim + j] - mu[i * act_dim + j]) * is;
      dmu[i * act_dim + j] += dlogp[i] * z * is;
      dlog_std[j] += dlogp[i] * (z * z - T(1));
    }
  }
}
template <class T>
T gaussian_entropy(const T* log_std, int act_dim) {
  T s = T(0);
  for (int j = 0; j < act_dim; ++j) s += T(0.5) + T(0.9189385332046727) + log_std[j];
  return s;
}
template <class T>
void gaussian_entropy_backward(T* dlog_std, T dentropy, int act_dim) {
  for (int j = 0; j < act_dim; ++j) dlog_std[j] += dentropy;
}

// ---------------------------------------------------------------------------------------------------------
// GRU cell (PyTorch equations, gate order r, z, n), batched over n rows of hidden size H.
// gi [n, 3H] = W_ih x + b_ih (precomputed, shared across windows); gh [n, 3H] = W_hh g_prev + b_hh (kept);
// r, z, nn [n, H] kept. valid[i] == 0 keeps row i at g = g_prev (an empty window slot: the hidden state
// stays zero until the window's first step).
template <class T>
void gru_cell_forward(T* g, T* gh, T* r, T* z, T* nn, const T* gi, const T* g_prev, const T* w_hh,
                      const T* b_hh, const std::uint8_t* valid, int n, int H) {
  linear_forward(gh, g_prev, w_hh, b_hh, n, H, 3 * H);
  for (int i = 0; i < n; ++i) {
    const std::size_t o3 = static_cast<std::size_t>(i) * 3 * H, o = static_cast<std::size_t>(i) * H;
    for (int k = 0; k < H; ++k) {
      if (valid != nullptr && valid[i] == 0) {
        g[o + k] = g_prev[o + k];
        r[o + k] = z[o + k] = nn[o + k] = T(0);
        continue;
      }
      const T rr = T(1) / (T(1) + std::exp(-(gi[o3 + k] + gh[o3 + k])));
      const T zz = T(1) / (T(1) + std::exp(-(gi[o3 + H + k] + gh[o3 + H + k])));
      const T n_ = std::tanh(gi[o3 + 2 * H + k] + rr * gh[o3 + 2 * H + k]);
      r[o + k] = rr;
      z[o + k] = zz;
      nn[o + k] = n_;
      g[o + k] = (T(1) - zz) * n_ + zz * g_prev[o + k];
    }
  }
}
// Given dg [n, H] (gradient into this step's output), writes dgi [n, 3H] (gradient of the input part,
// zero for invalid rows), accumulates dw_hh, db_hh, and writes dg_prev [n, H] (may alias dg only if
// dgh scratch [n, 3H] is separate — it is).
template <class T>
void gru_cell_backward(T* dg_prev, T* dgi, T* dgh, T* dw_hh, T* db_hh, const T* dg, const T* gh, const T* r,
                       const T* z, const T* nn, const T* g_prev, const T* w_hh, const std::uint8_t* valid,
                       int n, int H) {
  for (int i = 0; i < n; ++i) {
    const std::size_t o3 = static_cast<std::size_t>(i) * 3 * H, o = static_cast<std::size_t>(i) * H;
    const bool ok = valid == nullptr || valid[i] != 0;
    for (int k = 0; k < H; ++k) {
      if (!ok) {
        dgi[o3 + k] = dgi[o3 + H + k] = dgi[o3 + 2 * H + k] = T(0);
        dgh[o3 + k] = dgh[o3 + H + k] = dgh[o3 + 2 * H + k] = T(0);
        continue;
      }
      const T d = dg[o + k];
      const T dn = d * (T(1) - z[o + k]) * (T(1) - nn[o + k] * nn[o + k]);
      const T dz = d * (g_prev[o + k] - nn[o + k]) * z[o + k] * (T(1) - z[o + k]);
      const T dr = dn * gh[o3 + 2 * H + k] * r[o + k] * (T(1) - r[o + k]);
      dgi[o3 + k] = dr;
      dgi[o3 + H + k] = dz;
      dgi[o3 + 2 * H + k] = dn;
      dgh[o3 + k] = dr;
      dgh[o3 + H + k] = dz;
      dgh[o3 + 2 * H + k] = dn * r[o + k];
    }
  }
  // dg_prev = dg * z (valid) or dg (invalid: g = g_prev) + dgh W_hh.
  for (int i = 0; i < n; ++i) {
    const std::size_t o = static_cast<std::size_t>(i) * H;
    const bool ok = valid == nullptr || valid[i] != 0;
    for (int k = 0; k < H; ++k) dg_prev[o + k] = ok ? dg[o + k] * z[o + k] : dg[o + k];
  }
  linear_backward(dg_prev, dw_hh, db_hh, dgh, g_prev, w_hh, n, H, 3 * H, /*accumulate_dx=*/true);
}

}  // namespace dtppo::trainer::layers
