// The optimized fixed-point kernels (fixed_kernels.h, namespace opt). Every
// function returns exactly what its reference in fixed_kernels.cpp returns:
// the sums are exact integer sums (int32 where the bounds in the comments
// allow it, int64 otherwise), the rounding is the same shift_round, and any
// argument outside the ranges the fast paths are written for goes to the
// reference. No float anywhere (runtime.fixed_point_uses_no_float).
#include <stddef.h>

#include "fixed_kernels.h"
#include "fixed_luts.h"

#if defined(__ARM_FEATURE_DSP) && __ARM_FEATURE_DSP && defined(__ARM_FEATURE_SIMD32)
#include <arm_acle.h>
#define DTPPO_FX_ARM_DSP 1
#endif

namespace dtppo::rt::fx::opt {

namespace {

inline uint32_t load32(const void* p) {  // unaligned-safe; one LDR on Cortex-M4/M7
  uint32_t v;
  __builtin_memcpy(&v, p, 4);
  return v;
}

// The Arm DSP instructions used here, and exact C models of them for other
// targets (so the host tests run qlinear_dsp's own code).
#if DTPPO_FX_ARM_DSP
inline uint32_t sxtb16(uint32_t w) {  // [w.b0, w.b2] sign-extended to two int16
  return static_cast<uint32_t>(__sxtb16(static_cast<int8x4_t>(w)));
}
inline uint32_t sxtb16_ror8(uint32_t w) {  // [w.b1, w.b3]
  uint32_t r;
  __asm__("sxtb16 %0, %1, ror #8" : "=r"(r) : "r"(w));
  return r;
}
inline int32_t smlad(uint32_t a, uint32_t b, int32_t acc) {  // acc + a.lo b.lo + a.hi b.hi
  return __smlad(static_cast<int16x2_t>(a), static_cast<int16x2_t>(b), acc);
}
inline int64_t smlald(uint32_t a, uint32_t b, int64_t acc) {  // the same into 64 bits
  return __smlald(static_cast<int16x2_t>(a), static_cast<int16x2_t>(b), acc);
}
inline int32_t smlabb(int32_t a, uint32_t b, int32_t acc) {  // acc + a.lo b.lo
  return __smlabb(a, static_cast<int32_t>(b), acc);
}
inline int32_t smlabt(int32_t a, uint32_t b, int32_t acc) {  // acc + a.lo b.hi
  return __smlabt(a, static_cast<int32_t>(b), acc);
}
#else
inline int32_t lo16(uint32_t v) {
  return static_cast<int16_t>(static_cast<uint16_t>(v & 0xFFFFu));
}
inline int32_t hi16(uint32_t v) {
  return static_cast<int16_t>(static_cast<uint16_t>(v >> 16));
}
inline uint32_t sx8(uint32_t b) {  // byte -> sign-extended 16 bits
  return static_cast<uint16_t>(static_cast<int16_t>(static_cast<int8_t>(static_cast<uint8_t>(b & 0xFFu))));
}
inline uint32_t sxtb16(uint32_t w) {
  return sx8(w) | (sx8(w >> 16) << 16);
}
inline uint32_t sxtb16_ror8(uint32_t w) {
  return sx8(w >> 8) | (sx8(w >> 24) << 16);
}
inline int32_t smlad(uint32_t a, uint32_t b, int32_t acc) {  // wraps like the instruction
  const int64_t s = static_cast<int64_t>(acc) + lo16(a) * lo16(b) + static_cast<int64_t>(hi16(a)) * hi16(b);
  return static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(s)));
}
inline int64_t smlald(uint32_t a, uint32_t b, int64_t acc) {
  return acc + static_cast<int64_t>(lo16(a)) * lo16(b) + static_cast<int64_t>(hi16(a)) * hi16(b);
}
inline int32_t smlabb(int32_t a, uint32_t b, int32_t acc) {
  return static_cast<int32_t>(static_cast<uint32_t>(acc) +
                              static_cast<uint32_t>(lo16(static_cast<uint32_t>(a)) * lo16(b)));
}
inline int32_t smlabt(int32_t a, uint32_t b, int32_t acc) {
  return static_cast<int32_t>(static_cast<uint32_t>(acc) +
                              static_cast<uint32_t>(lo16(static_cast<uint32_t>(a)) * hi16(b)));
}
#endif

inline int16_t ssat16(int32_t v) {
#if DTPPO_FX_ARM_DSP
  return static_cast<int16_t>(__ssat(v, 16));
#else
  return static_cast<int16_t>(v > 32767 ? 32767 : (v < -32768 ? -32768 : v));
#endif
}

// shift_round for 0 < s < 62 (the callers check the range once per call).
inline int64_t sr_pos(int64_t v, int s) {
  return (v + (int64_t{1} << (s - 1))) >> s;
}

// The per-output part of ref::qlinear: y = sat16(shift_round(acc m, s) + bias term).
struct OutQ {
  int32_t m;
  int s;
  int64_t bt;  // rescale(bias_o, fb, fy), 0 without a bias (adding 0 is not adding)
};
inline OutQ out_q(const int32_t* rec, const int32_t* bias, int fb, int fx, int fy, uint32_t o) {
  return OutQ{rec[2 * o], rec[2 * o + 1] + fx - fy, bias != nullptr ? rescale(bias[o], fb, fy) : 0};
}
inline int16_t finish(int64_t acc, const OutQ& q) {
  return sat16(shift_round(acc * q.m, q.s) + q.bt);
}

constexpr uint32_t kBlock = 256;  // 256 products int8 x int16 (|p| <= 2^22) sum exactly in int32
constexpr uint32_t kChunk = 32;   // outputs whose epilogue constants the DSP linears compute at once

// Portable tile: R rows x O outputs, sums over [0, in) in int32 blocks.
template <int R, int O>
inline void tile_c(const int8_t* w, uint32_t in, const int16_t* x, uint32_t ldx, int64_t (&acc)[R][O]) {
  for (int r = 0; r < R; ++r)
    for (int o = 0; o < O; ++o) acc[r][o] = 0;
  for (uint32_t i0 = 0; i0 < in; i0 += kBlock) {
    const uint32_t n = in - i0 < kBlock ? in - i0 : kBlock;
    int32_t part[R][O] = {};
    for (uint32_t i = i0; i < i0 + n; ++i) {
      int32_t wv[O];
      for (int o = 0; o < O; ++o) wv[o] = w[static_cast<size_t>(o) * in + i];
      for (int r = 0; r < R; ++r) {
        const int32_t xv = x[static_cast<size_t>(r) * ldx + i];
        for (int o = 0; o < O; ++o) part[r][o] += wv[o] * xv;
      }
    }
    for (int r = 0; r < R; ++r)
      for (int o = 0; o < O; ++o) acc[r][o] += part[r][o];
  }
}

// Where the outputs go: int16 (y16, sat16) or int32 (y32, sat32, added to
// what it holds when acc).
struct OutRows {
  int16_t* y16;
  int32_t* y32;
  bool acc;
  uint32_t ldy;
};
inline OutRows row_of(const OutRows& k, uint32_t r) {
  const size_t off = static_cast<size_t>(r) * k.ldy;
  return OutRows{k.y16 != nullptr ? k.y16 + off : nullptr, k.y32 != nullptr ? k.y32 + off : nullptr, k.acc,
                 k.ldy};
}
inline void put(const OutRows& k, uint32_t r, uint32_t o, int64_t acc, const OutQ& q) {
  const size_t i = static_cast<size_t>(r) * k.ldy + o;
  if (k.y32 == nullptr) {
    k.y16[i] = finish(acc, q);
  } else {
    const int64_t v = shift_round(acc * q.m, q.s) + q.bt;  // |acc m| < 2^57
    k.y32[i] = sat32((k.acc ? static_cast<int64_t>(k.y32[i]) : 0) + v);
  }
}

// put() with the shift inline for 0 < s < 62 (the reference's other
// branches go through put()).
inline void put_fast(const OutRows& k, uint32_t r, uint32_t o, int64_t acc, const OutQ& q) {
  if (q.s <= 0 || q.s >= 62) {
    put(k, r, o, acc, q);
    return;
  }
  const int64_t v = ((acc * q.m + (int64_t{1} << (q.s - 1))) >> q.s) + q.bt;
  const size_t i = static_cast<size_t>(r) * k.ldy + o;
  if (k.y32 == nullptr) {
    k.y16[i] = sat16(v);
  } else {
    k.y32[i] = sat32((k.acc ? static_cast<int64_t>(k.y32[i]) : 0) + v);
  }
}

