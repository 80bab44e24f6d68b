// Float32 kernels of the runtime. Each kernel has a portable reference
// version (ref::, plain loops in the order of the equations) and an optimized
// one (opt::, kernels_opt.cpp; the reference one on targets without a vector
// unit); tests/runtime/test_kernels.cpp checks opt == ref within stated
// tolerances. The model code (core.cpp) calls opt:: only.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace dtppo::rt {

// What a linear does with W x + b before it stores it (fused epilogues).
enum Epilogue : uint32_t {
  kEpiNone = 0,   // Y = W x + b
  kEpiGelu = 1,   // Y = gelu(W x + b)
  kEpiTanh = 2,   // Y = tanh(W x + b)
  kEpiAccum = 3,  // Y += W x + b (residual add)
};

namespace ref {
// Y[r] = W X[r] + b for r < rows; W is [out, in] row-major; b may be null.
// X rows are ldx floats apart, Y rows ldy floats apart.
void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in);
// The same with W rows ldw floats apart and an epilogue.
void linear_ex(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
               uint32_t rows, uint32_t out, uint32_t in, Epilogue epi);
// LayerNorm (below) of each of rows vectors of n.
void layernorm_rows(const float* X, size_t ldx, const float* g, const float* b, float* Y, size_t ldy,
                    uint32_t rows, uint32_t n);
// Multi-head attention of nq queries (Q rows ldq apart) over nkeys keys and
// values (K, V rows ldk apart); head h uses columns [h hd, (h+1) hd); keys with
// mask[j] == 0 are never attended (mask may be null); scores are scaled by
// scale. O rows ldo apart. scratch: attention_scratch(nq, nkeys) floats.
void attention(const float* Q, size_t ldq, const float* K, const float* V, size_t ldk, uint32_t nq,
               uint32_t nkeys, const uint8_t* mask, uint32_t n_heads, uint32_t hd, float scale, float* O,
               size_t ldo, float* scratch);
// One query against nkeys rows with the key and value projections folded into the query side: for
// head h, s_j = scale q_h . (Wk_h y_j) and o_h = Wv_h (sum_j p_j y_j) + bv_h, p = softmax(s), where
// Wk_h, Wv_h are rows [h hd, (h+1) hd) of the [n_heads hd, d] projections and y_j the rows of Y (ldy
// apart). The same function as projecting every row and attending: the key bias adds q_h . bk_h to
// every score of a head, which softmax ignores, and the p_j sum to 1. Keys with mask[j] == 0 are
// never attended (mask may be null). scratch: 2 d floats; P: attention_scratch(1, nkeys) floats.
void attention_folded(const float* q, const float* Wk, const float* Wv, const float* bv, const float* Y,
                      size_t ldy, uint32_t nkeys, const uint8_t* mask, uint32_t n_heads, uint32_t hd,
                      uint32_t d, float scale, float* o, float* scratch, float* P);
// v[i] = gelu(v[i]) / tanh(v[i]) for i < n.
void gelu_inplace(float* v, uint32_t n);
void tanh_inplace(float* v, uint32_t n);
}  // namespace ref

namespace opt {
void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in);
void linear_ex(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
               uint32_t rows, uint32_t out, uint32_t in, Epilogue epi);
void layernorm_rows(const float* X, size_t ldx, const float* g, const float* b, float* Y, size_t ldy,
                    uint32_t rows, uint32_t n);
void attention(const float* Q, size_t ldq, const float* K, const float* V, size_t ldk, uint32_t nq,
               uint32_t nkeys, const uint8_t* mask, uint32_t n_heads, uint32_t hd, float scale, float* O,
               size_t ldo, float* scratch);
void attention_folded(const float* q, const float* Wk, const float* Wv, const float* bv, const float* Y,
                      size_t ldy, uint32_t nkeys, const uint8_t* mask, uint32_t n_heads, uint32_t hd,
                      uint32_t d, float scale, float* o, float* scratch, float* P);
void gelu_inplace(float* v, uint32_t n);
void tanh_inplace(float* v, uint32_t n);
// Lanes of the dot-product tiles of linear as built: 16 (AVX-512), 8 (AVX2, NEON), 1 (reference kernels).
uint32_t linear_lanes();
}  // namespace opt

// Scratch floats attention() needs for up to nq queries and nkeys keys (both
// versions; the optimized one keeps a score row per query and a key mask row).
constexpr uint32_t attention_scratch(uint32_t nq, uint32_t nkeys) {
  return (nq + 1u) * ((nkeys + 7u) & ~7u);
}

// LayerNorm of MODEL.md (biased variance, eps 1e-5) of one vector of n.
void layernorm(const float* x, const float* g, const float* b, float* y, uint32_t n);

// Cephes expf's degree-6 polynomial: exp(r) for the reduced argument r (|r| <= ln2 / 2), for a float
// (exp_f) or a vector of floats (kernels_opt.cpp's exp_v), in the same operation order.
template <class V>
inline V exp_poly(V r) {
  V p = V{} + 1.9875691500e-4f;
  p = p * r + 1.3981999507e-3f;
  p = p * r + 8.3334519073e-3f;
  p = p * r + 4.1665795894e-2f;
  p = p * r + 1.6666665459e-1f;
  p = p * r + 5.0000001201e-1f;
  return p * r * r + r + 1.0f;
}

// exp without libm: Cephes' expf (range reduction by ln 2, degree-6 polynomial,
// exponent by bit assembly); relative error <= 2e-7 on [-87, 88], clamped
// outside. Branch-free, so loops over arrays vectorize, and the same on every
// target (no libm differences).
inline float exp_f(float x) {
  // (written so that NaN, which fails every comparison, becomes the upper bound)
  x = x < 88.3f ? x : 88.3f;
  x = x > -87.3f ? x : -87.3f;
  // floor by truncation and a correction (exact here: |t| < 128), so no floorf from libm is linked
  // (GCC calls it on x86-64 and Cortex-M); the same value as floorf, as in the vector exp_v.
  const float t = x * 1.44269504088896341f + 0.5f;
  float n = static_cast<float>(static_cast<int32_t>(t));
  n = n > t ? n - 1.0f : n;
  float r = x - n * 0.693359375f;
  r = r - n * -2.12194440e-4f;
  const float p = exp_poly(r);
  const int32_t e = static_cast<int32_t>(n) + 127;
  const uint32_t bits = static_cast<uint32_t>(e) << 23;
  float scale;
  __builtin_memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}
// 1 / (1 + exp(-x))
inline float sigmoid(float x) {
  return 1.0f / (1.0f + exp_f(-x));
}
// 2 sigmoid(2x) - 1: absolute error <= 3e-7
inline float tanh_f(float x) {
  return 2.0f / (1.0f + exp_f(-2.0f * x)) - 1.0f;
}
// tanh-form GELU, 0.5 x (1 + tanh(u)) = x sigmoid(2u), u = sqrt(2/pi) (x + 0.044715 x^3)
inline float gelu(float x) {
  const float u = 0.7978845608028654f * (x + 0.044715f * x * x * x);
  return x / (1.0f + exp_f(-2.0f * u));
}

}  // namespace dtppo::rt
