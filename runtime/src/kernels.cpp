#include "kernels.h"

namespace dtppo::rt {

namespace ref {

namespace {
// Y[r] = W X[r] + b row by row (W rows ldw floats apart), each result v stored by put(y[o], v).
template <class Put>
void dot_rows(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
              uint32_t rows, uint32_t out, uint32_t in, Put put) {
  for (uint32_t r = 0; r < rows; ++r) {
    const float* x = X + r * ldx;
    float* y = Y + r * ldy;
    for (uint32_t o = 0; o < out; ++o) {
      const float* w = W + static_cast<size_t>(o) * ldw;
      float acc = 0.0f;
      for (uint32_t i = 0; i < in; ++i) acc += w[i] * x[i];
      put(y[o], acc + (b != nullptr ? b[o] : 0.0f));
    }
  }
}
}  // namespace

void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in) {
  dot_rows(W, in, b, X, ldx, Y, ldy, rows, out, in, [](float& y, float v) { y = v; });
}

void linear_ex(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
               uint32_t rows, uint32_t out, uint32_t in, Epilogue epi) {
  dot_rows(W, ldw, b, X, ldx, Y, ldy, rows, out, in, [epi](float& y, float v) {
    switch (epi) {
      case kEpiGelu: y = gelu(v); break;
      case kEpiTanh: y = tanh_f(v); break;
      case kEpiAccum: y += v; break;
      default: y = v; break;
    }
  });
}

void layernorm_rows(const float* X, size_t ldx, const float* g, const float* b, float* Y, size_t ldy,
                    uint32_t rows, uint32_t n) {
  for (uint32_t r = 0; r < rows; ++r) layernorm(X + r * ldx, g, b, Y + r * ldy, n);
}

void attention(const float* Q, size_t ldq, const float* K, const float* V, size_t ldk, uint32_t nq,
               uint32_t nkeys, const uint8_t* mask, uint32_t n_heads, uint32_t hd, float scale, float* O,
               size_t ldo, float* P) {
  for (uint32_t q = 0; q < nq; ++q) {
    for (uint32_t h = 0; h < n_heads; ++h) {
      const float* qh = Q + q * ldq + h * hd;
      float mx = -3.402823466e38f;
      for (uint32_t j = 0; j < nkeys; ++j) {
        if (mask != nullptr && mask[j] == 0) continue;
        const float* kh = K + j * ldk + h * hd;
        float s = 0.0f;
        for (uint32_t i = 0; i < hd; ++i) s += qh[i] * kh[i];
        s *= scale;
        P[j] = s;
        if (s > mx) mx = s;
      }
      float sum = 0.0f;
      for (uint32_t j = 0; j < nkeys; ++j) {
        if (mask != nullptr && mask[j] == 0) {
          P[j] = 0.0f;
          continue;
        }
        P[j] = exp_f(P[j] - mx);
        sum += P[j];
      }
      const float inv = 1.0f / sum;
      float* oh = O + q * ldo + h * hd;
      for (uint32_t i = 0; i < hd; ++i) oh[i] = 0.0f;
      for (uint32_t j = 0; j < nkeys; ++j) {
        if (P[j] == 0.0f) continue;
        const float p = P[j] * inv;
        const float* vh = V + j * ldk + h * hd;
        for (uint32_t i = 0; i < hd; ++i) oh[i] += p * vh[i];
      }
    }
  }
}

void attention_folded(const float* q, const float* Wk, const float* Wv, const float* bv, const float* Y,
                      size_t ldy, uint32_t nkeys, const uint8_t* mask, uint32_t n_heads, uint32_t hd,
                      uint32_t d, float scale, float* o, float* scratch, float* P) {
  float* u = scratch;   // Wk_h^T q_h
  float* ybar = u + d;  // sum_j p_j y_j
  for (uint32_t h = 0; h < n_heads; ++h) {
    const float* qh = q + h * hd;
    for (uint32_t i = 0; i < d; ++i) u[i] = 0.0f;
    for (uint32_t r = 0; r < hd; ++r) {
      const float* wk = Wk + static_cast<size_t>(h * hd + r) * d;
      for (uint32_t i = 0; i < d; ++i) u[i] += qh[r] * wk[i];
    }
    // one head of width d: the query u against the rows y_j as keys and as values
    attention(u, d, Y, Y, ldy, 1, nkeys, mask, 1, d, scale, ybar, d, P);
    linear(Wv + static_cast<size_t>(h) * hd * d, bv + h * hd, ybar, d, o + h * hd, hd, 1, hd, d);
  }
}

void gelu_inplace(float* v, uint32_t n) {
  for (uint32_t i = 0; i < n; ++i) v[i] = gelu(v[i]);
}

void tanh_inplace(float* v, uint32_t n) {
  for (uint32_t i = 0; i < n; ++i) v[i] = tanh_f(v[i]);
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
