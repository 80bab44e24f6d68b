// Thread-parallel wrappers of the layer functions (row splits; weight gradients split by output rows, so
// no reduction is needed; LayerNorm's dg/db are reduced in a fixed order). pool == nullptr or size 1:
// exactly the single-threaded layer function.
#pragma once

#include <algorithm>
#include <vector>

#include "aligned.h"
#include "layers.h"
#include "sim/thread_pool.h"

namespace dtppo::trainer {

using ThreadPool = sim::ThreadPool;

inline int n_par(const ThreadPool* p, long rows, long min_rows = 32) {
  if (p == nullptr || p->threads() == 1 || rows < 2 * min_rows) return 1;
  return static_cast<int>(std::min<long>(p->threads(), rows / min_rows));
}

// ldy: row stride of y (forward) / dy (backward), 0 = contiguous.
template <class T>
void par_linear_forward(ThreadPool* p, T* y, const T* x, const T* w, const T* b, int n, int in, int out,
                        bool accumulate = false, int ldy = 0) {
  const int nt = n_par(p, n);
  if (nt == 1) return layers::linear_forward(y, x, w, b, n, in, out, accumulate, ldy);
  const int ly = ldy > 0 ? ldy : out;
  p->parallel_for(nt, [&](int t) {
    const int r0 = static_cast<int>(static_cast<long>(n) * t / nt),
              r1 = static_cast<int>(static_cast<long>(n) * (t + 1) / nt);
    layers::linear_forward(y + static_cast<std::size_t>(r0) * ly, x + static_cast<std::size_t>(r0) * in, w, b,
                           r1 - r0, in, out, accumulate, ly);
  });
}

template <class T>
void par_linear_backward(ThreadPool* p, T* dx, T* dw, T* db, const T* dy, const T* x, const T* w, int n,
                         int in, int out, bool accumulate_dx = false, int ldy = 0) {
  const int nt = std::min(n_par(p, n), std::max(1, out / 8));
  if (nt == 1) return layers::linear_backward(dx, dw, db, dy, x, w, n, in, out, accumulate_dx, ldy);
  using namespace layers;
  const int ly = ldy > 0 ? ldy : out;
  p->parallel_for(nt, [&](int t) {
    const int o0 = out * t / nt, o1 = out * (t + 1) / nt;
    CMapMS<T> dYc(dy + o0, n, o1 - o0, Eigen::OuterStride<>(ly));
    if (dw != nullptr)
      MapM<T>(dw + static_cast<std::size_t>(o0) * in, o1 - o0, in).noalias() +=
          dYc.transpose() * CMapM<T>(x, n, in);
    if (db != nullptr) MapR<T>(db + o0, o1 - o0) += dYc.colwise().sum();
    if (dx != nullptr) {
      const int r0 = static_cast<int>(static_cast<long>(n) * t / nt),
                r1 = static_cast<int>(static_cast<long>(n) * (t + 1) / nt);
      MapM<T> dX(dx + static_cast<std::size_t>(r0) * in, r1 - r0, in);
      CMapMS<T> dY(dy + static_cast<std::size_t>(r0) * ly, r1 - r0, out, Eigen::OuterStride<>(ly));
      if (accumulate_dx)
        dX.noalias() += dY * CMapM<T>(w, out, in);
      else
        dX.noalias() = dY * CMapM<T>(w, out, in);
    }
  });
}

template <class T>
void par_layernorm_forward(ThreadPool* p, T* y, T* mean, T* rstd, const T* x, const T* g, const T* b, int n,
                           int w) {
  const int nt = n_par(p, n, 64);
  if (nt == 1) return layers::layernorm_forward(y, mean, rstd, x, g, b, n, w);
  p->parallel_for(nt, [&](int t) {
    const int r0 = n * t / nt, r1 = n * (t + 1) / nt;
    const std::size_t o = static_cast<std::size_t>(r0) * w;
    layers::layernorm_forward(y + o, mean + r0, rstd + r0, x + o, g, b, r1 - r0, w);
  });
}

// scratch: >= n_threads * 2 * w.
template <class T>
void par_layernorm_backward(ThreadPool* p, AVec<T>& scratch, T* dx, T* dg, T* db, const T* dy, const T* x,
                            const T* mean, const T* rstd, const T* g, int n, int w, bool accumulate_dx) {
  const int nt = n_par(p, n, 64);
  if (nt == 1) return layers::layernorm_backward(dx, dg, db, dy, x, mean, rstd, g, n, w, accumulate_dx);
  if (scratch.size() < static_cast<std::size_t>(nt) * 2 * w)
    scratch.resize(static_cast<std::size_t>(nt) * 2 * w);
  std::fill(scratch.begin(), scratch.begin() + static_cast<std::ptrdiff_t>(nt) * 2 * w, T(0));
  p->parallel_for(nt, [&](int t) {
    const int r0 = n * t / nt, r1 = n * (t + 1) / nt;
    const std::size_t o = static_cast<std::size_t>(r0) * w;
    T* pg = scratch.data() + static_cast<std::size_t>(t) * 2 * w;
    layers::layernorm_backward(dx + o, pg, pg + w, dy + o, x + o, mean + r0, rstd + r0, g, r1 - r0, w,
                               accumulate_dx);
  });
  for (int t = 0; t < nt; ++t)
    for (int j = 0; j < w; ++j) {
      dg[j] += scratch[static_cast<std::size_t>(t) * 2 * w + j];
      db[j] += scratch[static_cast<std::size_t>(t) * 2 * w + w + j];
    }
}

template <class T, class F>
void par_elementwise(ThreadPool* p, std::size_t n, F&& f) {  // f(begin, count)
  const int nt = n_par(p, static_cast<long>(n / 256), 16);
  if (nt == 1) return f(std::size_t{0}, n);
  p->parallel_for(nt, [&](int t) {
    const std::size_t a = n * t / nt / 16 * 16, b = (t + 1 == nt) ? n : n * (t + 1) / nt / 16 * 16;
    f(a, b - a);
  });
}

// Row boundaries [0 = s_0 < s_1 < ... < s_k = n] for the attention backward: no query at or after s_j
// has a key before s_j (dK/dV of a chunk stay inside it). Picks the valid boundary nearest each even split.
inline void attention_splits(std::vector<int>& splits, std::vector<int>& scratch, const int* kbeg, int n,
                             int nt) {
  splits.assign(1, 0);
  if (nt <= 1 || n == 0) {
    splits.push_back(n);
    return;
  }
  scratch.resize(static_cast<std::size_t>(n) + 1);
  scratch[n] = n;
  for (int i = n - 1; i >= 0; --i) scratch[i] = std::min(scratch[i + 1], kbeg[i]);  // suffix min of kbeg
  for (int t = 1; t < nt; ++t) {
    int r = static_cast<int>(static_cast<long>(n) * t / nt);
    while (r < n && scratch[r] < r) ++r;  // next valid boundary
    if (r > splits.back() && r < n) splits.push_back(r);
  }
  splits.push_back(n);
}

}  // namespace dtppo::trainer
