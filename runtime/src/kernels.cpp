#include "kernels.h"

namespace dtppo::rt {

namespace ref {

void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in) {
  for (uint32_t r = 0; r < rows; ++r) {
    const float* x = X + r * ldx;
    float* y = Y + r * ldy;
    for (uint32_t o = 0; o < out; ++o) {
      const float* w = W + static_cast<size_t>(o) * in;
      float acc = 0.0f;
      for (uint32_t i = 0; i < in; ++i) acc += w[i] * x[i];
      y[o] = acc + (b != nullptr ? b[o] : 0.0f);
    }
  }
}

}  // namespace ref

void layernorm(const float* x, const float* g, const float* b, float* y, uint32_t n) {
  float mean = 0.0f;
  for (uint32_t i = 0; i < n; ++i) mean += x[i];
  mean /= static_cast<float>(n);
  float var = 0.0f;
  for (uint32_t i = 0; i < n; ++i) {
    const float d = x[i] - mean;
    var += d * d;
  }
  var /= static_cast<float>(n);
  const float inv = 1.0f / __builtin_sqrtf(var + 1e-5f);
  for (uint32_t i = 0; i < n; ++i) y[i] = g[i] * ((x[i] - mean) * inv) + b[i];
}

}  // namespace dtppo::rt
