// kernel_check: the optimized f32 kernels (opt::) against the reference ones (ref::) on the
// awkward shapes of tests/runtime/test_kernels.cpp, with the same tolerances, without GoogleTest,
// so the cross builds can run it: tests/runtime runs the aarch64 build (NEON) under qemu-aarch64.
// Prints the tile width and the worst error per kernel; exit status 1 on any mismatch.
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <vector>

#include "../src/kernels.h"

using namespace dtppo::rt;

namespace {

uint32_t g_state = 12345u;
float uni(float lo, float hi) {  // xorshift32: the same numbers on every target
  g_state ^= g_state << 13;
  g_state ^= g_state >> 17;
  g_state ^= g_state << 5;
  return lo + (hi - lo) * static_cast<float>(g_state >> 8) * (1.0f / 16777216.0f);
}
int g_fail = 0;
void check(bool ok, const char* what, uint32_t a, uint32_t b, uint32_t c, double err) {
  if (ok) return;
  if (g_fail++ < 10) std::printf("MISMATCH %s %ux%ux%u: %g\n", what, a, b, c, err);
}

double linear_cases() {
  const uint32_t shapes[][3] = {{1, 149, 149}, {1, 20, 25},  {16, 16, 25}, {20, 596, 149}, {5, 32, 97},
                                {3, 9, 8},     {2, 5, 33},   {1, 3, 7},    {7, 64, 32},    {20, 20, 16},
                                {5, 32, 4},    {8, 33, 29},  {24, 96, 32}, {12, 20, 64},   {17, 5, 9},
                                {3, 12, 16},   {1, 9, 31},   {6, 11, 15},  {2, 40, 48},    {4, 5, 161},
                                {32, 20, 100}, {17, 9, 65},  {19, 24, 8},  {16, 8, 640},   {16, 3, 641},
                                {4, 149, 596}, {20, 33, 64}, {4, 9, 16},   {4, 17, 148},   {4, 5, 149}};
  double worst = 0;
  for (const auto& s : shapes) {
    const uint32_t rows = s[0], out = s[1], in = s[2];
    const size_t ldw = in % 4 == 0 ? in + 4 : in + 2, ldx = in + 3,
                 ldy = out + 5;  // (16-byte rows: the 4-row block)
    std::vector<float> W(out * ldw), b(out), X(rows * ldx), Y0(rows * ldy);
    for (auto& v : W) v = uni(-1, 1);
    for (auto& v : b) v = uni(-1, 1);
    for (auto& v : X) v = uni(-2, 2);
    for (auto& v : Y0) v = uni(-1, 1);
    for (Epilogue e : {kEpiNone, kEpiGelu, kEpiTanh, kEpiAccum}) {
      std::vector<float> Y1 = Y0, Y2 = Y0;
      ref::linear_ex(W.data(), ldw, b.data(), X.data(), ldx, Y1.data(), ldy, rows, out, in, e);
      opt::linear_ex(W.data(), ldw, b.data(), X.data(), ldx, Y2.data(), ldy, rows, out, in, e);
      for (uint32_t r = 0; r < rows; ++r)
        for (uint32_t o = 0; o < ldy; ++o) {
          if (o >= out) {
            check(Y2[r * ldy + o] == Y0[r * ldy + o], "linear wrote past out", rows, out, in, 0);
            continue;
          }
          double mag = 0;
          for (uint32_t i = 0; i < in; ++i) mag += std::fabs(W[o * ldw + i] * X[r * ldx + i]);
          const double err = std::fabs(Y1[r * ldy + o] - Y2[r * ldy + o]) / (1 + mag);
          worst = err > worst ? err : worst;
          check(err <= 1e-6, "linear", rows, out, in, err);
        }
    }
  }
  return worst;
}

double attention_cases() {
  const uint32_t cases[][4] = {{6, 25, 16, 16}, {6, 25, 1, 20}, {2, 16, 20, 20}, {2, 16, 1, 7},
                               {3, 8, 5, 9},    {1, 4, 3, 5},   {4, 33, 2, 17},  {1, 64, 1, 1},
                               {2, 16, 9, 40},  {1, 8, 24, 5},  {3, 12, 8, 8}};
  double worst = 0;
  for (const auto& cs : cases) {
    const uint32_t H = cs[0], hd = cs[1], nq = cs[2], nk = cs[3], inner = H * hd;
    const size_t ldq = inner + 1, ldk = inner + 3, ldo = inner + 2;
    std::vector<float> Q(nq * ldq), K(nk * ldk), V(nk * ldk), O1(nq * ldo, 5), O2(nq * ldo, 5);
    for (auto& v : Q) v = uni(-2, 2);
    for (auto& v : K) v = uni(-2, 2);
    for (auto& v : V) v = uni(-2, 2);
    std::vector<uint8_t> mask(nk);
    for (uint32_t j = 0; j < nk; ++j) mask[j] = j == 0 || (j % 3) != 1 ? 1 : 0;
    std::vector<float> s1(attention_scratch(nq, nk)), s2(attention_scratch(nq, nk));
    const float scale = 1.0f / std::sqrt(static_cast<float>(hd));
    ref::attention(Q.data(), ldq, K.data(), V.data(), ldk, nq, nk, mask.data(), H, hd, scale, O1.data(), ldo,
                   s1.data());
    opt::attention(Q.data(), ldq, K.data(), V.data(), ldk, nq, nk, mask.data(), H, hd, scale, O2.data(), ldo,
                   s2.data());
    for (uint32_t q = 0; q < nq; ++q)
      for (uint32_t i = 0; i < inner; ++i) {
        const double err = std::fabs(O1[q * ldo + i] - O2[q * ldo + i]);
        worst = err > worst ? err : worst;
        check(err <= 2e-6, "attention", H, hd, nq, err);
      }
  }
  return worst;
}

double folded_attention_cases() {
  const uint32_t cases[][4] = {{6, 25, 149, 16}, {6, 25, 149, 20}, {2, 16, 32, 20},
                               {1, 4, 8, 3},     {4, 33, 100, 2},  {2, 5, 17, 9}};
  double worst = 0;
  for (const auto& cs : cases) {
    const uint32_t H = cs[0], hd = cs[1], d = cs[2], nk = cs[3], inner = H * hd;
    const size_t ldy = d + 3;
    const float ws = 1.0f / std::sqrt(static_cast<float>(d));
    std::vector<float> q(inner), Wk(inner * d), Wv(inner * d), bv(inner), Y(nk * ldy);
    for (auto& v : q) v = uni(-2, 2);
    for (auto& v : Wk) v = ws * uni(-1, 1);
    for (auto& v : Wv) v = ws * uni(-1, 1);
    for (auto& v : bv) v = uni(-1, 1);
    for (auto& v : Y) v = uni(-2, 2);
    std::vector<uint8_t> mask(nk);
    for (uint32_t j = 0; j < nk; ++j) mask[j] = j == 0 || (j % 3) != 1 ? 1 : 0;
    std::vector<float> o1(inner), o2(inner), tmp(2 * d), P(attention_scratch(1, nk));
    const float scale = 1.0f / std::sqrt(static_cast<float>(hd));
    ref::attention_folded(q.data(), Wk.data(), Wv.data(), bv.data(), Y.data(), ldy, nk, mask.data(), H, hd, d,
                          scale, o1.data(), tmp.data(), P.data());
    opt::attention_folded(q.data(), Wk.data(), Wv.data(), bv.data(), Y.data(), ldy, nk, mask.data(), H, hd, d,
                          scale, o2.data(), tmp.data(), P.data());
    for (uint32_t i = 0; i < inner; ++i) {
      const double err = std::fabs(o1[i] - o2[i]);
      worst = err > worst ? err : worst;
      check(err <= 2e-6, "folded attention", H, hd, d, err);
    }
  }
  return worst;
}

double layernorm_cases() {
  double worst = 0;
  for (uint32_t n : {5u, 16u, 17u, 32u, 64u, 149u, 150u}) {
    const uint32_t rows = 7;
    const size_t ld = n + 4;
    std::vector<float> X(rows * ld), g(n), b(n), Y1(rows * ld), Y2(rows * ld);
    for (auto& v : X) v = uni(-3, 3) + 5;
    for (auto& v : g) v = uni(-3, 3);
    for (auto& v : b) v = uni(-3, 3);
    ref::layernorm_rows(X.data(), ld, g.data(), b.data(), Y1.data(), ld, rows, n);
    opt::layernorm_rows(X.data(), ld, g.data(), b.data(), Y2.data(), ld, rows, n);
    for (uint32_t r = 0; r < rows; ++r)
      for (uint32_t i = 0; i < n; ++i) {
        const double y = Y1[r * ld + i], err = std::fabs(Y2[r * ld + i] - y) / (1 + std::fabs(y));
        worst = err > worst ? err : worst;
        check(err <= 2e-5, "layernorm", rows, n, 0, err);  // both are within 1e-5 of the double formula
      }
  }
  return worst;
}

double activation_cases() {
  std::vector<float> v;
  for (float x = -95; x <= 95; x += 0.0731f) v.push_back(x);
  std::vector<float> g = v, t = v;
  opt::gelu_inplace(g.data(), static_cast<uint32_t>(g.size()));
  opt::tanh_inplace(t.data(), static_cast<uint32_t>(t.size()));
  double worst = 0;
  for (size_t i = 0; i < v.size(); ++i) {
    const double eg = std::fabs(g[i] - gelu(v[i])) / (1 + std::fabs(v[i])),
                 et = std::fabs(t[i] - tanh_f(v[i]));
    worst = eg > worst ? eg : worst;
    worst = et > worst ? et : worst;
    check(eg <= 1e-6 && et <= 2e-7, "gelu/tanh", static_cast<uint32_t>(i), 0, 0, eg > et ? eg : et);
  }
  return worst;
}

}  // namespace

int main() {
  const double l = linear_cases(), a = attention_cases(), f = folded_attention_cases(), n = layernorm_cases(),
               g = activation_cases();
  std::printf(
      "kernel_check: %u-lane tiles; worst: linear %.3g (bound 1e-6), attention %.3g (2e-6), "
      "folded attention %.3g (2e-6), layernorm %.3g (2e-5), gelu/tanh %.3g; %s\n",
      opt::linear_lanes(), l, a, f, n, g, g_fail == 0 ? "all equal within bounds" : "FAILED");
  return g_fail == 0 ? 0 : 1;
}