template <int R>
void lin_rows_portable(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* x,
                       uint32_t ldx, int fx, const OutRows& y, int fy, uint32_t out, uint32_t in) {
  uint32_t o = 0;
  for (; o + 2 <= out; o += 2) {
    int64_t acc[R][2];
    tile_c<R, 2>(W + static_cast<size_t>(o) * in, in, x, ldx, acc);
    const OutQ q0 = out_q(rec, bias, fb, fx, fy, o), q1 = out_q(rec, bias, fb, fx, fy, o + 1);
    for (int r = 0; r < R; ++r) {
      put(y, r, o, acc[r][0], q0);
      put(y, r, o + 1, acc[r][1], q1);
    }
  }
  if (o < out) {
    int64_t acc[R][1];
    tile_c<R, 1>(W + static_cast<size_t>(o) * in, in, x, ldx, acc);
    const OutQ q0 = out_q(rec, bias, fb, fx, fy, o);
    for (int r = 0; r < R; ++r) put(y, r, o, acc[r][0], q0);
  }
}

// int16 weights: pairs of int16 products (SMLALD) into int64, 2 rows x 2
// outputs per pass; |products| < 2^30, exact.
template <int R>
void rows16(const int16_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* x, uint32_t ldx,
            int fx, const OutRows& y, int fy, uint32_t out, uint32_t in) {
  const uint32_t n2 = in & ~1u;
  const int16_t* x1 = x + (R > 1 ? ldx : 0u);
  uint32_t o = 0;
  for (; o + 2 <= out; o += 2) {
    const int16_t* w0 = W + static_cast<size_t>(o) * in;
    const int16_t* w1 = w0 + in;
    int64_t s00 = 0, s01 = 0, s10 = 0, s11 = 0;
    for (uint32_t i = 0; i < n2; i += 2) {
      const uint32_t a = load32(w0 + i), b = load32(w1 + i), xa = load32(x + i);
      s00 = smlald(a, xa, s00);
      s01 = smlald(b, xa, s01);
      if (R > 1) {
        const uint32_t xb = load32(x1 + i);
        s10 = smlald(a, xb, s10);
        s11 = smlald(b, xb, s11);
      }
    }
    if (n2 < in) {
      s00 += static_cast<int32_t>(w0[n2]) * x[n2];
      s01 += static_cast<int32_t>(w1[n2]) * x[n2];
      if (R > 1) {
        s10 += static_cast<int32_t>(w0[n2]) * x1[n2];
        s11 += static_cast<int32_t>(w1[n2]) * x1[n2];
      }
    }
    const OutQ q0 = out_q(rec, bias, fb, fx, fy, o), q1 = out_q(rec, bias, fb, fx, fy, o + 1);
    put_fast(y, 0, o, s00, q0);
    put_fast(y, 0, o + 1, s01, q1);
    if (R > 1) {
      put_fast(y, 1, o, s10, q0);
      put_fast(y, 1, o + 1, s11, q1);
    }
  }
  if (o < out) {
    const int16_t* w0 = W + static_cast<size_t>(o) * in;
    const OutQ q0 = out_q(rec, bias, fb, fx, fy, o);
    for (int r = 0; r < R; ++r) {
      const int16_t* xr = x + static_cast<size_t>(r) * ldx;
      int64_t s0 = 0;
      for (uint32_t i = 0; i < n2; i += 2) s0 = smlald(load32(w0 + i), load32(xr + i), s0);
      if (n2 < in) s0 += static_cast<int32_t>(w0[n2]) * xr[n2];
      put_fast(y, r, o, s0, q0);
    }
  }
}

// The DSP epilogue: put() in 32-bit steps (exactly; where it cannot be done
// so, put() itself). With P = acc m + 2^(s-1) (computed modulo 2^64; exact as
// |acc m| < 2^53 for in <= 256), shift_round(acc m, s) = floor(P / 2^s): one
// 64-bit multiply-accumulate (SMLAL for int32 sums; UMLAL + MLA for int64
// sums), then from its words lo, hi:
//  - mode H, s >= 33 (s = 32 as m' = 2m, s' = 33): floor(P / 2^s) = hi >> (s -
//    32), within 2^30 as |acc m| < 2^53;
//  - mode S, 16 <= s <= 31 when the largest |acc| (amax = in 2^22 for int8
//    weights, in 2^30 for int16) gives amax m < 2^(s + 29): with m' = m 2^(32 -
//    s), floor((acc m' + 2^31) / 2^32) is the result, within 2^29 (exact modulo
//    2^64), and the bias term rides along in the high word of the added term;
//  - mode L, 1 <= s <= 31 otherwise: P' = P + 2^(30 + s); when 0 <= P' <
//    2^(31 + s), i.e. hi < 2^(s-1) unsigned (checked per output), floor(P' /
//    2^s) = (lo >> s) | (hi << (32 - s)) is the result plus 2^30 (subtracted
//    from the bias term), else put().
// Then |result| <= 2^30 and |bias term| <= 2^30 (else put() for that output)
// keep the sum in int32: int16 outputs saturate it (SSAT), int32 outputs add
// it to what they hold, saturating (QADD).
struct EpilogueParams {  // what the reference epilogue needs
  const int32_t* rec;
  const int32_t* bias;
  int fb, fx, fy;
};
enum Mode { kModeS, kModeL, kModeMixed };
struct Epi {
  int32_t m;        // m or m'
  uint32_t hl, hh;  // the term added to acc m before the high word is taken
  int32_t s;        // < 32: mode L, the checked funnel shift by s; >= 32: hi >> (s - 32)
  uint32_t lim;     // mode L: hi must be below it (0: put() for this output)
  int32_t bt;       // the bias term (mode L: minus 2^30; mode S: 0, it is in hh)
};
inline Epi epi_of(const EpilogueParams& c, uint32_t o, uint32_t in, int p_log2, int* mode) {
  OutQ q = out_q(c.rec, c.bias, c.fb, c.fx, c.fy, o);
  if (q.m <= 0 || q.m >= 32768 || q.s <= 0 || q.s > 62 || in > kBlock || q.bt < -(int64_t{1} << 30) ||
      q.bt > (int64_t{1} << 30)) {
    *mode = kModeL;  // lim 0: the check sends it to put()
    return Epi{0, 0, 0, 1, 0, 0};
  }
  const int32_t bt = static_cast<int32_t>(q.bt);
  if (q.s >= 16 && q.s <= 31 &&
      static_cast<uint64_t>(in) * static_cast<uint64_t>(q.m) < (uint64_t{1} << (q.s + 29 - p_log2))) {
    *mode = kModeS;
    return Epi{q.m << (32 - q.s), 0x80000000u, static_cast<uint32_t>(bt), 32, 0, 0};
  }
  if (q.s == 32) {
    q.m *= 2;
    q.s = 33;
  }
  if (q.s >= 33) {
    *mode = kModeMixed;
    return Epi{q.m, 0, uint32_t{1} << (q.s - 33), q.s, 0, bt};
  }
  *mode = kModeL;
  const uint64_t h = (uint64_t{1} << (q.s - 1)) + (uint64_t{1} << (30 + q.s));
  return Epi{q.m, static_cast<uint32_t>(h), static_cast<uint32_t>(h >> 32),
             q.s, uint32_t{1} << (q.s - 1), bt - (int32_t{1} << 30)};
}
inline uint64_t epi_mac(int32_t acc, const Epi& e) {  // h + acc m: SMLAL (|acc m| < 2^61)
  const int64_t h = static_cast<int64_t>((static_cast<uint64_t>(e.hh) << 32) | e.hl);
  return static_cast<uint64_t>(h + static_cast<int64_t>(acc) * e.m);
}
inline uint64_t epi_mac(int64_t acc, const Epi& e) {  // modulo 2^64
  return ((static_cast<uint64_t>(e.hh) << 32) | e.hl) +
         static_cast<uint64_t>(acc) * static_cast<uint32_t>(e.m);
}
inline int32_t qadd32(int32_t a, int32_t b) {  // sat32(a + b)
#if DTPPO_FX_ARM_DSP
  return __qadd(a, b);
#else
  return sat32(static_cast<int64_t>(a) + b);
#endif
}
// The outputs: int16 (sat16), int32 stored, int32 added (sat32).
enum Kind { kY16, kY32, kY32Acc };

