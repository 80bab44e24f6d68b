// f32 runtime vs the double reference of MODEL.md: max abs action error <= 1e-5
// on random weights and inputs, for every encoder variant and temporal mode,
// over episodes longer than the window (ring / KV cache wrap-around), with
// 0..n neighbours present.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "rt_test_util.h"

namespace dtppo::test {
namespace {

struct Case {
  const char* name;
  formats::ModelConfig cfg;
};

// Actions strictly inside (-1, 1) seen by the parity runs: a parity test of
// clipped values only would prove nothing.
std::uint64_t g_unclipped = 0, g_actions = 0;

double run_parity(const formats::ModelConfig& cfg, std::uint32_t steps, std::uint32_t n_present,
                  std::uint32_t seed, const std::vector<std::uint32_t>* check_steps = nullptr) {
  const auto w = reference::random_weights(cfg, seed);
  const reference::Model ref(cfg, w);
  Runtime rt(cfg, w);
  EXPECT_EQ(rt.init_rc, DTPPO_RT_OK) << dtppo_rt_strerror(rt.init_rc);
  if (rt.init_rc != DTPPO_RT_OK) return 1e9;
  const auto ep = reference::random_episode(cfg, steps, n_present, seed + 1);
  double max_err = 0;
  for (std::uint32_t t = 0; t < steps; ++t) {
    float a[4];
    EXPECT_EQ(rt.step(ep[t], a), DTPPO_RT_OK);
    bool check = check_steps == nullptr;
    if (check_steps != nullptr)
      for (auto s : *check_steps) check = check || s == t;
    if (!check) continue;
    const std::vector<reference::StepInput> prefix(ep.begin(), ep.begin() + t + 1);
    const auto mu = ref.mu(prefix);
    for (int i = 0; i < 4; ++i) {
      const double expect = std::min(1.0, std::max(-1.0, mu[i]));
      max_err = std::max(max_err, std::fabs(expect - static_cast<double>(a[i])));
      g_unclipped += std::fabs(mu[i]) < 0.999 ? 1u : 0u;
      ++g_actions;
    }
  }
  return max_err;
}

std::vector<Case> cases() {
  return {
      {"dual_t_window", small_config(DTPPO_ENCODER_DUAL_T, DTPPO_TEMPORAL_WINDOW)},
      {"dual_t_causal", small_config(DTPPO_ENCODER_DUAL_T, DTPPO_TEMPORAL_CAUSAL)},
      {"dual_t_window_no_residual", small_config(DTPPO_ENCODER_DUAL_T, DTPPO_TEMPORAL_WINDOW, false)},
      {"mlp", small_config(DTPPO_ENCODER_MLP, DTPPO_TEMPORAL_WINDOW)},
      {"no_spatial_window", small_config(DTPPO_ENCODER_NO_SPATIAL, DTPPO_TEMPORAL_WINDOW)},
      {"no_spatial_causal", small_config(DTPPO_ENCODER_NO_SPATIAL, DTPPO_TEMPORAL_CAUSAL)},
      {"gru_temporal", small_config(DTPPO_ENCODER_GRU_TEMPORAL, DTPPO_TEMPORAL_WINDOW)},
  };
}

TEST(Parity, EveryVariantWithinOneEMinus5) {
  for (const auto& c : cases()) {
    for (std::uint32_t present : {0u, 2u, 4u}) {
      const double err = run_parity(c.cfg, 3 * c.cfg.window + 2, present, 11 + present);
      std::printf("parity %-26s neighbours %u: max abs action error %.3g\n", c.name, present, err);
      EXPECT_LE(err, 1e-5) << c.name << " with " << present << " neighbours";
    }
  }
  std::printf("unclipped actions: %llu of %llu\n", static_cast<unsigned long long>(g_unclipped),
              static_cast<unsigned long long>(g_actions));
  EXPECT_GT(g_unclipped * 2, g_actions);
}

// The KV cache: the runtime computes one token per step from its per-layer
// cache; the reference recomputes the whole episode with the banded mask.
// Equality over 4 windows (so every cache slot is overwritten several times)
// is the test that "the cached step equals a full recomputation".
TEST(Parity, CausalKvCacheEqualsFullRecomputation) {
  auto cfg = small_config(DTPPO_ENCODER_DUAL_T, DTPPO_TEMPORAL_CAUSAL);
  cfg.n_temporal_layers = 3;  // receptive field 3(L-1)+1 > L: older-than-window steps matter
  const double err = run_parity(cfg, 4 * cfg.window + 1, 3, 77);
  std::printf("causal KV cache vs full recomputation: max abs action error %.3g\n", err);
  EXPECT_LE(err, 1e-5);
}

TEST(Parity, PresetsAtSelectedSteps) {
  for (const char* preset : {"mcu", "quick", "paper"}) {
    for (std::uint32_t mode : {0u, 1u}) {
      formats::ModelConfig cfg{};
      ASSERT_TRUE(formats::config_preset(preset, &cfg));
      cfg.temporal_mode = mode;
      const std::uint32_t steps = cfg.window + 3;
      const std::vector<std::uint32_t> at = {0, 4, steps - 1};
      const double err = run_parity(cfg, steps, 3, 5, &at);
      std::printf("parity preset %-5s %-6s: max abs action error %.3g\n", preset, mode ? "causal" : "window",
                  err);
      EXPECT_LE(err, 1e-5) << preset;
    }
  }
}

// With an observer the runtime computes the tokens of absent neighbours too
// (the observer reports every row of every site); without one it skips them.
// The actions agree, and the observer sees all n_tokens rows of the spatial input.
TEST(Parity, ObserverSeesEveryTokenAndChangesNoAction) {
  for (std::uint32_t mode : {DTPPO_TEMPORAL_WINDOW, DTPPO_TEMPORAL_CAUSAL}) {
    formats::ModelConfig cfg{};
    formats::config_preset("mcu", &cfg);
    cfg.window = 6;
    cfg.temporal_mode = mode;
    const auto w = reference::random_weights(cfg, 5);
    Runtime plain(cfg, w), observed(cfg, w);
    ASSERT_EQ(plain.init_rc, DTPPO_RT_OK);
    ASSERT_EQ(observed.init_rc, DTPPO_RT_OK);
    std::uint32_t rows = 0;
    auto count = [](void* user, std::uint32_t site, std::uint32_t layer, const float*, const std::int16_t*,
                    const std::int32_t*, std::int32_t, std::uint32_t) {
      if (site == formats::kFxSpX && layer == 0) ++*static_cast<std::uint32_t*>(user);
    };
    ASSERT_EQ(dtppo_rt_set_observer(&observed.ctx, count, &rows), DTPPO_RT_OK);
    const auto ep = reference::random_episode(cfg, 3 * cfg.window, 2, 9);
    for (const auto& s : ep) {
      float a[4], b[4];
      rows = 0;
      ASSERT_EQ(plain.step(s, a), DTPPO_RT_OK);
      ASSERT_EQ(observed.step(s, b), DTPPO_RT_OK);
      // the input rows, then layer 0's stream after attention and after the MLP
      EXPECT_EQ(rows, 3 * formats::n_tokens(cfg));
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(a[i], b[i], 1e-6);
    }
  }
}

}  // namespace
}  // namespace dtppo::test
