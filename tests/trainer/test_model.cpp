// Whole-model tests: gradient checks of every variant and mask (double), float32 vs double forward,
// window/causal semantics (sharing of spatial embeddings, causality, episode boundaries).
#include <gtest/gtest.h>

#include <cstdio>
#include <string>

#include "gradcheck.h"
#include "model_test_util.h"

using namespace dtppo::trainer;
using namespace dtppo::trainer::test;

namespace {

std::vector<ModelConfig> all_variants() {
  using E = Encoder;
  using M = TemporalMode;
  return {tiny_config(E::DualT, M::Window, true),       tiny_config(E::DualT, M::Causal, true),
          tiny_config(E::DualT, M::Window, false),      tiny_config(E::DualT, M::Causal, false),
          tiny_config(E::NoSpatial, M::Window, true),   tiny_config(E::NoSpatial, M::Causal, true),
          tiny_config(E::GruTemporal, M::Window, true), tiny_config(E::GruTemporal, M::Window, false),
          tiny_config(E::Mlp, M::Window, true),         tiny_config(E::Mlp, M::Window, false)};
}

SyntheticBatchSpec tiny_spec() {
  SyntheticBatchSpec s;
  s.n_segments = 2;
  s.seg_len = 10;
  s.n_context = 2;
  s.first_ep_step = 5;    // segment 0 starts mid-episode
  s.episode_restart = 6;  // segment 1 has an episode start at its step 6
  s.p_absent = 0.35;
  return s;
}

}  // namespace

TEST(trainer_ModelGrad, AllVariantsMatchFiniteDifferences) {
  for (const ModelConfig& c : all_variants()) {
    Model<double> m(c);
    randomize(m, 7);
    const Batch<double> b = synthetic_batch<double>(c, tiny_spec(), 11);
    Workspace<double> ws(1);
    Outputs<double> o;
    m.forward(b, ws, o);
    ASSERT_GT(o.n_pairs(), 0);
    const TestLoss tl(o, c.act_dim, 5);
    m.zero_grad();
    m.backward(b, ws, tl.grads(o, m.log_std(), c.act_dim));
    std::vector<char> skip(m.params.size(), 1);
    for (const auto& e : m.table().entries())
      for (std::size_t i = 0; i < e.size; ++i) skip[e.offset + i] = 0;
    auto loss = [&] {
      Outputs<double> oo;
      m.forward(b, ws, oo);
      return tl.value(oo, m.log_std(), c.act_dim);
    };
    const GradCheckResult r = gradcheck(m.params, m.grads, loss, 1e-4, 1e-4, &skip);
    std::printf("[gradcheck] model %-24s max_rel %.3e  max_abs %.3e  max|g| %.2e (%d/%d params)\n",
                variant_name(c).c_str(), r.max_rel, r.max_abs, r.max_grad, r.n_checked, r.n_total);
    EXPECT_LE(r.max_rel, 1e-6) << variant_name(c);
    EXPECT_LE(r.max_abs, 1e-8 * std::max(1.0, r.max_grad)) << variant_name(c);
    // Every tensor of the variant gets a gradient somewhere (no dead path), except the key bias of the last
    // block of each stack: only one query per key set is read there, and q . b_k shifts all its scores
    // equally, so softmax cancels it (its gradient is exactly 0; the finite differences above check that).
    const std::string last_sp = "sp.blk" + std::to_string(c.n_spatial_layers - 1) + ".attn.bk";
    const std::string last_tp = "tp.blk" + std::to_string(c.n_temporal_layers - 1) + ".attn.bk";
    for (const auto& e : m.table().entries()) {
      if (e.name == last_sp || e.name == last_tp) continue;
      double s = 0;
      for (std::size_t i = 0; i < e.size; ++i) s += std::fabs(m.grads[e.offset + i]);
      EXPECT_GT(s, 0.0) << variant_name(c) << " tensor " << e.name << " has zero gradient";
    }
  }
}