// put() for one output (what the fast modes cannot do).
__attribute__((noinline)) void epi_ref(const OutRows& y, uint32_t r, uint32_t o, int64_t acc,
                                       const EpilogueParams& c) {
  put(y, r, o, acc, out_q(c.rec, c.bias, c.fb, c.fx, c.fy, o));
}

// The epilogues of one row's outputs [o0, o0 + n) from their sums, for the
// chunk's mode M (kModeS: every output in mode S; kModeL: every output in mode
// L; kModeMixed: any).
template <int K, int M, class Acc>
void epi_row(const Acc* S, const Epi* tab, const EpilogueParams& c, const OutRows& y, uint32_t r, uint32_t o0,
             uint32_t n) {
  const size_t off = static_cast<size_t>(r) * y.ldy + o0;
  int16_t* y16 = K == kY16 ? y.y16 + off : nullptr;
  int32_t* y32 = K != kY16 ? y.y32 + off : nullptr;
  for (uint32_t o = 0; o < n; ++o) {
    const Epi& e = tab[o];
    const uint64_t p = epi_mac(S[o], e);
    const uint32_t lo = static_cast<uint32_t>(p), hi = static_cast<uint32_t>(p >> 32);
    int32_t v;
    if (M == kModeS) {
      v = static_cast<int32_t>(hi);
    } else if (M == kModeL || e.s < 32) {
      if (hi >= e.lim) {
        epi_ref(y, r, o0 + o, S[o], c);
        continue;
      }
      v = static_cast<int32_t>((lo >> e.s) | (hi << (32 - e.s))) + e.bt;
    } else {
      v = (static_cast<int32_t>(hi) >> (e.s - 32)) + e.bt;
    }
    if (K == kY16)
      y16[o] = ssat16(v);
    else if (K == kY32)
      y32[o] = v;
    else
      y32[o] = qadd32(y32[o], v);
  }
}
template <int K, class Acc>
void epi_row(int mode, const Acc* S, const Epi* tab, const EpilogueParams& c, const OutRows& y, uint32_t r,
             uint32_t o0, uint32_t n) {
  if (mode == kModeS)
    epi_row<K, kModeS>(S, tab, c, y, r, o0, n);
  else if (mode == kModeL)
    epi_row<K, kModeL>(S, tab, c, y, r, o0, n);
  else
    epi_row<K, kModeMixed>(S, tab, c, y, r, o0, n);
}

// SMLAD sums over n4 (a multiple of 4, <= 256) reordered columns. xs rows
// (kBlock apart): for every group of 4 columns [x0 x2 x1 x3], so that SXTB16
// (bytes 0, 2) and SXTB16 ROR 8 (bytes 1, 3) of a weight word meet their
// activations in one SMLAD each. The tail columns [n4, in) are added by the caller.
inline void load_x4(const int16_t* p, uint32_t* e, uint32_t* o) {  // p 8-byte aligned: one LDRD
  uint64_t v;
  __builtin_memcpy(&v, __builtin_assume_aligned(p, 8), 8);
  *e = static_cast<uint32_t>(v);
  *o = static_cast<uint32_t>(v >> 32);
}
inline void dot_2x2(const int8_t* w0, const int8_t* w1, const int16_t* xs, uint32_t n4, int32_t* s) {
  int32_t s00 = 0, s01 = 0, s10 = 0, s11 = 0;  // s[row][out]
#if DTPPO_FX_ARM_DSP
  // The same loop in hand-scheduled Thumb-2 (GCC spills in it): 19
  // instructions per 16 MACs. LDRD needs word alignment (xs is 8-aligned),
  // the weight LDRs may be unaligned (Cortex-M4/M7 allow it).
  if (n4 != 0) {
    const int16_t* px = xs;
    const int16_t* end = xs + n4;
    uint32_t x0e, x0o, x1e, x1o, wa, t;
    __asm__(
        "1:\n\t"
        "ldrd %[x0e], %[x0o], [%[px]]\n\t"
        "ldrd %[x1e], %[x1o], [%[px], #512]\n\t"
        "ldr %[wa], [%[w0]], #4\n\t"
        "adds %[px], %[px], #8\n\t"
        "sxtb16 %[t], %[wa]\n\t"
        "sxtb16 %[wa], %[wa], ror #8\n\t"
        "smlad %[s00], %[t], %[x0e], %[s00]\n\t"
        "smlad %[s00], %[wa], %[x0o], %[s00]\n\t"
        "smlad %[s10], %[t], %[x1e], %[s10]\n\t"
        "smlad %[s10], %[wa], %[x1o], %[s10]\n\t"
        "ldr %[wa], [%[w1]], #4\n\t"
        "sxtb16 %[t], %[wa]\n\t"
        "sxtb16 %[wa], %[wa], ror #8\n\t"
        "smlad %[s01], %[t], %[x0e], %[s01]\n\t"
        "smlad %[s01], %[wa], %[x0o], %[s01]\n\t"
        "smlad %[s11], %[t], %[x1e], %[s11]\n\t"
        "smlad %[s11], %[wa], %[x1o], %[s11]\n\t"
        "cmp %[px], %[end]\n\t"
        "bne 1b\n\t"
        : [s00] "+r"(s00), [s01] "+r"(s01), [s10] "+r"(s10), [s11] "+r"(s11), [px] "+r"(px), [w0] "+r"(w0),
          [w1] "+r"(w1), [x0e] "=&r"(x0e), [x0o] "=&r"(x0o), [x1e] "=&r"(x1e), [x1o] "=&r"(x1o),
          [wa] "=&r"(wa), [t] "=&r"(t)
        : [end] "r"(end)
        : "cc", "memory");
  }
#else
#pragma GCC unroll 2
  for (uint32_t i = 0; i < n4; i += 4) {
    uint32_t x0e, x0o, x1e, x1o;
    load_x4(xs + i, &x0e, &x0o);
    load_x4(xs + kBlock + i, &x1e, &x1o);
    const uint32_t wa = load32(w0 + i);
    const uint32_t ae = sxtb16(wa), ao = sxtb16_ror8(wa);
    s00 = smlad(ao, x0o, smlad(ae, x0e, s00));
    s10 = smlad(ao, x1o, smlad(ae, x1e, s10));
    const uint32_t wb = load32(w1 + i);
    const uint32_t be = sxtb16(wb), bo = sxtb16_ror8(wb);
    s01 = smlad(bo, x0o, smlad(be, x0e, s01));
    s11 = smlad(bo, x1o, smlad(be, x1e, s11));
  }
#endif
  s[0] = s00;
  s[1] = s01;
  s[2] = s10;
  s[3] = s11;
}
inline void dot_1x2(const int8_t* w0, const int8_t* w1, const int16_t* xs, uint32_t n4, int32_t* s) {
  int32_t s0 = 0, s1 = 0;
#pragma GCC unroll 2
  for (uint32_t i = 0; i < n4; i += 4) {
    uint32_t xe, xo;
    load_x4(xs + i, &xe, &xo);
    const uint32_t wa = load32(w0 + i), wb = load32(w1 + i);
    s0 = smlad(sxtb16_ror8(wa), xo, smlad(sxtb16(wa), xe, s0));
    s1 = smlad(sxtb16_ror8(wb), xo, smlad(sxtb16(wb), xe, s1));
  }
  s[0] = s0;
  s[1] = s1;
}
inline int32_t dot_1x1(const int8_t* w, const int16_t* xs, uint32_t n4) {
  int32_t s0 = 0;
  for (uint32_t i = 0; i < n4; i += 4) {
    const uint32_t wa = load32(w + i);
    s0 = smlad(sxtb16_ror8(wa), load32(xs + i + 2), smlad(sxtb16(wa), load32(xs + i), s0));
  }
  return s0;
}

