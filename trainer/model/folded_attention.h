// Attention of a few query rows over key rows whose K and V are never formed (the last block of a stack,
// where only the decision / output token is read): the key projection is folded into the query and the
// value projection is applied after the probability-weighted sum of the keys' LN1 rows. Per head h, with
// ln the LN1 output of the key rows, q the query row (bias included) and W_k,h / W_v,h [hd, w]:
//   qt_h  = scale * q_h W_k,h                          [w]  (scale = 1/sqrt(hd))
//   s_hj  = qt_h . ln_j                                     (the key bias adds scale * q_h . b_k,h to
//                                                            every key's score: softmax drops it)
//   p_h   = softmax_j(s_h)
//   lbar_h = sum_j p_hj ln_j                           [w]
//   ao_h  = lbar_h W_v,h^T + b_v,h                     [hd] (the p_hj sum to 1)
// Exactly the attention of layers.h on K = ln W_k^T + b_k, V = ln W_v^T + b_v, at I*w + 2*H*nk*w + I*w
// multiply-adds per query instead of 2*nk*I*w for the K|V rows (quick temporal: 18k instead of 164k).
// b_k gets no gradient: it cancels in the softmax.
#pragma once

#include <algorithm>
#include <cmath>
#include <limits>

#include "layers.h"
#include "parallel.h"
#include "sim/thread_pool.h"