TEST(trainer_ModelFloat, Float32ForwardMatchesDouble) {
  for (ModelConfig c : all_variants()) {
    Model<double> md(c);
    randomize(md, 3, 0.1);
    Model<float> mf = md.cast<float>();
    SyntheticBatchSpec s = tiny_spec();
    const Batch<double> bd = synthetic_batch<double>(c, s, 4);
    const Batch<float> bf = bd.cast<float>();
    Workspace<double> wd;
    Workspace<float> wf;
    Outputs<double> od;
    Outputs<float> of;
    md.forward(bd, wd, od);
    mf.forward(bf, wf, of);
    double err = 0;
    for (std::size_t i = 0; i < od.mu.size(); ++i) err = std::max(err, std::fabs(od.mu[i] - of.mu[i]));
    for (std::size_t i = 0; i < od.value.size(); ++i)
      err = std::max(err, std::fabs(od.value[i] - of.value[i]));
    for (std::size_t i = 0; i < od.pred.size(); ++i) err = std::max(err, std::fabs(od.pred[i] - of.pred[i]));
    std::printf("[f32 vs f64] model %-24s max abs diff %.3e\n", variant_name(c).c_str(), err);
    EXPECT_LE(err, 1e-4) << variant_name(c);
  }
}

// Paper-size model in float vs double (the 1e-4 claim at the real width).
TEST(trainer_ModelFloat, PaperPresetFloat32MatchesDouble) {
  ModelConfig c = model_preset("paper");
  Model<double> md(c);
  md.init(5);
  Model<float> mf = md.cast<float>();
  SyntheticBatchSpec s;
  s.n_segments = 1;
  s.seg_len = 24;
  s.n_context = 19;
  s.first_ep_step = 30;
  s.episode_restart = -1;
  const Batch<double> bd = synthetic_batch<double>(c, s, 6);
  Workspace<double> wd;
  Workspace<float> wf;
  Outputs<double> od;
  Outputs<float> of;
  md.forward(bd, wd, od);
  mf.forward(bd.cast<float>(), wf, of);
  double err = 0;
  for (std::size_t i = 0; i < od.mu.size(); ++i) err = std::max(err, std::fabs(od.mu[i] - of.mu[i]));
  for (std::size_t i = 0; i < od.value.size(); ++i) err = std::max(err, std::fabs(od.value[i] - of.value[i]));
  for (std::size_t i = 0; i < od.y.size(); ++i) err = std::max(err, std::fabs(od.y[i] - of.y[i]) * 1e-1);
  std::printf("[f32 vs f64] paper preset: max abs diff (mu, value; y/10) %.3e\n", err);
  EXPECT_LE(err, 1e-4);
}

namespace {
// The outputs of sample `i` of batch b, recomputed from a batch that holds only steps [lo, t] of its segment.
Outputs<double> sub_batch_outputs(const Model<double>& m, const Batch<double>& b, int lo, int t) {
  const ModelConfig& c = m.config();
  const int na = c.n_agents(), F = c.feat_dim(), A = c.act_dim;
  Batch<double> s;
  s.n_steps = t - lo + 1;
  s.seg_offsets = {0, s.n_steps};
  s.feat.assign(b.feat.begin() + std::size_t(lo) * na * F, b.feat.begin() + std::size_t(t + 1) * na * F);
  s.act_prev.assign(b.act_prev.begin() + std::size_t(lo) * na * A,
                    b.act_prev.begin() + std::size_t(t + 1) * na * A);
  s.rew_prev.assign(b.rew_prev.begin() + std::size_t(lo) * na, b.rew_prev.begin() + std::size_t(t + 1) * na);
  s.exists.assign(b.exists.begin() + std::size_t(lo) * na, b.exists.begin() + std::size_t(t + 1) * na);
  s.ep_step.assign(b.ep_step.begin() + lo, b.ep_step.begin() + t + 1);
  s.samples = {s.n_steps - 1};
  Workspace<double> ws;
  Outputs<double> o;
  m.forward(s, ws, o);
  return o;
}
double max_diff(const double* a, const double* b, int n) {
  double e = 0;
  for (int i = 0; i < n; ++i) e = std::max(e, std::fabs(a[i] - b[i]));
  return e;
}
}  // namespace

