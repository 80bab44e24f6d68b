// Optimized float32 kernels on 8-wide vectors of the GCC/Clang vector
// extension (AVX2 + FMA on x86-64-v3, NEON on aarch64). On targets without a
// vector unit (Cortex-M) every kernel is the reference one.
//
// linear: Y = X W^T + b with W in the blob's own [out, in] layout (no repacking,
// so nothing is added to the arena): 4 outputs x 3 rows per register tile (12
// accumulators along `in`, 7 loads per 12 FMAs), reduced by transpose-adds (a
// lane per output); the 4 weight rows of a tile stay in L1 while every row
// triple of X passes them, so each weight is read from memory once per call.
// Bias and the residual add are applied to the reduced vector before it is
// stored; GELU and tanh are a vector pass over the stored rows. The panel
// after next is prefetched (the hardware prefetcher does not run ahead of a
// panel that is revisited once per row triple). One row (decoding, causal
// mode): 8 outputs per tile, a plain stream the hardware prefetcher follows.
// Small `in` (<= 64) with 8 or more rows (the mcu preset, attention scores):
// rows in lanes instead (lanes_block), which needs no horizontal reductions.
//
// attention: per head, the scores as a small linear (transposed, queries in
// lanes, for 8 or more queries), softmax, then P V in register blocks; one
// query with the projections folded in (attention_folded) for the last layer.
#include "kernels.h"

#if defined(__AVX512F__)
#include <immintrin.h>  // one broadcast intrinsic (bcast4); everything else is the vector extension
#endif

// The 8-wide helpers are internal (anonymous namespace, inlined): the ABI note
// compilers give for wide vectors passed without AVX enabled does not apply.
#pragma GCC diagnostic ignored "-Wpsabi"

namespace dtppo::rt::opt {

#if defined(__ARM_ARCH_ISA_THUMB) && !defined(__ARM_NEON)

void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in) {
  ref::linear(W, b, X, ldx, Y, ldy, rows, out, in);
}
void linear_ex(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
               uint32_t rows, uint32_t out, uint32_t in, Epilogue epi) {
  ref::linear_ex(W, ldw, b, X, ldx, Y, ldy, rows, out, in, epi);
}
void layernorm_rows(const float* X, size_t ldx, const float* g, const float* b, float* Y, size_t ldy,
                    uint32_t rows, uint32_t n) {
  ref::layernorm_rows(X, ldx, g, b, Y, ldy, rows, n);
}
void attention(const float* Q, size_t ldq, const float* K, const float* V, size_t ldk, uint32_t nq,
               uint32_t nkeys, const uint8_t* mask, uint32_t n_heads, uint32_t hd, float scale, float* O,
               size_t ldo, float* scratch) {
  ref::attention(Q, ldq, K, V, ldk, nq, nkeys, mask, n_heads, hd, scale, O, ldo, scratch);
}
void attention_folded(const float* q, const float* Wk, const float* Wv, const float* bv, const float* Y,
                      size_t ldy, uint32_t nkeys, const uint8_t* mask, uint32_t n_heads, uint32_t hd,
                      uint32_t d, float scale, float* o, float* scratch, float* P) {
  ref::attention_folded(q, Wk, Wv, bv, Y, ldy, nkeys, mask, n_heads, hd, d, scale, o, scratch, P);
}
void gelu_inplace(float* v, uint32_t n) {
  ref::gelu_inplace(v, n);
}
void tanh_inplace(float* v, uint32_t n) {
  ref::tanh_inplace(v, n);
}
uint32_t linear_lanes() {
  return 1u;
}

#else

namespace {

typedef float v8 __attribute__((vector_size(32)));
typedef int32_t v8i __attribute__((vector_size(32)));
typedef float v4 __attribute__((vector_size(16)));
// The dot-product tiles of linear run at the target's full width: 16 lanes when
// the build enables AVX-512 (DTPPO_RUNTIME_MARCH, runtime/CMakeLists.txt), else 8.
typedef float v16 __attribute__((vector_size(64)));
typedef int32_t v16i __attribute__((vector_size(64)));
#if defined(__AVX512F__)
constexpr bool kWide = true;
#else
constexpr bool kWide = false;
#endif

template <class V>
struct Lanes;
template <>
struct Lanes<v8> {
  typedef v8i I;
  static constexpr uint32_t N = 8;
  static v8 fold8(v8 v) { return v; }
};
template <>
struct Lanes<v16> {
  typedef v16i I;
  static constexpr uint32_t N = 16;
  // lane k + lane k + 8: the 8-lane reductions below finish the sum
  static v8 fold8(v16 v) {
    return __builtin_shufflevector(v, v, 0, 1, 2, 3, 4, 5, 6, 7) +
           __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15);
  }
};
template <class V>
inline V loadv(const float* p) {
  V v;
  __builtin_memcpy(&v, p, sizeof v);
  return v;
}
template <class V>
inline void storev(float* p, V v) {
  __builtin_memcpy(p, &v, sizeof v);
}

inline v8 load(const float* p) {
  return loadv<v8>(p);
}
inline void store(float* p, v8 v) {
  storev(p, v);
}
inline v4 load4(const float* p) {
  return loadv<v4>(p);
}
// (an initializer list, not v8{} + s: the addition of +0 must be kept for s = -0, so GCC emitted an add
// and a register broadcast instead of one broadcast load, or a broadcast operand of the FMA)
inline v8 splat(float s) {
  return v8{s, s, s, s, s, s, s, s};
}
inline v16 splat16(float s) {
  return v16{s, s, s, s, s, s, s, s, s, s, s, s, s, s, s, s};
}
template <class V>
inline V splatv(float s) {
  if constexpr (Lanes<V>::N == 16)
    return splat16(s);
  else
    return splat(s);
}
inline uint32_t min_u(uint32_t a, uint32_t b) {
  return a < b ? a : b;
}