// The sums of R (1 or 2) rows for the outputs [o0, o0 + oc) into S (row r
// at S + r kChunk), int8 weights.
template <int R>
void sums_dsp(const int8_t* W, uint32_t o0, const int16_t* x, uint32_t ldx, uint32_t oc, uint32_t in,
              int16_t* xs, int32_t* S) {
  const uint32_t n4 = in & ~3u;
  for (int r = 0; r < R; ++r) {
    const int16_t* src = x + static_cast<size_t>(r) * ldx;
    int16_t* d = xs + r * kBlock;
    for (uint32_t i = 0; i < n4; i += 4) {
      d[i] = src[i];
      d[i + 1] = src[i + 2];
      d[i + 2] = src[i + 1];
      d[i + 3] = src[i + 3];
    }
  }
  const int16_t* x1 = x + (R > 1 ? ldx : 0u);
  uint32_t o = 0;
  for (; o + 2 <= oc; o += 2) {
    const int8_t* w0 = W + static_cast<size_t>(o0 + o) * in;
    const int8_t* w1 = w0 + in;
    int32_t s[4];
    if (R == 2) {
      dot_2x2(w0, w1, xs, n4, s);
    } else {
      dot_1x2(w0, w1, xs, n4, s);
    }
    for (uint32_t i = n4; i < in; ++i) {
      s[0] += w0[i] * x[i];
      s[1] += w1[i] * x[i];
      if (R == 2) {
        s[2] += w0[i] * x1[i];
        s[3] += w1[i] * x1[i];
      }
    }
    S[o] = s[0];
    S[o + 1] = s[1];
    if (R == 2) {
      S[kChunk + o] = s[2];
      S[kChunk + o + 1] = s[3];
    }
  }
  if (o < oc) {
    const int8_t* w0 = W + static_cast<size_t>(o0 + o) * in;
    for (int r = 0; r < R; ++r) {
      int32_t s0 = dot_1x1(w0, xs + r * kBlock, n4);
      const int16_t* xr = x + static_cast<size_t>(r) * ldx;
      for (uint32_t i = n4; i < in; ++i) s0 += w0[i] * xr[i];
      S[r * kChunk + o] = s0;
    }
  }
}

// int16 weights, 2 rows x 2 outputs: SMLALD (two int16 products into int64)
// over xi, the two rows' activations interleaved per column pair ([row 0's
// pair, row 1's pair] per two columns), for the first n16 columns (a multiple
// of 16). |products| <= 2^30: the int64 sums are exact.
#if DTPPO_FX_ARM_DSP
// Hand-scheduled (the loop needs 14 registers: GCC's inline asm cannot have
// them): 59 instructions per 16 columns (64 MACs); s = {s00, s01, s10, s11}.
extern "C" void dtppo_fx_dot16_2x2(const int16_t* w0, const int16_t* w1, const uint32_t* xi,
                                   const uint32_t* xi_end, int64_t* s);
__asm__(
    "  .pushsection .text.dtppo_fx_dot16_2x2,\"ax\",%progbits\n"
    "  .p2align 2\n"
    "  .global dtppo_fx_dot16_2x2\n"
    "  .type dtppo_fx_dot16_2x2, %function\n"
    "  .thumb_func\n"
    "dtppo_fx_dot16_2x2:\n"
    "  push {r3-r11, lr}\n"  // [sp] = xi_end, [sp, #40] = s
    "  movs r4, #0\n"
    "  movs r5, #0\n"
    "  movs r6, #0\n"
    "  movs r7, #0\n"
    "  mov r8, r4\n"
    "  mov r9, r4\n"
    "  mov r10, r4\n"
    "  mov r11, r4\n"
    "1:\n"
    "  .rept 8\n"
    "  ldrd r3, r12, [r2], #8\n"  // row 0's and row 1's pair
    "  ldr lr, [r0], #4\n"
    "  smlald r4, r5, lr, r3\n"
    "  smlald r8, r9, lr, r12\n"
    "  ldr lr, [r1], #4\n"
    "  smlald r6, r7, lr, r3\n"
    "  smlald r10, r11, lr, r12\n"
    "  .endr\n"
    "  ldr lr, [sp]\n"
    "  cmp r2, lr\n"
    "  bne 1b\n"
    "  ldr lr, [sp, #40]\n"
    "  strd r4, r5, [lr]\n"
    "  strd r6, r7, [lr, #8]\n"
    "  strd r8, r9, [lr, #16]\n"
    "  strd r10, r11, [lr, #24]\n"
    "  pop {r3-r11, pc}\n"
    "  .size dtppo_fx_dot16_2x2, . - dtppo_fx_dot16_2x2\n"
    "  .popsection\n");
#endif
inline void dot16_2x2(const int16_t* w0, const int16_t* w1, const uint32_t* xi, uint32_t n16, int64_t* s) {
#if DTPPO_FX_ARM_DSP
  if (n16 != 0) {
    dtppo_fx_dot16_2x2(w0, w1, xi, xi + n16, s);
    return;
  }
  s[0] = s[1] = s[2] = s[3] = 0;
#else
  int64_t s00 = 0, s01 = 0, s10 = 0, s11 = 0;
  for (uint32_t i = 0; i < n16; i += 2) {
    const uint32_t a = load32(w0 + i), b = load32(w1 + i), x0 = xi[i], x1 = xi[i + 1];
    s00 = smlald(a, x0, s00);
    s10 = smlald(a, x1, s10);
    s01 = smlald(b, x0, s01);
    s11 = smlald(b, x1, s11);
  }
  s[0] = s00;
  s[1] = s01;
  s[2] = s10;
  s[3] = s11;
#endif
}

// The sums of R (1 or 2) rows for the outputs [o0, o0 + oc) into S (row r at
// S + r kChunk), int16 weights; in <= kBlock, xi: scratch of kBlock words.
template <int R>
void sums16_dsp(const int16_t* W, uint32_t o0, const int16_t* x, uint32_t ldx, uint32_t oc, uint32_t in,
                uint32_t* xi, int64_t* S) {
  const uint32_t n2 = in & ~1u, n16 = R == 2 ? in & ~15u : 0u;
  const int16_t* x1 = x + (R > 1 ? ldx : 0u);
  if (R == 2)
    for (uint32_t i = 0; i < n2; i += 2) {
      xi[i] = load32(x + i);
      xi[i + 1] = load32(x1 + i);
    }
  uint32_t o = 0;
  for (; o + 2 <= oc; o += 2) {
    const int16_t* w0 = W + static_cast<size_t>(o0 + o) * in;
    const int16_t* w1 = w0 + in;
    int64_t s[4];
    if (R == 2) {
      dot16_2x2(w0, w1, xi, n16, s);
      for (uint32_t i = n16; i < n2; i += 2) {
        const uint32_t a = load32(w0 + i), b = load32(w1 + i);
        s[0] = smlald(a, xi[i], s[0]);
        s[1] = smlald(b, xi[i], s[1]);
        s[2] = smlald(a, xi[i + 1], s[2]);
        s[3] = smlald(b, xi[i + 1], s[3]);
      }
    } else {
      int64_t s0 = 0, s1 = 0;
      for (uint32_t i = 0; i < n2; i += 2) {
        const uint32_t xv = load32(x + i);
        s0 = smlald(load32(w0 + i), xv, s0);
        s1 = smlald(load32(w1 + i), xv, s1);
      }
      s[0] = s0;
      s[1] = s1;
    }
    if (n2 < in) {
      s[0] += static_cast<int32_t>(w0[n2]) * x[n2];
      s[1] += static_cast<int32_t>(w1[n2]) * x[n2];
      if (R == 2) {
        s[2] += static_cast<int32_t>(w0[n2]) * x1[n2];
        s[3] += static_cast<int32_t>(w1[n2]) * x1[n2];
      }
    }
    S[o] = s[0];
    S[o + 1] = s[1];
    if (R == 2) {
      S[kChunk + o] = s[2];
      S[kChunk + o + 1] = s[3];
    }
  }
  if (o < oc) {
    const int16_t* w0 = W + static_cast<size_t>(o0 + o) * in;
    for (int r = 0; r < R; ++r) {
      const int16_t* xr = x + static_cast<size_t>(r) * ldx;
      int64_t s0 = 0;
      for (uint32_t i = 0; i < n2; i += 2) s0 = smlald(load32(w0 + i), load32(xr + i), s0);
      if (n2 < in) s0 += static_cast<int32_t>(w0[n2]) * xr[n2];
      S[r * kChunk + o] = s0;
    }
  }
}

// floor(sqrt(n)) for 32-bit n: the bit-by-bit method of isqrt in 32-bit steps.
inline uint32_t isqrt32(uint32_t n) {
  return isqrt_bits(n);
}

