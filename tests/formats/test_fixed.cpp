// The fixed-point path end to end: random-weight checkpoint -> `convert
// --dtype fixed` with calibration inputs -> fixed-point blob -> runtime; max
// abs action error vs the float32 runtime <= 0.02 on held-out inputs, every
// variant; the per-layer error report; bit-exact determinism of the integer
// path (same inputs, same outputs, Q16.16 API == float API).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "../runtime/convert_test_util.h"
#include "../runtime/rt_test_util.h"
#include "convert.h"
#include "dtppo/formats/host/blob_writer.h"

namespace dtppo::formats {
namespace {

using test::calib_from;

Safetensors checkpoint(const ModelConfig& cfg, const reference::Weights& w) {
  return test::reference_checkpoint(cfg, w);
}

struct Both {
  test::Runtime f32;
  AlignedBlob qblob;
  std::vector<std::uint8_t> qarena;
  dtppo_rt_ctx q{};
};

double held_out_error(const ModelConfig& cfg, const reference::Weights& w,
                      const std::vector<std::uint8_t>& qbytes, std::uint32_t seed) {
  test::Runtime f(cfg, w);
  EXPECT_EQ(f.init_rc, DTPPO_RT_OK);
  AlignedBlob qb = aligned_copy(qbytes.data(), qbytes.size());
  std::size_t need = 0;
  EXPECT_EQ(dtppo_rt_arena_size(qb.data(), qb.size, &need), DTPPO_RT_OK);
  EXPECT_EQ(need, dtppo_rt_arena_bytes_fixed(&cfg));
  std::vector<std::uint8_t> arena(need + 16);
  auto* ar = arena.data() + ((16u - (reinterpret_cast<std::uintptr_t>(arena.data()) & 15u)) & 15u);
  const dtppo_rt_feed feed = test::default_feed(cfg);
  dtppo_rt_ctx q;
  EXPECT_EQ(dtppo_rt_init(&q, qb.data(), qb.size, ar, need, &feed), DTPPO_RT_OK);
  EXPECT_EQ(dtppo_rt_is_fixed(&q), 1);
  double err = 0;
  for (std::uint32_t e = 0; e < 3; ++e) {
    const auto ep = reference::random_episode(cfg, cfg.window + 8, e + 1, seed + e);
    dtppo_rt_reset(&f.ctx);
    dtppo_rt_reset(&q);
    for (const auto& s : ep) {
      float a[4], b[4];
      EXPECT_EQ(f.step(s, a), DTPPO_RT_OK);
      auto r = test::to_rt(s);
      EXPECT_EQ(dtppo_rt_step(&q, &r.agents[0], r.n_neighbors ? &r.agents[1] : nullptr, r.n_neighbors, b),
                DTPPO_RT_OK);
      for (int i = 0; i < 4; ++i) err = std::max(err, std::fabs(static_cast<double>(a[i]) - b[i]));
    }
  }
  return err;
}

TEST(Fixed, EveryVariantWithinTwoHundredthsOfFloat) {
  struct Case {
    const char* name;
    ModelConfig cfg;
  };
  std::vector<Case> cases = {
      {"dual_t_window", test::small_config(DTPPO_ENCODER_DUAL_T, 0)},
      {"dual_t_causal", test::small_config(DTPPO_ENCODER_DUAL_T, 1)},
      {"mlp", test::small_config(DTPPO_ENCODER_MLP, 0)},
      {"no_spatial_causal", test::small_config(DTPPO_ENCODER_NO_SPATIAL, 1)},
      {"gru_temporal", test::small_config(DTPPO_ENCODER_GRU_TEMPORAL, 0)},
  };
  ModelConfig mcu{};
  config_preset("mcu", &mcu);
  cases.push_back({"mcu_window", mcu});
  mcu.temporal_mode = 1;
  cases.push_back({"mcu_causal", mcu});
  for (const auto& c : cases) {
    const auto w = reference::random_weights(c.cfg, 100);
    std::vector<std::vector<reference::StepInput>> eps;
    for (std::uint32_t e = 0; e < 6; ++e)
      eps.push_back(reference::random_episode(c.cfg, c.cfg.window + 6, e % 5, 500 + e));
    const CalibData cd = calib_from(c.cfg, eps);
    ConvertOptions o;
    o.dtype = "fixed";
    o.calib = &cd;
    const ConvertResult r = convert_checkpoint(checkpoint(c.cfg, w), o);
    std::printf("== %s: blob %zu bytes (float32 %zu), arena %zu bytes\n%s", c.name, r.blob.size(),
                test::make_blob(c.cfg, w).size, dtppo_rt_arena_bytes_fixed(&c.cfg), r.report.c_str());
    EXPECT_LE(r.action_max_err, 0.02) << c.name << " (calibration inputs)";
    const double held = held_out_error(c.cfg, w, r.blob, 9000);
    std::printf("   held-out max abs action error %.4g\n", held);
    EXPECT_LE(held, 0.02) << c.name << " (held-out inputs)";
  }
}

// Weights with the properties that broke the version-2 numerics on trained
// policies (docs/RUNTIME.md, "Fixed point"): the decision, action and reward
// tokens' embeddings small (their rows' spread ~0.03 against obs tokens of
// several units, so each LayerNorm divides their rounding by ~0.03) and
// larger weight matrices (a network whose actions move with small
// perturbations). int8 weights and int16 streams gave 0.1 to 0.24 max abs
// action error on the trained `quick` checkpoints; the default conversion
// (int32 streams, own input scales for actions and rewards, int16 weights
// where the calibration error asks for them) must stay within 0.02.
reference::Weights trained_like(const ModelConfig& cfg, std::uint32_t seed) {
  auto w = reference::random_weights(cfg, seed);
  for (auto& [name, v] : w) {
    const bool small_token = name == "sp.dec" || name == "sp.pos" || name == "sp.exists" ||
                             name.rfind("sp.in_a.", 0) == 0 || name.rfind("sp.in_r.", 0) == 0;
    const bool matrix = name.find(".w") != std::string::npos && name.rfind("sp.in_", 0) != 0;
    for (double& x : v) x *= small_token ? 0.04 : (matrix ? 1.8 : 1.0);
  }
  return w;
}

TEST(Fixed, TrainedLikeWeightsWithinTwoHundredthsOfFloat) {
  ModelConfig cfg{};
  config_preset("mcu", &cfg);
  const auto w = trained_like(cfg, 41);
  std::vector<std::vector<reference::StepInput>> eps;
  for (std::uint32_t e = 0; e < 6; ++e)
    eps.push_back(reference::random_episode(cfg, cfg.window + 6, e % 5, 600 + e));
  const CalibData cd = calib_from(cfg, eps);
  ConvertOptions o;
  o.dtype = "fixed";
  o.calib = &cd;
  o.weights = "i8";
  o.allow_over_budget = true;  // measured for the printout only: int8 alone exceeds the 0.01 budget
  const ConvertResult r8 = convert_checkpoint(checkpoint(cfg, w), o);
  o.weights = "auto";
  o.allow_over_budget = false;
  const ConvertResult r = convert_checkpoint(checkpoint(cfg, w), o);
  std::printf("int8 weights: max abs action error %.4g (mean %.4g)\n== default (auto)\n%s", r8.action_max_err,
              r8.action_mean_err, r.report.c_str());
  EXPECT_LE(r.action_max_err, 0.02);
  const double held = held_out_error(cfg, w, r.blob, 9100);
  std::printf("   held-out max abs action error %.4g\n", held);
  EXPECT_LE(held, 0.02);
}

TEST(Fixed, IntegerApiEqualsFloatApiAndIsDeterministic) {
  const ModelConfig cfg = test::small_config(DTPPO_ENCODER_DUAL_T, 1);
  const auto w = reference::random_weights(cfg, 7);
  const auto ep = reference::random_episode(cfg, 2 * cfg.window, 3, 1);
  const CalibData cd = calib_from(cfg, {ep});
  ConvertOptions o;
  o.dtype = "fixed";
  o.calib = &cd;
  const auto r = convert_checkpoint(checkpoint(cfg, w), o);
  AlignedBlob qb = aligned_copy(r.blob.data(), r.blob.size());
  std::vector<std::uint8_t> arena(dtppo_rt_arena_bytes_fixed(&cfg) + 16);
  auto* ar = arena.data() + ((16u - (reinterpret_cast<std::uintptr_t>(arena.data()) & 15u)) & 15u);
  const dtppo_rt_feed feed = test::default_feed(cfg);
  dtppo_rt_ctx a, b;
  std::vector<std::uint8_t> arena2(arena.size());
  auto* ar2 = arena2.data() + ((16u - (reinterpret_cast<std::uintptr_t>(arena2.data()) & 15u)) & 15u);
  ASSERT_EQ(dtppo_rt_init(&a, qb.data(), qb.size, ar, arena.size() - 16, &feed), DTPPO_RT_OK);
  ASSERT_EQ(dtppo_rt_init(&b, qb.data(), qb.size, ar2, arena.size() - 16, &feed), DTPPO_RT_OK);
  auto q16 = [](double v) {
    return static_cast<std::int32_t>(std::lround(static_cast<float>(v) * 65536.0f));
  };
  for (const auto& s : ep) {
    auto f = test::to_rt(s);
    float fa[4];
    ASSERT_EQ(dtppo_rt_step(&a, &f.agents[0], &f.agents[1], f.n_neighbors, fa), DTPPO_RT_OK);
    std::vector<std::vector<std::int32_t>> obs;
    std::vector<dtppo_rt_agent_q16> qa;
    for (const auto& ag : s)
      if (ag.exists) {
        obs.emplace_back();
        for (double v : ag.obs) obs.back().push_back(q16(v));
      }
    std::size_t j = 0;
    for (const auto& ag : s) {
      if (!ag.exists) continue;
      dtppo_rt_agent_q16 x{};
      x.obs = obs[j++].data();
      for (int i = 0; i < 3; ++i) {
        x.rel_pos[i] = q16(ag.rel_pos[i]);
        x.rel_vel[i] = q16(ag.rel_vel[i]);
      }
      for (int i = 0; i < 4; ++i) x.prev_action[i] = q16(ag.prev_action[i]);
      x.prev_reward = q16(ag.prev_reward);
      qa.push_back(x);
    }
    std::int32_t qi[4];
    ASSERT_EQ(dtppo_rt_step_q16(&b, &qa[0], qa.size() > 1 ? &qa[1] : nullptr,
                                static_cast<std::uint32_t>(qa.size() - 1), qi),
              DTPPO_RT_OK);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(fa[i], static_cast<float>(qi[i]) / 65536.0f);
  }
  // a float32 blob refuses the integer API
  test::Runtime f(cfg, w);
  dtppo_rt_agent_q16 x{};
  std::int32_t out[4];
  EXPECT_EQ(dtppo_rt_step_q16(&f.ctx, &x, nullptr, 0, out), DTPPO_RT_E_UNSUPPORTED);
}

// Writes a fixed blob and Q16.16 inputs for runtime.fixed_bit_identical_aarch64
// (the host and the aarch64 build of fixed_replay must print the same actions).
TEST(Fixed, WritesReplayFixture) {
  ModelConfig cfg{};
  config_preset("mcu", &cfg);
  cfg.temporal_mode = DTPPO_TEMPORAL_CAUSAL;
  const auto w = reference::random_weights(cfg, 31);
  std::vector<std::vector<reference::StepInput>> eps;
  for (std::uint32_t e = 0; e < 3; ++e)
    eps.push_back(reference::random_episode(cfg, cfg.window + 10, e + 2, 70 + e));
  const CalibData cd = calib_from(cfg, eps);
  ConvertOptions o;
  o.dtype = "fixed";
  o.calib = &cd;
  const auto r = convert_checkpoint(checkpoint(cfg, w), o);
  const std::string dir = std::string(DTPPO_BIN_DIR) + "/../fixed_replay";
  ASSERT_EQ(std::system(("mkdir -p " + dir).c_str()), 0);
  write_file_atomic(dir + "/blob.bin", r.blob.data(), r.blob.size());
  std::vector<std::uint8_t> in;
  auto put = [&](std::int32_t v) {
    for (int i = 0; i < 4; ++i)
      in.push_back(static_cast<std::uint8_t>(static_cast<std::uint32_t>(v) >> (8 * i)));
  };
  auto q16 = [](double v) { return static_cast<std::int32_t>(std::lround(v * 65536.0)); };
  for (const auto& ep : eps)
    for (std::size_t t = 0; t < ep.size(); ++t) {
      put(t == 0 ? 1 : 0);
      std::int32_t n = 0;
      for (const auto& a : ep[t]) n += a.exists ? 1 : 0;
      put(n);
      for (const auto& a : ep[t]) {
        if (!a.exists) continue;
        for (double v : a.obs) put(q16(v));
        for (int i = 0; i < 3; ++i) put(q16(a.rel_pos[i]));
        for (int i = 0; i < 3; ++i) put(q16(a.rel_vel[i]));
        for (double v : a.prev_action) put(q16(v));
        put(q16(a.prev_reward));
      }
    }
  write_file_atomic(dir + "/inputs.bin", in.data(), in.size());
}

}  // namespace
}  // namespace dtppo::formats