namespace dtppo::trainer {

using ThreadPool = sim::ThreadPool;

struct FoldedDims {
  int w = 0;  // key row width (LN1 output)
  int n_heads = 0;
  int head_dim = 0;
  int maxk = 0;  // row stride of probs per head
  int inner() const { return n_heads * head_dim; }
  int hw() const { return n_heads * w; }  // width of a qt / lbar row
};

// Query rows [q0, q1). qq [nr, I] query projections; ln [n, w] key rows; query q reads keys
// [kbeg[rows[q]], kend[rows[q]]). wk, wv [I, w]; bv [I]. Writes ao [nr, I], qt and lbar [nr, H*w],
// probs [nr, H, maxk] (the cache of the backward pass).
template <class T>
void folded_attention_forward(T* ao, T* qt, T* probs, T* lbar, const T* qq, const T* ln, const T* wk,
                              const T* wv, const T* bv, const int* kbeg, const int* kend, const int* rows,
                              const FoldedDims& d, int q0, int q1) {
  using namespace layers;
  const int w = d.w, H = d.n_heads, hd = d.head_dim, I = d.inner(), HW = d.hw(), nq = q1 - q0;
  if (nq <= 0) return;
  const T scale = T(1) / std::sqrt(T(hd));
  const std::size_t o_hw = static_cast<std::size_t>(q0) * HW, o_i = static_cast<std::size_t>(q0) * I;
  for (int h = 0; h < H; ++h) {
    MapMS<T> Qt(qt + o_hw + static_cast<std::size_t>(h) * w, nq, w, Eigen::OuterStride<>(HW));
    Qt.noalias() =
        scale * (CMapMS<T>(qq + o_i + static_cast<std::size_t>(h) * hd, nq, hd, Eigen::OuterStride<>(I)) *
                 CMapM<T>(wk + static_cast<std::size_t>(h) * hd * w, hd, w));
  }
  for (int q = q0; q < q1; ++q) {
    const int kb = kbeg[rows[q]], nk = kend[rows[q]] - kb;
    const T* K = ln + static_cast<std::size_t>(kb) * w;
    for (int h = 0; h < H; ++h) {
      CMapR<T> qh(qt + static_cast<std::size_t>(q) * HW + static_cast<std::size_t>(h) * w, w);
      T* p = probs + (static_cast<std::size_t>(q) * H + h) * d.maxk;
      T mx = -std::numeric_limits<T>::infinity();
      for (int j = 0; j < nk; ++j) {
        p[j] = qh.dot(CMapR<T>(K + static_cast<std::size_t>(j) * w, w));
        mx = std::max(mx, p[j]);
      }
      MapA<T> P(p, nk);
      P = (P - mx).exp();
      P *= T(1) / P.sum();
      MapR<T> lb(lbar + static_cast<std::size_t>(q) * HW + static_cast<std::size_t>(h) * w, w);
      lb.setZero();
      for (int j = 0; j < nk; ++j) lb += p[j] * CMapR<T>(K + static_cast<std::size_t>(j) * w, w);
    }
  }
  for (int h = 0; h < H; ++h) {
    MapMS<T> A(ao + o_i + static_cast<std::size_t>(h) * hd, nq, hd, Eigen::OuterStride<>(I));
    A.rowwise() = CMapR<T>(bv + static_cast<std::size_t>(h) * hd, hd);
    A.noalias() += CMapMS<T>(lbar + o_hw + static_cast<std::size_t>(h) * w, nq, w, Eigen::OuterStride<>(HW)) *
                   CMapM<T>(wv + static_cast<std::size_t>(h) * hd * w, hd, w).transpose();
  }
}

// All nr query rows over threads (each thread its own query rows; pool may be null).
template <class T>
void par_folded_attention_forward(ThreadPool* pool, T* ao, T* qt, T* probs, T* lbar, const T* qq, const T* ln,
                                  const T* wk, const T* wv, const T* bv, const int* kbeg, const int* kend,
                                  const int* rows, const FoldedDims& d, int nr) {
  const int nt = n_par(pool, nr, 16);
  if (nt == 1)
    return folded_attention_forward(ao, qt, probs, lbar, qq, ln, wk, wv, bv, kbeg, kend, rows, d, 0, nr);
  pool->parallel_for(nt, [&](int t) {
    folded_attention_forward(ao, qt, probs, lbar, qq, ln, wk, wv, bv, kbeg, kend, rows, d, nr * t / nt,
                             nr * (t + 1) / nt);
  });
}

// Backward of folded_attention_forward over all nr queries. dao [nr, I] in; dqq [nr, I] out (written);
// dln [n, w] ACCUMULATES the key rows' gradient; dwk, dwv [I, w] and dbv [I] accumulate. dqt, dlbar
// [nr, H*w] are scratch. Heads run on separate threads (each owns its columns and weight rows); the
// per-query part runs on the calling thread because key ranges of different queries may overlap (causal
// mode).
template <class T>
void folded_attention_backward(ThreadPool* pool, T* dln, T* dqq, T* dwk, T* dwv, T* dbv, T* dqt, T* dlbar,
                               const T* dao, const T* qt, const T* probs, const T* lbar, const T* qq,
                               const T* ln, const T* wk, const T* wv, const int* kbeg, const int* kend,
                               const int* rows, const FoldedDims& d, int nr) {
  using namespace layers;
  const int w = d.w, H = d.n_heads, hd = d.head_dim, I = d.inner(), HW = d.hw();
  if (nr <= 0) return;
  const T scale = T(1) / std::sqrt(T(hd));
  const int nt = pool == nullptr ? 1 : std::min(pool->threads(), H);
  auto heads = [&](int t, auto&& f) {
    for (int h = H * t / nt; h < H * (t + 1) / nt; ++h) f(h);
  };
  auto run = [&](auto&& f) {
    if (nt == 1)
      heads(0, f);
    else
      pool->parallel_for(nt, [&](int t) { heads(t, f); });
  };
  // ao_h = lbar_h W_v,h^T + b_v,h
  run([&](int h) {
    CMapMS<T> dA(dao + static_cast<std::size_t>(h) * hd, nr, hd, Eigen::OuterStride<>(I));
    CMapMS<T> Lb(lbar + static_cast<std::size_t>(h) * w, nr, w, Eigen::OuterStride<>(HW));
    MapM<T>(dwv + static_cast<std::size_t>(h) * hd * w, hd, w).noalias() += dA.transpose() * Lb;
    MapR<T>(dbv + static_cast<std::size_t>(h) * hd, hd) += dA.colwise().sum();
    MapMS<T>(dlbar + static_cast<std::size_t>(h) * w, nr, w, Eigen::OuterStride<>(HW)).noalias() =
        dA * CMapM<T>(wv + static_cast<std::size_t>(h) * hd * w, hd, w);
  });
  // lbar_h = sum_j p_hj ln_j; p_h = softmax(s_h); s_hj = qt_h . ln_j
  alignas(64) T dp[1024];
  for (int q = 0; q < nr; ++q) {
    const int kb = kbeg[rows[q]], nk = kend[rows[q]] - kb;
    const T* K = ln + static_cast<std::size_t>(kb) * w;
    T* dK = dln + static_cast<std::size_t>(kb) * w;
    for (int h = 0; h < H; ++h) {
      const std::size_t oq = static_cast<std::size_t>(q) * HW + static_cast<std::size_t>(h) * w;
      CMapR<T> dlb(dlbar + oq, w), qh(qt + oq, w);
      const T* p = probs + (static_cast<std::size_t>(q) * H + h) * d.maxk;
      T pdp = T(0);
      for (int j = 0; j < nk; ++j) {
        dp[j] = dlb.dot(CMapR<T>(K + static_cast<std::size_t>(j) * w, w));
        pdp += p[j] * dp[j];
      }
      MapR<T> dq(dqt + oq, w);
      dq.setZero();
      for (int j = 0; j < nk; ++j) {
        const T ds = p[j] * (dp[j] - pdp);
        CMapR<T> kj(K + static_cast<std::size_t>(j) * w, w);
        dq += ds * kj;
        MapR<T>(dK + static_cast<std::size_t>(j) * w, w) += p[j] * dlb + ds * qh;
      }
    }
  }
  // qt_h = scale * q_h W_k,h
  run([&](int h) {
    CMapMS<T> dQt(dqt + static_cast<std::size_t>(h) * w, nr, w, Eigen::OuterStride<>(HW));
    CMapM<T> Wk(wk + static_cast<std::size_t>(h) * hd * w, hd, w);
    MapMS<T>(dqq + static_cast<std::size_t>(h) * hd, nr, hd, Eigen::OuterStride<>(I)).noalias() =
        scale * (dQt * Wk.transpose());
    MapM<T>(dwk + static_cast<std::size_t>(h) * hd * w, hd, w).noalias() +=
        scale *
        (CMapMS<T>(qq + static_cast<std::size_t>(h) * hd, nr, hd, Eigen::OuterStride<>(I)).transpose() * dQt);
  });
}

}  // namespace dtppo::trainer
