// Parity with the runtime: trainer checkpoint -> `dtppo convert` library -> runtime blob; for random weights
// and a random episode, the trainer's forward (one segment from the episode start, every step a sample:
// the output at step t) equals the runtime's f32 step t (action = clip(mu, -1, 1)) within 1e-5, for every
// encoder variant, window and causal mode, residual on and off.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>

#include "convert.h"
#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/host/blob_writer.h"
#include "model/checkpoint.h"
#include "model/model.h"
#include "safetensors/safetensors.h"

using namespace dtppo::trainer;

namespace {

ModelConfig parity_config(Encoder e, TemporalMode m, bool residual) {
  ModelConfig c = model_preset("mcu");
  c.obs_dim = 13;
  c.window = 6;  // episodes of 16 steps slide the window and wrap the causal ring
  c.encoder = e;
  c.temporal_mode = m;
  c.residual = residual;
  return c;
}

struct Episode {
  Batch<float> batch;  // one segment from the episode start, every step a sample
  std::vector<std::vector<dtppo_rt_agent>> agents;
  std::vector<std::vector<std::vector<float>>> obs;
  std::vector<std::uint32_t> n_present;
};

// Present neighbours first (the runtime pads the tail), a count that changes over the episode.
Episode make_episode(const ModelConfig& c, int T, std::uint64_t seed) {
  std::mt19937_64 g(seed);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::uniform_int_distribution<int> nn(0, c.n_neighbors);
  const int na = c.n_agents(), F = c.feat_dim(), A = c.act_dim;
  Episode e;
  Batch<float>& b = e.batch;
  b.n_steps = T;
  b.seg_offsets = {0, T};
  b.feat.assign(static_cast<std::size_t>(T) * na * F, 0.0f);
  b.act_prev.assign(static_cast<std::size_t>(T) * na * A, 0.0f);
  b.rew_prev.assign(static_cast<std::size_t>(T) * na, 0.0f);
  b.exists.assign(static_cast<std::size_t>(T) * na, 0.0f);
  e.agents.resize(T);
  e.obs.resize(T);
  for (int t = 0; t < T; ++t) {
    b.ep_step.push_back(t);
    b.samples.push_back(t);
    const int present = nn(g);
    e.n_present.push_back(static_cast<std::uint32_t>(present));
    e.obs[t].resize(1 + present);
    for (int k = 0; k <= present; ++k) {
      const std::size_t ak = static_cast<std::size_t>(t) * na + k;
      b.exists[ak] = 1.0f;
      dtppo_rt_agent a{};
      e.obs[t][k].resize(c.obs_dim);
      for (int j = 0; j < c.obs_dim; ++j) b.feat[ak * F + j] = e.obs[t][k][j] = 2.0f * u(g);
      for (int j = 0; j < 3; ++j) {
        a.rel_pos[j] = k == 0 ? 0.0f : 3.0f * u(g);
        a.rel_vel[j] = k == 0 ? 0.0f : u(g);
        b.feat[ak * F + c.obs_dim + j] = a.rel_pos[j];
        b.feat[ak * F + c.obs_dim + 3 + j] = a.rel_vel[j];
      }
      if (t > 0) {
        for (int j = 0; j < A; ++j) b.act_prev[ak * A + j] = a.prev_action[j] = u(g);
        b.rew_prev[ak] = a.prev_reward = 0.5f * u(g);
      }
      a.obs = e.obs[t][k].data();
      e.agents[t].push_back(a);
    }
  }
  return e;
}

}  // namespace

TEST(trainer_RuntimeParity, TrainerForwardEqualsRuntimeStep) {
  using E = Encoder;
  using M = TemporalMode;
  const auto dir = std::filesystem::temp_directory_path() / "dtppo_trainer_parity";
  std::filesystem::create_directories(dir);
  const std::vector<ModelConfig> variants = {
      parity_config(E::DualT, M::Window, true),       parity_config(E::DualT, M::Causal, true),
      parity_config(E::DualT, M::Window, false),      parity_config(E::DualT, M::Causal, false),
      parity_config(E::NoSpatial, M::Window, true),   parity_config(E::NoSpatial, M::Causal, true),
      parity_config(E::GruTemporal, M::Window, true), parity_config(E::Mlp, M::Window, true)};
  for (const ModelConfig& c : variants) {
    const std::string name = std::string(to_string(c.encoder)) + "/" + to_string(c.temporal_mode) +
                             (c.residual ? "/res" : "/nores");
    Model<float> m(c);
    m.init(17);
    std::mt19937_64 g(5);
    std::normal_distribution<float> n(0.0f, 0.2f);
    for (const auto& e : m.table().entries())
      for (std::size_t i = 0; i < e.size; ++i) m.params[e.offset + i] += n(g);
    for (std::size_t j = 0; j < m.norm_mean.size(); ++j) {
      m.norm_mean[j] = 0.3f * n(g);
      m.norm_var[j] = 0.5f + std::fabs(n(g));
    }
    const std::string path = (dir / "parity.safetensors").string();
    save_checkpoint(path, m, nullptr, nullptr, CheckpointMeta{});
    const auto conv = dtppo::formats::convert_checkpoint(dtppo::formats::read_safetensors(path), {});
    auto blob = dtppo::formats::aligned_copy(conv.blob.data(), conv.blob.size());
    std::size_t arena_bytes = 0;
    ASSERT_EQ(dtppo_rt_arena_size(blob.data(), blob.size, &arena_bytes), DTPPO_RT_OK) << name;
    std::vector<std::uint64_t> arena(arena_bytes / 8 + 2);
    dtppo_rt_ctx ctx;
    const dtppo_rt_feed feed{1u, static_cast<std::uint32_t>(c.obs_dim), static_cast<std::uint32_t>(c.n_neighbors), 48000u};
    ASSERT_EQ(dtppo_rt_init(&ctx, blob.data(), blob.size, arena.data(), arena.size() * 8, &feed), DTPPO_RT_OK) << name;

    const int T = 16;
    const Episode ep = make_episode(c, T, 99);
    Workspace<float> ws;
    Outputs<float> out;
    m.forward(ep.batch, ws, out);
    double err = 0.0;
    int unclipped = 0;
    for (int t = 0; t < T; ++t) {
      float act[DTPPO_RT_ACT_DIM];
      ASSERT_EQ(dtppo_rt_step(&ctx, &ep.agents[t][0], ep.n_present[t] ? &ep.agents[t][1] : nullptr, ep.n_present[t], act),
                DTPPO_RT_OK) << name << " step " << t;
      for (int j = 0; j < c.act_dim; ++j) {
        const float mu = out.mu[static_cast<std::size_t>(t) * c.act_dim + j];
        unclipped += std::fabs(mu) < 1.0f;
        err = std::max(err, static_cast<double>(std::fabs(std::clamp(mu, -1.0f, 1.0f) - act[j])));
      }
    }
    std::printf("[parity] %-22s max |action_trainer - action_runtime| = %.3e over %d steps (%d unclipped entries)\n",
                name.c_str(), err, T, unclipped);
    EXPECT_LE(err, 1e-5) << name;
    EXPECT_GT(unclipped, T) << name << ": too many saturated actions for a meaningful comparison";
  }
  std::filesystem::remove_all(dir);
}
