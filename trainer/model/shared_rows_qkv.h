// LN1 + QKV projection of a block whose input rows are sums of two shared rows, x_r = u[iu[r]] + v[iv[r]]
// (the first temporal block in window mode: a step's projection plus its window position's embedding; a
// step appears in up to L windows, a position in every window). With ubar, vbar the centred rows and rstd_r
// the LayerNorm scale of row r (computed from x_r as usual):
//   LN1(x_r) W^T + b_qkv = rstd_r * (A[iu[r]] + B[iv[r]]) + c0,
//   A = (g * ubar) W^T [nu, O],  B = (g * vbar) W^T [nv, O],  c0 = W beta + b_qkv,
// so the product runs once per shared row instead of once per row (quick, 512 samples: 816 + 20 rows
// instead of 10,240). Exact up to rounding; the gradient of rstd_r flows back into x_r.
#pragma once

#include <algorithm>
#include <cmath>

#include "aligned.h"
#include "layers.h"
#include "parallel.h"
#include "sim/thread_pool.h"

namespace dtppo::trainer {

using ThreadPool = sim::ThreadPool;

template <class T>
struct SharedRows {
  const T* u = nullptr;     // [nu, w]
  const int* iu = nullptr;  // [n] in [0, nu)
  int nu = 0;
  const T* v = nullptr;     // [nv, w]
  const int* iv = nullptr;  // [n] in [0, nv)
  int nv = 0;
};

template <class T>
struct SharedRowsCache {  // forward values kept for backward
  AVec<T> ubar, ug, vbar, vg, A, B, c0;
};

template <class T>
struct SharedRowsScratch {
  AVec<T> dA, dB, dug, dvg, dc0;
};

namespace shared_rows_detail {
template <class T>
void centre(T* bar, T* gbar, const T* x, const T* g, int n, int w) {
  using namespace layers;
  CMapR<T> G(g, w);
  for (int r = 0; r < n; ++r) {
    CMapR<T> X(x + static_cast<std::size_t>(r) * w, w);
    MapR<T> Xb(bar + static_cast<std::size_t>(r) * w, w);
    Xb.array() = X.array() - X.mean();
    MapR<T>(gbar + static_cast<std::size_t>(r) * w, w) = (Xb.array() * G.array()).matrix();
  }
}
}  // namespace shared_rows_detail

// x [n, w]: the rows x_r (for their LayerNorm statistics). Writes qkv [n, O], mean and rstd [n].
template <class T>
void shared_rows_qkv_forward(ThreadPool* pool, T* qkv, T* mean, T* rstd, SharedRowsCache<T>& c, const T* x,
                             const SharedRows<T>& s, const T* g, const T* beta, const T* wqkv, const T* bqkv,
                             int n, int w, int O) {
  using namespace layers;
  const std::size_t W = static_cast<std::size_t>(w);
  grow(c.ubar, s.nu * W);
  grow(c.ug, s.nu * W);
  grow(c.vbar, s.nv * W);
  grow(c.vg, s.nv * W);
  grow(c.A, static_cast<std::size_t>(s.nu) * O);
  grow(c.B, static_cast<std::size_t>(s.nv) * O);
  grow(c.c0, static_cast<std::size_t>(O));
  shared_rows_detail::centre(c.ubar.data(), c.ug.data(), s.u, g, s.nu, w);
  shared_rows_detail::centre(c.vbar.data(), c.vg.data(), s.v, g, s.nv, w);
  par_linear_forward(pool, c.A.data(), c.ug.data(), wqkv, static_cast<const T*>(nullptr), s.nu, w, O);
  par_linear_forward(pool, c.B.data(), c.vg.data(), wqkv, static_cast<const T*>(nullptr), s.nv, w, O);
  MapR<T>(c.c0.data(), O).noalias() = CMapR<T>(beta, w) * CMapM<T>(wqkv, O, w).transpose();
  MapR<T>(c.c0.data(), O) += CMapR<T>(bqkv, O);
  auto rows = [&](int r0, int r1) {
    CMapR<T> C0(c.c0.data(), O);
    for (int r = r0; r < r1; ++r) {
      CMapR<T> X(x + r * W, w);
      const T m = X.mean();
      const T var = (X.array() - m).square().mean();
      const T rs = T(1) / std::sqrt(var + T(1e-5));
      mean[r] = m;
      rstd[r] = rs;
      MapR<T>(qkv + static_cast<std::size_t>(r) * O, O) =
          rs * (CMapR<T>(c.A.data() + static_cast<std::size_t>(s.iu[r]) * O, O) +
                CMapR<T>(c.B.data() + static_cast<std::size_t>(s.iv[r]) * O, O)) +
          C0;
    }
  };
  const int nt = n_par(pool, n, 64);
  if (nt == 1)
    rows(0, n);
  else
    pool->parallel_for(nt, [&](int t) { rows(n * t / nt, n * (t + 1) / nt); });
}

// dqkv [n, O] in. dx [n, w] ACCUMULATES the gradient through rstd_r, du [nu, w] and dv [nv, w] the gradient
// through A and B; dg, dbeta, dw, db accumulate (LN1 gain and bias, W, b_qkv).
template <class T>
void shared_rows_qkv_backward(ThreadPool* pool, T* dx, T* du, T* dv, T* dg, T* dbeta, T* dw, T* db,
                              SharedRowsScratch<T>& sc, const T* dqkv, const SharedRowsCache<T>& c,
                              const T* x, const T* mean, const T* rstd, const SharedRows<T>& s, const T* g,
                              const T* beta, const T* wqkv, int n, int w, int O) {
  using namespace layers;
  const std::size_t W = static_cast<std::size_t>(w);
  grow(sc.dA, static_cast<std::size_t>(s.nu) * O);
  grow(sc.dB, static_cast<std::size_t>(s.nv) * O);
  grow(sc.dug, s.nu * W);
  grow(sc.dvg, s.nv * W);
  grow(sc.dc0, static_cast<std::size_t>(O));
  auto par = [&](int count, int min_count, auto&& f) {  // f(begin, end) over [0, count)
    const int k = n_par(pool, count, min_count);
    if (k == 1) return f(0, count);
    pool->parallel_for(k, [&](int t) { f(count * t / k, count * (t + 1) / k); });
  };
  // d rstd_r = dqkv_r . (A + B); the same rows' dx gets d var_r * 2 (x_r - mean_r) / w.
  par(n, 64, [&](int r0, int r1) {
    for (int r = r0; r < r1; ++r) {
      CMapR<T> dQ(dqkv + static_cast<std::size_t>(r) * O, O);
      const T drs = dQ.dot(CMapR<T>(c.A.data() + static_cast<std::size_t>(s.iu[r]) * O, O) +
                           CMapR<T>(c.B.data() + static_cast<std::size_t>(s.iv[r]) * O, O));
      const T rs = rstd[r], dvar = T(-0.5) * rs * rs * rs * drs;
      MapR<T>(dx + r * W, w).array() += (T(2) * dvar / T(w)) * (CMapR<T>(x + r * W, w).array() - mean[r]);
    }
  });
  // dA, dB, dc0: sums over the rows sharing a row, split by columns (each thread its own columns, every row
  // in order: the sums do not depend on the thread count).
  par(O, 16, [&](int c0, int c1) {
    const int k = c1 - c0;
    for (int i = 0; i < s.nu; ++i)
      std::fill(sc.dA.data() + static_cast<std::size_t>(i) * O + c0,
                sc.dA.data() + static_cast<std::size_t>(i) * O + c1, T(0));
    for (int i = 0; i < s.nv; ++i)
      std::fill(sc.dB.data() + static_cast<std::size_t>(i) * O + c0,
                sc.dB.data() + static_cast<std::size_t>(i) * O + c1, T(0));
    MapR<T> dC(sc.dc0.data() + c0, k);
    dC.setZero();
    for (int r = 0; r < n; ++r) {
      CMapR<T> dQ(dqkv + static_cast<std::size_t>(r) * O + c0, k);
      dC += dQ;
      MapR<T>(sc.dA.data() + static_cast<std::size_t>(s.iu[r]) * O + c0, k) += rstd[r] * dQ;
      MapR<T>(sc.dB.data() + static_cast<std::size_t>(s.iv[r]) * O + c0, k) += rstd[r] * dQ;
    }
  });
  // c0 = W beta + b_qkv
  MapR<T>(db, O) += CMapR<T>(sc.dc0.data(), O);
  MapM<T>(dw, O, w).noalias() += CMapR<T>(sc.dc0.data(), O).transpose() * CMapR<T>(beta, w);
  MapR<T>(dbeta, w).noalias() += CMapR<T>(sc.dc0.data(), O) * CMapM<T>(wqkv, O, w);
  // A = (g ubar) W^T, B = (g vbar) W^T
  par_linear_backward(pool, sc.dug.data(), dw, static_cast<T*>(nullptr), sc.dA.data(), c.ug.data(), wqkv,
                      s.nu, w, O);
  par_linear_backward(pool, sc.dvg.data(), dw, static_cast<T*>(nullptr), sc.dB.data(), c.vg.data(), wqkv,
                      s.nv, w, O);
  // ubar = u - mean(u): du += g dug - mean(g dug); dg += dug ubar (and the same for v).
  auto uncentre = [&](T* dout, T* dgb, const T* bar, int m) {  // dgb is overwritten
    CMapR<T> G(g, w);
    MapR<T> dG(dg, w);
    for (int i = 0; i < m; ++i) {
      MapR<T> D(dgb + i * W, w);
      dG.array() += D.array() * CMapR<T>(bar + i * W, w).array();
      D.array() *= G.array();
      D.array() -= D.mean();
      MapR<T>(dout + i * W, w) += D;
    }
  };
  uncentre(du, sc.dug.data(), c.ubar.data(), s.nu);
  uncentre(dv, sc.dvg.data(), c.vbar.data(), s.nv);
}

}  // namespace dtppo::trainer
