// Kernels: optimized == reference (same inputs, different summation order:
// |opt - ref| <= 1e-6 * (1 + sum |w x|)), and golden values of the scalar
// kernels against the double formulas of MODEL.md (tolerances stated below).
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "../../runtime/src/kernels.h"

namespace dtppo::rt {
namespace {

TEST(Kernels, OptimizedLinearEqualsReference) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> u(-1, 1);
  const std::uint32_t shapes[][3] = {{1, 1, 1},     {1, 4, 149},  {16, 150, 149}, {20, 596, 149},
                                     {3, 149, 596}, {5, 7, 9},    {4, 2, 8},      {7, 33, 17},
                                     {1, 4, 32},    {21, 64, 64}, {16, 32, 97},   {2, 3, 1}};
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
