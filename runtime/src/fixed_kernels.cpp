#include "fixed_kernels.h"

#include "fixed_luts.h"

namespace dtppo::rt::fx::ref {

void qlinear(const int8_t* W, const int32_t* rec, const int32_t* bias, int fb, const int16_t* X, uint32_t ldx,
             int fx, int16_t* Y, uint32_t ldy, int fy, uint32_t rows, uint32_t out, uint32_t in) {
  for (uint32_t r = 0; r < rows; ++r) {
    const int16_t* x = X + static_cast<uint64_t>(r) * ldx;
    int16_t* y = Y + static_cast<uint64_t>(r) * ldy;
    for (uint32_t o = 0; o < out; ++o) {
      const int8_t* w = W + static_cast<uint64_t>(o) * in;
      int64_t acc = 0;
      // 256 products of int8 x int16 (each |p| < 2^22) sum exactly in int32
      for (uint32_t i0 = 0; i0 < in; i0 += 256u) {
        const uint32_t n = in - i0 < 256u ? in - i0 : 256u;
        int32_t part = 0;
        for (uint32_t i = 0; i < n; ++i)
          part += static_cast<int32_t>(w[i0 + i]) * static_cast<int32_t>(x[i0 + i]);
        acc += part;
      }
      int64_t v = shift_round(acc * rec[2 * o], rec[2 * o + 1] + fx - fy);
      if (bias != nullptr) v += rescale(bias[o], fb, fy);
      y[o] = sat16(v);
    }
  }
}

void qlinear_g(const int8_t* W8, const int16_t* W16, const int32_t* rec, const int32_t* bias, int fb,
               const int16_t* X, uint32_t ldx, int fx, int16_t* Y16, int32_t* Y32, bool acc32, uint32_t ldy,
               int fy, uint32_t rows, uint32_t out, uint32_t in) {
  for (uint32_t r = 0; r < rows; ++r) {
    const int16_t* x = X + static_cast<uint64_t>(r) * ldx;
    for (uint32_t o = 0; o < out; ++o) {
      int64_t acc = 0;  // int16 x int16: |p| < 2^30, at most 4096 of them: |acc| < 2^42
      for (uint32_t i = 0; i < in; ++i) {
        const int32_t w = W16 != nullptr ? W16[static_cast<uint64_t>(o) * in + i]
                                         : static_cast<int32_t>(W8[static_cast<uint64_t>(o) * in + i]);
        acc += static_cast<int64_t>(w) * x[i];
      }
      // |acc m| < 2^57
      int64_t v = shift_round(acc * rec[2 * o], rec[2 * o + 1] + fx - fy);
      if (bias != nullptr) v += rescale(bias[o], fb, fy);
      const uint64_t k = static_cast<uint64_t>(r) * ldy + o;
      if (Y32 != nullptr)
        Y32[k] = sat32((acc32 ? static_cast<int64_t>(Y32[k]) : 0) + v);
      else
        Y16[k] = sat16(v);
    }
  }
}

void qlayernorm32(const int32_t* x, uint32_t n, int fx, const int32_t* g, int fg, const int32_t* b, int fb,
                  int16_t* y, int fy) {
  int64_t sum = 0;  // |sum| < 2^43
  for (uint32_t i = 0; i < n; ++i) sum += x[i];
  const int64_t mean = floor_div(2 * sum + n, 2 * static_cast<int64_t>(n));  // round half up, |mean| < 2^31
  int64_t ss = 0;  // |e| <= 2^24 + 1, e^2 < 2^49, n <= 2^12 of them
  for (uint32_t i = 0; i < n; ++i) {
    const int64_t e = shift_round(x[i] - mean, 8);
    ss += e * e;
  }
  const int64_t var = floor_div(ss, n);                                           // 2 (fx - 8) bits, < 2^50
  const int64_t eps = floor_div((int64_t{1} << (2 * (fx - 8))) + 50000, 100000);  // 1e-5, < 2^44
  int64_t sd = static_cast<int64_t>(isqrt(static_cast<uint64_t>(var + eps) << 10));  // fx - 3 bits
  if (sd < 1) sd = 1;
  const int64_t inv = floor_div(int64_t{1} << 45, sd);
  for (uint32_t i = 0; i < n; ++i) {
    // |e| <= sqrt(n var) + 1 <= 2^6 sd 2^-5 + 1, so |e inv| < 2^47: Q12, |nrm| <= sqrt(n) 2^12
    const int64_t nrm = shift_round(shift_round(x[i] - mean, 8) * inv, 28);
    y[i] = sat16(shift_round(static_cast<int64_t>(g[i]) * nrm, fg + 12 - fy) + rescale(b[i], fb, fy));
  }
}

void qlayernorm(const int16_t* x, uint32_t n, int fx, const int32_t* g, int fg, const int32_t* b, int fb,
                int16_t* y, int fy) {
  int64_t sum = 0;
  for (uint32_t i = 0; i < n; ++i) sum += x[i];
  const int64_t mean = floor_div(2 * sum + n, 2 * static_cast<int64_t>(n));  // round half up
  int64_t ss = 0;
  for (uint32_t i = 0; i < n; ++i) {
    const int64_t d = x[i] - mean;
    ss += d * d;
  }
  const int64_t var = floor_div(ss, n);                                        // 2 fx fractional bits
  const int64_t eps = floor_div((int64_t{1} << (2 * fx)) + 50000, 100000);     // 1e-5
  int64_t sd = static_cast<int64_t>(isqrt(static_cast<uint64_t>(var + eps)));  // fx fractional bits
  if (sd < 1) sd = 1;
  const int64_t inv = floor_div(int64_t{1} << 40, sd);
  for (uint32_t i = 0; i < n; ++i) {
    const int64_t nrm = shift_round((x[i] - mean) * inv, 28);  // Q12, |nrm| <= sqrt(n) 2^12
    y[i] = sat16(shift_round(static_cast<int64_t>(g[i]) * nrm, fg + 12 - fy) + rescale(b[i], fb, fy));
  }
}

namespace {

// Table t of n+1 Q16 points from lo with step 2^-step_log2; x with fx bits.
// Returns false when x is outside [lo, lo + n step).
bool lut(const int32_t* t, int32_t lo, int step_log2, uint32_t n, int64_t x, int fx, int32_t* out) {
  // position in steps with 16 fractional bits: (x - lo) * 2^step_log2 * 2^16
  const int64_t rel = x - rescale(lo, 0, fx);
  if (rel < 0) return false;
  const int64_t pos = rescale(rel, fx, 16 + step_log2);
  const int64_t idx = pos >> 16;
  if (idx >= static_cast<int64_t>(n)) return false;
  const int64_t fr = pos & 0xFFFF;
  *out = static_cast<int32_t>(t[idx] + shift_round((t[idx + 1] - t[idx]) * fr, 16));
  return true;
}

}  // namespace

int32_t gelu_q16(int64_t x, int fx) {
  int32_t y;
  if (lut(kGeluQ16, -8, 5, 512, x, fx, &y)) return y;
  return x < 0 ? 0 : sat32(rescale(x, fx, 16));
}

int32_t tanh_q16(int64_t x, int fx) {
  int32_t y;
  if (lut(kTanhQ16, -8, 5, 512, x, fx, &y)) return y;
  return x < 0 ? -65536 : 65536;
}

int32_t sigmoid_q16(int64_t x, int fx) {
  int32_t y;
  if (lut(kSigmQ16, -16, 4, 512, x, fx, &y)) return y;
  return x < 0 ? 0 : 65536;
}

int64_t exp_neg_q30(int64_t d) {
  if (d > 0) d = 0;
  // exp(-16384) is 0 in Q30 (below, n >= 31 anyway), and -d log2(e) 2^30
  // must not overflow: scores reach -2^33 when they saturate
  if (d <= -(int64_t{1} << 30)) return 0;
  // u = -d log2(e), Q16; log2(e) in Q30 = 1549082005
  const int64_t u = shift_round(-d * 1549082005ll, 30);
  const int64_t n = u >> 16;
  if (n >= 31) return 0;
  const int64_t pos = (u & 0xFFFF) << 8;  // steps of 1/256 with 16 fractional bits
  const int64_t idx = pos >> 16, fr = pos & 0xFFFF;
  const int64_t v = kExp2NegQ30[idx] + shift_round((kExp2NegQ30[idx + 1] - kExp2NegQ30[idx]) * fr, 16);
  return shift_round(v, static_cast<int>(n));
}

void qattend(const int16_t* q, int fq, const int16_t* K, int fk, const int16_t* V, uint32_t ldk,
             uint32_t nkeys, const uint8_t* mask, uint32_t heads, uint32_t hd, int64_t score_m, int64_t* p,
             int16_t* o) {
  const int64_t kSat = int64_t{1} << 32;
  for (uint32_t h = 0; h < heads; ++h) {
    const int16_t* qh = q + h * hd;
    int64_t mx = -kSat - 1;
    for (uint32_t j = 0; j < nkeys; ++j) {
      if (mask != nullptr && mask[j] == 0) continue;
      const int16_t* kh = K + static_cast<uint64_t>(j) * ldk + h * hd;
      int64_t s = 0;
      for (uint32_t i = 0; i < hd; ++i) s += static_cast<int32_t>(qh[i]) * static_cast<int32_t>(kh[i]);
      s = rescale(s, fq + fk, 16);  // raw score, Q16
      s = s > kSat ? kSat : (s < -kSat ? -kSat : s);
      s = shift_round(s * score_m, 30);  // / sqrt(head_dim)
      p[j] = s;
      if (s > mx) mx = s;
    }
    int64_t sum = 0;
    for (uint32_t j = 0; j < nkeys; ++j) {
      if (mask != nullptr && mask[j] == 0) {
        p[j] = 0;
        continue;
      }
      p[j] = exp_neg_q30(p[j] - mx);  // Q30, the maximum is exactly 2^30
      sum += p[j];
    }
    const int64_t inv = floor_div(int64_t{1} << 61, sum);
    for (uint32_t j = 0; j < nkeys; ++j) p[j] = (p[j] * inv) >> 46;  // Q15
    int16_t* oh = o + h * hd;
    for (uint32_t i = 0; i < hd; ++i) {
      int64_t acc = 0;
      for (uint32_t j = 0; j < nkeys; ++j)
        if (p[j] != 0) acc += p[j] * V[static_cast<uint64_t>(j) * ldk + h * hd + i];
      oh[i] = sat16(shift_round(acc, 15));
    }
  }
}

}  // namespace dtppo::rt::fx::ref