// Window mode: the batched forward (spatial embeddings shared by every window) gives each sample exactly
// what a forward over its own window alone gives; causal mode: each output only depends on the past
// (truncating the segment after t changes nothing), and with enough burn-in the oldest context is irrelevant.
TEST(trainer_ModelSemantics, SharedSpatialEmbeddingsAndCausality) {
  for (ModelConfig c : all_variants()) {
    Model<double> m(c);
    randomize(m, 9);
    SyntheticBatchSpec s = tiny_spec();
    s.seg_len = 14;
    const Batch<double> b = synthetic_batch<double>(c, s, 21);
    Workspace<double> ws;
    Outputs<double> o;
    m.forward(b, ws, o);
    const int L = c.window;
    double e_window = 0, e_prefix = 0;
    for (int i = 0; i < b.n_samples(); ++i) {
      const int t = b.samples[i];
      int seg0 = 0;
      for (std::size_t g = 0; g + 1 < b.seg_offsets.size(); ++g)
        if (t >= b.seg_offsets[g]) seg0 = b.seg_offsets[g];
      // Causal: everything from the segment start; others: only the window.
      const bool causal = c.temporal_mode == TemporalMode::Causal && c.has_temporal_transformer();
      const int lo = causal ? seg0 : std::max(seg0, t - L + 1);
      const Outputs<double> so = sub_batch_outputs(m, b, lo, t);
      e_window = std::max(e_window, max_diff(so.mu.data(), o.mu.data() + i * c.act_dim, c.act_dim));
      e_window = std::max(e_window, max_diff(so.value.data(), o.value.data() + i, 1));
      e_window = std::max(e_window, max_diff(so.y.data(), o.y.data() + i * c.d_temporal, c.d_temporal));
      // Extra history before the window (window mode) must not matter either.
      if (!causal && lo > seg0) {
        const Outputs<double> po = sub_batch_outputs(m, b, std::max(seg0, lo - 3), t);
        e_prefix = std::max(e_prefix, max_diff(po.mu.data(), o.mu.data() + i * c.act_dim, c.act_dim));
      }
    }
    EXPECT_LE(e_window, 1e-12) << variant_name(c);
    EXPECT_LE(e_prefix, 1e-12) << variant_name(c);
  }
}

// Causal mode, receptive field: with a burn-in of n_temporal_layers*(L-1) steps the output equals the one
// computed from the episode start; with less it differs (the documented truncation).
TEST(trainer_ModelSemantics, CausalBurnIn) {
  ModelConfig c = tiny_config(Encoder::DualT, TemporalMode::Causal, true);
  Model<double> m(c);
  randomize(m, 13);
  SyntheticBatchSpec s;
  s.n_segments = 1;
  s.seg_len = 20;
  s.n_context = 0;
  s.first_ep_step = 0;
  s.episode_restart = -1;
  const Batch<double> b = synthetic_batch<double>(c, s, 17);
  Workspace<double> ws;
  Outputs<double> full;
  m.forward(b, ws, full);
  const int t = 19, rf = c.n_temporal_layers * (c.window - 1);
  const Outputs<double> exact = sub_batch_outputs(m, b, t - rf, t);
  const Outputs<double> short_ = sub_batch_outputs(m, b, t - rf + 1, t);
  EXPECT_LE(max_diff(exact.mu.data(), full.mu.data() + t * c.act_dim, c.act_dim), 1e-12);
  EXPECT_GT(max_diff(short_.y.data(), full.y.data() + t * c.d_temporal, c.d_temporal), 1e-9);
}

