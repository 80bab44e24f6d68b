#include "optimizer.h"

#include <cmath>
#include <stdexcept>

namespace dtppo::trainer {

// Summed in double over 8 interleaved partial sums (a fixed order, so the result depends on nothing but
// the data; the vector units do 8 lanes at once instead of one dependent add per element).
template <class T>
double global_grad_norm(const T* g, std::size_t n) {
  double acc[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  std::size_t i = 0;
  for (; i + 8 <= n; i += 8)
    for (int l = 0; l < 8; ++l) acc[l] += static_cast<double>(g[i + l]) * static_cast<double>(g[i + l]);
  for (int l = 0; i < n; ++i, ++l) acc[l] += static_cast<double>(g[i]) * static_cast<double>(g[i]);
  const double s = ((acc[0] + acc[1]) + (acc[2] + acc[3])) + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
  return std::sqrt(s);
}

template <class T>
double clip_grad_norm(T* g, std::size_t n, double max_norm) {
  const double norm = global_grad_norm(g, n);
  if (max_norm > 0 && norm > max_norm) {
    const T scale = static_cast<T>(max_norm / (norm + 1e-6));  // torch: max_norm / (total_norm + 1e-6)
    for (std::size_t i = 0; i < n; ++i) g[i] *= scale;
  }
  return norm;
}

template <class T>
void adam_step(T* p, const T* g, AdamState<T>& s, const AdamConfig& c, double lr) {
  if (s.m.empty() || s.m.size() != s.v.size())
    throw std::invalid_argument("adam_step: state not initialised (reset(n))");
  const std::size_t n = s.m.size();
  ++s.step;
  const double bc1 = 1.0 - std::pow(c.beta1, static_cast<double>(s.step));
  const double bc2 = 1.0 - std::pow(c.beta2, static_cast<double>(s.step));
  const T b1 = static_cast<T>(c.beta1), b2 = static_cast<T>(c.beta2);
  const T step_size = static_cast<T>(lr / bc1);
  const T inv_sqrt_bc2 = static_cast<T>(1.0 / std::sqrt(bc2));
  const T eps = static_cast<T>(c.eps);
  T* __restrict m = s.m.data();
  T* __restrict v = s.v.data();
  T* __restrict pp = p;
  const T* __restrict gg = g;
  for (std::size_t i = 0; i < n; ++i) {
    m[i] = b1 * m[i] + (T(1) - b1) * gg[i];
    v[i] = b2 * v[i] + (T(1) - b2) * gg[i] * gg[i];
    pp[i] -= step_size * m[i] / (std::sqrt(v[i]) * inv_sqrt_bc2 + eps);
  }
}

template double global_grad_norm<float>(const float*, std::size_t);
template double global_grad_norm<double>(const double*, std::size_t);
template double clip_grad_norm<float>(float*, std::size_t, double);
template double clip_grad_norm<double>(double*, std::size_t, double);
template void adam_step<float>(float*, const float*, AdamState<float>&, const AdamConfig&, double);
template void adam_step<double>(double*, const double*, AdamState<double>&, const AdamConfig&, double);

}  // namespace dtppo::trainer
