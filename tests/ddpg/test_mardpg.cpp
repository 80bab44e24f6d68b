// MARDPG (trainer/ddpg with recurrent = true): the recurrent critic's truncated-BPTT gradients and the
// actor loss through the gru_temporal actor against finite differences (double), the replay buffer's
// episode links, and the trainer: it learns after warm-up, resumes bit for bit, refuses what it cannot
// train.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <random>
#include <vector>

#include "../support/temp_dir.h"
#include "../support/tiny_train_def.h"
#include "../trainer/gradcheck.h"
#include "../trainer/model_test_util.h"
#include "ddpg/ddpg_trainer.h"
#include "ddpg/losses.h"
#include "ddpg/rcritic.h"
#include "ddpg/replay_buffer.h"
#include "model/checkpoint.h"
#include "model/synthetic_batch.h"
#include "safetensors/safetensors.h"

namespace {

using namespace dtppo;
using dtppo::trainer::AVec;
using dtppo::trainer::test::gradcheck;

AVec<double> randn(std::size_t n, std::uint64_t seed, double s = 1.0) {
  std::mt19937_64 g(seed);
  std::normal_distribution<double> d(0.0, s);
  AVec<double> v(n);
  for (auto& x : v) x = d(g);
  return v;
}

// L = sum_t w_t Q_t over a run of P steps of S sequences, some left-padded (invalid), from random states:
// the parameter gradient, dQ/dx (the path of dQ/da) and the gradient into the starting state, all
// through the GRU's recurrence (BPTT over the P steps).
TEST(MardpgCritic, SequenceGradientsMatchFiniteDifferences) {
  ddpg::RCriticShape cs;
  cs.in = 7;
  cs.hidden = 5;
  AVec<double> p(cs.total());
  ddpg::init_rcritic(cs, 3, p.data());
  for (auto& v : p) v *= 2.0;  // gates away from their linear middle
  const int P = 4, S = 3;
  const std::size_t n = static_cast<std::size_t>(P * S);
  AVec<double> x = randn(n * cs.in, 5), g0 = randn(static_cast<std::size_t>(S) * cs.hidden, 6, 0.5);
  std::vector<std::uint8_t> valid(n, 1);
  valid[0 * S + 1] = valid[1 * S + 1] = 0;  // sequence 1 starts at step 2
  valid[0 * S + 2] = 0;                     // sequence 2 at step 1
  AVec<double> w = randn(n, 7);
  for (std::size_t i = 0; i < n; ++i)
    if (!valid[i]) w[i] = 0;
  ddpg::RCriticCache<double> c;
  AVec<double> q(n);
  auto loss = [&] {
    ddpg::rcritic_forward(cs, p.data(), x.data(), valid.data(), P, S, g0.data(), c, q.data());
    double s = 0;
    for (std::size_t i = 0; i < n; ++i) s += w[i] * q[i];
    return s;
  };
  loss();
  AVec<double> dp(p.size(), 0.0), dx(x.size(), 0.0), dg0(g0.size(), 0.0);
  ddpg::rcritic_backward(cs, p.data(), x.data(), c, w.data(), dp.data(), dx.data(), dg0.data());
  const auto rp = gradcheck(p, dp, loss);
  EXPECT_LT(rp.max_rel, 1e-6);
  EXPECT_GT(rp.n_checked, cs.hidden * cs.in);
  const auto rx = gradcheck(x, dx, loss);
  EXPECT_LT(rx.max_rel, 1e-6);
  EXPECT_GT(rx.n_checked, static_cast<int>(n) * cs.in / 3);
  const auto rg = gradcheck(g0, dg0, loss);
  EXPECT_LT(rg.max_rel, 1e-6);
  EXPECT_EQ(rg.n_checked, S * cs.hidden);
  // An invalid step keeps its sequence's state: its inputs get no gradient.
  for (int k = 0; k < cs.in; ++k) EXPECT_EQ(dx[static_cast<std::size_t>((0 * S + 1) * cs.in + k)], 0.0);
}

// The TD loss over the masked steps of a chunk run from a detached burn-in state (TBPTT): its parameter
// gradient is that of the loss with the starting state held fixed.
TEST(MardpgCritic, TdLossGradientMatchesFiniteDifferences) {
  ddpg::RCriticShape cs;
  cs.in = 6;
  cs.hidden = 4;
  AVec<double> p(cs.total());
  ddpg::init_rcritic(cs, 11, p.data());
  const int P = 5, S = 2;
  const std::size_t n = static_cast<std::size_t>(P * S);
  AVec<double> x = randn(n * cs.in, 13), y = randn(n, 17),
               g0 = randn(static_cast<std::size_t>(S) * cs.hidden, 19);
  std::vector<std::uint8_t> valid(n, 1), mask(n, 1);
  valid[0] = 0;
  mask[0] = 0;
  mask[4 * S + 1] = 0;  // a step where the ego no longer flies
  AVec<double> q, dq, dp(p.size(), 0.0), scratch(p.size());
  ddpg::RCriticCache<double> c;
  ddpg::rcritic_td_loss(cs, p.data(), c, x.data(), valid.data(), P, S, g0.data(), y.data(), mask.data(), q,
                        dq, dp.data());
  auto loss = [&] {
    return ddpg::rcritic_td_loss(cs, p.data(), c, x.data(), valid.data(), P, S, g0.data(), y.data(),
                                 mask.data(), q, dq, scratch.data());
  };
  const auto r = gradcheck(p, dp, loss);
  EXPECT_LT(r.max_rel, 1e-6);
  EXPECT_GT(r.n_checked, 50);
}

// dQ/da into the recurrent actor: the actor loss over the recurrent critic one step on from given states
// (the history's), through the gru_temporal model's backward over windows with context, on every actor
// parameter.
TEST(MardpgActor, LossGradientThroughTheGruActorMatchesFiniteDifferences) {
  using namespace dtppo::trainer;
  const ModelConfig mc = test::tiny_config(Encoder::GruTemporal, TemporalMode::Window, true);
  Model<double> m(mc);
  test::randomize(m, 21, 0.2);
  SyntheticBatchSpec spec;
  spec.n_segments = 3;
  spec.seg_len = 7;
  spec.n_context = mc.window - 1;  // the chunk's samples see whole windows
  const Batch<double> b = synthetic_batch<double>(mc, spec, 23);
  const int n = b.n_samples(), A = mc.act_dim;
  ASSERT_GT(n, 5);
  ddpg::RCriticShape cs;
  cs.in = 9;
  cs.hidden = 5;
  AVec<double> cp(cs.total());
  ddpg::init_rcritic(cs, 25, cp.data());
  for (auto& v : cp) v *= 3.0;
  const AVec<double> xv = randn(static_cast<std::size_t>(n) * cs.in, 27);
  const AVec<double> gv = randn(static_cast<std::size_t>(n) * cs.hidden, 28, 0.5);
  AVec<double> teacher = randn(static_cast<std::size_t>(n) * A, 29, 0.5);
  std::vector<std::uint8_t> has(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) has[static_cast<std::size_t>(i)] = i % 3 != 0;
  ddpg::ActorLossTerms terms;
  terms.act_dim = A;
  terms.flown = 1;
  terms.ego_action = 3;
  terms.action_reg = 0.3;
  terms.imitation_coef = 0.7;
  Workspace<double> ws(1);
  Outputs<double> out;
  ddpg::RCriticCache<double> cc;
  AVec<double> q, dx, dmu(static_cast<std::size_t>(n) * A), x;
  auto loss = [&] {
    m.forward(b, ws, out);
    x.assign(xv.begin(), xv.end());
    return ddpg::actor_loss_with(
               terms, static_cast<std::size_t>(cs.in), out.mu.data(), x.data(), n, teacher.data(), has.data(),
               q, dx, dmu.data(),
               [&](const double* xx, int nn, double* qq) {
                 ddpg::rcritic_forward(cs, cp.data(), xx, static_cast<const std::uint8_t*>(nullptr), 1, nn,
                                       gv.data(), cc, qq);
               },
               [&](const double* dq, double* dxx) {
                 ddpg::rcritic_backward(cs, cp.data(), x.data(), cc, dq, static_cast<double*>(nullptr), dxx,
                                        static_cast<double*>(nullptr));
               })
        .loss;
  };
  loss();
  int inside = 0;
  for (double v : out.mu) inside += std::fabs(v) < 0.95;
  ASSERT_GT(inside, n);
  OutputGrads<double> d;
  d.dmu.assign(dmu.begin(), dmu.end());
  m.zero_grad();
  m.backward(b, ws, d);
  AVec<double> grads = m.grads;
  const auto r = gradcheck(m.params, grads, loss);
  EXPECT_LT(r.max_rel, 1e-6);
  EXPECT_GT(r.n_checked, 100);
  EXPECT_GT(std::fabs(grads[m.table().offset("gru.w_hh")]) + std::fabs(grads[m.table().offset("gru.w_ih")]),
            0.0);
}

// Episode links: the previous transition of an episode while it is held, -1 once overwritten or at an
// episode start; serials, and a round trip through tensors.
TEST(MardpgReplay, EpisodeLinksFollowTheRingAndRoundTrip) {
  ddpg::ReplayBuffer rb(4, 1, 2, 1);
  std::int64_t last = -1;
  for (int t = 0; t < 7; ++t) {
    const bool start = t == 0 || t == 3;
    const long k = rb.add(start ? -1 : last, start ? 0 : rb.ep_step(rb.slot_of(last)) + 1);
    last = rb.serial(k);
    EXPECT_EQ(last, t);
    EXPECT_EQ(k, t % 4);
  }
  EXPECT_EQ(rb.added(), 7);
  // held: serials 3..6 in slots 3, 0, 1, 2; serial 3 starts an episode
  EXPECT_EQ(rb.prev(2), 1);  // 6 -> 5
  EXPECT_EQ(rb.prev(0), 3);  // 4 -> 3
  EXPECT_EQ(rb.prev(3), -1);
  EXPECT_EQ(rb.ep_step(2), 3);
  EXPECT_EQ(rb.slot_of(2), -1);  // overwritten
  ddpg::ReplayBuffer one(2, 1, 2, 1);
  one.add(-1, 0);
  one.add(0, 1);
  one.add(1, 2);  // serial 2 overwrites serial 0; 1 -> 0 is gone
  EXPECT_EQ(one.prev(1), -1);
  EXPECT_EQ(one.prev(0), 1);
  std::vector<formats::StTensor> ts;
  rb.to_tensors("r.", ts);
  ddpg::ReplayBuffer back(4, 1, 2, 1);
  back.from_tensors("r.", ts, rb.size(), rb.head(), rb.added());
  EXPECT_EQ(back.hash(), rb.hash());
  EXPECT_EQ(back.prev(2), 1);
  EXPECT_THROW(back.from_tensors("r.", ts, rb.size(), rb.head(), rb.added() + 1), std::runtime_error);
}

ppo::TrainDef tiny_def() {
  ppo::TrainDef d = dtppo_test::tiny_train_def();
  d.model.encoder = trainer::Encoder::GruTemporal;
  d.total_updates = 4;
  return d;
}

ddpg::DdpgDef tiny_mardpg() {
  ddpg::DdpgDef g;
  g.recurrent = true;
  g.buffer_size = 100;  // wraps within the run
  g.warmup_steps = 30;
  g.rcritic_hidden = 16;
  g.chunk_len = 6;
  g.burn_in = 3;
  g.batch_chunks = 2;
  g.grad_every = 2;
  g.policy_every = 2;
  return g;
}

TEST(MardpgTrainer, LearnsAfterWarmupAndReportsPpoColumns) {
  ddpg::DdpgTrainer t(tiny_def(), tiny_mardpg());
  const ddpg::DdpgStats a = t.run_update();
  EXPECT_TRUE(a.warmup);
  const ddpg::DdpgStats b = t.run_update();
  EXPECT_GT(b.grad_steps, 0);
  EXPECT_TRUE(std::isfinite(b.base.critic_loss));
  EXPECT_TRUE(std::isfinite(b.base.actor_loss));
  EXPECT_TRUE(std::isnan(b.base.approx_kl));
  EXPECT_EQ(b.base.env_steps, 2L * 2 * 2 * 18);
  // Episode links: every held transition but an episode's first has its predecessor, one step before.
  const ddpg::ReplayBuffer& r = t.replay();
  long linked = 0;
  for (long k = 0; k < r.size(); ++k) {
    const long p = r.prev(k);
    if (p < 0) continue;
    ++linked;
    EXPECT_EQ(r.ep_step(p) + 1, r.ep_step(k));
  }
  EXPECT_GT(linked, r.size() / 2);
}

// The windows the learner cuts from the replay are the ones the drones flew: with no noise and no
// gradient step, every stored action of an update is the runtime's clip(mu); the trainer's model on
// the window of L rows that ends at that step (walked back through the episode links) gives the same
// action (to float rounding: the runtime and the trainer are different code).
TEST(MardpgTrainer, ReplayedWindowsAreTheFlownOnes) {
  ddpg::DdpgDef g = tiny_mardpg();
  g.warmup_steps = 0;
  g.noise_start = g.noise_end = 0;
  g.grad_every = 100000;
  ppo::TrainDef d = tiny_def();
  d.model.window = 5;  // shorter than an episode (18 steps), so windows slide
  ddpg::DdpgTrainer t(d, g);
  t.run_update();
  // The behaviour policy of the next update: the actor and normaliser as of its start (the normaliser
  // merges each update's observations at its end).
  const trainer::Model<float> m = t.model();
  const std::int64_t first = t.replay().added();
  t.run_update();
  const ddpg::ReplayBuffer& r = t.replay();
  const trainer::ModelConfig& mc = m.config();
  const int na = mc.n_agents(), fd = mc.feat_dim(), A = mc.act_dim, L = mc.window;
  trainer::Workspace<float> ws(1);
  trainer::Outputs<float> out;
  double worst = 0;
  int checked = 0;
  for (long k = 0; k < r.size(); ++k)
    for (int j = 0; j < r.drones(); ++j) {
      if (!(r.flags(k, j) & ddpg::kActive) || r.serial(k) < first) continue;
      std::vector<long> chain;
      for (long q = k; q >= 0 && static_cast<int>(chain.size()) < L; q = r.prev(q)) chain.push_back(q);
      std::reverse(chain.begin(), chain.end());
      trainer::Batch<float> b;
      b.n_steps = static_cast<int>(chain.size());
      b.seg_offsets = {0, b.n_steps};
      for (long q : chain) {
        const float* row = r.row(q, j);
        b.feat.insert(b.feat.end(), row, row + na * fd);
        b.act_prev.insert(b.act_prev.end(), row + na * fd, row + na * (fd + A));
        b.rew_prev.insert(b.rew_prev.end(), row + na * (fd + A), row + na * (fd + A + 1));
        b.exists.insert(b.exists.end(), row + na * (fd + A + 1), row + na * (fd + A + 2));
        b.exists[b.exists.size() - static_cast<std::size_t>(na)] = 1.0f;
        b.ep_step.push_back(r.ep_step(q));
      }
      b.samples = {b.n_steps - 1};
      m.forward(b, ws, out);
      for (int c = 0; c < 3; ++c)
        worst = std::max(
            worst,
            std::fabs(static_cast<double>(std::clamp(out.mu[static_cast<std::size_t>(c)], -1.0f, 1.0f)) -
                      r.action(k, j)[c]));
      ++checked;
    }
  EXPECT_GT(checked, 40);
  EXPECT_LT(worst, 1e-4);
}

// 4 updates in one go against 2, save, load into a new trainer, 2 more: the same state, bit for bit.
TEST(MardpgTrainer, ResumeIsBitIdentical) {
  const auto dir = dtppo_test::unique_temp_dir("dtppo_mardpg_resume");
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  const std::string ckpt = (dir / "checkpoint.safetensors").string();
  ddpg::DdpgTrainer full(tiny_def(), tiny_mardpg());
  for (int u = 0; u < 4; ++u) full.run_update();
  EXPECT_EQ(full.replay().size(), full.replay().capacity());
  ddpg::DdpgTrainer first(tiny_def(), tiny_mardpg());
  first.run_update();
  first.save(ckpt);
  first.run_update();
  first.save(ckpt);
  // The replay buffer is in segments of the transitions each save added (update 1: serials [0, 36),
  // update 2: [36, 72)), not in the companion; together they are the buffer.
  const auto rdir = std::filesystem::path(ddpg::DdpgTrainer::replay_dir(ckpt));
  EXPECT_TRUE(std::filesystem::exists(rdir / "0-36.safetensors"));
  EXPECT_TRUE(std::filesystem::exists(rdir / "36-72.safetensors"));
  EXPECT_LT(std::filesystem::file_size(ddpg::DdpgTrainer::companion_path(ckpt, 1)),
            std::filesystem::file_size(rdir / "36-72.safetensors"));
  ddpg::DdpgTrainer resumed(tiny_def(), tiny_mardpg());
  resumed.load(ckpt);
  EXPECT_EQ(resumed.state_hash(), first.state_hash());
  // Saved again after the buffer wrapped (capacity 50 joint transitions): the wholly overwritten segment
  // [0, 36) goes once no checkpoint names it; each save writes only its update's transitions.
  {
    ddpg::DdpgTrainer again(tiny_def(), tiny_mardpg());
    again.load(ckpt);
    again.run_update();
    again.save(ckpt);  // names [36, 72) and [72, 108)
    EXPECT_TRUE(std::filesystem::exists(rdir / "72-108.safetensors"));
    again.run_update();
    again.save(ckpt);  // names [72, 108) and [108, 144); the previous one named [36, 72)
    EXPECT_FALSE(std::filesystem::exists(rdir / "0-36.safetensors"));
    EXPECT_TRUE(std::filesystem::exists(rdir / "36-72.safetensors"));
    ddpg::DdpgTrainer back(tiny_def(), tiny_mardpg());
    back.load(ckpt);
    EXPECT_EQ(back.state_hash(), again.state_hash());
    EXPECT_EQ(back.replay().hash(), full.replay().hash());
  }
  for (int u = 0; u < 2; ++u) resumed.run_update();
  EXPECT_EQ(resumed.state_hash(), full.state_hash());
  const auto c = trainer::load_checkpoint(ckpt);
  EXPECT_EQ(c.meta.extra.at("algo"), "mardpg");
  EXPECT_EQ(c.model.config().encoder, trainer::Encoder::GruTemporal);
  // MADDPG does not take a MARDPG checkpoint.
  ppo::TrainDef dm = tiny_def();
  dm.model.encoder = trainer::Encoder::Mlp;
  ddpg::DdpgDef gm = tiny_mardpg();
  gm.recurrent = false;
  ddpg::DdpgTrainer other(dm, gm);
  EXPECT_THROW(other.load(ckpt), std::runtime_error);
  std::filesystem::remove_all(dir);
}

TEST(MardpgTrainer, RefusesAnEncoderItCannotTrainAndBadSettings) {
  ppo::TrainDef d = tiny_def();
  d.model.encoder = trainer::Encoder::Mlp;
  EXPECT_THROW(ddpg::DdpgTrainer(d, tiny_mardpg()), std::invalid_argument);
  for (auto bad : {+[](ddpg::DdpgDef& g) { g.chunk_len = 0; }, +[](ddpg::DdpgDef& g) { g.burn_in = -1; },
                   +[](ddpg::DdpgDef& g) { g.batch_chunks = 0; }, +[](ddpg::DdpgDef& g) { g.grad_every = 0; },
                   +[](ddpg::DdpgDef& g) { g.rcritic_hidden = 0; }}) {
    ddpg::DdpgDef g = tiny_mardpg();
    bad(g);
    EXPECT_THROW(ddpg::DdpgTrainer(tiny_def(), g), std::invalid_argument);
  }
}

}  // namespace