// exp_f of kernels.h, lane by lane (same constants, same operation order; floor
// by truncation and a correction, exact for the clamped range), 8 or 16 lanes.
template <class V>
inline V exp_v(V x) {
  typedef typename Lanes<V>::I I;
  x = x < 88.3f ? x : V{} + 88.3f;  // NaN fails the comparison: upper bound, like exp_f
  x = x > -87.3f ? x : V{} + -87.3f;
  const V t = x * 1.44269504088896341f + 0.5f;
  V n = __builtin_convertvector(__builtin_convertvector(t, I), V);
  n = n > t ? n - 1.0f : n;
  V r = x - n * 0.693359375f;
  r = r - n * -2.12194440e-4f;
  const V p = exp_poly(r);
  const I bits = (__builtin_convertvector(n, I) + 127) << 23;
  V scale;
  __builtin_memcpy(&scale, &bits, sizeof scale);
  return p * scale;
}
template <class V>
inline V gelu_v(V x) {
  const V u = 0.7978845608028654f * (x + 0.044715f * x * x * x);
  return x / (1.0f + exp_v(-2.0f * u));
}
template <class V>
inline V tanh_v(V x) {
  return 2.0f / (1.0f + exp_v(-2.0f * x)) - 1.0f;
}

inline float hsum(v8 v) {
  return ((v[0] + v[4]) + (v[1] + v[5])) + ((v[2] + v[6]) + (v[3] + v[7]));
}

// [a0+a1, a2+a3, b0+b1, b2+b3, a4+a5, a6+a7, b4+b5, b6+b7] (vhaddps)
inline v8 hadd(v8 a, v8 b) {
  return __builtin_shufflevector(a, b, 0, 2, 8, 10, 4, 6, 12, 14) +
         __builtin_shufflevector(a, b, 1, 3, 9, 11, 5, 7, 13, 15);
}
// Lane k = the sum of the lanes of v[k].
inline v8 reduce8(const v8* v) {
  const v8 g0 = hadd(hadd(v[0], v[1]), hadd(v[2], v[3]));
  const v8 g1 = hadd(hadd(v[4], v[5]), hadd(v[6], v[7]));
  return __builtin_shufflevector(g0, g1, 0, 1, 2, 3, 8, 9, 10, 11) +
         __builtin_shufflevector(g0, g1, 4, 5, 6, 7, 12, 13, 14, 15);
}

// Geometry of the reduction dimension (in >= N lanes): full vectors [0, nfull),
// then (if tail) one vector over [in - N, in) whose lanes below nfull are masked off.
template <class V>
struct Span {
  static constexpr uint32_t N = Lanes<V>::N;
  uint32_t in, nfull;
  bool tail;
  typename Lanes<V>::I keep;
  explicit Span(uint32_t n) : in(n), nfull(n & ~(N - 1u)), tail((n & (N - 1u)) != 0u) {
    const uint32_t skip = nfull + N - n;  // lanes of the tail vector already summed
    for (uint32_t k = 0; k < N; ++k) keep[k] = k >= skip ? -1 : 0;
  }
};

// Dot products of O weight rows with R input rows, N-wide partial sums. The tail (the last `in % N`)
// is the loop's last step, over [in - N, in) with the lanes already summed masked off; one loop and
// a local accumulator array keep the accumulators in registers (a separate tail block after the loop
// made GCC store them to the stack and reload them: 15 % slower at in = 149).
template <class V, int O, int R>
__attribute__((always_inline)) inline void tile(const float* const* w, const float* const* x,
                                                const Span<V>& s, V (&acc)[O][R]) {
  constexpr uint32_t N = Lanes<V>::N;
  V a[O][R];
  for (int o = 0; o < O; ++o)
    for (int r = 0; r < R; ++r) a[o][r] = V{};
  const uint32_t steps = (s.in + N - 1u) / N;
  for (uint32_t k = 0; k < steps; ++k) {
    const bool last = k + 1u == steps && s.tail;
    const uint32_t i = last ? s.in - N : k * N;
    V xv[R];
    for (int r = 0; r < R; ++r) xv[r] = loadv<V>(x[r] + i);
    if (last)
      for (int r = 0; r < R; ++r) xv[r] = s.keep != 0 ? xv[r] : V{};
    for (int o = 0; o < O; ++o) {
      const V wv = loadv<V>(w[o] + i);
      for (int r = 0; r < R; ++r) a[o][r] += wv * xv[r];
    }
  }
  for (int o = 0; o < O; ++o)
    for (int r = 0; r < R; ++r) acc[o][r] = a[o][r];
}

// Lane o = the sum of the lanes of v[o], o < 4.
inline v4 reduce4(v8 a, v8 b, v8 c, v8 d) {
  const v8 g = hadd(hadd(a, b), hadd(c, d));
  return __builtin_shufflevector(g, g, 0, 1, 2, 3) + __builtin_shufflevector(g, g, 4, 5, 6, 7);
}

// Stores the 4 or 8 results of one row in v (n of them valid) after bias and epilogue
// (kEpiNone or kEpiAccum; the activations are a separate pass).
template <uint32_t E, class V>
inline void finish(V v, const float* b, uint32_t o0, uint32_t n, float* y) {
  if (n == sizeof(V) / sizeof(float)) {
    if (b != nullptr) v += loadv<V>(b + o0);
    if (E == kEpiAccum) v += loadv<V>(y + o0);
    storev(y + o0, v);
    return;
  }
  for (uint32_t k = 0; k < n; ++k) {
    float t = v[k] + (b != nullptr ? b[o0 + k] : 0.0f);
    if (E == kEpiAccum) t += y[o0 + k];
    y[o0 + k] = t;
  }
}

