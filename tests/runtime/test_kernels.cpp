// Kernels: optimized == reference (same inputs, different summation order:
// |opt - ref| <= 1e-6 * (1 + sum |w x|)), and golden values of the scalar
// kernels against the double formulas of MODEL.md (tolerances stated below).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "../../runtime/src/kernels.h"

namespace dtppo::rt {
namespace {

// The build's tile width (DTPPO_RUNTIME_MARCH: 16 lanes with AVX-512, else 8), as CMake expects it.
TEST(Kernels, LinearLanesAsBuilt) {
  std::printf("opt::linear lanes: %u\n", opt::linear_lanes());
#ifdef DTPPO_EXPECT_LANES
  EXPECT_EQ(opt::linear_lanes(), static_cast<std::uint32_t>(DTPPO_EXPECT_LANES));
#endif
}

TEST(Kernels, OptimizedLinearEqualsReference) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1, 1);
  const std::uint32_t shapes[][3] = {{1, 1, 1},
                                     {1, 4, 149},
                                     {16, 150, 149},
                                     {20, 596, 149},
                                     {3, 149, 596},
                                     {5, 7, 9},
                                     {4, 2, 8},
                                     {7, 33, 17},
                                     {1, 4, 32},
                                     {21, 64, 64},
                                     {16, 32, 97},
                                     {2, 3, 1},
                                     {20, 96, 32},
                                     {9, 7, 64},
                                     {32, 64, 65},
                                     {8, 8, 8},
                                     // 16-lane tiles (AVX-512 builds): in below, at and just past 16 lanes
                                     {3, 12, 16},
                                     {1, 9, 31},
                                     {6, 11, 15},
                                     {2, 40, 48},
                                     {7, 13, 47},
                                     {1, 17, 16},
                                     {4, 5, 161}};
  for (const auto& s : shapes) {
    const std::uint32_t rows = s[0], out = s[1], in = s[2];
    const std::size_t ldx = in + 3, ldy = out + 5;
    std::vector<float> W(static_cast<std::size_t>(out) * in), b(out), X(rows * ldx), Y1(rows * ldy, 9),
        Y2(rows * ldy, 9);
    for (auto& v : W) v = u(rng);
    for (auto& v : b) v = u(rng);
    for (auto& v : X) v = u(rng);
    for (const float* bias : {static_cast<const float*>(b.data()), static_cast<const float*>(nullptr)}) {
      ref::linear(W.data(), bias, X.data(), ldx, Y1.data(), ldy, rows, out, in);
      opt::linear(W.data(), bias, X.data(), ldx, Y2.data(), ldy, rows, out, in);
      for (std::uint32_t r = 0; r < rows; ++r) {
        for (std::uint32_t o = 0; o < ldy; ++o) {
          if (o >= out) {
            EXPECT_EQ(Y2[r * ldy + o], 9.0f) << "wrote past out";
            continue;
          }
          double mag = 0;
          for (std::uint32_t i = 0; i < in; ++i) mag += std::fabs(W[o * in + i] * X[r * ldx + i]);
          EXPECT_NEAR(Y1[r * ldy + o], Y2[r * ldy + o], 1e-6 * (1 + mag)) << rows << "x" << out << "x" << in;
        }
      }
    }
  }
}

