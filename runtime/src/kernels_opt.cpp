// Optimized linear: register-blocked 2 outputs x 4 rows, 8-wide vectors via
// the GCC/Clang vector extension (AVX2 on x86 with -march, NEON on aarch64).
// On targets without a vector unit (Cortex-M) it is the reference kernel.
#include "kernels.h"

// The 8-wide helpers are internal (anonymous namespace, inlined): the ABI note
// compilers give for wide vectors passed without AVX enabled does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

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

// O outputs x R rows of Y = X W^T + b, 8-wide accumulators, scalar tail.
template <int O, int R>
inline void tile(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
                 uint32_t o0, uint32_t r0, uint32_t in) {
  const float* w[O];
  const float* x[R];
  for (int o = 0; o < O; ++o) w[o] = W + static_cast<size_t>(o0 + o) * in;
  for (int r = 0; r < R; ++r) x[r] = X + (r0 + r) * ldx;
  v8 acc[O][R];
  for (int o = 0; o < O; ++o)
    for (int r = 0; r < R; ++r) acc[o][r] = v8{0, 0, 0, 0, 0, 0, 0, 0};
  uint32_t i = 0;
  for (; i + 8 <= in; i += 8) {
    v8 xv[R];
    for (int r = 0; r < R; ++r) xv[r] = load(x[r] + i);
    for (int o = 0; o < O; ++o) {
      const v8 wv = load(w[o] + i);
      for (int r = 0; r < R; ++r) acc[o][r] += wv * xv[r];
    }
  }
  // Tail: one overlapping vector over the last 8 elements, the lanes already
  // summed masked to zero (no scalar loop unless in < 8).
  uint32_t scalar_from = i;
  if (i < in && in >= 8) {
    const uint32_t t0 = in - 8, skip = i - t0;  // lanes [0, skip) were done
    v8 mask;
    for (uint32_t k = 0; k < 8; ++k) mask[k] = k >= skip ? 1.0f : 0.0f;
    v8 xv[R];
    for (int r = 0; r < R; ++r) xv[r] = load(x[r] + t0);
    for (int o = 0; o < O; ++o) {
      const v8 wv = load(w[o] + t0) * mask;
      for (int r = 0; r < R; ++r) acc[o][r] += wv * xv[r];
    }
    scalar_from = in;
  }
  for (int o = 0; o < O; ++o) {
    for (int r = 0; r < R; ++r) {
      float sum = hsum(acc[o][r]);
      for (uint32_t k = scalar_from; k < in; ++k) sum += w[o][k] * x[r][k];
      Y[(r0 + r) * ldy + o0 + o] = sum + (b != nullptr ? b[o0 + o] : 0.0f);
    }
  }
}

template <int R>
inline void row_block(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
                      uint32_t r0, uint32_t out, uint32_t in) {
  uint32_t o = 0;
  for (; o + 2 <= out; o += 2) tile<2, R>(W, b, X, ldx, Y, ldy, o, r0, in);
  for (; o < out; ++o) tile<1, R>(W, b, X, ldx, Y, ldy, o, r0, in);
}

}  // namespace

void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in) {
  uint32_t r = 0;
  for (; r + 4 <= rows; r += 4) row_block<4>(W, b, X, ldx, Y, ldy, r, out, in);
  for (; r + 2 <= rows; r += 2) row_block<2>(W, b, X, ldx, Y, ldy, r, out, in);
  for (; r < rows; ++r) row_block<1>(W, b, X, ldx, Y, ldy, r, out, in);
}

#endif

}  // namespace dtppo::rt::opt
