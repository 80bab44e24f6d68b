// Optimized linear: register-blocked 2 outputs x 4 rows, 8-wide vectors via
// the GCC/Clang vector extension (AVX2 on x86 with -march, NEON on aarch64).
// On targets without a vector unit (Cortex-M) it is the reference kernel.
#include "kernels.h"

namespace dtppo::rt::opt {

#if defined(__ARM_ARCH_ISA_THUMB) && !defined(__ARM_NEON)

void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in) {
  ref::linear(W, b, X, ldx, Y, ldy, rows, out, in);
}

#else

namespace {

typedef float v8 __attribute__((vector_size(32)));

inline v8 load(const float* p) {
  v8 v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}

inline float hsum(v8 v) {
  return ((v[0] + v[4]) + (v[1] + v[5])) + ((v[2] + v[6]) + (v[3] + v[7]));
}

// One output o against up to 4 rows.
template <int R>
inline void dot_rows(const float* w, const float* const* x, uint32_t in, float* acc_out) {
  v8 acc[R];
  for (int r = 0; r < R; ++r) acc[r] = v8{0, 0, 0, 0, 0, 0, 0, 0};
  uint32_t i = 0;
  for (; i + 8 <= in; i += 8) {
    const v8 wv = load(w + i);
    for (int r = 0; r < R; ++r) acc[r] += wv * load(x[r] + i);
  }
  for (int r = 0; r < R; ++r) {
    float s = hsum(acc[r]);
    for (uint32_t k = i; k < in; ++k) s += w[k] * x[r][k];
    acc_out[r] = s;
  }
}

template <int R>
inline void dot2_rows(const float* w0, const float* w1, const float* const* x, uint32_t in, float* a0,
                      float* a1) {
  v8 acc0[R], acc1[R];
  for (int r = 0; r < R; ++r) acc0[r] = acc1[r] = v8{0, 0, 0, 0, 0, 0, 0, 0};
  uint32_t i = 0;
  for (; i + 8 <= in; i += 8) {
    const v8 wv0 = load(w0 + i), wv1 = load(w1 + i);
    for (int r = 0; r < R; ++r) {
      const v8 xv = load(x[r] + i);
      acc0[r] += wv0 * xv;
      acc1[r] += wv1 * xv;
    }
  }
  for (int r = 0; r < R; ++r) {
    float s0 = hsum(acc0[r]), s1 = hsum(acc1[r]);
    for (uint32_t k = i; k < in; ++k) {
      s0 += w0[k] * x[r][k];
      s1 += w1[k] * x[r][k];
    }
    a0[r] = s0;
    a1[r] = s1;
  }
}

}  // namespace

void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in) {
  uint32_t r = 0;
  for (; r + 4 <= rows; r += 4) {
    const float* x[4] = {X + r * ldx, X + (r + 1) * ldx, X + (r + 2) * ldx, X + (r + 3) * ldx};
    uint32_t o = 0;
    for (; o + 2 <= out; o += 2) {
      float a0[4], a1[4];
      dot2_rows<4>(W + static_cast<size_t>(o) * in, W + static_cast<size_t>(o + 1) * in, x, in, a0, a1);
      for (int k = 0; k < 4; ++k) {
        Y[(r + k) * ldy + o] = a0[k] + (b != nullptr ? b[o] : 0.0f);
        Y[(r + k) * ldy + o + 1] = a1[k] + (b != nullptr ? b[o + 1] : 0.0f);
      }
    }
    for (; o < out; ++o) {
      float a[4];
      dot_rows<4>(W + static_cast<size_t>(o) * in, x, in, a);
      for (int k = 0; k < 4; ++k) Y[(r + k) * ldy + o] = a[k] + (b != nullptr ? b[o] : 0.0f);
    }
  }
  for (; r < rows; ++r) {
    const float* x[1] = {X + r * ldx};
    uint32_t o = 0;
    for (; o + 2 <= out; o += 2) {
      float a0, a1;
      dot2_rows<1>(W + static_cast<size_t>(o) * in, W + static_cast<size_t>(o + 1) * in, x, in, &a0, &a1);
      Y[r * ldy + o] = a0 + (b != nullptr ? b[o] : 0.0f);
      Y[r * ldy + o + 1] = a1 + (b != nullptr ? b[o + 1] : 0.0f);
    }
    for (; o < out; ++o) {
      float a;
      dot_rows<1>(W + static_cast<size_t>(o) * in, x, in, &a);
      Y[r * ldy + o] = a + (b != nullptr ? b[o] : 0.0f);
    }
  }
}

#endif

}  // namespace dtppo::rt::opt