// The thread-parallel path (row splits, split weight gradients, attention chunks at group boundaries)
// computes the same function: 2 threads == 1 thread up to rounding, for every variant.
TEST(trainer_ModelThreads, TwoThreadsMatchOneThread) {
  for (ModelConfig c : all_variants()) {
    c.d_model = 24;
    c.d_temporal = 20;
    c.head_hidden = 16;  // enough rows and columns to split
    Model<double> m1(c);
    randomize(m1, 31);
    Model<double> m2 = m1.cast<double>();
    SyntheticBatchSpec s = tiny_spec();
    s.n_segments = 8;
    s.seg_len = 24;
    const Batch<double> b = synthetic_batch<double>(c, s, 8);
    Workspace<double> w1(1), w2(2);
    Outputs<double> o1, o2;
    m1.forward(b, w1, o1);
    m2.forward(b, w2, o2);
    const TestLoss tl(o1, c.act_dim, 3);
    m1.zero_grad();
    m2.zero_grad();
    m1.backward(b, w1, tl.grads(o1, m1.log_std(), c.act_dim));
    m2.backward(b, w2, tl.grads(o2, m2.log_std(), c.act_dim));
    double eo = 0, eg = 0, gmax = 0;
    for (std::size_t i = 0; i < o1.mu.size(); ++i) eo = std::max(eo, std::fabs(o1.mu[i] - o2.mu[i]));
    for (std::size_t i = 0; i < m1.grads.size(); ++i) {
      eg = std::max(eg, std::fabs(m1.grads[i] - m2.grads[i]));
      gmax = std::max(gmax, std::fabs(m1.grads[i]));
    }
    EXPECT_LE(eo, 1e-12) << variant_name(c);
    EXPECT_LE(eg, 1e-11 * std::max(1.0, gmax)) << variant_name(c);
  }
}

// Shapes PPO can produce: no samples, one-step segments, no neighbours, window 1, all neighbours absent.
TEST(trainer_ModelEdgeCases, DegenerateBatchesAndConfigs) {
  for (ModelConfig c : all_variants()) {
    for (int variant = 0; variant < 3; ++variant) {
      ModelConfig cc = c;
      if (variant == 1) cc.n_neighbors = 0;
      if (variant == 2) cc.window = 1;
      Model<double> m(cc);
      randomize(m, 2);
      SyntheticBatchSpec s;
      s.n_segments = 3;
      s.seg_len = 1;
      s.n_context = 0;
      s.first_ep_step = 0;
      s.episode_restart = -1;
      s.p_absent = 1.0;  // every neighbour is padding
      Batch<double> b = synthetic_batch<double>(cc, s, 1);
      Workspace<double> ws(2);
      Outputs<double> o;
      m.forward(b, ws, o);
      ASSERT_EQ(o.mu.size(), 3u * cc.act_dim) << variant_name(cc);
      EXPECT_EQ(o.n_pairs(), 0);
      for (double v : o.mu) EXPECT_TRUE(std::isfinite(v)) << variant_name(cc);
      OutputGrads<double> d;
      d.dmu.assign(o.mu.size(), 1.0);
      d.dvalue.assign(o.value.size(), 1.0);
      m.zero_grad();
      m.backward(b, ws, d);
      for (double g : m.grads) ASSERT_TRUE(std::isfinite(g)) << variant_name(cc);
      // No samples at all.
      b.samples.clear();
      m.forward(b, ws, o);
      EXPECT_TRUE(o.mu.empty());
      m.backward(b, ws, OutputGrads<double>{});
    }
  }
}

TEST(trainer_ModelEdgeCases, BadBatchesAreRejected) {
  const ModelConfig c = tiny_config(Encoder::DualT, TemporalMode::Causal, true);
  Model<double> m(c);
  m.init(1);
  Workspace<double> ws;
  Outputs<double> o;
  Batch<double> b = synthetic_batch<double>(c, tiny_spec(), 3);
  b.ep_step[4] += 2;  // a gap inside a segment
  EXPECT_THROW(m.forward(b, ws, o), std::invalid_argument);
  b = synthetic_batch<double>(c, tiny_spec(), 3);
  b.samples = {5, 3};
  EXPECT_THROW(m.forward(b, ws, o), std::invalid_argument);
  b = synthetic_batch<double>(c, tiny_spec(), 3);
  b.exists[0] = 0;  // self must exist
  EXPECT_THROW(m.forward(b, ws, o), std::invalid_argument);
}

