// MARDPG's recurrent centralized critic: Q over the sequence of one ego's joint inputs (joint_input.h),
//   e_t = relu(W1 x_t + b1),  g_t = GRU(e_t, g_{t-1})  (PyTorch's equations, gate order r, z, n),
//   Q_t = w3 relu(W2 g_t + b2) + b3,
// the recurrent variant of critic.h (R-MADDPG / RDPG style: fc, GRU, fc). The GRU cell is the model's
// (trainer/model/layers.h, the one the gru_temporal encoder uses). Parameters are one flat buffer with
// tensors at offsets rounded up to 16 elements, as critic.h's. A run of P steps of S sequences is laid out
// step-major (row p * S + s); an invalid step keeps its sequence's state (left padding of sequences that
// start later). Backward is truncated backpropagation through time over the P steps of the call: the
// state the call starts from (g0, e.g. the end of a burn-in run) is an input; its gradient is returned
// on request but the caller does not pass it further back. Templated on the scalar (double for the
// gradient checks).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "ddpg/critic.h"
#include "model/aligned.h"
#include "model/layers.h"
#include "model/random.h"

namespace dtppo::ddpg {

struct RCriticShape {
  int in = 0, hidden = 256;
  std::size_t H() const { return static_cast<std::size_t>(hidden); }
  std::size_t w1() const { return 0; }
  std::size_t b1() const { return w1() + round16(H() * static_cast<std::size_t>(in)); }
  std::size_t w_ih() const { return b1() + round16(H()); }
  std::size_t b_ih() const { return w_ih() + round16(3 * H() * H()); }
  std::size_t w_hh() const { return b_ih() + round16(3 * H()); }
  std::size_t b_hh() const { return w_hh() + round16(3 * H() * H()); }
  std::size_t w2() const { return b_hh() + round16(3 * H()); }
  std::size_t b2() const { return w2() + round16(H() * H()); }
  std::size_t w3() const { return b2() + round16(H()); }
  std::size_t b3() const { return w3() + round16(H()); }
  std::size_t total() const { return b3() + 16; }
};

// PyTorch's defaults: nn.Linear U(+-1/sqrt(fan_in)) for weight and bias, nn.GRU U(+-1/sqrt(hidden)) for
// all four tensors; from the trainer's own random stream.
template <class T>
void init_rcritic(const RCriticShape& s, std::uint64_t seed, T* p) {
  std::uint64_t rng = seed * 0x9E3779B97F4A7C15ull + 0x6A09E667u;
  auto fill = [&](std::size_t off, std::size_t n, int fan_in) {
    fill_fan_in_uniform(rng, p, off, n, fan_in);
  };
  for (std::size_t i = 0; i < s.total(); ++i) p[i] = T(0);
  const std::size_t H = s.H();
  fill(s.w1(), H * static_cast<std::size_t>(s.in), s.in);
  fill(s.b1(), H, s.in);
  fill(s.w_ih(), 3 * H * H, s.hidden);
  fill(s.b_ih(), 3 * H, s.hidden);
  fill(s.w_hh(), 3 * H * H, s.hidden);
  fill(s.b_hh(), 3 * H, s.hidden);
  fill(s.w2(), H * H, s.hidden);
  fill(s.b2(), H, s.hidden);
  fill(s.w3(), H, s.hidden);
  fill(s.b3(), 1, s.hidden);
}

// What backward needs from forward (one cache per concurrent run). Buffers grow and are then reused.
template <class T>
struct RCriticCache {
  int P = 0, S = 0;
  trainer::AVec<T> e, gi, g, gh, r, z, n, h2;  // e [P*S, H], gi [P*S, 3H], g [(P+1)*S, H] (g[0] = g0), ...
  std::vector<std::uint8_t> valid;             // [P*S]
  trainer::AVec<T> dh2, dG, dgc, dgp, dgi, dgh, de;  // backward scratch
};

// q[P*S] = Q_t over P steps of S sequences from the states g0 [S, H] (null: zeros). x [P*S, in];
// valid [P*S] (null: all valid). After the call c.g holds every state: row (p+1)*S + s = g after step p.
template <class T>
void rcritic_forward(const RCriticShape& s, const T* p, const T* x, const std::uint8_t* valid, int P, int S,
                     const T* g0, RCriticCache<T>& c, T* q) {
  namespace L = trainer::layers;
  const int H = s.hidden;
  const std::size_t n = static_cast<std::size_t>(P) * S, Hs = s.H();
  c.P = P;
  c.S = S;
  trainer::grow(c.e, n * Hs);
  trainer::grow(c.gi, n * 3 * Hs);
  trainer::grow(c.g, (n + S) * Hs);
  trainer::grow(c.gh, n * 3 * Hs);
  trainer::grow(c.r, n * Hs);
  trainer::grow(c.z, n * Hs);
  trainer::grow(c.n, n * Hs);
  trainer::grow(c.h2, n * Hs);
  c.valid.assign(n, 1);
  if (valid) std::copy(valid, valid + n, c.valid.begin());
  const int N = static_cast<int>(n);
  L::linear_forward(c.e.data(), x, p + s.w1(), p + s.b1(), N, s.in, H);
  for (std::size_t k = 0; k < n * Hs; ++k) c.e[k] = c.e[k] > T(0) ? c.e[k] : T(0);
  L::linear_forward(c.gi.data(), c.e.data(), p + s.w_ih(), p + s.b_ih(), N, H, 3 * H);
  if (g0)
    std::copy(g0, g0 + static_cast<std::size_t>(S) * Hs, c.g.data());
  else
    std::fill(c.g.data(), c.g.data() + static_cast<std::size_t>(S) * Hs, T(0));
  for (int t = 0; t < P; ++t) {
    const std::size_t o = static_cast<std::size_t>(t) * S;
    L::gru_cell_forward(c.g.data() + (o + S) * Hs, c.gh.data() + o * 3 * Hs, c.r.data() + o * Hs,
                        c.z.data() + o * Hs, c.n.data() + o * Hs, c.gi.data() + o * 3 * Hs,
                        c.g.data() + o * Hs, p + s.w_hh(), p + s.b_hh(), c.valid.data() + o, S, H);
  }
  L::linear_forward(c.h2.data(), c.g.data() + static_cast<std::size_t>(S) * Hs, p + s.w2(), p + s.b2(), N, H,
                    H);
  for (std::size_t k = 0; k < n * Hs; ++k) c.h2[k] = c.h2[k] > T(0) ? c.h2[k] : T(0);
  L::linear_forward(q, c.h2.data(), p + s.w3(), p + s.b3(), N, H, 1);
}

// Backward of the last forward on c (same x): dq [P*S] (an invalid step's entry must be 0: its Q is its
// state's, not its own). dp += dL/dparams (null: skip), dx = dL/dx [P*S, in] (null: skip), dg0 = dL/dg0
// [S, H] (null: skip). A ReLU's derivative at exactly 0 is 0 (PyTorch's).
template <class T>
void rcritic_backward(const RCriticShape& s, const T* p, const T* x, RCriticCache<T>& c, const T* dq, T* dp,
                      T* dx, T* dg0) {
  namespace L = trainer::layers;
  const int H = s.hidden, P = c.P, S = c.S;
  const std::size_t n = static_cast<std::size_t>(P) * S, Hs = s.H();
  const int N = static_cast<int>(n);
  trainer::grow(c.dh2, n * Hs);
  trainer::grow(c.dG, n * Hs);
  trainer::grow(c.dgc, static_cast<std::size_t>(S) * Hs);
  trainer::grow(c.dgp, static_cast<std::size_t>(S) * Hs);
  trainer::grow(c.dgi, n * 3 * Hs);
  trainer::grow(c.dgh, static_cast<std::size_t>(S) * 3 * Hs);
  trainer::grow(c.de, n * Hs);
  auto at = [&](T* base, std::size_t off) { return dp ? base + off : static_cast<T*>(nullptr); };
  L::linear_backward(c.dh2.data(), at(dp, s.w3()), at(dp, s.b3()), dq, c.h2.data(), p + s.w3(), N, H, 1);
  for (std::size_t k = 0; k < n * Hs; ++k)
    if (!(c.h2[k] > T(0))) c.dh2[k] = T(0);
  L::linear_backward(c.dG.data(), at(dp, s.w2()), at(dp, s.b2()), c.dh2.data(),
                     c.g.data() + static_cast<std::size_t>(S) * Hs, p + s.w2(), N, H, H);
  std::fill(c.dgc.data(), c.dgc.data() + static_cast<std::size_t>(S) * Hs, T(0));
  for (int t = P - 1; t >= 0; --t) {
    const std::size_t o = static_cast<std::size_t>(t) * S;
    T* dg = c.dG.data() + o * Hs;  // this step's output gradient: its head's plus the later steps'
    for (std::size_t k = 0; k < static_cast<std::size_t>(S) * Hs; ++k) dg[k] += c.dgc[k];
    L::gru_cell_backward(c.dgp.data(), c.dgi.data() + o * 3 * Hs, c.dgh.data(), at(dp, s.w_hh()),
                         at(dp, s.b_hh()), dg, c.gh.data() + o * 3 * Hs, c.r.data() + o * Hs,
                         c.z.data() + o * Hs, c.n.data() + o * Hs, c.g.data() + o * Hs, p + s.w_hh(),
                         c.valid.data() + o, S, H);
    std::swap(c.dgc, c.dgp);
  }
  if (dg0) std::copy(c.dgc.data(), c.dgc.data() + static_cast<std::size_t>(S) * Hs, dg0);
  L::linear_backward(c.de.data(), at(dp, s.w_ih()), at(dp, s.b_ih()), c.dgi.data(), c.e.data(), p + s.w_ih(),
                     N, H, 3 * H);
  for (std::size_t k = 0; k < n * Hs; ++k)
    if (!(c.e[k] > T(0))) c.de[k] = T(0);
  L::linear_backward(dx, at(dp, s.w1()), at(dp, s.b1()), c.de.data(), x, p + s.w1(), N, s.in, H);
}

}  // namespace dtppo::ddpg