// 4 outputs x R rows from row r0 (R = 1, 2, 3).
template <class V, uint32_t E, int R>
__attribute__((always_inline)) inline void rows_tile(const float* const* w, const float* X, size_t ldx,
                                                     float* Y, size_t ldy, uint32_t r0, const Span<V>& s,
                                                     const float* b, uint32_t o0, uint32_t n) {
  const float* x[R];
  for (int r = 0; r < R; ++r) x[r] = X + (r0 + r) * ldx;
  V acc[4][R];
  tile<V, 4, R>(w, x, s, acc);
  typedef Lanes<V> L;
  for (int r = 0; r < R; ++r)
    finish<E>(reduce4(L::fold8(acc[0][r]), L::fold8(acc[1][r]), L::fold8(acc[2][r]), L::fold8(acc[3][r])), b,
              o0, n, Y + (r0 + r) * ldy);
}

// In place: v[j] lane l becomes v[l] lane j (an 8 x 8 transpose in 24 shuffles).
inline void transpose8(v8 (&v)[8]) {
  v8 t[8], u[8];
  for (int k = 0; k < 8; k += 2) {
    t[k] = __builtin_shufflevector(v[k], v[k + 1], 0, 8, 1, 9, 4, 12, 5, 13);
    t[k + 1] = __builtin_shufflevector(v[k], v[k + 1], 2, 10, 3, 11, 6, 14, 7, 15);
  }
  for (int k = 0; k < 8; k += 4)
    for (int j = 0; j < 2; ++j) {
      u[k + 2 * j] = __builtin_shufflevector(t[k + j], t[k + j + 2], 0, 1, 8, 9, 4, 5, 12, 13);
      u[k + 2 * j + 1] = __builtin_shufflevector(t[k + j], t[k + j + 2], 2, 3, 10, 11, 6, 7, 14, 15);
    }
  for (int j = 0; j < 4; ++j) {
    v[j] = __builtin_shufflevector(u[j], u[j + 4], 0, 1, 2, 3, 8, 9, 10, 11);
    v[j + 4] = __builtin_shufflevector(u[j], u[j + 4], 4, 5, 6, 7, 12, 13, 14, 15);
  }
}

// The results of a rows-in-lanes block, res[k][l] = output o0 + k of row l (8 outputs, NL = 8 or 16
// rows, n of the outputs valid), transposed back to rows 8 x 8 at a time and stored after the bias
// and the residual add.
template <uint32_t E, int NL>
inline void store_lanes(const float (*res)[NL], const float* b, uint32_t o0, uint32_t n, float* Y,
                        size_t ldy) {
  for (int h = 0; h < NL / 8; ++h) {
    v8 c[8];
    for (int k = 0; k < 8; ++k) c[k] = load(&res[k][8 * h]);
    transpose8(c);
    for (int l = 0; l < 8; ++l) finish<E>(c[l], b, o0, n, Y + static_cast<size_t>(8 * h + l) * ldy);
  }
}

// Rows in lanes, for several rows at a small `in` (the mcu preset's 32 and 64), where a dot-product tile
// is only in/8 FMA steps and its horizontal reduction costs as much as they do. A block of 8 H input
// rows is transposed into a stack panel xt[i][8 H] (row l of the block in lane l % 8 of vector l / 8);
// every weight is broadcast once and multiplied into all the block's rows, so nothing is reduced and the
// sum along `in` runs in the reference order. H = 2: 4 outputs x 16 rows per register tile (8
// accumulators, 6 loads per 8 FMAs); H = 1: 8 outputs x 8 rows. Each 8 x 8 block of results is
// transposed back to rows before the bias, the residual add and the store.
constexpr uint32_t kLanesMaxIn = 64;

template <uint32_t E, int H>
inline void lanes_block(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y,
                        size_t ldy, uint32_t out, uint32_t in) {
  constexpr int NL = 8 * H;          // rows of the block
  constexpr int K = H == 2 ? 4 : 8;  // outputs per register tile
  alignas(32) float xt[kLanesMaxIn * NL];
  const uint32_t nfull = in & ~7u;
  for (int h = 0; h < H; ++h) {
    for (uint32_t i0 = 0; i0 < nfull; i0 += 8) {
      v8 c[8];
      for (int l = 0; l < 8; ++l) c[l] = load(X + static_cast<size_t>(8 * h + l) * ldx + i0);
      transpose8(c);
      for (int j = 0; j < 8; ++j) store(xt + (i0 + j) * NL + 8 * h, c[j]);
    }
    for (uint32_t i = nfull; i < in; ++i)
      for (int l = 0; l < 8; ++l) xt[i * NL + 8 * h + l] = X[static_cast<size_t>(8 * h + l) * ldx + i];
  }
  alignas(32) float res[8][NL];  // 8 outputs x the block's rows
  for (uint32_t o = 0; o < out; o += 8) {
    for (int k0 = 0; k0 < 8; k0 += K) {
      const float* w[K];
      for (int k = 0; k < K; ++k) w[k] = W + static_cast<size_t>(min_u(o + k0 + k, out - 1u)) * ldw;
      v8 acc[K][H];
      for (int k = 0; k < K; ++k)
        for (int h = 0; h < H; ++h) acc[k][h] = v8{};
      for (uint32_t i = 0; i < in; ++i) {
        v8 xv[H];
        for (int h = 0; h < H; ++h) xv[h] = load(xt + i * NL + 8 * h);
        for (int k = 0; k < K; ++k) {
          const v8 wk = splat(w[k][i]);
          for (int h = 0; h < H; ++h) acc[k][h] += wk * xv[h];
        }
      }
      for (int k = 0; k < K; ++k)
        for (int h = 0; h < H; ++h) store(&res[k0 + k][8 * h], acc[k][h]);
    }
    store_lanes<E, NL>(res, b, o, min_u(8u, out - o), Y, ldy);
  }
}

