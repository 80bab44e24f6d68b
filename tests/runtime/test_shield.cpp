// dtppo_rt_shield, the range shield the drone flies (float, from a blob's shield tensors), against the
// simulator's (double, sim.shield.*) on the feature rows of real flights through a dense map: the two
// run the same definition (formats/range_shield.h), so the actions agree to float precision.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"
#include "sim/batched_env.h"
#include "sim/map_presets.h"
#include "sim/observation_layout.h"
#include "sim/range_shield.h"
#include "sim/velocity_action.h"

namespace {

using namespace dtppo;

// The shield's tolerances: face lines and circles (0 = off).
struct Tolerances {
  double face = 0, circle = 0;
};

sim::SimDef quick_flight(Tolerances tol = {}) {
  sim::SimDef d = sim::DefaultSimDef();
  d.shield.face_tolerance = tol.face;
  d.shield.circle_tolerance = tol.circle;
  d.flight.rates.ctrl_hz = 240;
  d.flight.rates.decision_hz = 6;
  d.flight.speed_limit = 1.0;
  d.flight.action_mapping = sim::ActionMapping::PerAxis;
  d.episode.max_seconds = 8;
  d.shield.enabled = true;
  return d;
}

// A blob of the mcu model (weights do not matter here) that asks for the sim's shield, with its first
// n_params shield parameters (8: written as before face_tolerance, 9: before circle_tolerance).
formats::AlignedBlob shield_blob(const sim::WorldModel& m, bool with_shield = true,
                                 std::size_t n_params = DTPPO_SHIELD_PARAMS) {
  formats::ModelConfig cfg{};
  EXPECT_TRUE(formats::config_preset("mcu", &cfg));
  EXPECT_EQ(static_cast<int>(cfg.obs_dim), m.obs_dim());
  formats::BlobContents bc;
  bc.config = cfg;
  bc.bundle = formats::BlobBundle{1u, 6000u, 1.0f, 1.0f, DTPPO_ACTION_MAPPING_PER_AXIS};
  bc.bundle.shield = with_shield ? DTPPO_SHIELD_RANGE : DTPPO_SHIELD_NONE;
  bc.arena_bytes = static_cast<std::uint32_t>(dtppo_rt_arena_bytes_for_config(&cfg));
  formats::for_each_tensor(cfg, [&](std::uint32_t, const formats::TensorSpec& s) {
    bc.tensors[s.name] =
        std::vector<float>(formats::spec_numel(s), std::string(s.name) == "norm.var" ? 1.0f : 0.0f);
  });
  const sim::RangeShieldDef& d = m.def().shield;
  if (!with_shield) {
    const auto bytes = formats::write_blob(bc);
    return formats::aligned_copy(bytes.data(), bytes.size());
  }
  bc.tensors[formats::kShieldParamsName] = {static_cast<float>(d.obstacle_margin),
                                            static_cast<float>(d.drone_margin),
                                            static_cast<float>(d.brake_accel),
                                            static_cast<float>(d.reaction_time),
                                            static_cast<float>(d.lag),
                                            static_cast<float>(d.passes),
                                            static_cast<float>(m.def().flight.drone.collision_radius),
                                            static_cast<float>(m.def().sensing.ray_range),
                                            static_cast<float>(d.face_tolerance),
                                            static_cast<float>(d.circle_tolerance)};
  bc.tensors[formats::kShieldParamsName].resize(n_params);
  std::vector<float> rays;
  for (const auto& r : m.ray_dirs())
    for (int a = 0; a < 3; ++a) rays.push_back(static_cast<float>(r[a]));
  bc.tensors[formats::kShieldRaysName] = rays;
  const auto bytes = formats::write_blob(bc);
  return formats::aligned_copy(bytes.data(), bytes.size());
}

// Blind flights at the goal through `map`, each decision's action filtered by the sim's shield (with
// `sim_tol`) and by the runtime's (a blob of `blob_tol` and its first n_params parameters); returns the
// worst difference and counts the decisions the sim's shield changed.
double worst_against_sim(const char* map, Tolerances sim_tol, Tolerances blob_tol, std::size_t n_params,
                         int* filtered, int* compared) {
  sim::MapDef md = sim::preset_map(map);
  md.drones = 4;
  sim::BatchedEnv env(quick_flight(sim_tol), {md}, /*auto_reset=*/false);
  env.reset();
  const sim::WorldModel& m = env.model(0);
  sim::BatchedEnv blob_env(quick_flight(blob_tol), {md}, /*auto_reset=*/false);
  formats::AlignedBlob blob = shield_blob(blob_env.model(0), true, n_params);
  size_t need = 0;
  EXPECT_EQ(dtppo_rt_arena_size(blob.data(), blob.size, &need), DTPPO_RT_OK);
  std::vector<unsigned char> arena(need + 16);
  void* a16 = arena.data() + ((16u - reinterpret_cast<uintptr_t>(arena.data()) % 16u) % 16u);
  dtppo_rt_ctx ctx;
  const dtppo_rt_feed feed{1u, static_cast<uint32_t>(m.obs_dim()), 4u, 6000u};
  if (dtppo_rt_init(&ctx, blob.data(), blob.size, a16, need, &feed) != DTPPO_RT_OK ||
      dtppo_rt_has_shield(&ctx) != 1) {
    ADD_FAILURE() << "the shield blob does not load";
    return 1e9;
  }

  const int n = m.drones(), fd = m.feature_dim(), sd = sim::slot_dim(m.rays());
  std::vector<double> act(static_cast<size_t>(n) * 4);
  double worst = 0;
  *filtered = *compared = 0;
  for (int step = 0; step < 48 && !env.episode_ended(0); ++step) {
    const sim::EnvData& d = env.data(0);
    for (int i = 0; i < n; ++i) {
      // Blind flight at the goal: the shield has work to do in a 50% map.
      const double* f = d.features.data() + static_cast<size_t>(i) * static_cast<size_t>(fd);
      const double* g = f + sim::kSlotObs + sim::kObsGoalRel;
      const double gn = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
      double* a = act.data() + 4 * i;
      for (int k = 0; k < 3; ++k) a[k] = gn > 0 ? g[k] / gn : 0;
      a[3] = 1;
      if (!d.drones[static_cast<size_t>(i)].active) continue;
      // The simulator's shield (what env_step does with sim.shield.enabled).
      const sim::FlightDef& fl = m.def().flight;
      const Eigen::Vector3d t = sim::target_velocity(a, fl.speed_limit, fl.action_mapping);
      double v[3] = {t[0], t[1], t[2]};
      sim::shield_velocity(m.def().shield, fl.drone.collision_radius, f, m.rays(),
                           m.ray_dirs().front().data(), m.def().sensing.ray_range, fl.speed_limit, v);
      double want[4];
      sim::velocity_to_action(Eigen::Vector3d(v[0], v[1], v[2]), fl.speed_limit, fl.action_mapping, want);
      // The runtime's, from float copies of the same feature row.
      std::vector<float> obs(f + sim::kSlotObs, f + sim::kSlotObs + m.obs_dim());
      dtppo_rt_agent self{};
      self.obs = obs.data();
      dtppo_rt_agent nb[4] = {};
      uint32_t k = 0;
      for (int j = 1; j <= sim::kNeighbours; ++j) {
        const double* s = f + j * sd;
        if (s[sim::kSlotExists] <= 0) continue;
        for (int c = 0; c < 3; ++c) {
          nb[k].rel_pos[c] = static_cast<float>(s[sim::kSlotRelPos + c]);
          nb[k].rel_vel[c] = static_cast<float>(s[sim::kSlotRelVel + c]);
        }
        nb[k].obs = obs.data();  // unused by the shield
        ++k;
      }
      float got[4] = {static_cast<float>(a[0]), static_cast<float>(a[1]), static_cast<float>(a[2]),
                      static_cast<float>(a[3])};
      EXPECT_EQ(dtppo_rt_shield(&ctx, &self, k ? nb : nullptr, k, got), DTPPO_RT_OK);
      for (int c = 0; c < 4; ++c) worst = std::fmax(worst, std::fabs(got[c] - want[c]));
      if (std::fabs(want[0] - a[0]) + std::fabs(want[1] - a[1]) + std::fabs(want[2] - a[2]) > 0.05)
        ++*filtered;
      ++*compared;
    }
    env.step(act.data());
  }
  std::cout << map << ": " << *compared << " decisions, " << *filtered
            << " filtered, worst |action difference| " << worst << "\n";
  return worst;
}

TEST(RuntimeShield, FiltersActionsAsTheSimulatorDoesOnFlightsThroughADenseMap) {
  for (const char* map : {"II-50", "I-50"}) {
    for (const Tolerances tol : {Tolerances{0, 0}, Tolerances{0.001, 0}, Tolerances{0.001, 0.001}}) {
      int filtered = 0, compared = 0;
      const double worst = worst_against_sim(map, tol, tol, DTPPO_SHIELD_PARAMS, &filtered, &compared);
      EXPECT_GT(filtered, 20) << map << ": the flights never came near anything: the comparison says little";
      // measured 2.1e-7: float against double
      EXPECT_LE(worst, 1e-6) << map << " face_tolerance " << tol.face << " circle_tolerance " << tol.circle;
    }
  }
}

TEST(RuntimeShield, ABlobOfEightParametersFliesWithoutFaceLines) {
  int filtered = 0, compared = 0;
  // Written before face_tolerance: flies as face_tolerance 0 ...
  EXPECT_LE(worst_against_sim("I-50", {0, 0}, {0, 0}, DTPPO_SHIELD_PARAMS_V1, &filtered, &compared), 1e-6);
  // ... which differs from the face lines on the same flights (else the line above says nothing).
  EXPECT_GT(worst_against_sim("I-50", {0.001, 0}, {0, 0}, DTPPO_SHIELD_PARAMS_V1, &filtered, &compared),
            0.05);
}

TEST(RuntimeShield, ABlobOfNineParametersFliesWithoutCircles) {
  int filtered = 0, compared = 0;
  // Written before circle_tolerance: flies its face lines, without circles ...
  EXPECT_LE(
      worst_against_sim("II-50", {0.001, 0}, {0.001, 0.001}, DTPPO_SHIELD_PARAMS_V2, &filtered, &compared),
      1e-6);
  // ... which differs from the circles on the same flights.
  EXPECT_GT(worst_against_sim("II-50", {0.001, 0.001}, {0.001, 0.001}, DTPPO_SHIELD_PARAMS_V2, &filtered,
                              &compared),
            0.05);
}

TEST(RuntimeShield, NonFiniteInputStopsTheDroneAndABlobWithoutAShieldLeavesTheActionAlone) {
  sim::MapDef md = sim::preset_map("I-10");
  md.drones = 1;
  sim::BatchedEnv env(quick_flight(), {md}, /*auto_reset=*/false);
  env.reset();
  formats::AlignedBlob blob = shield_blob(env.model(0));
  size_t need = 0;
  ASSERT_EQ(dtppo_rt_arena_size(blob.data(), blob.size, &need), DTPPO_RT_OK);
  std::vector<unsigned char> arena(need + 16);
  void* a16 = arena.data() + ((16u - reinterpret_cast<uintptr_t>(arena.data()) % 16u) % 16u);
  dtppo_rt_ctx ctx;
  const dtppo_rt_feed feed{1u, static_cast<uint32_t>(env.model(0).obs_dim()), 4u, 6000u};
  ASSERT_EQ(dtppo_rt_init(&ctx, blob.data(), blob.size, a16, need, &feed), DTPPO_RT_OK);
  std::vector<float> obs(static_cast<size_t>(env.model(0).obs_dim()), 2.0f);
  obs[DTPPO_OBS_VEL] = NAN;
  dtppo_rt_agent self{};
  self.obs = obs.data();
  float a[4] = {0.5f, 0, 0, 1};
  EXPECT_EQ(dtppo_rt_shield(&ctx, &self, nullptr, 0, a), DTPPO_RT_E_NONFINITE);
  EXPECT_EQ(a[0], 0.0f);
  EXPECT_EQ(dtppo_rt_shield(&ctx, nullptr, nullptr, 0, a), DTPPO_RT_E_NULL);
  EXPECT_EQ(dtppo_rt_shield(&ctx, &self, nullptr, 1, a), DTPPO_RT_E_NULL);
  // Open space (every ray reads its range 2 m, standing still): the command flies as it is.
  obs[DTPPO_OBS_VEL] = 0;
  float b[4] = {0.5f, -0.25f, 0.1f, 0.3f};
  ASSERT_EQ(dtppo_rt_shield(&ctx, &self, nullptr, 0, b), DTPPO_RT_OK);
  EXPECT_NEAR(b[0], 0.5f, 1e-6);
  EXPECT_NEAR(b[1], -0.25f, 1e-6);
  EXPECT_NEAR(b[2], 0.1f, 1e-6);

  // A blob trained without the shield: nothing to filter, whatever the inputs.
  formats::AlignedBlob plain = shield_blob(env.model(0), /*with_shield=*/false);
  dtppo_rt_ctx pc;
  ASSERT_EQ(dtppo_rt_init(&pc, plain.data(), plain.size, a16, need, &feed), DTPPO_RT_OK);
  EXPECT_EQ(dtppo_rt_has_shield(&pc), 0);
  obs[DTPPO_OBS_VEL] = NAN;
  float c[4] = {0.5f, -0.25f, 0.1f, 0.3f};
  EXPECT_EQ(dtppo_rt_shield(&pc, &self, nullptr, 0, c), DTPPO_RT_OK);
  EXPECT_EQ(c[0], 0.5f);
  EXPECT_EQ(c[3], 0.3f);
}

}  // namespace