// Dead work is skipped, not mis-indexed: an absent agent's tokens get no spatial rows, and the empty slots
// of a window (before an episode start) get no temporal rows. Whatever an absent agent's inputs hold must
// not change any output or gradient (bit for bit), in every variant; and a window cut by an episode start
// must give what a batch holding only the episode's steps gives.
TEST(trainer_ModelSemantics, AbsentAgentsAndEmptySlotsAreSkipped) {
  for (const ModelConfig& c : all_variants()) {
    if (c.n_neighbors == 0) continue;
    Model<double> m(c);
    randomize(m, 41);
    const Batch<double> b = synthetic_batch<double>(c, tiny_spec(), 43);
    Batch<double> junk = b;
    std::mt19937_64 g(5);
    std::normal_distribution<double> nd(0.0, 3.0);
    const int na = c.n_agents(), F = c.feat_dim(), A = c.act_dim;
    int n_absent = 0;
    for (int t = 0; t < b.n_steps; ++t)
      for (int k = 1; k < na; ++k) {
        const std::size_t ak = static_cast<std::size_t>(t) * na + k;
        if (b.exists[ak] != 0.0) continue;
        ++n_absent;
        for (int j = 0; j < F; ++j) junk.feat[ak * F + j] = nd(g);
        // mlp / no_spatial concatenate a and r as given (the batch contract: 0 for padding); the spatial
        // transformer never reads them.
        if (c.has_spatial()) {
          for (int j = 0; j < A; ++j) junk.act_prev[ak * A + j] = nd(g);
          junk.rew_prev[ak] = nd(g);
        }
      }
    ASSERT_GT(n_absent, 0);
    Workspace<double> w1, w2;
    Outputs<double> o1, o2;
    m.forward(b, w1, o1);
    Model<double> m2 = m.cast<double>();
    m2.forward(junk, w2, o2);
    EXPECT_EQ(max_diff(o1.mu.data(), o2.mu.data(), static_cast<int>(o1.mu.size())), 0.0) << variant_name(c);
    EXPECT_EQ(max_diff(o1.y.data(), o2.y.data(), static_cast<int>(o1.y.size())), 0.0) << variant_name(c);
    // The predictor reads every agent's a and r as given (A, R of MODEL.md), so its loss is left out here.
    const TestLoss tl(o1, c.act_dim, 3);
    OutputGrads<double> d1 = tl.grads(o1, m.log_std(), c.act_dim), d2 = tl.grads(o2, m2.log_std(), c.act_dim);
    d1.dpred.clear();
    d2.dpred.clear();
    m.zero_grad();
    m2.zero_grad();
    m.backward(b, w1, d1);
    m2.backward(junk, w2, d2);
    EXPECT_EQ(max_diff(m.grads.data(), m2.grads.data(), static_cast<int>(m.grads.size())), 0.0)
        << variant_name(c);
  }
  // A window whose episode starts 5 steps before the sample: same output as the episode's own steps alone.
  ModelConfig c = tiny_config(Encoder::DualT, TemporalMode::Window, true);
  Model<double> m(c);
  randomize(m, 45);
  SyntheticBatchSpec s;
  s.n_segments = 2;
  s.seg_len = 14;
  s.n_context = 2;
  s.first_ep_step = 0;
  s.episode_restart = 7;
  const Batch<double> b = synthetic_batch<double>(c, s, 47);
  Workspace<double> ws;
  Outputs<double> o;
  m.forward(b, ws, o);
  const int seg1 = b.seg_offsets[1], t = seg1 + 7 + 4;  // 5 steps into the restarted episode
  int i = 0;
  while (b.samples[i] != t) ++i;
  const Outputs<double> so = sub_batch_outputs(m, b, seg1 + 7, t);
  EXPECT_LE(max_diff(so.mu.data(), o.mu.data() + i * c.act_dim, c.act_dim), 1e-12);
}