// AVX-512 builds: the same rows-in-lanes layout for any `in` from 8 to kWideLanesMaxIn and 16 or more
// rows, 16 rows in one 16-lane vector and 8 outputs per register tile, the even and the odd inputs in
// two sets of 8 accumulators added at the end (1 aligned load and 8 broadcasts per 8 FMAs; 8 chains
// alone are exactly the FMA latency times the 2 FMA pipes, and measured 3 to 6 % slower per decision;
// 16 outputs per tile instead, 16 accumulators and 16 weight row pointers, measured slower still). The blob's
// weight rows are read as broadcasts, so their alignment does not matter: 16-lane loads of the unaligned
// [out, in] rows split cache lines and made 16-lane dot tiles slower than 8-lane ones. Stack: 40 KB of panel
// (host and companion-computer builds only; Cortex-M runs the reference kernels).
constexpr uint32_t kWideLanesMaxIn = 640;

template <uint32_t E>
void lanes16_block(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y,
                   size_t ldy, uint32_t out, uint32_t in) {
  alignas(64) float xt[kWideLanesMaxIn * 16];
  const uint32_t nfull = in & ~7u;
  for (int h = 0; h < 2; ++h) {
    for (uint32_t i0 = 0; i0 < nfull; i0 += 8) {
      v8 c[8];
      for (int l = 0; l < 8; ++l) c[l] = load(X + static_cast<size_t>(8 * h + l) * ldx + i0);
      transpose8(c);
      for (int j = 0; j < 8; ++j) store(xt + (i0 + j) * 16 + 8 * h, c[j]);
    }
    for (uint32_t i = nfull; i < in; ++i)
      for (int l = 0; l < 8; ++l) xt[i * 16 + 8 * h + l] = X[static_cast<size_t>(8 * h + l) * ldx + i];
  }
  alignas(64) float res[8][16];
  for (uint32_t o = 0; o < out; o += 8) {
    const float* w[8];
    for (int k = 0; k < 8; ++k) w[k] = W + static_cast<size_t>(min_u(o + k, out - 1u)) * ldw;
    v16 even[8], odd[8];
    for (int k = 0; k < 8; ++k) even[k] = odd[k] = v16{};
    uint32_t i = 0;
    for (; i + 2 <= in; i += 2) {
      const v16 x0 = loadv<v16>(xt + i * 16), x1 = loadv<v16>(xt + i * 16 + 16);
      for (int k = 0; k < 8; ++k) {
        even[k] += splat16(w[k][i]) * x0;
        odd[k] += splat16(w[k][i + 1]) * x1;
      }
    }
    if (i < in) {
      const v16 x0 = loadv<v16>(xt + i * 16);
      for (int k = 0; k < 8; ++k) even[k] += splat16(w[k][i]) * x0;
    }
    for (int k = 0; k < 8; ++k) {
      const v16 sum = even[k] + odd[k];
      __builtin_memcpy(res[k], &sum, sizeof sum);
    }
    store_lanes<E, 16>(res, b, o, min_u(8u, out - o), Y, ldy);
  }
}

// AVX-512 builds, 4 rows (what is left of 20 temporal tokens after a 16-row block): lane 4 r + j
// holds row r at input i + j, so one 16-lane FMA covers 4 rows x 4 inputs; each weight row's 4
// inputs are one 16-byte broadcast (no cache-line split to speak of), the input rows a zero-padded
// stack panel. 8 outputs per register tile; the 4 partial sums of a lane group are added at the end.
// [a b c d] four times (vbroadcastf32x4; a shufflevector from 4 to 16 lanes went through the stack).
inline v16 bcast4(v4 q) {
#if defined(__AVX512F__)
  return reinterpret_cast<v16>(
      _mm512_maskz_broadcast_f32x4(0xFFFF, reinterpret_cast<__m128>(q)));  // (the unmasked
  // form trips GCC 12's -Wmaybe-uninitialized inside avx512fintrin.h)
#else
  return __builtin_shufflevector(q, q, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3, 0, 1, 2, 3);
#endif
}

template <uint32_t E>
void quad4_block(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
                 uint32_t nrows, uint32_t out, uint32_t in) {
  alignas(64) float xp[kWideLanesMaxIn * 4];  // in/4 blocks of 16
  const uint32_t nb = (in + 3u) / 4u, nfb = in / 4u;
  for (uint32_t k = 0; k < nb; ++k)
    for (uint32_t r = 0; r < 4; ++r)
      for (uint32_t j = 0; j < 4; ++j) {
        const uint32_t i = 4u * k + j;
        xp[16u * k + 4u * r + j] = r < nrows && i < in ? X[r * ldx + i] : 0.0f;
      }
  alignas(64) float res[8][16];
  for (uint32_t o = 0; o < out; o += 8) {
    const float* w[8];
    for (int k = 0; k < 8; ++k) w[k] = W + static_cast<size_t>(min_u(o + k, out - 1u)) * ldw;
    v16 acc[8];
    for (int k = 0; k < 8; ++k) acc[k] = v16{};
    for (uint32_t q = 0; q < nfb; ++q) {
      const v16 xv = loadv<v16>(xp + 16u * q);
      for (int k = 0; k < 8; ++k) {
        acc[k] += bcast4(load4(w[k] + 4u * q)) * xv;
      }
    }
    if (nfb < nb) {  // the last in % 4 inputs (the padded lanes of the panel are 0)
      const v16 xv = loadv<v16>(xp + 16u * nfb);
      for (int k = 0; k < 8; ++k) {
        v4 w4{};
        for (uint32_t j = 0; 4u * nfb + j < in; ++j) w4[j] = w[k][4u * nfb + j];
        acc[k] += bcast4(w4) * xv;
      }
    }
    for (int k = 0; k < 8; ++k) {
      v16 t = acc[k] +
              __builtin_shufflevector(acc[k], acc[k], 2, 3, 0, 1, 6, 7, 4, 5, 10, 11, 8, 9, 14, 15, 12, 13);
      t += __builtin_shufflevector(t, t, 1, 0, 3, 2, 5, 4, 7, 6, 9, 8, 11, 10, 13, 12, 15, 14);
      __builtin_memcpy(res[k], &t, sizeof t);
    }
    const uint32_t no = min_u(8u, out - o);
    for (uint32_t r = 0; r < nrows; ++r) {
      const v8 y = {res[0][4 * r], res[1][4 * r], res[2][4 * r], res[3][4 * r],
                    res[4][4 * r], res[5][4 * r], res[6][4 * r], res[7][4 * r]};
      finish<E>(y, b, o, no, Y + r * ldy);
    }
  }
}