// linear_ex: strided weight rows and every fused epilogue; one row (the
// decoding tile), odd rows, outputs not a multiple of the tile; and the
// rows-in-lanes path (in <= 64, 8 or more rows: blocks of 16 and 8 rows, the
// rest by the dot-product tiles, `in` not a multiple of 8).
TEST(Kernels, OptimizedLinearExEqualsReference) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<float> u(-1, 1);
  const std::uint32_t shapes[][3] = {
      {1, 149, 149},
      {1, 20, 25},
      {16, 16, 25},
      {20, 596, 149},
      {5, 32, 97},
      {3, 9, 8},
      {2, 5, 33},
      {1, 3, 7},
      {7, 64, 32},
      {20, 20, 16},
      {5, 32, 4},
      {5, 32, 1},
      {8, 33, 29},
      {24, 96, 32},
      {12, 20, 64},
      {17, 5, 9},
      // AVX-512 builds: 16 rows in lanes (exact blocks, leftovers, in = 8, 640,
      // 641), the 4-row block (aligned rows, in a multiple of 4 or not), 16 lanes
      {32, 20, 100},
      {17, 9, 65},
      {19, 24, 8},
      {16, 8, 640},
      {16, 3, 641},
      {4, 149, 596},
      {20, 33, 64},
      {4, 9, 16},
      {4, 17, 148},
      {4, 5, 149},
      {3, 12, 16},
      {1, 9, 31},
      {6, 11, 15},
      {2, 40, 48},
      {4, 5, 161},
      // one row: rows starting at every lane of a 16-lane chunk, outputs not a multiple of 8
      {1, 150, 149},
      {1, 13, 100},
      {1, 3, 96},
      {1, 21, 160},
      {1, 9, 95},
      {1, 9, 161}};
  for (const auto& s : shapes) {
    const std::uint32_t rows = s[0], out = s[1], in = s[2];
    // (ldw a multiple of 4 when in is: the 4-row AVX-512 block needs 16-byte aligned weight rows)
    const std::size_t ldw = in % 4 == 0 ? in + 4 : in + 2, ldx = in + 3, ldy = out + 5;
    std::vector<float> W(static_cast<std::size_t>(out) * ldw), b(out), X(rows * ldx), Y0(rows * ldy);
    for (auto& v : W) v = u(rng);
    for (auto& v : b) v = u(rng);
    for (auto& v : X) v = 2 * u(rng);
    for (auto& v : Y0) v = u(rng);
    for (Epilogue e : {kEpiNone, kEpiGelu, kEpiTanh, kEpiAccum}) {
      for (const float* bias : {static_cast<const float*>(b.data()), static_cast<const float*>(nullptr)}) {
        std::vector<float> Y1 = Y0, Y2 = Y0;
        ref::linear_ex(W.data(), ldw, bias, X.data(), ldx, Y1.data(), ldy, rows, out, in, e);
        opt::linear_ex(W.data(), ldw, bias, X.data(), ldx, Y2.data(), ldy, rows, out, in, e);
        for (std::uint32_t r = 0; r < rows; ++r) {
          for (std::uint32_t o = 0; o < ldy; ++o) {
            if (o >= out) {
              EXPECT_EQ(Y2[r * ldy + o], Y0[r * ldy + o]) << "wrote past out";
              continue;
            }
            double mag = 0;
            for (std::uint32_t i = 0; i < in; ++i) mag += std::fabs(W[o * ldw + i] * X[r * ldx + i]);
            EXPECT_NEAR(Y1[r * ldy + o], Y2[r * ldy + o], 1e-6 * (1 + mag))
                << rows << "x" << out << "x" << in << " epilogue " << e;
          }
        }
      }
    }
  }
}

// The one-row paths give the same bits wherever the weights lie: a decision must not depend on the
// blob's address (a kernel that reads aligned chunks of the matrix as it lies in memory sums each row
// in a grouping set by the address unless it puts the lanes back in order).
TEST(Kernels, OneRowLinearDoesNotDependOnTheWeightsAddress) {
  std::mt19937 rng(6);
  std::uniform_real_distribution<float> u(-1, 1);
  for (const std::uint32_t in : {96u, 149u, 150u, 160u, 596u}) {
    const std::uint32_t out = 37;
    std::vector<float> W0(static_cast<std::size_t>(out) * in), x(in), b(out);
    for (auto& v : W0) v = u(rng);
    for (auto& v : x) v = u(rng);
    for (auto& v : b) v = u(rng);
    std::vector<float> buf(W0.size() + 32), first(out), y(out);
    for (std::uint32_t shift = 0; shift < 16; ++shift) {
      float* W = buf.data() + shift;
      std::copy(W0.begin(), W0.end(), W);
      opt::linear(W, b.data(), x.data(), 0, y.data(), 0, 1, out, in);
      if (shift == 0) first = y;
      for (std::uint32_t o = 0; o < out; ++o) EXPECT_EQ(y[o], first[o]) << "in " << in << " shift " << shift;
    }
  }
}

