// The C API contract of dtppo_rt.h: init failures (arena size reported, bundle
// mismatch, alignment, bad blob), NaN/Inf input -> error + zero action with the
// temporal state untouched, reset, velocity mapping, neighbour count.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>

#include "rt_test_util.h"

namespace dtppo::test {
namespace {

struct Fixture {
  formats::ModelConfig cfg = small_config(DTPPO_ENCODER_DUAL_T, DTPPO_TEMPORAL_WINDOW);
  reference::Weights w = reference::random_weights(cfg, 3);
  formats::AlignedBlob blob = make_blob(cfg, w);
  std::size_t need = dtppo_rt_arena_bytes_for_config(&cfg);
  std::vector<std::uint8_t> storage = std::vector<std::uint8_t>(need + 64);
  std::uint8_t* arena =
      storage.data() + ((16u - (reinterpret_cast<std::uintptr_t>(storage.data()) & 15u)) & 15u);
  dtppo_rt_feed feed = default_feed(cfg);
};

TEST(Api, InitReportsRequiredArenaSize) {
  Fixture f;
  dtppo_rt_ctx ctx;
  size_t q = 0;
  ASSERT_EQ(dtppo_rt_arena_size(f.blob.data(), f.blob.size, &q), DTPPO_RT_OK);
  EXPECT_EQ(q, f.need);
  EXPECT_EQ(dtppo_rt_init(&ctx, f.blob.data(), f.blob.size, f.arena, f.need - 1, &f.feed),
            DTPPO_RT_E_ARENA_SMALL);
  EXPECT_EQ(dtppo_rt_required_arena(&ctx), f.need);
  EXPECT_EQ(dtppo_rt_init(&ctx, f.blob.data(), f.blob.size, nullptr, 0, &f.feed), DTPPO_RT_E_NULL);
  EXPECT_EQ(dtppo_rt_init(&ctx, f.blob.data(), f.blob.size, f.arena + 4, f.need, &f.feed),
            DTPPO_RT_E_ARENA_ALIGN);
  float a[4] = {1, 1, 1, 1};
  std::vector<float> obs(f.cfg.obs_dim, 0.0f);
  dtppo_rt_agent self{obs.data(), {0, 0, 0}, {0, 0, 0}, {0, 0, 0, 0}, 0};
  EXPECT_EQ(dtppo_rt_step(&ctx, &self, nullptr, 0, a), DTPPO_RT_E_NOT_INIT);
  EXPECT_EQ(a[0], 0.0f);
  EXPECT_EQ(dtppo_rt_init(&ctx, f.blob.data(), f.blob.size, f.arena, f.need, &f.feed), DTPPO_RT_OK);
  EXPECT_EQ(dtppo_rt_steps(&ctx), 0u);
  std::printf("arena bytes for the small test config: %zu\n", f.need);
}

TEST(Api, BadBlobIsReportedWithItsFormatError) {
  Fixture f;
  dtppo_rt_ctx ctx;
  f.blob.data()[0] = 'X';
  EXPECT_EQ(dtppo_rt_init(&ctx, f.blob.data(), f.blob.size, f.arena, f.need, &f.feed), DTPPO_RT_E_BLOB);
  EXPECT_EQ(dtppo_rt_blob_error(&ctx), DTPPO_FMT_E_MAGIC);
  f.blob.data()[0] = 'D';
  f.blob.data()[f.blob.size - 1] ^= 0x55;
  EXPECT_EQ(dtppo_rt_init(&ctx, f.blob.data(), f.blob.size, f.arena, f.need, &f.feed), DTPPO_RT_E_BLOB);
  EXPECT_EQ(dtppo_rt_blob_error(&ctx), DTPPO_FMT_E_CRC);
  EXPECT_EQ(dtppo_rt_init(&ctx, nullptr, 0, f.arena, f.need, &f.feed), DTPPO_RT_E_NULL);
  EXPECT_EQ(dtppo_rt_init(nullptr, f.blob.data(), f.blob.size, f.arena, f.need, &f.feed), DTPPO_RT_E_NULL);
}

TEST(Api, RefusesABundleThatDoesNotMatchTheFeed) {
  Fixture f;
  dtppo_rt_ctx ctx;
  auto expect_mismatch = [&](dtppo_rt_feed feed) {
    EXPECT_EQ(dtppo_rt_init(&ctx, f.blob.data(), f.blob.size, f.arena, f.need, &feed),
              DTPPO_RT_E_BUNDLE_MISMATCH);
  };
  dtppo_rt_feed g = f.feed;
  g.obs_layout_version = 2;
  expect_mismatch(g);
  g = f.feed;
  g.obs_dim = f.cfg.obs_dim - 1;
  expect_mismatch(g);
  g = f.feed;
  g.max_neighbors = f.cfg.n_neighbors + 1;
  expect_mismatch(g);
  g = f.feed;
  g.decision_mhz = 30000;
  expect_mismatch(g);
  g = f.feed;
  g.max_neighbors = 2;  // feeding fewer slots than the model has is fine
  EXPECT_EQ(dtppo_rt_init(&ctx, f.blob.data(), f.blob.size, f.arena, f.need, &g), DTPPO_RT_OK);
}

TEST(Api, NonFiniteInputGivesSafeActionAndLeavesStateAlone) {
  Fixture f;
  const auto ep = reference::random_episode(f.cfg, 12, 3, 9);
  Runtime clean(f.cfg, f.w), dirty(f.cfg, f.w);
  ASSERT_EQ(clean.init_rc, DTPPO_RT_OK);
  ASSERT_EQ(dirty.init_rc, DTPPO_RT_OK);
  const float bad_values[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                              -std::numeric_limits<float>::infinity()};
  int field = 0;
  for (std::size_t t = 0; t < ep.size(); ++t) {
    float a[4], b[4];
    ASSERT_EQ(clean.step(ep[t], a), DTPPO_RT_OK);
    // a poisoned copy of this step first: refused with the zero action
    RtStep s = to_rt(ep[t]);
    auto poisoned = s.obs;
    const float bad = bad_values[t % 3];
    switch (field++ % 6) {
      case 0: poisoned[0][5] = bad; break;
      case 1: s.agents[0].prev_reward = bad; break;
      case 2: s.agents[0].prev_action[2] = bad; break;
      case 3: s.agents[1].rel_pos[1] = bad; break;
      case 4: s.agents[2].rel_vel[0] = bad; break;
      default: poisoned[3][f.cfg.obs_dim - 1] = bad; break;
    }
    for (std::size_t k = 0; k < s.agents.size(); ++k) s.agents[k].obs = poisoned[k].data();
    float z[4] = {7, 7, 7, 7};
    EXPECT_EQ(dtppo_rt_step(&dirty.ctx, &s.agents[0], &s.agents[1], s.n_neighbors, z), DTPPO_RT_E_NONFINITE);
    for (float v : z) EXPECT_EQ(v, 0.0f);
    ASSERT_EQ(dirty.step(ep[t], b), DTPPO_RT_OK);
    for (int i = 0; i < 4; ++i) EXPECT_EQ(a[i], b[i]) << "step " << t;
  }
  EXPECT_EQ(dtppo_rt_steps(&dirty.ctx), ep.size());
}

TEST(Api, ResetRestartsTheEpisodeExactly) {
  Fixture f;
  Runtime rt(f.cfg, f.w);
  ASSERT_EQ(rt.init_rc, DTPPO_RT_OK);
  const auto ep = reference::random_episode(f.cfg, 15, 4, 21);
  std::vector<std::array<float, 4>> first, second;
  for (const auto& s : ep) {
    float a[4];
    ASSERT_EQ(rt.step(s, a), DTPPO_RT_OK);
    first.push_back({a[0], a[1], a[2], a[3]});
  }
  ASSERT_EQ(dtppo_rt_reset(&rt.ctx), DTPPO_RT_OK);
  EXPECT_EQ(dtppo_rt_steps(&rt.ctx), 0u);
  for (const auto& s : ep) {
    float a[4];
    ASSERT_EQ(rt.step(s, a), DTPPO_RT_OK);
    second.push_back({a[0], a[1], a[2], a[3]});
  }
  EXPECT_EQ(first, second);
}

TEST(Api, NeighbourCountAndNullChecks) {
  Fixture f;
  Runtime rt(f.cfg, f.w);
  ASSERT_EQ(rt.init_rc, DTPPO_RT_OK);
  std::vector<float> obs(f.cfg.obs_dim, 0.5f);
  dtppo_rt_agent ag[6];
  for (auto& a : ag) a = dtppo_rt_agent{obs.data(), {1, 0, 0}, {0, 0, 0}, {0, 0, 0, 0}, 0};
  float act[4];
  EXPECT_EQ(dtppo_rt_step(&rt.ctx, &ag[0], &ag[1], f.cfg.n_neighbors + 1, act), DTPPO_RT_E_NEIGHBORS);
  EXPECT_EQ(dtppo_rt_step(&rt.ctx, &ag[0], nullptr, 2, act), DTPPO_RT_E_NULL);
  EXPECT_EQ(dtppo_rt_step(&rt.ctx, nullptr, nullptr, 0, act), DTPPO_RT_E_NULL);
  ag[2].obs = nullptr;
  EXPECT_EQ(dtppo_rt_step(&rt.ctx, &ag[0], &ag[1], 3, act), DTPPO_RT_E_NULL);
  EXPECT_EQ(dtppo_rt_step(&rt.ctx, &ag[0], &ag[1], 1, act), DTPPO_RT_OK);
  EXPECT_EQ(dtppo_rt_step(&rt.ctx, &ag[0], nullptr, 0, act), DTPPO_RT_OK);
  EXPECT_EQ(dtppo_rt_steps(&rt.ctx), 2u);
}

TEST(Api, VelocityMappingUsesTheBundleSpeedLimit) {
  Fixture f;
  Runtime rt(f.cfg, f.w);
  ASSERT_EQ(rt.init_rc, DTPPO_RT_OK);
  const float a[4] = {3, 0, 4, -0.5f};
  float v[3];
  ASSERT_EQ(dtppo_rt_velocity(&rt.ctx, a, v), DTPPO_RT_OK);
  EXPECT_NEAR(v[0], 0.25f * 0.5f * 0.6f, 1e-7);
  EXPECT_NEAR(v[1], 0.0f, 1e-7);
  EXPECT_NEAR(v[2], 0.25f * 0.5f * 0.8f, 1e-7);
  const float zero[4] = {0, 0, 0, 1};
  ASSERT_EQ(dtppo_rt_velocity(&rt.ctx, zero, v), DTPPO_RT_OK);
  EXPECT_EQ(v[0], 0.0f);
  EXPECT_EQ(v[2], 0.0f);
}

TEST(Api, VelocityMappingPerAxisIsLinearAndCapped) {
  Fixture f;
  Runtime rt(f.cfg, f.w, DTPPO_ACTION_MAPPING_PER_AXIS);
  ASSERT_EQ(rt.init_rc, DTPPO_RT_OK);
  float v[3];
  const float inside[4] = {0.3f, -0.4f, 0.0f, -1.0f};  // |a[0:3]| = 0.5; a3 is not used
  ASSERT_EQ(dtppo_rt_velocity(&rt.ctx, inside, v), DTPPO_RT_OK);
  EXPECT_NEAR(v[0], 0.25f * 0.3f, 1e-7);
  EXPECT_NEAR(v[1], -0.25f * 0.4f, 1e-7);
  EXPECT_EQ(v[2], 0.0f);
  const float outside[4] = {3, 0, 4, 0};  // |a[0:3]| = 5: capped at the speed limit
  ASSERT_EQ(dtppo_rt_velocity(&rt.ctx, outside, v), DTPPO_RT_OK);
  EXPECT_NEAR(v[0], 0.25f * 0.6f, 1e-7);
  EXPECT_NEAR(v[2], 0.25f * 0.8f, 1e-7);
}

TEST(Api, ErrorStrings) {
  for (int e = 0; e < DTPPO_RT_ERROR_COUNT; ++e) {
    EXPECT_STRNE(dtppo_rt_strerror(e), "runtime: unknown error");
    for (int g = 0; g < e; ++g) EXPECT_STRNE(dtppo_rt_strerror(e), dtppo_rt_strerror(g));
  }
  EXPECT_STREQ(dtppo_rt_strerror(-1), "runtime: unknown error");
  EXPECT_EQ(dtppo_rt_abi_version(), DTPPO_RT_ABI_VERSION);
}

}  // namespace
}  // namespace dtppo::test