constexpr uint32_t kPrefetchRows = 8;  // weight rows ahead of the current panel

// The dot-product tiles over all rows, V-wide along `in` (in >= the lanes of V).
template <class V, uint32_t E>
void dot_rows(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
              uint32_t rows, uint32_t out, uint32_t in) {
  const Span<V> s(in);
  if (rows >= 2) {
    for (uint32_t o = 0; o < out; o += 4) {
      const float* w[4];
      for (uint32_t k = 0; k < 4; ++k) w[k] = W + static_cast<size_t>(min_u(o + k, out - 1u)) * ldw;
      const uint32_t n = min_u(4u, out - o);
      // The panel is passed once per row triple, which the hardware prefetcher
      // does not follow far enough ahead: fetch the panel after next now (it
      // is contiguous: rows o + 8 .. o + 11).
      if (o + kPrefetchRows < out) {
        const float* p0 = W + static_cast<size_t>(o + kPrefetchRows) * ldw;
        const float* p1 = W + static_cast<size_t>(min_u(o + kPrefetchRows + 4u, out)) * ldw;
        for (const float* p = p0; p < p1; p += 16) __builtin_prefetch(p);
      }
      uint32_t r = 0;
      for (; r + 3 <= rows; r += 3) rows_tile<V, E, 3>(w, X, ldx, Y, ldy, r, s, b, o, n);
      if (rows - r == 2u) rows_tile<V, E, 2>(w, X, ldx, Y, ldy, r, s, b, o, n);
      if (rows - r == 1u) rows_tile<V, E, 1>(w, X, ldx, Y, ldy, r, s, b, o, n);
    }
    return;
  }
  const float* x[1] = {X};
  for (uint32_t o = 0; o < out; o += 8) {
    const float* w[8];
    for (uint32_t k = 0; k < 8; ++k) w[k] = W + static_cast<size_t>(min_u(o + k, out - 1u)) * ldw;
    V acc[8][1];
    tile<V, 8, 1>(w, x, s, acc);
    typedef Lanes<V> L;
    const v8 v[8] = {L::fold8(acc[0][0]), L::fold8(acc[1][0]), L::fold8(acc[2][0]), L::fold8(acc[3][0]),
                     L::fold8(acc[4][0]), L::fold8(acc[5][0]), L::fold8(acc[6][0]), L::fold8(acc[7][0])};
    finish<E>(reduce8(v), b, o, min_u(8u, out - o), Y);
  }
}

// Y = X W^T + b (E: none or accumulate). Several rows: 4 weight rows at a
// time against 3 input rows (12 accumulators: 7 loads for 12 FMAs, enough
// independent chains to hide the FMA latency), leftovers by 2 or 1; one row: 8
// weight rows at a time.
template <uint32_t E>
void linear_t(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
              uint32_t rows, uint32_t out, uint32_t in) {
  if constexpr (kWide) {
    if (in >= 8u && in <= kWideLanesMaxIn && rows >= 16) {
      uint32_t r = 0;
      for (; r + 16 <= rows; r += 16)
        lanes16_block<E>(W, ldw, b, X + r * ldx, ldx, Y + r * ldy, ldy, out, in);
      if (r == rows) return;
      X += r * ldx;
      Y += r * ldy;
      rows -= r;
    }
  }
  if (in <= kLanesMaxIn && rows >= 8) {
    uint32_t r = 0;
    for (; r + 16 <= rows; r += 16) lanes_block<E, 2>(W, ldw, b, X + r * ldx, ldx, Y + r * ldy, ldy, out, in);
    if (rows - r >= 8) {
      lanes_block<E, 1>(W, ldw, b, X + r * ldx, ldx, Y + r * ldy, ldy, out, in);
      r += 8;
    }
    if (r == rows) return;
    X += r * ldx;
    Y += r * ldy;
    rows -= r;
  }
  if constexpr (kWide) {
    // (only 4 rows, and weight rows on 16-byte boundaries: the 16-byte broadcasts of rows shifted by
    // 20 bytes, in = 149, split cache lines often enough to lose against the dot tiles)
    if (rows == 4u && in >= 16u && in <= kWideLanesMaxIn && (ldw & 3u) == 0u &&
        (reinterpret_cast<uintptr_t>(W) & 15u) == 0u) {
      quad4_block<E>(W, ldw, b, X, ldx, Y, ldy, rows, out, in);
      return;
    }
  }
  // (16-lane dot tiles only for one row: with several rows they load the blob's unaligned weight rows
  // as 16 lanes, each load splitting two cache lines, and measured slower than 8 lanes)
  if constexpr (kWide) {
    if (rows == 1u && in >= 16u) {
      dot_rows<v16, E>(W, ldw, b, X, ldx, Y, ldy, rows, out, in);
      return;
    }
  }
  dot_rows<v8, E>(W, ldw, b, X, ldx, Y, ldy, rows, out, in);
}

