// Integer kernels of the fixed-point path (docs/RUNTIME.md, "Fixed point").
// No float anywhere: this header and fixed.cpp are compiled with
// -mfloat-abi=soft in a test that checks no float helper is referenced.
//
// The one rounding rule: shift_round(v, s) = floor((v + 2^(s-1)) / 2^s) for
// 0 < s < 62 (round half up), 0 for s >= 62, v * 2^-s exactly for s <= 0
// (saturated). Signed right
// shifts are arithmetic (two's complement; GCC and Clang define it, C++20
// mandates it; checked below). No shift ever has a negative or >= 64 count.
#pragma once

#include <stdint.h>

namespace dtppo::rt::fx {

static_assert((-5 >> 1) == -3, "arithmetic right shift required");

constexpr int64_t kI64Max = 0x7FFFFFFFFFFFFFFFll;

inline int64_t shift_round(int64_t v, int s) {
  if (s > 0) {
    if (s >= 62) return 0;  // |v| < 2^61 everywhere in this path
    return (v + (int64_t{1} << (s - 1))) >> s;
  }
  if (s == 0) return v;
  const int l = -s;
  if (l >= 62) return v == 0 ? 0 : (v > 0 ? kI64Max : -kI64Max);
  const int64_t lim = kI64Max >> l;
  if (v > lim) return kI64Max;
  if (v < -lim) return -kI64Max;
  return v * (int64_t{1} << l);
}

// Value with `from` fractional bits re-expressed with `to` fractional bits.
inline int64_t rescale(int64_t v, int from, int to) {
  return shift_round(v, from - to);
}

inline int16_t sat16(int64_t v) {
  return static_cast<int16_t>(v > 32767 ? 32767 : (v < -32768 ? -32768 : v));
}
inline int32_t sat32(int64_t v) {
  return static_cast<int32_t>(v > 2147483647ll ? 2147483647ll
                                               : (v < -2147483647ll - 1 ? -2147483647ll - 1 : v));
}

// floor(a / b) for b > 0.
inline int64_t floor_div(int64_t a, int64_t b) {
  const int64_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

// floor(sqrt(n)), bit by bit, in U's width (uint64_t: isqrt; uint32_t: the optimized kernels' 32-bit
// steps on a 32-bit core).
template <class U>
inline U isqrt_bits(U n) {
  U r = 0, b = U{1} << (8 * sizeof(U) - 2);
  while (b > n) b >>= 2;
  while (b != 0) {
    if (n >= r + b) {
      n -= r + b;
      r = (r >> 1) + b;
    } else {
      r >>= 1;
    }
    b >>= 2;
  }
  return r;
}
inline uint64_t isqrt(uint64_t n) {
  return isqrt_bits(n);
}

// The kernels come twice, with bit-identical results (tests/runtime/
// test_fixed_kernels.cpp checks every optimized kernel against its reference,
// tests/firmware_port the Arm DSP build against the host build):
//  - ref::  the reference kernels (fixed_kernels.cpp): the definition, written
//           for clarity;
//  - opt::  the optimized kernels (fixed_kernels_opt.cpp) the fixed-point step
//           runs: int32 accumulation, 2 x 2 register blocking, Arm DSP dual
//           16-bit MACs (SMLAD) on Cortex-M4/M7, 32-bit LayerNorm arithmetic.
namespace ref {

// Y[r] = sat16(shift_round(sum_i W[o,i] X[r,i] * m_o, e_o + fx - fy) + bias_o) with
// W int8 [out, in], per-row records rec[2o] = m_o, rec[2o+1] = e_o (real scale
// m_o 2^-e_o), bias int32 with `fb` fractional bits (may be null), X int16 with
// fx fractional bits, Y int16 with fy.
void qlinear(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X, uint32_t ldx,
             int fx, int16_t* Y, uint32_t ldy, int fy, uint32_t rows, uint32_t out, uint32_t in);

// The general linear layer: weights int8 (W8) or int16 (W16; exactly one is
// non-null, same records: real weight = q m_o 2^-e_o), output int16 (Y16:
// sat16 as qlinear) or int32 (Y32: sat32 of the same sum, added to what Y32
// holds when acc32). int16 weights: |products| < 2^30, summed in int64.
void qlinear_g(const int8_t* W8, const int16_t* W16, const int32_t* rec, const int32_t* bias, int fb,
               const int16_t* X, uint32_t ldx, int fx, int16_t* Y16, int32_t* Y32, bool acc32, uint32_t ldy,
               int fy, uint32_t rows, uint32_t out, uint32_t in);

// LayerNorm (MODEL.md) of n int16 values with fx fractional bits; g with fg
// and b with fb fractional bits (int32); output int16 with fy.
void qlayernorm(const int16_t* x, uint32_t n, int fx, const int32_t* g, int fg, const int32_t* b, int fb,
                int16_t* y, int fy);

// LayerNorm of n int32 values (the residual streams) with 8 <= fx <= 30
// fractional bits: deviations from the rounded mean taken to fx - 8 bits
// (e = shift_round(x - mean, 8), |e| < 2^25), var = floor(sum e^2 / n),
// sd = isqrt((var + eps) 2^10) with fx - 3 bits, eps = 1e-5 at 2 (fx - 8)
// bits, normalised values in Q12 as qlayernorm. n <= 4096.
void qlayernorm32(const int32_t* x, uint32_t n, int fx, const int32_t* g, int fg, const int32_t* b, int fb,
                  int16_t* y, int fy);

// Table functions: x with fx fractional bits -> Q16 (int32).
int32_t gelu_q16(int64_t x, int fx);
int32_t tanh_q16(int64_t x, int fx);
int32_t sigmoid_q16(int64_t x, int fx);
// exp(d) for d <= 0 given in Q16 -> Q30.
int64_t exp_neg_q30(int64_t d_q16);

// One attention query: q (fq), keys/values rows ldk apart (fk, fv), nkeys, key
// mask (nullable), per-head output o (fv). score_m = floor(2^30 / sqrt(head_dim)).
// p: scratch of nkeys int64.
void qattend(const int16_t* q, int fq, const int16_t* K, int fk, const int16_t* V, uint32_t ldk,
             uint32_t nkeys, const uint8_t* mask, uint32_t heads, uint32_t hd, int64_t score_m, int64_t* p,
             int16_t* o);

}  // namespace ref

namespace opt {

// ref::qlinear. On Arm cores with the DSP extension (__ARM_FEATURE_DSP:
// Cortex-M4/M7/M33) this is qlinear_dsp, elsewhere qlinear_c.
void qlinear(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X, uint32_t ldx,
             int fx, int16_t* Y, uint32_t ldy, int fy, uint32_t rows, uint32_t out, uint32_t in);
// Portable C: 2 rows x 2 outputs per pass, int32 sums over blocks of 256.
void qlinear_c(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X,
               uint32_t ldx, int fx, int16_t* Y, uint32_t ldy, int fy, uint32_t rows, uint32_t out,
               uint32_t in);
// SMLAD / SXTB16 (ACLE intrinsics on Arm DSP cores; exact C models of them
// elsewhere, so the host tests run this very code): 2 rows x 2 outputs per
// pass, the two rows' activations reordered once into a stack buffer (1 KiB)
// to match SXTB16's byte order; weights read in place (flash). in > 256 falls
// back to qlinear_c.
void qlinear_dsp(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X,
                 uint32_t ldx, int fx, int16_t* Y, uint32_t ldy, int fy, uint32_t rows, uint32_t out,
                 uint32_t in);

// ref::qlinear_g: int8 weights to int16 go to qlinear; the rest 2 x 2
// blocked (int32 block sums for int8 weights, SMLALD pairs into int64 for
// int16 weights).
void qlinear_g(const int8_t* W8, const int16_t* W16, const int32_t* rec, const int32_t* bias, int fb,
               const int16_t* X, uint32_t ldx, int fx, int16_t* Y16, int32_t* Y32, bool acc32, uint32_t ldy,
               int fy, uint32_t rows, uint32_t out, uint32_t in);

// qlinear_g's int8 path through qlinear_dsp's loops (what Arm DSP cores run;
// exact C models elsewhere, so the host tests check it). W8 only.
void qlinear_g_dsp(const int8_t* W8, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X,
                   uint32_t ldx, int fx, int16_t* Y16, int32_t* Y32, bool acc32, uint32_t ldy, int fy,
                   uint32_t rows, uint32_t out, uint32_t in);

// ref::qlayernorm32 on `rows` rows ldx / ldy apart.
void qlayernorm32(const int32_t* X, uint32_t ldx, uint32_t rows, uint32_t n, int fx, const int32_t* g, int fg,
                  const int32_t* b, int fb, int16_t* Y, uint32_t ldy, int fy);

// ref::qlayernorm on `rows` rows ldx / ldy apart.
void qlayernorm(const int16_t* x, uint32_t ldx, uint32_t rows, uint32_t n, int fx, const int32_t* g, int fg,
                const int32_t* b, int fb, int16_t* y, uint32_t ldy, int fy);

// v[i] = sat16(rescale(ref::gelu_q16(v[i], f), 16, f)) for n values.
void gelu_inplace(int16_t* v, uint32_t n, int f);

int32_t tanh_q16(int64_t x, int fx);     // = ref::tanh_q16
int32_t sigmoid_q16(int64_t x, int fx);  // = ref::sigmoid_q16

// ref::qattend (p: scratch of nkeys int64).
void qattend(const int16_t* q, int fq, const int16_t* K, int fk, const int16_t* V, uint32_t ldk,
             uint32_t nkeys, const uint8_t* mask, uint32_t heads, uint32_t hd, int64_t score_m, int64_t* p,
             int16_t* o);

}  // namespace opt

}  // namespace dtppo::rt::fx
