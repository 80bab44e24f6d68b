// Helpers shared by the runtime tests: blobs from reference weights, runtime
// inputs from reference inputs.
#pragma once

#include <cstdint>
#include <vector>

#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"
#include "reference_model.h"

namespace dtppo::test {

inline formats::AlignedBlob make_blob(const formats::ModelConfig& cfg, const reference::Weights& w,
                                      std::uint32_t action_mapping = DTPPO_ACTION_MAPPING_VELOCITY_AVIARY) {
  formats::BlobContents bc;
  bc.config = cfg;
  bc.bundle = formats::BlobBundle{1u, 48000u, 0.25f, 1.0f, action_mapping};
  bc.arena_bytes = static_cast<std::uint32_t>(dtppo_rt_arena_bytes_for_config(&cfg));
  std::vector<std::string> keep;
  formats::for_each_tensor(cfg, [&](std::uint32_t, const formats::TensorSpec& s) { keep.push_back(s.name); });
  for (const auto& n : keep) {
    const auto& v = w.at(n);
    bc.tensors[n] = std::vector<float>(v.begin(), v.end());
  }
  const auto bytes = formats::write_blob(bc);
  return formats::aligned_copy(bytes.data(), bytes.size());
}

inline dtppo_rt_feed default_feed(const formats::ModelConfig& cfg) {
  return dtppo_rt_feed{1u, cfg.obs_dim, cfg.n_neighbors, 48000u};
}

// Owns the float copies the dtppo_rt_agent structs point to.
struct RtStep {
  std::vector<std::vector<float>> obs;
  std::vector<dtppo_rt_agent> agents;  // [0] self, then the present neighbours
  std::uint32_t n_neighbors = 0;
};

inline RtStep to_rt(const reference::StepInput& in) {
  RtStep s;
  for (const auto& a : in) {
    if (!a.exists) continue;
    s.obs.emplace_back(a.obs.begin(), a.obs.end());
  }
  std::size_t j = 0;
  for (const auto& a : in) {
    if (!a.exists) continue;
    dtppo_rt_agent r{};
    r.obs = s.obs[j++].data();
    for (int i = 0; i < 3; ++i) {
      r.rel_pos[i] = static_cast<float>(a.rel_pos[i]);
      r.rel_vel[i] = static_cast<float>(a.rel_vel[i]);
    }
    for (std::size_t i = 0; i < DTPPO_RT_ACT_DIM && i < a.prev_action.size(); ++i)
      r.prev_action[i] = static_cast<float>(a.prev_action[i]);
    r.prev_reward = static_cast<float>(a.prev_reward);
    s.agents.push_back(r);
  }
  s.n_neighbors = static_cast<std::uint32_t>(s.agents.size() - 1);
  return s;
}

// A runtime context with its arena.
struct Runtime {
  formats::AlignedBlob blob;
  std::vector<std::uint8_t> arena_storage;
  std::uint8_t* arena = nullptr;
  dtppo_rt_ctx ctx{};
  int init_rc = -1;

  Runtime(const formats::ModelConfig& cfg, const reference::Weights& w,
          std::uint32_t action_mapping = DTPPO_ACTION_MAPPING_VELOCITY_AVIARY)
      : blob(make_blob(cfg, w, action_mapping)) {
    const std::size_t need = dtppo_rt_arena_bytes_for_config(&cfg);
    arena_storage.resize(need + 16);
    arena =
        arena_storage.data() + ((16u - (reinterpret_cast<std::uintptr_t>(arena_storage.data()) & 15u)) & 15u);
    const dtppo_rt_feed feed = default_feed(cfg);
    init_rc = dtppo_rt_init(&ctx, blob.data(), blob.size, arena, need, &feed);
  }
  int step(const reference::StepInput& in, float* action) {
    RtStep s = to_rt(in);
    return dtppo_rt_step(&ctx, &s.agents[0], s.n_neighbors ? &s.agents[1] : nullptr, s.n_neighbors, action);
  }
};

// Small configs of every variant for fast parity tests.
inline formats::ModelConfig small_config(std::uint32_t encoder, std::uint32_t mode, bool residual = true) {
  formats::ModelConfig c{};
  formats::config_preset("mcu", &c);
  c.d_model = 24;
  c.d_temporal = 20;
  c.n_heads = 3;
  c.head_dim = 7;
  c.mlp_ratio = 2;
  c.window = 6;
  c.head_hidden = 18;
  c.encoder = encoder;
  c.temporal_mode = mode;
  c.residual = residual ? 1u : 0u;
  return c;
}

}  // namespace dtppo::test