// in < 8: scalar dot products in the reference order, no per-element switch.
template <uint32_t E>
void linear_short(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y,
                  size_t ldy, uint32_t rows, uint32_t out, uint32_t in) {
  for (uint32_t r = 0; r < rows; ++r) {
    const float* x = X + r * ldx;
    float* y = Y + r * ldy;
    for (uint32_t o = 0; o < out; ++o) {
      const float* w = W + static_cast<size_t>(o) * ldw;
      float acc = 0.0f;
      for (uint32_t i = 0; i < in; ++i) acc += w[i] * x[i];
      const float v = acc + (b != nullptr ? b[o] : 0.0f);
      y[o] = E == kEpiAccum ? y[o] + v : v;
    }
  }
}

}  // namespace

void linear_ex(const float* W, size_t ldw, const float* b, const float* X, size_t ldx, float* Y, size_t ldy,
               uint32_t rows, uint32_t out, uint32_t in, Epilogue epi) {
  if (rows == 0u || out == 0u) return;
  if (in < 8u) {  // the action and reward embeddings (in = 4, 1): too short for a vector
    if (epi == kEpiAccum)
      linear_short<kEpiAccum>(W, ldw, b, X, ldx, Y, ldy, rows, out, in);
    else
      linear_short<kEpiNone>(W, ldw, b, X, ldx, Y, ldy, rows, out, in);
    if (epi == kEpiGelu)
      for (uint32_t r = 0; r < rows; ++r) gelu_inplace(Y + r * ldy, out);
    else if (epi == kEpiTanh)
      for (uint32_t r = 0; r < rows; ++r) tanh_inplace(Y + r * ldy, out);
    return;
  }
  if (epi == kEpiAccum) {
    linear_t<kEpiAccum>(W, ldw, b, X, ldx, Y, ldy, rows, out, in);
    return;
  }
  linear_t<kEpiNone>(W, ldw, b, X, ldx, Y, ldy, rows, out, in);
  // GELU and tanh as a pass over the stored rows: applied to each reduced tile
  // they would put a long dependent chain (exp, divide) behind every tile.
  if (epi == kEpiGelu)
    for (uint32_t r = 0; r < rows; ++r) gelu_inplace(Y + r * ldy, out);
  else if (epi == kEpiTanh)
    for (uint32_t r = 0; r < rows; ++r) tanh_inplace(Y + r * ldy, out);
}

void linear(const float* W, const float* b, const float* X, size_t ldx, float* Y, size_t ldy, uint32_t rows,
            uint32_t out, uint32_t in) {
  linear_ex(W, in, b, X, ldx, Y, ldy, rows, out, in, kEpiNone);
}

void layernorm_rows(const float* X, size_t ldx, const float* g, const float* b, float* Y, size_t ldy,
                    uint32_t rows, uint32_t n) {
  if (n < 16u) {
    ref::layernorm_rows(X, ldx, g, b, Y, ldy, rows, n);
    return;
  }
  const float inv_n = 1.0f / static_cast<float>(n);
  for (uint32_t r = 0; r < rows; ++r) {
    const float* x = X + r * ldx;
    float* y = Y + r * ldy;
    v8 s0{}, s1{};
    uint32_t i = 0;
    for (; i + 16 <= n; i += 16) {
      s0 += load(x + i);
      s1 += load(x + i + 8);
    }
    for (; i + 8 <= n; i += 8) s0 += load(x + i);
    float sum = hsum(s0 + s1);
    for (; i < n; ++i) sum += x[i];
    const float mean = sum * inv_n;
    v8 q0{}, q1{};
    for (i = 0; i + 16 <= n; i += 16) {
      const v8 d0 = load(x + i) - mean, d1 = load(x + i + 8) - mean;
      q0 += d0 * d0;
      q1 += d1 * d1;
    }
    for (; i + 8 <= n; i += 8) {
      const v8 d = load(x + i) - mean;
      q0 += d * d;
    }
    float var = hsum(q0 + q1);
    for (; i < n; ++i) var += (x[i] - mean) * (x[i] - mean);
    const float inv = 1.0f / __builtin_sqrtf(var * inv_n + 1e-5f);
    for (i = 0; i + 8 <= n; i += 8) store(y + i, load(g + i) * ((load(x + i) - mean) * inv) + load(b + i));
    for (; i < n; ++i) y[i] = g[i] * ((x[i] - mean) * inv) + b[i];
  }
}