TEST(Kernels, OptimizedLayerNormRowsEqualsReference) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-3, 3);
  for (std::uint32_t n : {5u, 16u, 17u, 32u, 64u, 149u, 150u}) {
    const std::uint32_t rows = 7;
    const std::size_t ld = n + 4;
    std::vector<float> X(rows * ld), g(n), b(n), Y1(rows * ld, 7), Y2(rows * ld, 7);
    for (auto& v : X) v = u(rng) + 5;  // a large mean
    for (auto& v : g) v = u(rng);
    for (auto& v : b) v = u(rng);
    ref::layernorm_rows(X.data(), ld, g.data(), b.data(), Y1.data(), ld, rows, n);
    opt::layernorm_rows(X.data(), ld, g.data(), b.data(), Y2.data(), ld, rows, n);
    // both against the double formula (the two sum in different orders; with a
    // mean of 5 over 149 values each is a few 1e-6 off)
    for (std::uint32_t r = 0; r < rows; ++r) {
      double mean = 0, var = 0;
      for (std::uint32_t i = 0; i < n; ++i) mean += X[r * ld + i];
      mean /= n;
      for (std::uint32_t i = 0; i < n; ++i) var += (X[r * ld + i] - mean) * (X[r * ld + i] - mean);
      const double inv = 1 / std::sqrt(var / n + 1e-5);
      for (std::uint32_t i = 0; i < ld; ++i) {
        if (i >= n) {
          EXPECT_EQ(Y2[r * ld + i], 7.0f) << "wrote past n";
          continue;
        }
        const double y = g[i] * (X[r * ld + i] - mean) * inv + b[i];
        EXPECT_NEAR(Y1[r * ld + i], y, 1e-5 * (1 + std::fabs(y))) << n;
        EXPECT_NEAR(Y2[r * ld + i], y, 1e-5 * (1 + std::fabs(y))) << n;
      }
    }
  }
}