// floor(sqrt(n)) for n < 2^62: isqrt32 of the top bits (isqrt(n >> 2k) =
// isqrt(n) >> k), then the k low bits one at a time (c^2 <= n, c < 2^31).
inline uint32_t isqrt62(uint64_t n) {
  if ((n >> 32) == 0) return isqrt32(static_cast<uint32_t>(n));
  const int k = (64 - __builtin_clzll(n) - 31) / 2;  // n >> 2k < 2^32
  uint32_t r = isqrt32(static_cast<uint32_t>(n >> (2 * k))) << k;
  for (int b = k - 1; b >= 0; --b) {
    const uint32_t c = r | (uint32_t{1} << b);
    if (static_cast<uint64_t>(c) * c <= n) r = c;
  }
  return r;
}

// floor(a / d) and a mod d for 1 <= d < 2^16: the high word, then two 16-bit
// digits (each partial remainder times 2^16 stays below 2^32), 32-bit UDIVs.
inline uint64_t udiv_small(uint64_t a, uint32_t d, uint32_t* rem) {
  const uint32_t hi = static_cast<uint32_t>(a >> 32), lo = static_cast<uint32_t>(a);
  const uint32_t q2 = hi / d;
  uint32_t r = hi - q2 * d;
  uint32_t t = (r << 16) | (lo >> 16);
  const uint32_t q1 = t / d;
  r = t - q1 * d;
  t = (r << 16) | (lo & 0xFFFFu);
  const uint32_t q0 = t / d;
  *rem = t - q0 * d;
  return (static_cast<uint64_t>(q2) << 32) + (q1 << 16) + q0;
}

// floor(2^45 / d) for 1 <= d < 2^31: floor(2^31 / d), then the other 14 bits
// in digits of clz(d) >= 1 bits (the remainder, below d, times 2^clz(d) stays
// below 2^32).
inline uint64_t recip_2pow45(uint32_t d) {
  uint32_t q = 0x80000000u / d, r = 0x80000000u - q * d;
  uint64_t acc = q;
  const int c = __builtin_clz(d);
  for (int left = 14; left > 0;) {
    const int t = left < c ? left : c;
    r <<= t;
    const uint32_t qd = r / d;
    r -= qd * d;
    acc = (acc << t) | qd;
    left -= t;
  }
  return acc;
}

// floor(2^40 / d), d >= 1: three 16-bit digits of long division with 32-bit
// divides while d < 2^16, else one 64-bit divide.
inline int64_t recip40(uint32_t d) {
  if (d >= 0x10000u) return static_cast<int64_t>((uint64_t{1} << 40) / d);
  uint32_t rem = 256u;  // 2^40 = 256 * 2^32
  const uint32_t q0 = rem / d;
  rem -= q0 * d;
  rem <<= 16;  // rem < d < 2^16
  const uint32_t q1 = rem / d;
  rem -= q1 * d;
  rem <<= 16;
  const uint32_t q2 = rem / d;
  return (static_cast<int64_t>(q0) << 32) + (static_cast<int64_t>(q1) << 16) + q2;
}

inline int32_t floor_div32(int32_t a, int32_t b) {  // b > 0
  const int32_t q = a / b;
  return (a % b != 0 && a < 0) ? q - 1 : q;
}

// ref::exp_neg_q30 (d in Q16) in 32-bit steps where it can.
inline int32_t exp_neg_q30_fast(int64_t d) {
  if (d > 0) d = 0;
  if (d <= -(int64_t{1} << 30)) return 0;  // as ref::exp_neg_q30
  // u = shift_round(-d log2(e) 2^30, 30) with -d < 2^30: < 2^31
  const uint32_t u =
      static_cast<uint32_t>((static_cast<uint64_t>(-d) * 1549082005u + (uint64_t{1} << 29)) >> 30);
  const uint32_t n = u >> 16;
  if (n >= 31u) return 0;
  const uint32_t idx = (u >> 8) & 0xFFu, fr = (u & 0xFFu) << 8;
  const int32_t t0 = kExp2NegQ30[idx], t1 = kExp2NegQ30[idx + 1];
  const int64_t v = t0 + sr_pos(static_cast<int64_t>(t1 - t0) * fr, 16);  // 0 <= v <= 2^30
  return static_cast<int32_t>(n == 0 ? v : sr_pos(v, static_cast<int>(n)));
}

}  // namespace

namespace {

void lin_c(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X, uint32_t ldx,
           int fx, const OutRows& Y, int fy, uint32_t rows, uint32_t out, uint32_t in) {
  uint32_t r = 0;
  for (; r + 2 <= rows; r += 2)
    lin_rows_portable<2>(W, rec, bias, fb, X + static_cast<size_t>(r) * ldx, ldx, fx, row_of(Y, r), fy, out,
                         in);
  if (r < rows)
    lin_rows_portable<1>(W, rec, bias, fb, X + static_cast<size_t>(r) * ldx, ldx, fx, row_of(Y, r), fy, out,
                         in);
}

// lin_dsp / lin16 for one output kind K: outputs in chunks of kChunk (their
// epilogue constants computed once per call), rows in pairs.
template <int K, class Wt, class Acc, class Sums2, class Sums1>
void lin_rows(const Wt* W, const EpilogueParams& c, const int16_t* X, uint32_t ldx, const OutRows& Y,
              uint32_t rows, uint32_t out, uint32_t in, int p_log2, Acc* S, Sums2 sums2, Sums1 sums1) {
  Epi tab[kChunk];
  for (uint32_t o0 = 0; o0 < out; o0 += kChunk) {
    const uint32_t oc = out - o0 < kChunk ? out - o0 : kChunk;
    int mode = -1;
    for (uint32_t o = 0; o < oc; ++o) {
      int m;
      tab[o] = epi_of(c, o0 + o, in, p_log2, &m);
      mode = mode == -1 || mode == m ? m : kModeMixed;
    }
    for (uint32_t r = 0; r < rows; r += 2) {
      const int16_t* x = X + static_cast<size_t>(r) * ldx;
      if (r + 2 <= rows) {
        sums2(W, o0, x, ldx, oc, in, S);
        epi_row<K>(mode, S, tab, c, Y, r, o0, oc);
        epi_row<K>(mode, S + kChunk, tab, c, Y, r + 1, o0, oc);
      } else {
        sums1(W, o0, x, ldx, oc, in, S);
        epi_row<K>(mode, S, tab, c, Y, r, o0, oc);
      }
    }
  }
}

template <int K>
void lin_dsp_rows(const int8_t* W, const EpilogueParams& c, const int16_t* X, uint32_t ldx, const OutRows& Y,
                  uint32_t rows, uint32_t out, uint32_t in) {
  alignas(8) int16_t xs[2 * kBlock];
  int32_t S[2 * kChunk];
  lin_rows<K>(
      W, c, X, ldx, Y, rows, out, in, 22, S,
      [&](const int8_t* w, uint32_t o0, const int16_t* x, uint32_t lx, uint32_t oc, uint32_t n, int32_t* s) {
        sums_dsp<2>(w, o0, x, lx, oc, n, xs, s);
      },
      [&](const int8_t* w, uint32_t o0, const int16_t* x, uint32_t lx, uint32_t oc, uint32_t n, int32_t* s) {
        sums_dsp<1>(w, o0, x, lx, oc, n, xs, s);
      });
}

void lin_dsp(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X, uint32_t ldx,
             int fx, const OutRows& Y, int fy, uint32_t rows, uint32_t out, uint32_t in) {
  if (in > kBlock) {
    lin_c(W, rec, bias, fb, X, ldx, fx, Y, fy, rows, out, in);
    return;
  }
  const EpilogueParams c{rec, bias, fb, fx, fy};
  if (Y.y32 == nullptr)
    lin_dsp_rows<kY16>(W, c, X, ldx, Y, rows, out, in);
  else if (Y.acc)
    lin_dsp_rows<kY32Acc>(W, c, X, ldx, Y, rows, out, in);
  else
    lin_dsp_rows<kY32>(W, c, X, ldx, Y, rows, out, in);
}

template <int K>
void lin16_k(const int16_t* W, const EpilogueParams& c, const int16_t* X, uint32_t ldx, const OutRows& Y,
             uint32_t rows, uint32_t out, uint32_t in) {
  alignas(8) uint32_t xi[kBlock];
  int64_t S[2 * kChunk];
  lin_rows<K>(
      W, c, X, ldx, Y, rows, out, in, 30, S,
      [&](const int16_t* w, uint32_t o0, const int16_t* x, uint32_t lx, uint32_t oc, uint32_t n, int64_t* s) {
        sums16_dsp<2>(w, o0, x, lx, oc, n, xi, s);
      },
      [&](const int16_t* w, uint32_t o0, const int16_t* x, uint32_t lx, uint32_t oc, uint32_t n, int64_t* s) {
        sums16_dsp<1>(w, o0, x, lx, oc, n, xi, s);
      });
}

void lin16(const int16_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X, uint32_t ldx,
           int fx, const OutRows& Y, int fy, uint32_t rows, uint32_t out, uint32_t in) {
  if (in > kBlock) {  // the portable 2 x 2 loop
    uint32_t r = 0;
    for (; r + 2 <= rows; r += 2)
      rows16<2>(W, rec, bias, fb, X + static_cast<size_t>(r) * ldx, ldx, fx, row_of(Y, r), fy, out, in);
    if (r < rows)
      rows16<1>(W, rec, bias, fb, X + static_cast<size_t>(r) * ldx, ldx, fx, row_of(Y, r), fy, out, in);
    return;
  }
  const EpilogueParams c{rec, bias, fb, fx, fy};
  if (Y.y32 == nullptr)
    lin16_k<kY16>(W, c, X, ldx, Y, rows, out, in);
  else if (Y.acc)
    lin16_k<kY32Acc>(W, c, X, ldx, Y, rows, out, in);
  else
    lin16_k<kY32>(W, c, X, ldx, Y, rows, out, in);
}

}  // namespace

