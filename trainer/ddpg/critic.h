// The centralized critic of MADDPG: Q(x) with x the joint input of one ego drone (critic_input.h), a
// two-hidden-layer ReLU MLP (CleanRL's QNetwork / MADDPG's mlp_model): h1 = relu(W1 x + b1),
// h2 = relu(W2 h1 + b2), Q = w3 h2 + b3. Parameters, gradients and Adam moments are one flat buffer each
// (as the model's: trainer/model/param_table.h), tensors at offsets rounded up to 16 elements. Forward and
// backward by hand on trainer/model/layers.h's linear layer; templated on the scalar (double for the
// gradient checks).
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "model/aligned.h"
#include "model/layers.h"
#include "model/random.h"

namespace dtppo::ddpg {

// The critics' tensors sit at offsets rounded up to 16 elements.
inline std::size_t round16(std::size_t n) {
  return (n + 15) / 16 * 16;
}

// PyTorch's nn.Linear and nn.GRU defaults: n values U(-1/sqrt(fan_in), 1/sqrt(fan_in)) at p + off, from
// the trainer's own random stream (same numbers on every standard library).
template <class T>
void fill_fan_in_uniform(std::uint64_t& rng, T* p, std::size_t off, std::size_t n, int fan_in) {
  const double k = 1.0 / std::sqrt(static_cast<double>(fan_in));
  for (std::size_t i = 0; i < n; ++i) p[off + i] = T((2.0 * trainer::next_uniform(rng) - 1.0) * k);
}

struct CriticShape {
  int in = 0, hidden = 256;
  std::size_t w1() const { return 0; }
  std::size_t b1() const { return w1() + round16(static_cast<std::size_t>(hidden) * in); }
  std::size_t w2() const { return b1() + round16(hidden); }
  std::size_t b2() const { return w2() + round16(static_cast<std::size_t>(hidden) * hidden); }
  std::size_t w3() const { return b2() + round16(hidden); }
  std::size_t b3() const { return w3() + round16(hidden); }
  std::size_t total() const { return b3() + 16; }
};

// PyTorch's nn.Linear default (CleanRL's critic keeps it): weights and biases U(-1/sqrt(fan_in),
// 1/sqrt(fan_in)), from the trainer's own random stream (same numbers on every standard library).
template <class T>
void init_critic(const CriticShape& s, std::uint64_t seed, T* p) {
  std::uint64_t rng = seed * 0x9E3779B97F4A7C15ull + 0x51ED27u;
  auto fill = [&](std::size_t off, std::size_t n, int fan_in) {
    fill_fan_in_uniform(rng, p, off, n, fan_in);
  };
  for (std::size_t i = 0; i < s.total(); ++i) p[i] = T(0);
  const std::size_t H = static_cast<std::size_t>(s.hidden);
  fill(s.w1(), H * static_cast<std::size_t>(s.in), s.in);
  fill(s.b1(), H, s.in);
  fill(s.w2(), H * H, s.hidden);
  fill(s.b2(), H, s.hidden);
  fill(s.w3(), H, s.hidden);
  fill(s.b3(), 1, s.hidden);
}

// What backward needs from forward. Buffers grow to the largest batch and are then reused.
template <class T>
struct CriticCache {
  trainer::AVec<T> h1, h2;  // [n, hidden] post-ReLU
  trainer::AVec<T> d1, d2;  // backward scratch
};

// q[n] = Q(x[n, in]).
template <class T>
void critic_forward(const CriticShape& s, const T* p, const T* x, int n, CriticCache<T>& c, T* q) {
  namespace L = trainer::layers;
  const std::size_t nh = static_cast<std::size_t>(n) * static_cast<std::size_t>(s.hidden);
  trainer::grow(c.h1, nh);
  trainer::grow(c.h2, nh);
  L::linear_forward(c.h1.data(), x, p + s.w1(), p + s.b1(), n, s.in, s.hidden);
  for (std::size_t k = 0; k < nh; ++k) c.h1[k] = c.h1[k] > T(0) ? c.h1[k] : T(0);
  L::linear_forward(c.h2.data(), c.h1.data(), p + s.w2(), p + s.b2(), n, s.hidden, s.hidden);
  for (std::size_t k = 0; k < nh; ++k) c.h2[k] = c.h2[k] > T(0) ? c.h2[k] : T(0);
  L::linear_forward(q, c.h2.data(), p + s.w3(), p + s.b3(), n, s.hidden, 1);
}

// Backward of the last forward on c (same x): dp += dL/dparams (null: skip), dx = dL/dx (null: skip).
// A ReLU's derivative at exactly 0 is taken as 0 (PyTorch's convention).
template <class T>
void critic_backward(const CriticShape& s, const T* p, const T* x, int n, CriticCache<T>& c, const T* dq,
                     T* dp, T* dx) {
  namespace L = trainer::layers;
  const std::size_t nh = static_cast<std::size_t>(n) * static_cast<std::size_t>(s.hidden);
  trainer::grow(c.d1, nh);
  trainer::grow(c.d2, nh);
  L::linear_backward(c.d2.data(), dp ? dp + s.w3() : nullptr, dp ? dp + s.b3() : nullptr, dq, c.h2.data(),
                     p + s.w3(), n, s.hidden, 1);
  for (std::size_t k = 0; k < nh; ++k)
    if (!(c.h2[k] > T(0))) c.d2[k] = T(0);
  L::linear_backward(c.d1.data(), dp ? dp + s.w2() : nullptr, dp ? dp + s.b2() : nullptr, c.d2.data(),
                     c.h1.data(), p + s.w2(), n, s.hidden, s.hidden);
  for (std::size_t k = 0; k < nh; ++k)
    if (!(c.h1[k] > T(0))) c.d1[k] = T(0);
  L::linear_backward(dx, dp ? dp + s.w1() : nullptr, dp ? dp + s.b1() : nullptr, c.d1.data(), x, p + s.w1(),
                     n, s.in, s.hidden);
}

// target = (1 - tau) target + tau online, elementwise (Polyak averaging; tau = 1 copies).
template <class T>
void polyak_update(T* target, const T* online, std::size_t n, double tau) {
  const T a = T(tau), b = T(1.0 - tau);
  for (std::size_t i = 0; i < n; ++i) target[i] = b * target[i] + a * online[i];
}

}  // namespace dtppo::ddpg
