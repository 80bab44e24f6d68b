// Gradient checks of every layer function (double, central differences) and a float-vs-double check.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <random>
#include <string>

#include "gradcheck.h"
#include "model/block.h"
#include "model/layers.h"

using namespace dtppo::trainer;
using namespace dtppo::trainer::layers;
using dtppo::trainer::test::gradcheck;
using dtppo::trainer::test::GradCheckResult;

namespace {

std::vector<double> rnd(std::size_t n, std::mt19937_64& g, double s = 1.0) {
  std::normal_distribution<double> d(0.0, s);
  std::vector<double> v(n);
  for (auto& x : v) x = d(g);
  return v;
}
double dot(const std::vector<double>& a, const double* b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

void report(const char* name, const GradCheckResult& r) {
  std::printf("[gradcheck] %-28s max_rel %.3e  max_abs %.3e  (%d/%d entries)\n", name, r.max_rel, r.max_abs,
              r.n_checked, r.n_total);
  EXPECT_LE(r.max_rel, 1e-6) << name;
  EXPECT_LE(r.max_abs, 1e-8 * std::max(1.0, r.max_grad)) << name;
  EXPECT_GT(r.n_checked, 0) << name;
}

// theta = concatenation of the pieces; views into it.
struct Pack {
  std::vector<double> theta;
  std::vector<std::size_t> off;
  std::size_t add(std::size_t n, std::mt19937_64& g, double s = 1.0) {
    off.push_back(theta.size());
    auto v = rnd(n, g, s);
    theta.insert(theta.end(), v.begin(), v.end());
    return off.size() - 1;
  }
  double* p(std::size_t k) { return theta.data() + off[k]; }
};

// The 12 tensors of a transformer block, in BlockWeights order.
std::array<std::size_t, 12> block_tensor_sizes(const BlockDims& bd) {
  const std::size_t w = bd.w, I = bd.inner(), h = bd.hid;
  return {w, w, 3 * I * w, 3 * I, w * I, w, w, w, h * w, h, w * h, w};
}

// A block's tensors added to a Pack (N(0, 0.5^2)), and views of them into the Pack or a gradient buffer of
// the same layout.
struct BlockParams {
  std::size_t off[12];
  BlockParams(Pack& P, const BlockDims& bd, std::mt19937_64& g) {
    const auto sizes = block_tensor_sizes(bd);
    for (int i = 0; i < 12; ++i) off[i] = P.off[P.add(sizes[i], g, 0.5)];
  }
  BlockWeights<double> views(double* b) const {
    return BlockWeights<double>{b + off[0], b + off[1], b + off[2], b + off[3], b + off[4],  b + off[5],
                                b + off[6], b + off[7], b + off[8], b + off[9], b + off[10], b + off[11]};
  }
  BlockWeights<const double> cviews(const double* b) const {
    auto v = views(const_cast<double*>(b));
    return BlockWeights<const double>{v.ln1g, v.ln1b, v.wqkv, v.bqkv, v.wo, v.bo,
                                      v.ln2g, v.ln2b, v.w1,   v.b1,   v.w2, v.b2};
  }
};

}  // namespace

TEST(trainer_LayerGrad, Linear) {
  std::mt19937_64 g(1);
  const int n = 5, in = 7, out = 4;
  Pack P;
  auto X = P.add(n * in, g), W = P.add(out * in, g), B = P.add(out, g);
  auto R = rnd(n * out, g);
  std::vector<double> y(n * out);
  auto loss = [&] {
    linear_forward(y.data(), P.p(X), P.p(W), P.p(B), n, in, out);
    return dot(R, y.data());
  };
  loss();
  std::vector<double> grad(P.theta.size(), 0.0);
  linear_backward(grad.data() + P.off[X], grad.data() + P.off[W], grad.data() + P.off[B], R.data(), P.p(X),
                  P.p(W), n, in, out);
  report("linear", gradcheck(P.theta, grad, loss));
}

TEST(trainer_LayerGrad, Embedding) {
  std::mt19937_64 g(2);
  const int n = 6, w = 5;
  Pack P;
  auto E = P.add(3 * w, g);
  std::vector<int> idx{0, 2, 1, 2, 2, 0};
  auto R = rnd(n * w, g);
  std::vector<double> y(n * w);
  auto loss = [&] {
    embedding_forward(y.data(), P.p(E), idx.data(), n, w, false);
    return dot(R, y.data());
  };
  std::vector<double> grad(P.theta.size(), 0.0);
  embedding_backward(grad.data(), R.data(), idx.data(), n, w);
  report("embedding", gradcheck(P.theta, grad, loss));
}

TEST(trainer_LayerGrad, LayerNorm) {
  std::mt19937_64 g(3);
  const int n = 4, w = 9;
  Pack P;
  auto X = P.add(n * w, g), G = P.add(w, g), B = P.add(w, g);
  auto R = rnd(n * w, g);
  std::vector<double> y(n * w), m(n), rs(n);
  auto loss = [&] {
    layernorm_forward(y.data(), m.data(), rs.data(), P.p(X), P.p(G), P.p(B), n, w);
    return dot(R, y.data());
  };
  loss();
  std::vector<double> grad(P.theta.size(), 0.0);
  layernorm_backward(grad.data() + P.off[X], grad.data() + P.off[G], grad.data() + P.off[B], R.data(), P.p(X),
                     m.data(), rs.data(), P.p(G), n, w, false);
  report("layernorm", gradcheck(P.theta, grad, loss));
}

TEST(trainer_LayerGrad, GeluAndTanh) {
  std::mt19937_64 g(4);
  for (int act = 0; act < 2; ++act) {
    Pack P;
    auto X = P.add(40, g, 2.0);
    auto R = rnd(40, g);
    std::vector<double> y(40);
    auto loss = [&] {
      if (act == 0)
        gelu_forward(y.data(), P.p(X), 40);
      else
        tanh_forward(y.data(), P.p(X), 40);
      return dot(R, y.data());
    };
    loss();
    std::vector<double> grad(40);
    if (act == 0)
      gelu_backward(grad.data(), R.data(), P.p(X), 40);
    else
      tanh_backward(grad.data(), R.data(), y.data(), 40);
    report(act == 0 ? "gelu" : "tanh", gradcheck(P.theta, grad, loss));
  }
}

// Three masks: groups with masked keys (spatial), right-aligned window with a masked prefix, banded causal.
TEST(trainer_LayerGrad, AttentionMasks) {
  // head_dim 3 runs the dynamic-size kernel, 16 and 25 the fixed-size ones (quick/mcu, paper).
  for (const int hd : {3, 16, 25})
    for (int mode = 0; mode < 3; ++mode) {
      const int H = 2, I = H * hd;
      std::mt19937_64 g(10 + mode);
      const int n = 12;
      std::vector<int> kb(n), ke(n);
      std::vector<std::uint8_t> ok(n, 1);
      int maxk = 0;
      for (int i = 0; i < n; ++i) {
        if (mode == 0) {  // groups of 6, keys 3 and 4 of each group masked
          kb[i] = i / 6 * 6;
          ke[i] = kb[i] + 6;
          if (i % 6 == 3 || i % 6 == 4) ok[i] = 0;
        } else if (mode ==
                   1) {  // windows of 4; window 0 has 1 empty slot, window 1 has 3 (a one-step history)
          const int w0 = i / 4 * 4, first = (i / 4 == 0) ? 1 : (i / 4 == 1 ? 3 : 0);
          kb[i] = w0 + first;
          ke[i] = w0 + 4;
        } else {  // band 4, an episode start at row 7
          const int ep = i >= 7 ? 7 : 0;
          kb[i] = std::max(i - 3, ep);
          ke[i] = i + 1;
        }
        maxk = std::max(maxk, ke[i] - kb[i]);
      }
      Pack P;
      auto Q = P.add(n * 3 * I, g);
      auto R = rnd(n * I, g);
      std::vector<double> out(n * I), probs(n * H * maxk);
      const std::uint8_t* okp = mode == 0 ? ok.data() : nullptr;
      auto loss = [&] {
        attention_forward(out.data(), probs.data(), P.p(Q), kb.data(), ke.data(), okp, n, H, hd, maxk);
        return dot(R, out.data());
      };
      loss();
      std::vector<double> grad(P.theta.size(), 0.0);
      attention_backward(grad.data(), R.data(), probs.data(), P.p(Q), kb.data(), ke.data(), n, H, hd, maxk);
      const char* names[3] = {"attention (key mask)", "attention (window)", "attention (banded causal)"};
      report((std::string(names[mode]) + " hd" + std::to_string(hd)).c_str(), gradcheck(P.theta, grad, loss));
      // Masked keys get exactly zero gradient in K and V.
      if (mode == 0) {
        for (int i = 0; i < n; ++i) {
          if (ok[i]) continue;
          for (int j = I; j < 3 * I; ++j) EXPECT_EQ(grad[i * 3 * I + j], 0.0);
        }
      }
    }
}

TEST(trainer_LayerGrad, Mlp2TanhAndGelu) {
  for (int a = 0; a < 2; ++a) {
    std::mt19937_64 g(20 + a);
    const int n = 4, in = 5, hid = 7, nout = 3;
    Pack P;
    auto X = P.add(n * in, g), W1 = P.add(hid * in, g), B1 = P.add(hid, g), W2 = P.add(nout * hid, g),
         B2 = P.add(nout, g);
    auto R = rnd(n * nout, g);
    std::vector<double> out(n * nout), hp(n * hid), ha(n * hid), dh(n * hid);
    const Act act = a == 0 ? Act::Tanh : Act::Gelu;
    auto loss = [&] {
      mlp2_forward(out.data(), hp.data(), ha.data(), P.p(X), P.p(W1), P.p(B1), P.p(W2), P.p(B2), n, in, hid,
                   nout, act);
      return dot(R, out.data());
    };
    loss();
    std::vector<double> grad(P.theta.size(), 0.0);
    double* G = grad.data();
    mlp2_backward(G + P.off[X], G + P.off[W1], G + P.off[B1], G + P.off[W2], G + P.off[B2], dh.data(),
                  R.data(), P.p(X), hp.data(), ha.data(), P.p(W1), P.p(W2), n, in, hid, nout, act, false);
    report(a == 0 ? "mlp2 tanh (actor/critic head)" : "mlp2 gelu (predictor)",
           gradcheck(P.theta, grad, loss));
  }
}

TEST(trainer_LayerGrad, TransformerBlock) {
  std::mt19937_64 g(30);
  const BlockDims bd{5, 2, 3, 10};
  const int n = 8, w = bd.w;
  Pack P;
  auto X = P.add(n * w, g);
  const BlockParams bp(P, bd, g);
  std::vector<int> kb(n), ke(n);
  std::vector<std::uint8_t> ok(n, 1);
  for (int i = 0; i < n; ++i) {
    kb[i] = i / 4 * 4;
    ke[i] = kb[i] + 4;
  }
  ok[2] = 0;
  const AttnMask m{kb.data(), ke.data(), ok.data(), 4};
  auto R = rnd(n * w, g);
  BlockCache<double> c;
  BlockScratch<double> s;
  std::vector<double> y(n * w);
  auto views = [&](double* base) { return bp.views(base); };
  auto cviews = [&] { return bp.cviews(P.theta.data()); };
  auto loss = [&] {
    c.reserve(n, bd, 4);
    std::copy(P.p(X), P.p(X) + n * w, c.x.data());
    block_forward<double>(nullptr, y.data(), c, cviews(), bd, m, n);
    return dot(R, y.data());
  };
  loss();
  std::vector<double> grad(P.theta.size(), 0.0);
  block_backward<double>(nullptr, grad.data() + P.off[X], s, views(grad.data()), c, cviews(), bd, m, R.data(),
                         n);
  report("pre-LN transformer block", gradcheck(P.theta, grad, loss));
}

TEST(trainer_LayerGrad, GruSequence) {
  std::mt19937_64 g(40);
  const int n = 3, Hd = 4, steps = 3;
  Pack P;
  auto GI = P.add(steps * n * 3 * Hd, g), W = P.add(3 * Hd * Hd, g, 0.5), B = P.add(3 * Hd, g);
  // Row 1 has an empty first slot, row 2 two empty slots (hidden state stays zero until its first step).
  std::vector<std::uint8_t> valid{1, 0, 0, 1, 1, 0, 1, 1, 1};
  auto R = rnd(n * Hd, g);
  std::vector<double> gs((steps + 1) * n * Hd, 0.0), gh(steps * n * 3 * Hd), r(steps * n * Hd),
      z(steps * n * Hd), nn(steps * n * Hd);
  auto loss = [&] {
    for (int p = 0; p < steps; ++p)
      gru_cell_forward(gs.data() + (p + 1) * n * Hd, gh.data() + p * n * 3 * Hd, r.data() + p * n * Hd,
                       z.data() + p * n * Hd, nn.data() + p * n * Hd, P.p(GI) + p * n * 3 * Hd,
                       gs.data() + p * n * Hd, P.p(W), P.p(B), valid.data() + p * n, n, Hd);
    return dot(R, gs.data() + steps * n * Hd);
  };
  loss();
  std::vector<double> grad(P.theta.size(), 0.0), dg(R), dgh(n * 3 * Hd);
  for (int p = steps - 1; p >= 0; --p)
    gru_cell_backward(dg.data(), grad.data() + P.off[GI] + p * n * 3 * Hd, dgh.data(), grad.data() + P.off[W],
                      grad.data() + P.off[B], dg.data(), gh.data() + p * n * 3 * Hd, r.data() + p * n * Hd,
                      z.data() + p * n * Hd, nn.data() + p * n * Hd, gs.data() + p * n * Hd, P.p(W),
                      valid.data() + p * n, n, Hd);
  report("gru (window, empty slots)", gradcheck(P.theta, grad, loss));
}

TEST(trainer_LayerGrad, GaussianPolicy) {
  std::mt19937_64 g(50);
  const int n = 5, A = 3;
  Pack P;
  auto MU = P.add(n * A, g), LS = P.add(A, g, 0.3);
  auto act = rnd(n * A, g);
  auto R = rnd(n, g);
  std::vector<double> lp(n);
  const double we = 0.7;
  auto loss = [&] {
    gaussian_log_prob(lp.data(), P.p(MU), P.p(LS), act.data(), n, A);
    return dot(R, lp.data()) + we * gaussian_entropy(P.p(LS), A);
  };
  loss();
  std::vector<double> grad(P.theta.size(), 0.0);
  gaussian_log_prob_backward(grad.data() + P.off[MU], grad.data() + P.off[LS], R.data(), P.p(MU), P.p(LS),
                             act.data(), n, A);
  gaussian_entropy_backward(grad.data() + P.off[LS], we, A);
  report("gaussian log-prob + entropy", gradcheck(P.theta, grad, loss));
}

TEST(trainer_LayerFloat, BlockFloatMatchesDouble) {
  std::mt19937_64 g(60);
  const BlockDims bd{16, 2, 8, 32};
  const int n = 16, w = bd.w;
  const auto sizes = block_tensor_sizes(bd);
  std::vector<std::vector<double>> pd;
  std::vector<std::vector<float>> pf;
  for (auto s : sizes) {
    pd.push_back(rnd(s, g, 0.3));
    pf.emplace_back(pd.back().begin(), pd.back().end());
  }
  for (int i : {0, 6}) {
    for (auto& v : pd[i]) v += 1.0;
    for (auto& v : pf[i]) v += 1.0f;
  }
  auto x = rnd(n * w, g);
  std::vector<int> kb(n, 0), ke(n, n);
  const AttnMask m{kb.data(), ke.data(), nullptr, n};
  BlockCache<double> cd;
  BlockCache<float> cf;
  cd.reserve(n, bd, n);
  cf.reserve(n, bd, n);
  std::copy(x.begin(), x.end(), cd.x.begin());
  std::copy(x.begin(), x.end(), cf.x.begin());
  std::vector<double> yd(n * w);
  std::vector<float> yf(n * w);
  block_forward<double>(nullptr, yd.data(), cd,
                        BlockWeights<const double>{pd[0].data(), pd[1].data(), pd[2].data(), pd[3].data(),
                                                   pd[4].data(), pd[5].data(), pd[6].data(), pd[7].data(),
                                                   pd[8].data(), pd[9].data(), pd[10].data(), pd[11].data()},
                        bd, m, n);
  block_forward<float>(nullptr, yf.data(), cf,
                       BlockWeights<const float>{pf[0].data(), pf[1].data(), pf[2].data(), pf[3].data(),
                                                 pf[4].data(), pf[5].data(), pf[6].data(), pf[7].data(),
                                                 pf[8].data(), pf[9].data(), pf[10].data(), pf[11].data()},
                       bd, m, n);
  double err = 0;
  for (int i = 0; i < n * w; ++i) err = std::max(err, std::fabs(yd[i] - yf[i]));
  std::printf("[f32 vs f64] block max abs diff %.3e\n", err);
  EXPECT_LE(err, 1e-4);
}

// The chunked attention kernels (what the model runs) against the per-(query, key) reference kernels:
// key masks, window prefixes, banded causal, a query subset (qrows), a band wider than a chunk's key span
// (reference fallback per query), and head widths on the fixed-size, dynamic and fallback paths.
TEST(trainer_LayerAttention, ChunkedKernelsMatchReference) {
  for (const int hd : {3, 16, 25, 70})
    for (int mode = 0; mode < 5; ++mode) {
      const int H = 2, I = H * hd, n = 150;
      std::mt19937_64 g(100 + mode * 7 + hd);
      std::vector<int> kb(n), ke(n), qrows;
      std::vector<std::uint8_t> ok(n, 1);
      int maxk = 0;
      for (int i = 0; i < n; ++i) {
        if (mode == 0) {  // spatial-like groups of 13 with masked keys
          kb[i] = i / 13 * 13;
          ke[i] = std::min(n, kb[i] + 13);
          if (i % 13 >= 10 || (i % 13 == 4 && i / 13 % 2 == 1)) ok[i] = 0;
        } else if (mode == 1) {  // windows of 20 with variable empty prefixes
          const int w0 = i / 20 * 20;
          kb[i] = w0 + (i / 20) % 5 * 3;
          ke[i] = std::min(n, w0 + 20);
        } else if (mode == 2) {  // band 20, episode starts at rows 37 and 90
          const int ep = i >= 90 ? 90 : (i >= 37 ? 37 : 0);
          kb[i] = std::max(i - 19, ep);
          ke[i] = i + 1;
        } else if (mode == 3) {  // band 80: wider than a chunk's key span, reference fallback
          kb[i] = std::max(i - 79, 0);
          ke[i] = i + 1;
        } else {  // windows of 20, only the last row of each queried (the "output rows only" block)
          kb[i] = i / 20 * 20;
          ke[i] = std::min(n, kb[i] + 20);
          if (i % 20 == 19 || i == n - 1) qrows.push_back(i);
        }
        maxk = std::max(maxk, ke[i] - kb[i]);
      }
      if (mode == 0) ok[13 * 3] = ok[13 * 3 + 1] = 1;
      if (mode == 0)  // one group with every key masked: output 0
        for (int i = 26; i < 39; ++i) ok[i] = 0;
      const std::uint8_t* okp = mode == 0 ? ok.data() : nullptr;
      const int nq = mode == 4 ? static_cast<int>(qrows.size()) : n;
      const int* qr = mode == 4 ? qrows.data() : nullptr;
      auto qkv = rnd(static_cast<std::size_t>(n) * 3 * I, g);
      auto dout = rnd(static_cast<std::size_t>(nq) * I, g);
      std::vector<double> o1(nq * I), o2(nq * I), p1(nq * H * maxk, 0.0), p2(nq * H * maxk, 0.0);
      std::vector<double> g1(n * 3 * I, 0.0), g2(n * 3 * I, 0.0);
      attention_forward(o1.data(), p1.data(), qkv.data(), kb.data(), ke.data(), okp, n, H, hd, maxk, 0, nq,
                        qr);
      attention_forward_reference(o2.data(), p2.data(), qkv.data(), kb.data(), ke.data(), okp, n, H, hd, maxk,
                                  0, nq, qr);
      attention_backward(g1.data(), dout.data(), p1.data(), qkv.data(), kb.data(), ke.data(), n, H, hd, maxk,
                         0, nq, qr);
      attention_backward_ref(g2.data(), dout.data(), p2.data(), qkv.data(), kb.data(), ke.data(), n, H, hd,
                             maxk, 0, nq, qr);
      double eo = 0, ep = 0, eg = 0;
      for (std::size_t i = 0; i < o1.size(); ++i) eo = std::max(eo, std::fabs(o1[i] - o2[i]));
      for (std::size_t i = 0; i < p1.size(); ++i) ep = std::max(ep, std::fabs(p1[i] - p2[i]));
      for (std::size_t i = 0; i < g1.size(); ++i) eg = std::max(eg, std::fabs(g1[i] - g2[i]));
      EXPECT_LE(eo, 1e-12) << "hd " << hd << " mode " << mode;
      EXPECT_LE(ep, 1e-12) << "hd " << hd << " mode " << mode;
      EXPECT_LE(eg, 1e-12) << "hd " << hd << " mode " << mode;
      if (mode == 0)
        for (int i = 0; i < n; ++i) {
          if (ok[i]) continue;  // masked keys: exactly zero gradient in K and V, probability exactly 0
          for (int j = I; j < 3 * I; ++j) EXPECT_EQ(g1[i * 3 * I + j], 0.0);
        }
    }
}

TEST(trainer_LayerGrad, GeluWithKeptDerivative) {
  std::mt19937_64 g(70);
  const std::size_t n = 1300;  // more than one internal chunk
  auto x = rnd(n, g, 2.0);
  std::vector<double> y1(n), y2(n), gp(n), dy = rnd(n, g), dx1(n), dx2(n);
  gelu_forward(y1.data(), x.data(), n);
  gelu_backward(dx1.data(), dy.data(), x.data(), n);
  std::vector<double> xx = x;
  gelu_forward_grad(y2.data(), xx.data(), xx.data(),
                    n);  // derivative over the pre-activation, as the block does
  mul_backward(dx2.data(), dy.data(), xx.data(), n);
  for (std::size_t i = 0; i < n; ++i) {
    EXPECT_NEAR(y1[i], y2[i], 1e-14);
    EXPECT_NEAR(dx1[i], dx2[i], 1e-14);
  }
}

// The "output rows only" last block (LN1 on all rows; Q, the folded attention, Wo, LN2, MLP on the query
// rows) against the full block read at those rows, forward and backward, and its own finite-difference
// check. The key ranges overlap in the last rows (a causal band), as in causal mode.
TEST(trainer_LayerGrad, BlockOutputRowsMatchFullBlock) {
  std::mt19937_64 g(80);
  const BlockDims bd{5, 2, 3, 10};
  const int n = 12, w = bd.w;
  Pack P;
  auto X = P.add(n * w, g);
  const BlockParams bp(P, bd, g);
  std::vector<int> kb(n), ke(n);
  for (int i = 0; i < n; ++i) {  // windows of 4 (the first with an empty slot), a band in the last 4 rows
    kb[i] = i < 8 ? i / 4 * 4 + (i < 4 ? 1 : 0) : std::max(8, i - 2);
    ke[i] = i < 8 ? i / 4 * 4 + 4 : i + 1;
  }
  const std::vector<int> rows = {3, 7, 9, 11};
  const int nr = static_cast<int>(rows.size());
  const AttnMask m{kb.data(), ke.data(), nullptr, 4};
  auto views = [&](double* base) { return bp.views(base); };
  auto cviews = [&] { return bp.cviews(P.theta.data()); };
  auto R = rnd(nr * w, g);
  // Full block.
  BlockCache<double> cf;
  BlockScratch<double> sf;
  std::vector<double> yf(n * w);
  cf.reserve(n, bd, 4);
  std::copy(P.p(X), P.p(X) + n * w, cf.x.data());
  block_forward<double>(nullptr, yf.data(), cf, cviews(), bd, m, n);
  std::vector<double> dyf(n * w, 0.0);
  for (int q = 0; q < nr; ++q)
    std::copy(R.begin() + q * w, R.begin() + (q + 1) * w, dyf.begin() + rows[q] * w);
  std::vector<double> gfull(P.theta.size(), 0.0);
  block_backward<double>(nullptr, gfull.data() + P.off[X], sf, views(gfull.data()), cf, cviews(), bd, m,
                         dyf.data(), n);
  // Output rows only.
  BlockCache<double> c;
  BlockScratch<double> s;
  std::vector<double> y(nr * w);
  auto loss = [&] {
    c.reserve(n, bd, 4);
    std::copy(P.p(X), P.p(X) + n * w, c.x.data());
    block_forward_rows<double>(nullptr, y.data(), c, cviews(), bd, m, n, rows.data(), nr);
    return dot(R, y.data());
  };
  loss();
  for (int q = 0; q < nr; ++q)
    for (int j = 0; j < w; ++j) EXPECT_NEAR(y[q * w + j], yf[rows[q] * w + j], 1e-12);
  std::vector<double> grad(P.theta.size(), 0.0);
  block_backward_rows<double>(nullptr, grad.data() + P.off[X], s, views(grad.data()), c, cviews(), bd, m,
                              R.data(), n, rows.data(), nr);
  double e = 0;
  for (std::size_t i = 0; i < grad.size(); ++i) e = std::max(e, std::fabs(grad[i] - gfull[i]));
  EXPECT_LE(e, 1e-12) << "rows-only backward vs full-block backward";
  report("block, output rows only", gradcheck(P.theta, grad, loss));
}

// A block whose input rows are sums of shared rows (x_r = u[iu[r]] + v[iv[r]], shared_rows_qkv.h) against the
// plain block on the same rows: same output, same parameter gradients, and the same gradient into u and v
// once the plain block's row gradients are summed onto the rows they came from; then its own
// finite-difference check over u, v and the weights.
TEST(trainer_LayerGrad, BlockWithSharedInputRowsMatchesPlainBlock) {
  std::mt19937_64 g(90);
  const BlockDims bd{5, 2, 3, 10};
  const int nu = 5, nv = 4, w = bd.w;
  // Windows of 4 consecutive u rows at positions 0..3 (the first window starts one slot late).
  std::vector<int> iu, iv, kb, ke;
  for (int s0 = -1; s0 + 3 < nu; ++s0) {
    const int row0 = static_cast<int>(iu.size());
    for (int p = 0; p < nv; ++p) {
      if (s0 + p < 0) continue;
      iu.push_back(s0 + p);
      iv.push_back(p);
    }
    for (int r = row0; r < static_cast<int>(iu.size()); ++r) {
      kb.push_back(row0);
      ke.push_back(static_cast<int>(iu.size()));
    }
  }
  const int n = static_cast<int>(iu.size());
  Pack P;
  auto U = P.add(nu * w, g), V = P.add(nv * w, g);
  const BlockParams bp(P, bd, g);
  const AttnMask m{kb.data(), ke.data(), nullptr, nv};
  auto views = [&](double* base) { return bp.views(base); };
  auto cviews = [&] { return bp.cviews(P.theta.data()); };
  auto R = rnd(n * w, g);
  auto fill_rows = [&](BlockCache<double>& c) {
    c.reserve(n, bd, nv);
    for (int r = 0; r < n; ++r)
      for (int j = 0; j < w; ++j) c.x[r * w + j] = P.p(U)[iu[r] * w + j] + P.p(V)[iv[r] * w + j];
  };
  // Plain block.
  BlockCache<double> cp;
  BlockScratch<double> sp;
  std::vector<double> yp(n * w), dxp(n * w);
  fill_rows(cp);
  block_forward<double>(nullptr, yp.data(), cp, cviews(), bd, m, n);
  std::vector<double> gp(P.theta.size(), 0.0);
  block_backward<double>(nullptr, dxp.data(), sp, views(gp.data()), cp, cviews(), bd, m, R.data(), n);
  for (int r = 0; r < n; ++r)
    for (int j = 0; j < w; ++j) {
      gp[P.off[U] + iu[r] * w + j] += dxp[r * w + j];
      gp[P.off[V] + iv[r] * w + j] += dxp[r * w + j];
    }
  // Shared rows.
  BlockCache<double> c;
  BlockScratch<double> s;
  std::vector<double> y(n * w), dx(n * w), du(nu * w), dv(nv * w);
  const SharedRows<double> sr{P.p(U), iu.data(), nu, P.p(V), iv.data(), nv};
  auto loss = [&] {
    fill_rows(c);
    block_forward<double>(nullptr, y.data(), c, cviews(), bd, m, n, &sr);
    return dot(R, y.data());
  };
  loss();
  for (int i = 0; i < n * w; ++i) EXPECT_NEAR(y[i], yp[i], 1e-12);
  std::vector<double> grad(P.theta.size(), 0.0);
  block_backward<double>(nullptr, dx.data(), s, views(grad.data()), c, cviews(), bd, m, R.data(), n, &sr,
                         du.data(), dv.data());
  for (int i = 0; i < nu * w; ++i) grad[P.off[U] + i] += du[i];
  for (int i = 0; i < nv * w; ++i) grad[P.off[V] + i] += dv[i];
  for (int r = 0; r < n; ++r)
    for (int j = 0; j < w; ++j) {
      grad[P.off[U] + iu[r] * w + j] += dx[r * w + j];
      grad[P.off[V] + iv[r] * w + j] += dx[r * w + j];
    }
  double e = 0;
  for (std::size_t i = 0; i < grad.size(); ++i) e = std::max(e, std::fabs(grad[i] - gp[i]));
  EXPECT_LE(e, 1e-12) << "shared-rows backward vs plain-block backward";
  report("block, shared input rows", gradcheck(P.theta, grad, loss));
}