void qlinear_c(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X,
               uint32_t ldx, int fx, int16_t* Y, uint32_t ldy, int fy, uint32_t rows, uint32_t out,
               uint32_t in) {
  lin_c(W, rec, bias, fb, X, ldx, fx, OutRows{Y, nullptr, false, ldy}, fy, rows, out, in);
}

void qlinear_dsp(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X,
                 uint32_t ldx, int fx, int16_t* Y, uint32_t ldy, int fy, uint32_t rows, uint32_t out,
                 uint32_t in) {
  lin_dsp(W, rec, bias, fb, X, ldx, fx, OutRows{Y, nullptr, false, ldy}, fy, rows, out, in);
}

void qlinear_g_dsp(const int8_t* W8, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X,
                   uint32_t ldx, int fx, int16_t* Y16, int32_t* Y32, bool acc32, uint32_t ldy, int fy,
                   uint32_t rows, uint32_t out, uint32_t in) {
  lin_dsp(W8, rec, bias, fb, X, ldx, fx, OutRows{Y32 != nullptr ? nullptr : Y16, Y32, acc32, ldy}, fy, rows,
          out, in);
}

void qlinear_g(const int8_t* W8, const int16_t* W16, const int32_t* rec, const int32_t* bias, int fb,
               const int16_t* X, uint32_t ldx, int fx, int16_t* Y16, int32_t* Y32, bool acc32, uint32_t ldy,
               int fy, uint32_t rows, uint32_t out, uint32_t in) {
  const OutRows k{Y32 != nullptr ? nullptr : Y16, Y32, acc32, ldy};
  if (W16 != nullptr) {
    lin16(W16, rec, bias, fb, X, ldx, fx, k, fy, rows, out, in);
    return;
  }
#if DTPPO_FX_ARM_DSP
  lin_dsp(W8, rec, bias, fb, X, ldx, fx, k, fy, rows, out, in);
#else
  lin_c(W8, rec, bias, fb, X, ldx, fx, k, fy, rows, out, in);
#endif
}

void qlinear(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X, uint32_t ldx,
             int fx, int16_t* Y, uint32_t ldy, int fy, uint32_t rows, uint32_t out, uint32_t in) {
#if DTPPO_FX_ARM_DSP
  qlinear_dsp(W, rec, bias, fb, X, ldx, fx, Y, ldy, fy, rows, out, in);
#else
  qlinear_c(W, rec, bias, fb, X, ldx, fx, Y, ldy, fy, rows, out, in);
#endif
}

namespace {

// qlayernorm32 in 32-bit steps for rows of n <= 64 (false: outside its
// bounds, nothing written). Per row: the mean and var by udiv_small, the
// deviations e = shift_round(x - mean, 8) as (x >> 8) + (c >> 8) + (((x & 255) +
// (c & 255)) >> 8) with c = 128 - mean (all within int32), sd by isqrt62, inv =
// floor(2^45 / sd) by recip_2pow45; nrm = shift_round(e inv, 28) is the high word
// of e (16 inv) + 2^31 (SMLAL) when inv < 2^27. |nrm| <= sqrt(n) 2^17 + 1 <
// 2^21 (|e| < sqrt(n (var + 1)) and sd >= 32 sqrt(var) - 1, or |e| < sqrt(n)
// and inv <= 2^45 when var = 0), so with a + b = 32 - s_out, b = min(10, 32 -
// s_out), g' = g 2^a < 2^31 and nrm' = nrm 2^b < 2^31, the output
// sat16(shift_round(g nrm, s_out) + bt) is SSAT of the high word of g' nrm' +
// 2^31 + bt 2^32 (exact: |g'nrm'| < 2^62; the high word, the result plus bt,
// fits int32 as max |g| < 2^(s_out + 8) makes |result| <= 2^29 + 1 and |bt| <
// 2^30).
bool ln32_fast(const int32_t* X, uint32_t ldx, uint32_t rows, uint32_t n, int64_t eps, const int32_t* g,
               const int32_t* b, int fb, int fy, int s_out, int16_t* Y, uint32_t ldy) {
  constexpr uint32_t kE = 64;
  if (n > kE || s_out > 32) return false;
  const int sb = 32 - s_out < 10 ? 32 - s_out : 10, sa = 32 - s_out - sb;
  int32_t gs[kE];
  uint32_t bt[kE];  // the bias terms' words
  for (uint32_t i = 0; i < n; ++i) {
    const int64_t t = rescale(b[i], fb, fy);
    const int64_t ga = g[i] < 0 ? -static_cast<int64_t>(g[i]) : g[i];
    if (t <= -(int64_t{1} << 30) || t >= (int64_t{1} << 30) || ga >= (int64_t{1} << (s_out + 8)) ||
        (ga << sa) >= (int64_t{1} << 31))
      return false;
    gs[i] = static_cast<int32_t>(static_cast<uint32_t>(g[i]) << sa);
    bt[i] = static_cast<uint32_t>(static_cast<int32_t>(t));
  }
  int32_t e[kE];
  for (uint32_t r = 0; r < rows; ++r) {
    const int32_t* x = X + static_cast<size_t>(r) * ldx;
    int16_t* y = Y + static_cast<size_t>(r) * ldy;
    int64_t sum = 0;
    for (uint32_t i = 0; i < n; ++i) sum += x[i];
    // mean = floor((2 sum + n) / 2n), |mean| < 2^31
    const int64_t A = 2 * sum + n;
    uint32_t rem;
    const uint64_t qa =
        udiv_small(A < 0 ? 0 - static_cast<uint64_t>(A) : static_cast<uint64_t>(A), 2 * n, &rem);
    const int64_t mean = A < 0 ? -static_cast<int64_t>(qa + (rem != 0 ? 1u : 0u)) : static_cast<int64_t>(qa);
    const int64_t c = 128 - mean;
    const int32_t cq = static_cast<int32_t>(c >> 8), cr = static_cast<int32_t>(c & 255);
    int64_t ss = 0;  // e^2 < 2^50, n <= 64 of them
    for (uint32_t i = 0; i < n; ++i) {
      const int32_t ei = (x[i] >> 8) + cq + (((x[i] & 255) + cr) >> 8);
      e[i] = ei;
      ss += static_cast<int64_t>(ei) * ei;
    }
    const uint64_t var = udiv_small(static_cast<uint64_t>(ss), n, &rem);
    uint32_t sd = isqrt62((var + static_cast<uint64_t>(eps)) << 10);  // < 2^61
    if (sd < 1) sd = 1;
    const uint64_t inv = recip_2pow45(sd);
    if (inv < (uint64_t{1} << 27)) {
      const int32_t inv16 = static_cast<int32_t>(inv << 4);
      for (uint32_t i = 0; i < n; ++i) {
        const int32_t nrm = static_cast<int32_t>(
            static_cast<uint64_t>(static_cast<int64_t>(0x80000000u) + static_cast<int64_t>(e[i]) * inv16) >>
            32);
        const int64_t h = static_cast<int64_t>((static_cast<uint64_t>(bt[i]) << 32) | 0x80000000u);
        const int64_t p =
            h + static_cast<int64_t>(gs[i]) * static_cast<int32_t>(static_cast<uint32_t>(nrm) << sb);
        y[i] = ssat16(static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(p) >> 32)));
      }
    } else {
      for (uint32_t i = 0; i < n; ++i) {
        const int32_t nrm =
            static_cast<int32_t>(sr_pos(static_cast<int64_t>(e[i]) * static_cast<int64_t>(inv), 28));
        const int64_t h = static_cast<int64_t>((static_cast<uint64_t>(bt[i]) << 32) | 0x80000000u);
        const int64_t p =
            h + static_cast<int64_t>(gs[i]) * static_cast<int32_t>(static_cast<uint32_t>(nrm) << sb);
        y[i] = ssat16(static_cast<int32_t>(static_cast<uint32_t>(static_cast<uint64_t>(p) >> 32)));
      }
    }
  }
  return true;
}

}  // namespace