// Attention: head widths with and without an 8-wide tail and below 8 (the
// reference path), key masks, one query (decoding) and many (8 or more: the scores transposed, queries
// in lanes, when they fit the scratch: 16 + 8 lanes, and 9 x 40 which does not fit).
TEST(Kernels, OptimizedAttentionEqualsReference) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<float> u(-2, 2);
  const std::uint32_t cases[][4] = {// heads, head_dim, queries, keys
                                    {6, 25, 16, 16}, {6, 25, 1, 20}, {2, 16, 20, 20}, {2, 16, 1, 7},
                                    {3, 8, 5, 9},    {1, 4, 3, 5},   {4, 33, 2, 17},  {1, 64, 1, 1},
                                    {2, 16, 9, 40},  {1, 8, 24, 5},  {3, 12, 8, 8}};
  for (const auto& cs : cases) {
    const std::uint32_t H = cs[0], hd = cs[1], nq = cs[2], nk = cs[3], inner = H * hd;
    const std::size_t ldq = inner + 1, ldk = inner + 3, ldo = inner + 2;
    std::vector<float> Q(nq * ldq), K(nk * ldk), V(nk * ldk), O1(nq * ldo, 5), O2(nq * ldo, 5);
    for (auto& v : Q) v = u(rng);
    for (auto& v : K) v = u(rng);
    for (auto& v : V) v = u(rng);
    std::vector<std::uint8_t> mask(nk);
    for (std::uint32_t j = 0; j < nk; ++j) mask[j] = j == 0 || (j % 3) != 1 ? 1 : 0;
    std::vector<float> s1(attention_scratch(nq, nk)), s2(attention_scratch(nq, nk));
    for (const std::uint8_t* m :
         {static_cast<const std::uint8_t*>(nullptr), static_cast<const std::uint8_t*>(mask.data())}) {
      const float scale = 1.0f / std::sqrt(static_cast<float>(hd));
      ref::attention(Q.data(), ldq, K.data(), V.data(), ldk, nq, nk, m, H, hd, scale, O1.data(), ldo,
                     s1.data());
      opt::attention(Q.data(), ldq, K.data(), V.data(), ldk, nq, nk, m, H, hd, scale, O2.data(), ldo,
                     s2.data());
      for (std::uint32_t q = 0; q < nq; ++q) {
        for (std::uint32_t i = 0; i < ldo; ++i) {
          if (i >= inner) {
            EXPECT_EQ(O2[q * ldo + i], 5.0f) << "wrote past the heads";
            continue;
          }
          EXPECT_NEAR(O1[q * ldo + i], O2[q * ldo + i], 2e-6) << H << "x" << hd << " q" << nq << " k" << nk;
        }
      }
      if (m != nullptr) {  // a masked key's value does not matter
        std::vector<float> V2 = V, O3(nq * ldo, 5);
        if (nk > 1) {
          for (std::uint32_t i = 0; i < inner; ++i) V2[1 * ldk + i] = 1e6f;
          opt::attention(Q.data(), ldq, K.data(), V2.data(), ldk, nq, nk, m, H, hd, scale, O3.data(), ldo,
                         s2.data());
          for (std::uint32_t q = 0; q < nq; ++q)
            for (std::uint32_t i = 0; i < inner; ++i) EXPECT_EQ(O3[q * ldo + i], O2[q * ldo + i]);
        }
      }
    }
  }
}

// One query with the projections folded in: opt == ref, and ref equals projecting every row (with the
// key bias) and attending, which is what it replaces. Widths below 8 (the reference path), 8 and 16
// lanes with a tail, one key, masked keys.
TEST(Kernels, FoldedAttentionEqualsProjectedAttention) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1, 1);
  const std::uint32_t cases[][4] = {// heads, head_dim, d, keys
                                    {6, 25, 149, 16}, {6, 25, 149, 20}, {2, 16, 32, 16},
                                    {2, 16, 32, 20},  {1, 4, 8, 3},     {3, 8, 7, 5},
                                    {4, 33, 100, 2},  {1, 64, 64, 1},   {2, 5, 17, 9}};
  for (const auto& cs : cases) {
    const std::uint32_t H = cs[0], hd = cs[1], d = cs[2], nk = cs[3], inner = H * hd;
    const std::size_t ldy = d + 3;
    const float ws = 1.0f / std::sqrt(static_cast<float>(d));
    std::vector<float> q(inner), Wk(inner * d), Wv(inner * d), bk(inner), bv(inner), Y(nk * ldy);
    for (auto& v : q) v = 2 * u(rng);
    for (auto& v : Wk) v = ws * u(rng);
    for (auto& v : Wv) v = ws * u(rng);
    for (auto& v : bk) v = u(rng);
    for (auto& v : bv) v = u(rng);
    for (auto& v : Y) v = 2 * u(rng);
    std::vector<std::uint8_t> mask(nk);
    for (std::uint32_t j = 0; j < nk; ++j) mask[j] = j == 0 || (j % 3) != 1 ? 1 : 0;
    const float scale = 1.0f / std::sqrt(static_cast<float>(hd));
    for (const std::uint8_t* m :
         {static_cast<const std::uint8_t*>(nullptr), static_cast<const std::uint8_t*>(mask.data())}) {
      std::vector<float> o1(inner + 2, 5), o2(inner + 2, 5), o3(inner), tmp(2 * d),
          P(attention_scratch(1, nk));
      ref::attention_folded(q.data(), Wk.data(), Wv.data(), bv.data(), Y.data(), ldy, nk, m, H, hd, d, scale,
                            o1.data(), tmp.data(), P.data());
      opt::attention_folded(q.data(), Wk.data(), Wv.data(), bv.data(), Y.data(), ldy, nk, m, H, hd, d, scale,
                            o2.data(), tmp.data(), P.data());
      std::vector<float> K(nk * inner), V(nk * inner), S(attention_scratch(1, nk));
      ref::linear(Wk.data(), bk.data(), Y.data(), ldy, K.data(), inner, nk, inner, d);
      ref::linear(Wv.data(), bv.data(), Y.data(), ldy, V.data(), inner, nk, inner, d);
      ref::attention(q.data(), inner, K.data(), V.data(), inner, 1, nk, m, H, hd, scale, o3.data(), inner,
                     S.data());
      for (std::uint32_t i = 0; i < inner; ++i) {
        EXPECT_NEAR(o1[i], o2[i], 2e-6) << H << "x" << hd << " d" << d << " k" << nk;
        EXPECT_NEAR(o1[i], o3[i], 1e-5) << H << "x" << hd << " d" << d << " k" << nk;
      }
      EXPECT_EQ(o2[inner], 5.0f) << "wrote past the heads";
    }
  }
}

