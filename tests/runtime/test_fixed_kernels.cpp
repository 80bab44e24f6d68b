// Fixed-point kernels: every optimized kernel (opt::) gives exactly the
// reference kernel's (ref::) results, bit for bit, on random and extreme
// inputs, including the ranges where the fast paths hand over to the
// reference. qlinear_dsp runs here with exact C models of SMLAD / SXTB16; the
// Cortex-M images run the instructions themselves and tests/firmware_port
// compares their actions with the host build's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "../../runtime/src/fixed_kernels.h"
#include "../../runtime/src/fixed_luts.h"

namespace dtppo::rt::fx {
namespace {

using Linear = void (*)(const int8_t*, const int32_t*, const int32_t*, int, const int16_t*, uint32_t, int,
                        int16_t*, uint32_t, int, uint32_t, uint32_t, uint32_t);

struct LinCase {
  uint32_t rows, out, in;
  int fx, fy, fb;
  bool extreme;  // weights and activations at the ends of their ranges
};

void check_linear(const LinCase& c, std::mt19937& rng) {
  const uint32_t ldx = c.in + 3, ldy = c.out + 5;
  std::uniform_int_distribution<int> w8(-127, 127), x16(-32768, 32767), m15(1, 32767), e(4, 30);
  std::vector<int8_t> W(static_cast<size_t>(c.out) * c.in);
  std::vector<int32_t> rec(2 * c.out), b(c.out);
  std::vector<int16_t> X(static_cast<size_t>(c.rows) * ldx);
  for (auto& v : W) v = static_cast<int8_t>(c.extreme ? (w8(rng) < 0 ? -128 : 127) : w8(rng));
  for (auto& v : X) v = static_cast<int16_t>(c.extreme ? (x16(rng) < 0 ? -32768 : 32767) : x16(rng));
  for (uint32_t o = 0; o < c.out; ++o) {
    rec[2 * o] = m15(rng);
    rec[2 * o + 1] = e(rng);
    b[o] = x16(rng) * 1000;
  }
  // a few outputs with shifts <= 0 and >= 62 (the reference's other branches)
  if (c.out > 2) {
    rec[1] = c.fy - c.fx - 3;
    rec[3] = 70;
  }
  for (const int32_t* bias : {static_cast<const int32_t*>(b.data()), static_cast<const int32_t*>(nullptr)}) {
    std::vector<int16_t> ref_y(static_cast<size_t>(c.rows) * ldy, 77);
    ref::qlinear(W.data(), rec.data(), bias, c.fb, X.data(), ldx, c.fx, ref_y.data(), ldy, c.fy, c.rows,
                 c.out, c.in);
    for (Linear f : {&opt::qlinear, &opt::qlinear_c, &opt::qlinear_dsp}) {
      std::vector<int16_t> y(static_cast<size_t>(c.rows) * ldy, 77);
      f(W.data(), rec.data(), bias, c.fb, X.data(), ldx, c.fx, y.data(), ldy, c.fy, c.rows, c.out, c.in);
      ASSERT_EQ(y, ref_y) << c.rows << "x" << c.out << "x" << c.in << " fx " << c.fx << " fy " << c.fy
                          << (bias ? " bias" : " no bias") << (c.extreme ? " extreme" : "");
    }
  }
}

TEST(FixedKernels, LinearOptimizedEqualsReference) {
  std::mt19937 rng(5);
  const uint32_t shapes[][3] = {{1, 1, 1},    {1, 4, 32},   {2, 2, 4},   {3, 5, 7},    {16, 32, 32},
                                {20, 64, 32}, {16, 32, 64}, {5, 32, 97}, {5, 33, 102}, {1, 4, 64},
                                {4, 3, 255},  {3, 6, 256},  {2, 3, 257}, {3, 5, 515},  {1, 7, 600},
                                {21, 9, 13},  {2, 1, 6},    {7, 2, 1}};
  for (const auto& s : shapes)
    for (int fx : {0, 7, 12, 15})
      for (int fy : {0, 10, 15})
        for (int fb : {20, 0})  // bias terms small, and beyond 2^30 (the DSP epilogue's 64-bit branch)
          check_linear(LinCase{s[0], s[1], s[2], fx, fy, fb, false}, rng);
  for (const auto& s : shapes) check_linear(LinCase{s[0], s[1], s[2], 15, 0, 31, true}, rng);
}

// qlinear_g: int8 or int16 weights, int16 or int32 outputs (stored or added).
void check_linear_g(uint32_t rows, uint32_t out, uint32_t in, int fx, int fy, int fb, bool w16, bool y32,
                    bool acc, bool extreme, std::mt19937& rng) {
  const uint32_t ldx = in + 3, ldy = out + 5;
  std::uniform_int_distribution<int> w8d(-127, 127), x16(-32768, 32767), m15(1, 32767), e(4, 40);
  std::uniform_int_distribution<int32_t> y32d(-2147483647 - 1, 2147483647);
  std::vector<int8_t> W8(static_cast<size_t>(out) * in);
  std::vector<int16_t> W16(W8.size());
  std::vector<int32_t> rec(2 * out), b(out);
  std::vector<int16_t> X(static_cast<size_t>(rows) * ldx);
  for (size_t i = 0; i < W8.size(); ++i) {
    W8[i] = static_cast<int8_t>(extreme ? (w8d(rng) < 0 ? -128 : 127) : w8d(rng));
    W16[i] = static_cast<int16_t>(extreme ? (x16(rng) < 0 ? -32768 : 32767) : x16(rng));
  }
  for (auto& v : X) v = static_cast<int16_t>(extreme ? (x16(rng) < 0 ? -32768 : 32767) : x16(rng));
  for (uint32_t o = 0; o < out; ++o) {
    rec[2 * o] = m15(rng);
    rec[2 * o + 1] = e(rng);
    b[o] = x16(rng) * 1000;
  }
  if (out > 2) {
    rec[1] = fy - fx - 3;  // shift <= 0
    rec[3] = 70;           // shift >= 62
  }
  std::vector<int32_t> init(static_cast<size_t>(rows) * ldy);
  for (auto& v : init) v = extreme ? (y32d(rng) < 0 ? -2147483647 : 2147483647) : y32d(rng) / 256;
  for (const int32_t* bias : {static_cast<const int32_t*>(b.data()), static_cast<const int32_t*>(nullptr)}) {
    std::vector<int16_t> r16(static_cast<size_t>(rows) * ldy, 77), o16(r16);
    std::vector<int32_t> r32(init), o32(init);
    const int8_t* w8 = w16 ? nullptr : W8.data();
    const int16_t* wq = w16 ? W16.data() : nullptr;
    ref::qlinear_g(w8, wq, rec.data(), bias, fb, X.data(), ldx, fx, y32 ? nullptr : r16.data(),
                   y32 ? r32.data() : nullptr, acc, ldy, fy, rows, out, in);
    opt::qlinear_g(w8, wq, rec.data(), bias, fb, X.data(), ldx, fx, y32 ? nullptr : o16.data(),
                   y32 ? o32.data() : nullptr, acc, ldy, fy, rows, out, in);
    const auto what = [&] {
      return std::to_string(rows) + "x" + std::to_string(out) + "x" + std::to_string(in) + " fx " +
             std::to_string(fx) + " fy " + std::to_string(fy) + (w16 ? " w16" : " w8") +
             (y32 ? (acc ? " y32 acc" : " y32") : " y16") + (bias ? " bias" : "") +
             (extreme ? " extreme" : "");
    };
    ASSERT_EQ(o16, r16) << what();
    ASSERT_EQ(o32, r32) << what();
    if (!w16) {  // the Arm DSP loops (C models of the instructions here)
      std::vector<int16_t> d16(static_cast<size_t>(rows) * ldy, 77);
      std::vector<int32_t> d32(init);
      opt::qlinear_g_dsp(w8, rec.data(), bias, fb, X.data(), ldx, fx, y32 ? nullptr : d16.data(),
                         y32 ? d32.data() : nullptr, acc, ldy, fy, rows, out, in);
      ASSERT_EQ(d16, r16) << what() << " dsp";
      ASSERT_EQ(d32, r32) << what() << " dsp";
    }
  }
}

TEST(FixedKernels, GeneralLinearOptimizedEqualsReference) {
  std::mt19937 rng(11);
  const uint32_t shapes[][3] = {{1, 1, 1},   {1, 4, 32},   {2, 2, 4},   {3, 5, 7},   {16, 32, 32},
                                {5, 32, 97}, {5, 33, 102}, {4, 3, 255}, {2, 3, 257}, {3, 5, 515},
                                {21, 9, 13}, {7, 2, 1},    {2, 1, 6}};
  for (const auto& s : shapes)
    for (bool w16 : {false, true})
      for (int mode = 0; mode < 3; ++mode)  // y16, y32 stored, y32 added
        for (int fx : {0, 11, 15})
          for (int fy : {0, 12, 25}) {
            if (mode == 0 && fy > 15) continue;
            check_linear_g(s[0], s[1], s[2], fx, fy, 20, w16, mode != 0, mode == 2, false, rng);
          }
  for (const auto& s : shapes)
    for (bool w16 : {false, true})
      for (int mode = 0; mode < 3; ++mode)
        check_linear_g(s[0], s[1], s[2], 15, mode == 0 ? 0 : 24, 31, w16, mode != 0, mode == 2, true, rng);
}

// The DSP epilogue's modes (fixed_kernels_opt.cpp) at their bounds: every
// shift s from 1 to 62, multipliers at the mode-S bound (in m < 2^(s + 29 -
// p_log2)) and one past it, bias terms at +-2^30 and one past, sums at their
// largest (all weights and activations at the ends of their ranges, both
// signs) and random; int16, int32 and int32-added outputs (the latter near
// saturation).
TEST(FixedKernels, LinearEpilogueModesAtTheirBounds) {
  std::mt19937 rng(17);
  std::uniform_int_distribution<int> x16(-32768, 32767), w8d(-128, 127), m15(1, 32767);
  std::uniform_int_distribution<int32_t> y32d(-2147483647 - 1, 2147483647);
  const int fx = 10, fy = 12;
  for (bool w16 : {false, true})
    for (uint32_t in : {1u, 2u, 16u, 17u, 32u, 64u, 97u, 256u}) {
      const int p_log2 = w16 ? 30 : 22;
      std::vector<int32_t> rec, b;
      const int32_t bts[] = {0, 1 << 30, -(1 << 30), (1 << 30) + 1, -(1 << 30) - 1, 12345};
      for (int s = 1; s <= 62; ++s) {
        const int sh = s + 29 - p_log2;
        const int64_t mb = sh >= 40 ? 32767 : ((int64_t{1} << sh) - 1) / in;  // largest m in mode S
        for (int64_t m : {int64_t{1}, mb, mb + 1, int64_t{32767}, int64_t{m15(rng)}}) {
          if (m < 1 || m > 32767) continue;
          rec.push_back(static_cast<int32_t>(m));
          rec.push_back(s - fx + fy);
          b.push_back(bts[b.size() % 6]);
        }
      }
      const uint32_t out = static_cast<uint32_t>(b.size()), rows = 5, ldx = in, ldy = out;
      for (int kind = 0; kind < 4; ++kind) {
        std::vector<int8_t> W8(static_cast<size_t>(out) * in);
        std::vector<int16_t> W16(W8.size()), X(static_cast<size_t>(rows) * ldx);
        for (size_t i = 0; i < W8.size(); ++i) {
          const bool lo = kind == 0 || (kind == 2 && i % 3 == 0);
          W8[i] = static_cast<int8_t>(kind == 3 ? w8d(rng) : (lo ? -128 : 127));
          W16[i] = static_cast<int16_t>(kind == 3 ? x16(rng) : (lo ? -32768 : 32767));
        }
        for (size_t i = 0; i < X.size(); ++i)
          X[i] = static_cast<int16_t>(kind == 3 ? x16(rng) : (i % 2 == 0 || kind == 0 ? -32768 : 32767));
        for (int mode = 0; mode < 3; ++mode) {
          std::vector<int32_t> init(static_cast<size_t>(rows) * ldy);
          for (auto& v : init) v = mode == 2 ? y32d(rng) : 0;
          std::vector<int16_t> r16(init.size(), 7), o16(r16);
          std::vector<int32_t> r32(init), o32(init), d32(init);
          std::vector<int16_t> d16(r16);
          const bool y32 = mode != 0;
          const int8_t* w8 = w16 ? nullptr : W8.data();
          const int16_t* wq = w16 ? W16.data() : nullptr;
          ref::qlinear_g(w8, wq, rec.data(), b.data(), fy, X.data(), ldx, fx, y32 ? nullptr : r16.data(),
                         y32 ? r32.data() : nullptr, mode == 2, ldy, fy, rows, out, in);
          opt::qlinear_g(w8, wq, rec.data(), b.data(), fy, X.data(), ldx, fx, y32 ? nullptr : o16.data(),
                         y32 ? o32.data() : nullptr, mode == 2, ldy, fy, rows, out, in);
          const std::string what = std::string(w16 ? "w16" : "w8") + " in " + std::to_string(in) + " kind " +
                                   std::to_string(kind) + " mode " + std::to_string(mode);
          ASSERT_EQ(o16, r16) << what;
          ASSERT_EQ(o32, r32) << what;
          if (!w16) {
            opt::qlinear_g_dsp(w8, rec.data(), b.data(), fy, X.data(), ldx, fx, y32 ? nullptr : d16.data(),
                               y32 ? d32.data() : nullptr, mode == 2, ldy, fy, rows, out, in);
            ASSERT_EQ(d16, r16) << what << " dsp";
            ASSERT_EQ(d32, r32) << what << " dsp";
          }
        }
      }
    }
}

// Random gains and biases (drawn after X, from the same stream), then the optimized LayerNorm over all rows
// must equal the reference row by row, bit for bit (int16 or int32 input rows).
template <class T, class Ref, class Opt>
void expect_layernorm_opt_equals_ref(const std::vector<T>& X, uint32_t rows, uint32_t n, uint32_t ldx, int fx,
                                     int fy, int fg, int fb, int kind, std::mt19937& rng, Ref ref_ln,
                                     Opt opt_ln) {
  const uint32_t ldy = n + 1;
  std::uniform_int_distribution<int> x16(-32768, 32767);
  std::vector<int32_t> g(n), b(n);
  for (uint32_t i = 0; i < n; ++i) {
    g[i] = x16(rng) * 4;
    b[i] = x16(rng) * 64;
  }
  std::vector<int16_t> yr(static_cast<size_t>(rows) * ldy, 55), yo(yr);
  for (uint32_t r = 0; r < rows; ++r)
    ref_ln(X.data() + r * ldx, n, fx, g.data(), fg, b.data(), fb, yr.data() + r * ldy, fy);
  opt_ln(X.data(), ldx, rows, n, fx, g.data(), fg, b.data(), fb, yo.data(), ldy, fy);
  ASSERT_EQ(yo, yr) << "rows " << rows << " n " << n << " fx " << fx << " fy " << fy << " fg " << fg << " fb "
                    << fb << " kind " << kind;
}

void check_layernorm32(uint32_t rows, uint32_t n, int fx, int fy, int fg, int fb, int kind,
                       std::mt19937& rng) {
  const uint32_t ldx = n + 2;
  std::uniform_int_distribution<int32_t> x32(-2147483647 - 1, 2147483647), small(-300, 300);
  std::uniform_int_distribution<int> x16(-32768, 32767);
  std::vector<int32_t> X(static_cast<size_t>(rows) * ldx);
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t i = 0; i < n; ++i) {
      int32_t v = x32(rng);
      if (kind == 1) v = 123456789;                                         // constant: variance 0
      if (kind == 2) v = (i % 2 != 0) ? 2147483647 : -2147483647 - 1;       // largest deviations
      if (kind == 3) v = small(rng);                                        // tiny variance
      if (kind == 4) v = static_cast<int32_t>((r * 97 + i) % 300) * 40000;  // ramps
      if (kind == 5) v = 1000000000 + small(rng);                           // tiny variance on a large mean
      X[static_cast<size_t>(r) * ldx + i] = v;
    }
  expect_layernorm_opt_equals_ref(
      X, rows, n, ldx, fx, fy, fg, fb, kind, rng, [](auto&&... a) { ref::qlayernorm32(a...); },
      [](auto&&... a) { opt::qlayernorm32(a...); });
}

TEST(FixedKernels, LayerNorm32OptimizedEqualsReference) {
  std::mt19937 rng(13);
  for (uint32_t n : {1u, 2u, 5u, 32u, 64u, 65u, 97u, 149u, 300u})
    for (int fx : {8, 12, 20, 25, 30})
      for (int kind = 0; kind < 6; ++kind) {
        check_layernorm32(3, n, fx, 11, 14, 16, kind, rng);
        check_layernorm32(1, n, fx, 15, 20, 9, kind, rng);
      }
  for (int fg : {4, 16, 20, 28, 32, 33})  // output shifts around the 32-bit step's range
    for (int kind = 0; kind < 6; ++kind) check_layernorm32(2, 32, 27, 12, fg, 12, kind, rng);
  check_layernorm32(2, 32, 24, 30, 10, 16, 0, rng);
  check_layernorm32(2, 32, 24, 0, 55, 16, 0, rng);
  check_layernorm32(2, 32, 24, 5, 14, 80, 0, rng);
}

// The int32 LayerNorm against the real formula: a row with a small spread on
// an offset (the trained model's decision and reward tokens: sd ~0.03 among
// stream values of 10) normalises to within 2^-10 of the exact value.
TEST(FixedKernels, LayerNorm32IsPreciseOnLowVarianceRows) {
  const uint32_t n = 32;
  const int fx = 25, fy = 12;
  std::vector<int32_t> x(n), g(n, 65536), b(n, 0);
  std::vector<double> xd(n);
  for (uint32_t i = 0; i < n; ++i) {
    xd[i] = 0.5 + 0.03 * std::sin(1.7 * i + 0.3);
    x[i] = static_cast<int32_t>(std::lround(std::ldexp(xd[i], fx)));
  }
  double mean = 0, var = 0;
  for (double v : xd) mean += v / n;
  for (double v : xd) var += (v - mean) * (v - mean) / n;
  std::vector<int16_t> y(n);
  ref::qlayernorm32(x.data(), n, fx, g.data(), 16, b.data(), 16, y.data(), fy);
  for (uint32_t i = 0; i < n; ++i)
    EXPECT_NEAR(std::ldexp(y[i], -fy), (xd[i] - mean) / std::sqrt(var + 1e-5), 1.0 / 1024) << i;
}

TEST(FixedKernels, DspInstructionModels) {
  // The bytes SXTB16 takes and how SMLAD pairs halves, on known words.
  std::vector<int8_t> w = {-128, 127, -1, 2, 5, -6};
  std::vector<int16_t> x = {-32768, 32767, -32768, 1, 300, -7};
  std::vector<int32_t> rec = {1, 0};
  int16_t y = 0;
  // one output of 6 products, scale 1: the sum 8390025 saturates
  opt::qlinear_dsp(w.data(), rec.data(), nullptr, 0, x.data(), 6, 0, &y, 1, 0, 1, 1, 6);
  int16_t yr = 0;
  ref::qlinear(w.data(), rec.data(), nullptr, 0, x.data(), 6, 0, &yr, 1, 0, 1, 1, 6);
  EXPECT_EQ(y, yr);
  rec = {1, 10};  // >> 10: not saturated
  opt::qlinear_dsp(w.data(), rec.data(), nullptr, 0, x.data(), 6, 0, &y, 1, 0, 1, 1, 6);
  const int64_t sum = -128 * -32768 + 127 * 32767 + -1 * -32768 + 2 * 1 + 5 * 300 + -6 * -7;
  EXPECT_EQ(y, static_cast<int16_t>((sum + 512) >> 10));
}

void check_layernorm(uint32_t rows, uint32_t n, int fx, int fy, int fg, int fb, int kind, std::mt19937& rng) {
  const uint32_t ldx = n + 2;
  std::uniform_int_distribution<int> x16(-32768, 32767), small(-3, 3);
  std::vector<int16_t> X(static_cast<size_t>(rows) * ldx);
  for (uint32_t r = 0; r < rows; ++r)
    for (uint32_t i = 0; i < n; ++i) {
      int v = x16(rng);
      if (kind == 1) v = 1234;                                // constant: variance 0
      if (kind == 2) v = (i % 2 != 0) ? 32767 : -32768;       // largest variance
      if (kind == 3) v = small(rng);                          // tiny variance
      if (kind == 4) v = static_cast<int>(r * 97 + i) % 300;  // ramps
      X[static_cast<size_t>(r) * ldx + i] = static_cast<int16_t>(v);
    }
  expect_layernorm_opt_equals_ref(
      X, rows, n, ldx, fx, fy, fg, fb, kind, rng, [](auto&&... a) { ref::qlayernorm(a...); },
      [](auto&&... a) { opt::qlayernorm(a...); });
}

TEST(FixedKernels, LayerNormOptimizedEqualsReference) {
  std::mt19937 rng(9);
  for (uint32_t n : {1u, 2u, 5u, 32u, 97u, 149u, 300u})
    for (int fx : {-1, 0, 3, 9, 12, 15, 16})
      for (int kind = 0; kind < 5; ++kind) {
        check_layernorm(3, n, fx, 11, 14, 16, kind, rng);
        check_layernorm(1, n, fx, 15, 20, 9, kind, rng);
      }
  // output shifts at and beyond the fast path's range (fg + 12 - fy <= 0, >= 62)
  check_layernorm(2, 32, 12, 30, 10, 16, 0, rng);
  check_layernorm(2, 32, 12, 0, 55, 16, 0, rng);
  check_layernorm(2, 32, 12, 5, 14, 80, 0, rng);
}

TEST(FixedKernels, GeluOptimizedEqualsReferenceExhaustive) {
  for (int f = -1; f <= 16; ++f) {
    std::vector<int16_t> v(65536), r(65536);
    for (int i = 0; i < 65536; ++i) {
      v[i] = static_cast<int16_t>(i - 32768);
      r[i] = sat16(rescale(ref::gelu_q16(v[i], f), 16, f));
    }
    opt::gelu_inplace(v.data(), 65536, f);
    ASSERT_EQ(v, r) << "f " << f;
  }
}

TEST(FixedKernels, TableSlopesFitInt32Interpolation) {
  // gelu_inplace interpolates in 64 bits, but the tables are also meant to
  // stay smooth: consecutive entries differ by less than 2^15 (Q16).
  for (int i = 0; i < 512; ++i) {
    EXPECT_LT(std::abs(kGeluQ16[i + 1] - kGeluQ16[i]), 1 << 15);
    EXPECT_LT(std::abs(kTanhQ16[i + 1] - kTanhQ16[i]), 1 << 15);
    EXPECT_LT(std::abs(kSigmQ16[i + 1] - kSigmQ16[i]), 1 << 15);
  }
}

void check_attend(uint32_t nkeys, uint32_t heads, uint32_t hd, int fq, int fk, int kind, bool masked,
                  std::mt19937& rng) {
  const uint32_t inner = heads * hd, ldk = inner + 2;
  std::uniform_int_distribution<int> x16(-32768, 32767), mid(-3000, 3000), bit(0, 3);
  auto gen = [&]() {
    if (kind == 1) return x16(rng) < 0 ? -32768 : 32767;
    if (kind == 2) return 0;
    return kind == 3 ? x16(rng) : mid(rng);
  };
  std::vector<int16_t> q(inner), K(static_cast<size_t>(nkeys) * ldk), V(K.size());
  for (auto& v : q) v = static_cast<int16_t>(gen());
  for (auto& v : K) v = static_cast<int16_t>(gen());
  for (auto& v : V) v = static_cast<int16_t>(x16(rng));
  std::vector<uint8_t> mask(nkeys, 1);
  if (masked)
    for (uint32_t j = 1; j < nkeys; ++j) mask[j] = bit(rng) != 0 ? 1 : 0;
  const int64_t score_m = static_cast<int64_t>(isqrt((uint64_t{1} << 60) / hd));
  std::vector<int64_t> p1(nkeys + 1), p2(nkeys + 1);
  std::vector<int16_t> o1(inner + 3, 5), o2(inner + 3, 5);
  ref::qattend(q.data(), fq, K.data(), fk, V.data(), ldk, nkeys, masked ? mask.data() : nullptr, heads, hd,
               score_m, p1.data(), o1.data());
  opt::qattend(q.data(), fq, K.data(), fk, V.data(), ldk, nkeys, masked ? mask.data() : nullptr, heads, hd,
               score_m, p2.data(), o2.data());
  ASSERT_EQ(o2, o1) << "nkeys " << nkeys << " heads " << heads << " hd " << hd << " fq " << fq << " fk " << fk
                    << " kind " << kind << (masked ? " masked" : "");
}

TEST(FixedKernels, AttendOptimizedEqualsReference) {
  std::mt19937 rng(13);
  const uint32_t shapes[][3] = {{1, 1, 1}, {16, 2, 16}, {20, 2, 16}, {16, 6, 25},
                                {3, 3, 7}, {64, 1, 64}, {65, 2, 8},  {5, 1, 65}};
  for (const auto& s : shapes)
    for (int kind = 0; kind < 4; ++kind)
      for (bool masked : {false, true}) {
        check_attend(s[0], s[1], s[2], 12, 12, kind, masked, rng);
        check_attend(s[0], s[1], s[2], 15, 15, kind, masked, rng);
        check_attend(s[0], s[1], s[2], 4, 6, kind, masked, rng);  // saturated scores
      }
}

}  // namespace
}  // namespace dtppo::rt::fx