void qlayernorm32(const int32_t* X, uint32_t ldx, uint32_t rows, uint32_t n, int fx, const int32_t* g, int fg,
                  const int32_t* b, int fb, int16_t* Y, uint32_t ldy, int fy) {
  const int s_out = fg + 12 - fy;
  if (n == 0 || n > 4096u || fx < 8 || fx > 30 || s_out <= 0 || s_out >= 62) {
    for (uint32_t r = 0; r < rows; ++r)
      ref::qlayernorm32(X + static_cast<size_t>(r) * ldx, n, fx, g, fg, b, fb,
                        Y + static_cast<size_t>(r) * ldy, fy);
    return;
  }
  const int64_t eps = floor_div((int64_t{1} << (2 * (fx - 8))) + 50000, 100000);
  if (ln32_fast(X, ldx, rows, n, eps, g, b, fb, fy, s_out, Y, ldy)) return;
  constexpr uint32_t kE = 64;
  int32_t e[kE];  // the deviations of one row, |e| <= 2^24 + 1
  // the bias terms rescale(b_i, fb, fy), the same for every row; with
  // |bt| < 2^30 the output step stays in int32 after the 64-bit product
  int32_t bt[kE];
  bool bt_ok = n <= kE;
  for (uint32_t i = 0; bt_ok && i < n; ++i) {
    const int64_t t = rescale(b[i], fb, fy);
    bt_ok = t > -(int64_t{1} << 30) && t < (int64_t{1} << 30);
    bt[i] = static_cast<int32_t>(bt_ok ? t : 0);
  }
  const int64_t half = int64_t{1} << (s_out - 1);
  for (uint32_t r = 0; r < rows; ++r) {
    const int32_t* x = X + static_cast<size_t>(r) * ldx;
    int16_t* y = Y + static_cast<size_t>(r) * ldy;
    int64_t sum = 0;
    for (uint32_t i = 0; i < n; ++i) sum += x[i];
    const int64_t mean = floor_div(2 * sum + n, 2 * static_cast<int64_t>(n));
    int64_t ss = 0;
    for (uint32_t i = 0; i < n; ++i) {
      const int32_t ei = static_cast<int32_t>(sr_pos(x[i] - mean, 8));
      if (i < kE) e[i] = ei;
      ss += static_cast<int64_t>(ei) * ei;
    }
    const int64_t var = static_cast<int64_t>(static_cast<uint64_t>(ss) / n);  // ss >= 0: floor = trunc
    int64_t sd = static_cast<int64_t>(isqrt(static_cast<uint64_t>(var + eps) << 10));
    if (sd < 1) sd = 1;
    const int64_t inv = static_cast<int64_t>((uint64_t{1} << 45) / static_cast<uint64_t>(sd));
    if (bt_ok && inv < (int64_t{1} << 31)) {
      // |e| < 2^25, inv < 2^31: one SMULL; |nrm| <= sqrt(n) 2^12 < 2^16; |g nrm| < 2^47
      const int32_t inv32 = static_cast<int32_t>(inv);
      for (uint32_t i = 0; i < n; ++i) {
        const int32_t nrm =
            static_cast<int32_t>((static_cast<int64_t>(e[i]) * inv32 + (int64_t{1} << 27)) >> 28);
        y[i] = sat16(((static_cast<int64_t>(g[i]) * nrm + half) >> s_out) + bt[i]);
      }
      continue;
    }
    for (uint32_t i = 0; i < n; ++i) {
      const int64_t ei = i < kE ? e[i] : sr_pos(x[i] - mean, 8);
      const int64_t nrm = sr_pos(ei * inv, 28);
      y[i] = sat16(sr_pos(static_cast<int64_t>(g[i]) * nrm, s_out) + rescale(b[i], fb, fy));
    }
  }
}

void qlayernorm(const int16_t* X, uint32_t ldx, uint32_t rows, uint32_t n, int fx, const int32_t* g, int fg,
                const int32_t* b, int fb, int16_t* Y, uint32_t ldy, int fy) {
  const int s_out = fg + 12 - fy;
  if (n == 0 || n > 32767u || fx < 0 || fx > 15 || s_out <= 0 || s_out >= 62) {
    for (uint32_t r = 0; r < rows; ++r)
      ref::qlayernorm(X + static_cast<size_t>(r) * ldx, n, fx, g, fg, b, fb, Y + static_cast<size_t>(r) * ldy,
                      fy);
    return;
  }
  // eps = floor((2^(2 fx) + 50000) / 100000) < 2^31 for fx <= 15
  const uint32_t eps = ((uint32_t{1} << (2 * fx)) + 50000u) / 100000u;
  const int32_t n32 = static_cast<int32_t>(n);
  // 32-bit output step when the bounds allow it (checked once per call): the
  // bias terms t_i = rescale(b_i, fb, fy) (the same for every row) with
  // |t_i| < 2^30, s_out <= 31, max |g_i| < 2^(s_out + 2) (then, as |nrm| < 2^28,
  // |shift_round(g nrm, s_out)| <= 2^30 and adding t_i stays in int32).
  constexpr uint32_t kBt = 64;
  int32_t bt[kBt];
  bool fast = n <= kBt && s_out <= 31;
  if (fast) {
    int64_t gmax = 0;
    for (uint32_t i = 0; i < n; ++i) {
      const int64_t t = rescale(b[i], fb, fy);
      if (t <= -(int64_t{1} << 30) || t >= (int64_t{1} << 30)) fast = false;
      bt[i] = static_cast<int32_t>(fast ? t : 0);
      const int64_t ga = g[i] < 0 ? -static_cast<int64_t>(g[i]) : g[i];
      if (ga > gmax) gmax = ga;
    }
    if (gmax >= (int64_t{1} << (s_out + 2))) fast = false;
  }
  const uint32_t half = uint32_t{1} << (s_out <= 31 ? s_out - 1 : 0);
  for (uint32_t r = 0; r < rows; ++r) {
    const int16_t* x = X + static_cast<size_t>(r) * ldx;
    int16_t* y = Y + static_cast<size_t>(r) * ldy;
    int32_t sum = 0;  // |sum| <= 2^15 n < 2^30
    for (uint32_t i = 0; i < n; ++i) sum += x[i];
    const int32_t mean = floor_div32(2 * sum + n32, 2 * n32);  // |2 sum + n| < 2^31
    uint64_t ss = 0;
    for (uint32_t i = 0; i < n; ++i) {
      const int32_t d = x[i] - mean;  // |d| < 2^16
      ss += static_cast<uint64_t>(static_cast<int64_t>(d) * d);
    }
    const uint64_t var = (ss >> 32) == 0 ? static_cast<uint32_t>(ss) / n : ss / n;  // ss >= 0: floor = trunc
    const uint64_t ve = var + eps;
    uint32_t sd = static_cast<uint32_t>((ve >> 32) == 0 ? isqrt32(static_cast<uint32_t>(ve)) : isqrt(ve));
    if (sd < 1) sd = 1;
    const int64_t inv = recip40(sd);  // <= 2^40
    // |x - mean| < 2^16 and inv <= 2^40: |nrm| < 2^28 fits int32; SMULL when inv < 2^31
    if (fast && inv < (int64_t{1} << 31)) {
      const int32_t inv32 = static_cast<int32_t>(inv);
      for (uint32_t i = 0; i < n; ++i) {
        const int32_t nrm = static_cast<int32_t>(sr_pos(static_cast<int64_t>(x[i] - mean) * inv32, 28));
        const uint64_t p = static_cast<uint64_t>(static_cast<int64_t>(g[i]) * nrm) + half;
        const uint32_t lo = static_cast<uint32_t>(p), hi = static_cast<uint32_t>(p >> 32);
        y[i] = ssat16(static_cast<int32_t>((lo >> s_out) | (hi << (32 - s_out))) + bt[i]);
      }
    } else {
      for (uint32_t i = 0; i < n; ++i) {
        const int32_t nrm = static_cast<int32_t>(sr_pos((x[i] - mean) * inv, 28));
        y[i] = sat16(sr_pos(static_cast<int64_t>(g[i]) * nrm, s_out) + rescale(b[i], fb, fy));
      }
    }
  }
}

