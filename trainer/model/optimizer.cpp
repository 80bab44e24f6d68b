#include "optimizer.h"

#include <cmath>
#include <stdexcept>

namespace dtppo::trainer {

template <class T>
double global_grad_norm(const T* g, std::size_t n) {
  double s = 0.0;
  for (std::size_t i = 0; i < n; ++i) s += static_cast<double>(g[i]) * static_cast<double>(g[i]);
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
  if (s.m.empty() || s.m.size() != s.v.size()) throw std::invalid_argument("adam_step: state not initialised (reset(n))");
  const std::size_t n = s.m.size();
  ++s.step;
  const double bc1 = 1.0 - std::pow(c.beta1, static_cast<double>(s.step));
  const double bc2 = 1.0 - std::pow(c.beta2, static_cast<double>(s.step));
  const T b1 = static_cast<T>(c.beta1), b2 = static_cast<T>(c.beta2);
  const T step_size = static_cast<T>(lr / bc1);
  const T inv_sqrt_bc2 = static_cast<T>(1.0 / std::sqrt(bc2));
  const T eps = static_cast<T>(c.eps);
  T* m = s.m.data();
  T* v = s.v.data();
  for (std::size_t i = 0; i < n; ++i) {
    m[i] = b1 * m[i] + (T(1) - b1) * g[i];
    v[i] = b2 * v[i] + (T(1) - b2) * g[i] * g[i];
    p[i] -= step_size * m[i] / (std::sqrt(v[i]) * inv_sqrt_bc2 + eps);
  }
}

template double global_grad_norm<float>(const float*, std::size_t);
template double global_grad_norm<double>(const double*, std::size_t);
template double clip_grad_norm<float>(float*, std::size_t, double);
template double clip_grad_norm<double>(double*, std::size_t, double);
template void adam_step<float>(float*, const float*, AdamState<float>&, const AdamConfig&, double);
template void adam_step<double>(double*, const double*, AdamState<double>&, const AdamConfig&, double);

}  // namespace dtppo::trainer