TEST(Kernels, VectorActivationsEqualScalar) {
  std::vector<float> v, g, t;
  for (float x = -95; x <= 95; x += 0.0731f) v.push_back(x);
  v.push_back(__builtin_nanf(""));
  g = v;
  t = v;
  opt::gelu_inplace(g.data(), static_cast<std::uint32_t>(g.size()));
  opt::tanh_inplace(t.data(), static_cast<std::uint32_t>(t.size()));
  for (std::size_t i = 0; i + 1 < v.size(); ++i) {
    EXPECT_NEAR(g[i], gelu(v[i]), 1e-6 * (1 + std::fabs(v[i]))) << v[i];
    EXPECT_NEAR(t[i], tanh_f(v[i]), 2e-7) << v[i];
  }
  // NaN maps like the scalar functions (exp_f clamps NaN to its upper bound)
  EXPECT_EQ(std::isnan(g.back()), std::isnan(gelu(v.back())));
  EXPECT_EQ(std::isnan(t.back()), std::isnan(tanh_f(v.back())));
}

TEST(Kernels, GoldenScalarFunctions) {
  for (double x = -12; x <= 12; x += 0.173) {
    const double expect = 0.5 * x * (1 + std::tanh(std::sqrt(2 / M_PI) * (x + 0.044715 * x * x * x)));
    EXPECT_NEAR(rt::gelu(static_cast<float>(x)), expect, 2e-6 * (1 + std::fabs(x)));
    EXPECT_NEAR(sigmoid(static_cast<float>(x)), 1 / (1 + std::exp(-x)), 3e-7);
    EXPECT_NEAR(tanh_f(static_cast<float>(x)), std::tanh(x), 4e-7);
  }
  for (double x = -87; x <= 88; x += 0.0917) {
    const double e = std::exp(static_cast<double>(static_cast<float>(x)));
    EXPECT_NEAR(exp_f(static_cast<float>(x)) / e, 1.0, 3e-7) << x;
  }
}

TEST(Kernels, GoldenLayerNorm) {
  const float x[5] = {1, 2, 3, 4, 10}, g[5] = {1, 2, 1, 1, 0.5f}, b[5] = {0, 0, 1, 0, -1};
  float y[5];
  layernorm(x, g, b, y, 5);
  const double mean = 4, var = (9 + 4 + 1 + 0 + 36) / 5.0, inv = 1 / std::sqrt(var + 1e-5);
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(y[i], g[i] * (x[i] - mean) * inv + b[i], 1e-6);
}

}  // namespace
}  // namespace dtppo::rt