namespace {
constexpr bool steps_below(const int32_t* t, int n, int32_t lim) {
  for (int i = 0; i < n; ++i)
    if (t[i + 1] - t[i] >= lim || t[i] - t[i + 1] >= lim) return false;
  return true;
}
static_assert(steps_below(kGeluQ16, 512, 1 << 15), "gelu_inplace interpolates in int32");
static_assert(kGeluQ16[0] > -(1 << 20) && kGeluQ16[512] < (1 << 20), "gelu table range");
}  // namespace

void gelu_inplace(int16_t* v, uint32_t n, int f) {
  if (f < 0 || f > 15) {
    for (uint32_t i = 0; i < n; ++i) v[i] = sat16(rescale(ref::gelu_q16(v[i], f), 16, f));
    return;
  }
  // ref::gelu_q16 (table on [-8, 8), step 1/32) then rescale to f bits, for
  // int16 x with 0 <= f <= 15: rel = x + 8 2^f in [0, 2^19); the position in
  // steps is rel 2^(5 - f) exactly. Beyond the table: 0 below, x above (the
  // identity's round trip x 2^(16-f) 2^(f-16) is exact).
  const int32_t lo = int32_t{8} << f;
  const int up = f <= 5 ? 5 - f : 0, dn = f > 5 ? f - 5 : 0;
  const int32_t frac_mask = (int32_t{1} << dn) - 1;
  const int fr_sh = 16 - dn;  // fr = (rel & mask) << (16 - dn) has 16 bits
  const int out_sh = 16 - f;  // >= 1
  const int32_t out_half = int32_t{1} << (out_sh - 1);
  for (uint32_t i = 0; i < n; ++i) {
    const int32_t x = v[i];
    const int32_t rel = x + lo;
    if (rel < 0) {
      v[i] = 0;
      continue;
    }
    const int32_t idx = (rel << up) >> dn;
    if (idx >= 512) continue;  // identity
    const int32_t fr = (rel & frac_mask) << fr_sh;
    const int32_t t0 = kGeluQ16[idx], t1 = kGeluQ16[idx + 1];
    // |t1 - t0| < 2^15 (checked at compile time below) and fr < 2^16: the
    // interpolation and the rescale stay in int32 (|g| <= 8 2^16)
    const int32_t g = t0 + (((t1 - t0) * fr + (int32_t{1} << 15)) >> 16);
    v[i] = ssat16((g + out_half) >> out_sh);
  }
}

int32_t tanh_q16(int64_t x, int fx) {
  return ref::tanh_q16(x, fx);
}
int32_t sigmoid_q16(int64_t x, int fx) {
  return ref::sigmoid_q16(x, fx);
}

void qattend(const int16_t* q, int fq, const int16_t* K, int fk, const int16_t* V, uint32_t ldk,
             uint32_t nkeys, const uint8_t* mask, uint32_t heads, uint32_t hd, int64_t score_m, int64_t* p,
             int16_t* o) {
  constexpr uint32_t kMax = 64;
  const int s_qk = fq + fk - 16;
  if (nkeys == 0 || nkeys > kMax || hd > kMax || s_qk <= -62 || s_qk >= 62) {
    ref::qattend(q, fq, K, fk, V, ldk, nkeys, mask, heads, hd, score_m, p, o);
    return;
  }
  const int64_t kSat = int64_t{1} << 32;
  const uint32_t hd2 = hd & ~1u;
  for (uint32_t h = 0; h < heads; ++h) {
    const int16_t* qh = q + h * hd;
    int64_t mx = -kSat - 1;
    for (uint32_t j = 0; j < nkeys; ++j) {
      if (mask != nullptr && mask[j] == 0) continue;
      const int16_t* kh = K + static_cast<size_t>(j) * ldk + h * hd;
      int64_t s = 0;  // 16 x 16-bit products need 64 bits
      for (uint32_t i = 0; i < hd2; i += 2) s = smlald(load32(qh + i), load32(kh + i), s);
      if (hd2 < hd) s += static_cast<int32_t>(qh[hd2]) * static_cast<int32_t>(kh[hd2]);
      s = shift_round(s, s_qk);  // raw score, Q16
      s = s > kSat ? kSat : (s < -kSat ? -kSat : s);
      s = sr_pos(s * score_m, 30);  // / sqrt(head_dim); |s m| <= 2^62
      p[j] = s;
      if (s > mx) mx = s;
    }
    int64_t sum = 0;
    for (uint32_t j = 0; j < nkeys; ++j) {
      if (mask != nullptr && mask[j] == 0) {
        p[j] = 0;
        continue;
      }
      p[j] = exp_neg_q30_fast(p[j] - mx);  // Q30, the maximum is exactly 2^30
      sum += p[j];
    }
    const int64_t inv = floor_div(int64_t{1} << 61, sum);
    int32_t pj[kMax];
    for (uint32_t j = 0; j < nkeys; ++j)
      pj[j] = static_cast<int32_t>((p[j] * inv) >> 46);  // Q15, sum <= 2^15
    // sum_j p_j v_j with sum p_j <= 2^15 and |v| <= 2^15: |acc| <= 2^30, exact in int32
    int32_t acc[kMax];
    bool one = false;  // p_j = 2^15 (one key takes it all) does not fit SMLABB's int16
    for (uint32_t j = 0; j < nkeys; ++j) one = one || pj[j] > 32767;
    uint32_t c0 = 0;
    if (!one)
      for (; c0 + 8 <= hd; c0 += 8) {  // 8 columns in registers, two per 32-bit load
        int32_t a0 = 0, a1 = 0, a2 = 0, a3 = 0, a4 = 0, a5 = 0, a6 = 0, a7 = 0;
        for (uint32_t j = 0; j < nkeys; ++j) {
          const int32_t pv = pj[j];
          if (pv == 0) continue;
          const int16_t* vr = V + static_cast<size_t>(j) * ldk + h * hd + c0;
          const uint32_t v01 = load32(vr), v23 = load32(vr + 2), v45 = load32(vr + 4), v67 = load32(vr + 6);
          a0 = smlabb(pv, v01, a0);
          a1 = smlabt(pv, v01, a1);
          a2 = smlabb(pv, v23, a2);
          a3 = smlabt(pv, v23, a3);
          a4 = smlabb(pv, v45, a4);
          a5 = smlabt(pv, v45, a5);
          a6 = smlabb(pv, v67, a6);
          a7 = smlabt(pv, v67, a7);
        }
        acc[c0] = a0;
        acc[c0 + 1] = a1;
        acc[c0 + 2] = a2;
        acc[c0 + 3] = a3;
        acc[c0 + 4] = a4;
        acc[c0 + 5] = a5;
        acc[c0 + 6] = a6;
        acc[c0 + 7] = a7;
      }
    for (uint32_t i = c0; i < hd; ++i) acc[i] = 0;
    for (uint32_t j = 0; j < nkeys; ++j) {
      const int32_t pv = pj[j];
      if (pv == 0) continue;
      const int16_t* vr = V + static_cast<size_t>(j) * ldk + h * hd;
      for (uint32_t i = c0; i < hd; ++i) acc[i] += pv * vr[i];
    }
    int16_t* oh = o + h * hd;
    for (uint32_t i = 0; i < hd; ++i) oh[i] = sat16((acc[i] + (int32_t{1} << 14)) >> 15);
  }
}

}  // namespace dtppo::rt::fx::opt