namespace {

// Softmax of one score row p[0, np) in place: scaled, keys with keep 0 (and the
// padding) get probability 0.
inline void softmax_row(float* p, const float* keep, uint32_t np, float scale) {
  v8 mx = splat(-3.402823466e38f);
  for (uint32_t j = 0; j < np; j += 8) {
    const v8 sj = load(p + j) * scale;
    store(p + j, sj);
    const v8 cand = load(keep + j) != 0.0f ? sj : mx;
    mx = cand > mx ? cand : mx;
  }
  float m = mx[0];
  for (int k = 1; k < 8; ++k) m = mx[k] > m ? mx[k] : m;
  v8 sum{};
  for (uint32_t j = 0; j < np; j += 8) {
    const v8 e = exp_v(load(p + j) - m) * load(keep + j);
    store(p + j, e);
    sum += e;
  }
  const float inv = 1.0f / hsum(sum);
  for (uint32_t j = 0; j < np; j += 8) store(p + j, load(p + j) * inv);
}

// Softmax of the queries [q0, q0 + lanes of V) of a transposed score block S[j][q] (rows ld apart),
// queries in lanes: the max, the exponentials and their sum run down the keys in the reference order
// with no horizontal step, one divide per vector of queries. Keys with keep 0 get probability 0.
template <class V>
inline void softmax_cols(float* S, size_t ld, uint32_t q0, uint32_t nkeys, const float* keep, float scale) {
  V mx = splatv<V>(-3.402823466e38f);
  for (uint32_t j = 0; j < nkeys; ++j) {
    if (keep[j] == 0.0f) continue;
    const V s = loadv<V>(S + j * ld + q0) * scale;
    __builtin_memcpy(S + j * ld + q0, &s, sizeof s);
    mx = s > mx ? s : mx;
  }
  V sum{};
  for (uint32_t j = 0; j < nkeys; ++j) {
    const V e = keep[j] != 0.0f ? exp_v(loadv<V>(S + j * ld + q0) - mx) : V{};
    __builtin_memcpy(S + j * ld + q0, &e, sizeof e);
    sum += e;
  }
  const V inv = 1.0f / sum;
  for (uint32_t j = 0; j < nkeys; ++j) {
    const V p = loadv<V>(S + j * ld + q0) * inv;
    __builtin_memcpy(S + j * ld + q0, &p, sizeof p);
  }
}

// O[q][off(c)..+8) = sum_j P[q][j] V[j][off(c)..+8) for QB queries and two
// value chunks c0, c1 (the same chunk twice when only one is left); P[q][j] is P[q sq + j sj].
template <int QB>
inline void pv_block(const float* P, size_t sq, size_t sj, const float* V, size_t ldk, uint32_t nkeys,
                     uint32_t c0, uint32_t c1, float* O, size_t ldo) {
  v8 acc[QB][2];
  for (int q = 0; q < QB; ++q) acc[q][0] = acc[q][1] = v8{};
  for (uint32_t j = 0; j < nkeys; ++j) {
    const float* vj = V + j * ldk;
    const v8 v0 = load(vj + c0), v1 = load(vj + c1);
    for (int q = 0; q < QB; ++q) {
      const v8 pj = splat(P[q * sq + j * sj]);
      acc[q][0] += pj * v0;
      acc[q][1] += pj * v1;
    }
  }
  for (int q = 0; q < QB; ++q) {
    store(O + q * ldo + c0, acc[q][0]);
    store(O + q * ldo + c1, acc[q][1]);
  }
}

// AVX-512 builds: the same for 16-wide value chunks, QB queries x NC chunks (8 accumulators).
template <int QB, int NC>
inline void pv_block16(const float* P, size_t sq, size_t sj, const float* V, size_t ldk, uint32_t nkeys,
                       const uint32_t* c, float* O, size_t ldo) {
  v16 acc[QB][NC];
  for (int q = 0; q < QB; ++q)
    for (int k = 0; k < NC; ++k) acc[q][k] = v16{};
  for (uint32_t j = 0; j < nkeys; ++j) {
    const float* vj = V + j * ldk;
    v16 vv[NC];
    for (int k = 0; k < NC; ++k) vv[k] = loadv<v16>(vj + c[k]);
    for (int q = 0; q < QB; ++q) {
      const v16 pj = splat16(P[q * sq + j * sj]);
      for (int k = 0; k < NC; ++k) acc[q][k] += pj * vv[k];
    }
  }
  for (int q = 0; q < QB; ++q)
    for (int k = 0; k < NC; ++k) __builtin_memcpy(O + q * ldo + c[k], &acc[q][k], sizeof acc[q][k]);
}

}  // namespace

void attention(const float* Q, size_t ldq, const float* K, const float* V, size_t ldk, uint32_t nq,
               uint32_t nkeys, const uint8_t* mask, uint32_t n_heads, uint32_t hd, float scale, float* O,
               size_t ldo, float* scratch) {
  if (hd < 8u || nkeys == 0u) {
    ref::attention(Q, ldq, K, V, ldk, nq, nkeys, mask, n_heads, hd, scale, O, ldo, scratch);
    return;
  }
  const uint32_t np = (nkeys + 7u) & ~7u;
  float* keep = scratch;    // [np] 1 for keys that may be attended, else 0
  float* S = scratch + np;  // [nq][np] scores, then probabilities
  for (uint32_t j = 0; j < np; ++j) keep[j] = j < nkeys && (mask == nullptr || mask[j] != 0) ? 1.0f : 0.0f;
  // Value columns of a head in 8-wide chunks, the last one overlapping (it
  // recomputes the same sums for its first lanes, so the stores agree).
  const uint32_t nchunks = (hd + 7u) / 8u;
  auto off = [hd](uint32_t c) { return 8u * c + 8u <= hd ? 8u * c : hd - 8u; };
  // 8 or more queries: the scores transposed (S[j][q], queries in lanes) when they fit the scratch,
  // so the softmax needs no horizontal max and sum per query; else one score row per query.
  const uint32_t nqp = (nq + 7u) & ~7u;
  const bool by_cols = nq >= 8u && static_cast<size_t>(nkeys) * nqp <= static_cast<size_t>(nq) * np;
  const size_t sq = by_cols ? 1u : np, sj = by_cols ? nqp : 1u;  // P[q][j] = S[q sq + j sj]
  for (uint32_t h = 0; h < n_heads; ++h) {
    const uint32_t h0 = h * hd;
    if (by_cols) {
      linear_t<kEpiNone>(Q + h0, ldq, nullptr, K + h0, ldk, S, nqp, nkeys, nq, hd);
      for (uint32_t j = 0; j < nkeys; ++j)
        for (uint32_t q = nq; q < nqp; ++q) S[j * nqp + q] = 0.0f;
      uint32_t q0 = 0;
      if constexpr (kWide)
        for (; q0 + 16u <= nqp; q0 += 16u) softmax_cols<v16>(S, nqp, q0, nkeys, keep, scale);
      for (; q0 < nqp; q0 += 8u) softmax_cols<v8>(S, nqp, q0, nkeys, keep, scale);
    } else {
      linear_t<kEpiNone>(K + h0, ldk, nullptr, Q + h0, ldq, S, np, nq, nkeys, hd);
      for (uint32_t q = 0; q < nq; ++q) {
        float* p = S + q * np;
        for (uint32_t j = nkeys; j < np; ++j) p[j] = 0.0f;
        softmax_row(p, keep, np, scale);
      }
    }
    const float* Vh = V + h0;
    if constexpr (kWide) {
      if (hd >= 16u) {  // 16-wide chunks, the last one overlapping as below
        const uint32_t n16 = (hd + 15u) / 16u;
        auto off16 = [hd](uint32_t c) { return 16u * c + 16u <= hd ? 16u * c : hd - 16u; };
        uint32_t c = 0;
        for (; c + 2 <= n16; c += 2) {
          const uint32_t cc[2] = {off16(c), off16(c + 1)};
          uint32_t q = 0;
          for (; q + 4 <= nq; q += 4)
            pv_block16<4, 2>(S + q * sq, sq, sj, Vh, ldk, nkeys, cc, O + q * ldo + h0, ldo);
          for (; q < nq; ++q) pv_block16<1, 2>(S + q * sq, sq, sj, Vh, ldk, nkeys, cc, O + q * ldo + h0, ldo);
        }
        if (c < n16) {
          const uint32_t cc[1] = {off16(c)};
          uint32_t q = 0;
          for (; q + 8 <= nq; q += 8)
            pv_block16<8, 1>(S + q * sq, sq, sj, Vh, ldk, nkeys, cc, O + q * ldo + h0, ldo);
          for (; q < nq; ++q) pv_block16<1, 1>(S + q * sq, sq, sj, Vh, ldk, nkeys, cc, O + q * ldo + h0, ldo);
        }
        continue;
      }
    }
    for (uint32_t c = 0; c < nchunks; c += 2) {
      const uint32_t c0 = off(c), c1 = off(c + 1 < nchunks ? c + 1 : c);
      uint32_t q = 0;
      for (; q + 4 <= nq; q += 4)
        pv_block<4>(S + q * sq, sq, sj, Vh, ldk, nkeys, c0, c1, O + q * ldo + h0, ldo);
      for (; q < nq; ++q) pv_block<1>(S + q * sq, sq, sj, Vh, ldk, nkeys, c0, c1, O + q * ldo + h0, ldo);
    }
  }
}

namespace {

// out[i] = sum_r p[r] R[r][i] for i < n (n >= the lanes of V; rows ldr apart), summed in the order
// of r; the last chunk overlaps the one before it (the same sums for the shared lanes).
template <class V>
void weighted_rows(const float* p, uint32_t m, const float* R, size_t ldr, uint32_t n, float* out) {
  constexpr uint32_t N = Lanes<V>::N;
  for (uint32_t i0 = 0; i0 < n; i0 += N) {
    const uint32_t i = i0 + N <= n ? i0 : n - N;
    V acc{};
    for (uint32_t r = 0; r < m; ++r) {
      if (p[r] == 0.0f) continue;  // (a masked key: its row is never read, as in the reference)
      acc += splatv<V>(p[r]) * loadv<V>(R + r * ldr + i);
    }
    __builtin_memcpy(out + i, &acc, sizeof acc);
  }
}

}  // namespace

void attention_folded(const float* q, const float* Wk, const float* Wv, const float* bv, const float* Y,
                      size_t ldy, uint32_t nkeys, const uint8_t* mask, uint32_t n_heads, uint32_t hd,
                      uint32_t d, float scale, float* o, float* scratch, float* P) {
  if (d < 8u || nkeys == 0u) {
    ref::attention_folded(q, Wk, Wv, bv, Y, ldy, nkeys, mask, n_heads, hd, d, scale, o, scratch, P);
    return;
  }
  float* u = scratch;
  float* ybar = u + d;
  const uint32_t np = (nkeys + 7u) & ~7u;
  float* keep = P;
  float* S = P + np;
  for (uint32_t j = 0; j < np; ++j) keep[j] = j < nkeys && (mask == nullptr || mask[j] != 0) ? 1.0f : 0.0f;
  auto rows = [&](const float* p, uint32_t m, const float* R, size_t ldr, float* out) {
    if constexpr (kWide) {
      if (d >= 16u) {
        weighted_rows<v16>(p, m, R, ldr, d, out);
        return;
      }
    }
    weighted_rows<v8>(p, m, R, ldr, d, out);
  };
  for (uint32_t h = 0; h < n_heads; ++h) {
    const size_t h0 = static_cast<size_t>(h) * hd;
    rows(q + h0, hd, Wk + h0 * d, d, u);
    linear_t<kEpiNone>(Y, ldy, nullptr, u, 0, S, 0, 1, nkeys, d);  // S[j] = y_j . u
    for (uint32_t j = nkeys; j < np; ++j) S[j] = 0.0f;
    softmax_row(S, keep, np, scale);
    rows(S, nkeys, Y, ldy, ybar);
    linear_t<kEpiNone>(Wv + h0 * d, d, bv + h0, ybar, 0, o + h0, 0, 1, hd, d);
  }
}

namespace {

// f over v[0, n): 16 lanes at a time in AVX-512 builds, then 8, the rest in one padded vector.
template <class F>
inline void map_inplace(float* v, uint32_t n, F f) {
  uint32_t i = 0;
  if constexpr (kWide)
    for (; i + 16 <= n; i += 16) {
      const v16 y = f(loadv<v16>(v + i));
      __builtin_memcpy(v + i, &y, sizeof y);
    }
  for (; i + 8 <= n; i += 8) store(v + i, f(load(v + i)));
  if (i < n) {
    v8 t{};
    for (uint32_t k = 0; i + k < n; ++k) t[k] = v[i + k];
    t = f(t);
    for (uint32_t k = 0; i + k < n; ++k) v[i + k] = t[k];
  }
}

}  // namespace

void gelu_inplace(float* v, uint32_t n) {
  map_inplace(v, n, [](auto x) { return gelu_v(x); });
}

void tanh_inplace(float* v, uint32_t n) {
  map_inplace(v, n, [](auto x) { return tanh_v(x); });
}

uint32_t linear_lanes() {
  return kWide ? 16u : 8u;
}

#endif

}  // namespace dtppo::rt::opt
