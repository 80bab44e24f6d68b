// The multi-drone env: layouts, observations, neighbours, rewards, flags, bounce.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/batched_env.h"
#include "sim/env_step.h"
#include "sim/map_generator.h"
#include "sim/map_presets.h"
#include "sim/observation_layout.h"

namespace dtppo::sim {
namespace {

Map open_map(int drones) {
  MapDef md = DefaultMapDef();
  md.density_pct = 0;
  md.drones = drones;
  return generate_map(md);
}

TEST(simEnv, LayoutIsVersion1With91Observations) {
  EXPECT_EQ(kObsLayoutVersion, 1);
  EXPECT_EQ(obs_dim(18), 91);
  const ObsLayout l = obs_layout(18);
  EXPECT_EQ(l.dim, 91);
  int end = 0;
  for (const auto& f : l.fields) {
    EXPECT_EQ(f.offset, end) << f.name;
    end = f.offset + f.size;
  }
  EXPECT_EQ(end, 91);
  EXPECT_EQ(slot_dim(18), 1 + 3 + 3 + 91 + 4 + 1);
  EXPECT_EQ(feature_dim(18), 5 * slot_dim(18));
  const WorldModel m(DefaultSimDef(), open_map(2));
  EXPECT_EQ(m.obs_dim(), 91);
  EXPECT_EQ(m.feature_dim(), feature_dim(18));
}

TEST(simEnv, ObservationFieldsAndActionHistory) {
  const WorldModel m(DefaultSimDef(), open_map(2));
  EnvData d = make_env_data(m);
  const double* o = d.obs.data();
  for (int k = 0; k < 3; ++k)
    EXPECT_DOUBLE_EQ(o[kObsGoalRel + k], m.map().goals[0][k] - m.map().starts[0][k]);
  EXPECT_DOUBLE_EQ(o[kObsAltitude], m.map().starts[0][2]);
  for (int k = 0; k < 60; ++k) EXPECT_EQ(o[kObsActionHistory + k], 0.0);
  // Ray 0 points along +x: in an empty arena it sees the wall or nothing (2 m).
  EXPECT_DOUBLE_EQ(o[kObsRangeScan], std::min(2.0, 10.0 - m.map().starts[0][0]));
  EXPECT_DOUBLE_EQ(o[kObsRangeScan + 17], std::min(2.0, m.map().starts[0][2]));  // down
  double a[8] = {0.1, 0.2, 0.3, 0.4, -5, 0, 0, 1};
  env_step(m, d, a);
  const double* h = d.obs.data() + kObsActionHistory + 14 * 4;  // newest last
  EXPECT_DOUBLE_EQ(h[0], 0.1);
  EXPECT_DOUBLE_EQ(h[3], 0.4);
  EXPECT_DOUBLE_EQ(d.obs[91 + kObsActionHistory + 14 * 4], -1.0);  // clipped to [-1, 1]
  double b[8] = {1, 0, 0, 1, 1, 0, 0, 1};
  env_step(m, d, b);
  h = d.obs.data() + kObsActionHistory + 13 * 4;
  EXPECT_DOUBLE_EQ(h[0], 0.1);  // the previous action moved one slot older
  EXPECT_DOUBLE_EQ(h[4], 1.0);
}

TEST(simEnv, NeighboursAreNearestFirstWithinRange) {
  SimDef def = DefaultSimDef();
  def.sensing.neighbour_range = 3.0;
  const WorldModel m(def, open_map(8));
  EnvData d = make_env_data(m);
  const int fd = m.feature_dim(), sd = slot_dim(18);
  for (int i = 0; i < 8; ++i) {
    const double* f = d.features.data() + i * fd;
    EXPECT_EQ(f[kSlotExists], 1.0);
    for (int k = 0; k < 91; ++k) ASSERT_EQ(f[kSlotObs + k], d.obs[static_cast<size_t>(i * 91 + k)]);
    double last = 0;
    int expected = 0;
    for (int j = 0; j < 8; ++j)
      if (j != i &&
          (m.map().starts[static_cast<size_t>(j)] - m.map().starts[static_cast<size_t>(i)]).norm() <= 3.0)
        ++expected;
    for (int s = 1; s <= 4; ++s) {
      const double* slot = f + s * sd;
      if (s > expected) {
        for (int k = 0; k < sd; ++k) ASSERT_EQ(slot[k], 0.0) << "absent neighbour slots are zero";
        continue;
      }
      EXPECT_EQ(slot[kSlotExists], 1.0);
      const double dist = Eigen::Vector3d(slot[1], slot[2], slot[3]).norm();
      EXPECT_LE(dist, 3.0);
      EXPECT_GE(dist, last);
      last = dist;
    }
  }
}

TEST(simEnv, RewardMatchesTheFormula) {
  const WorldModel m(DefaultSimDef(), open_map(1));
  EnvData d = make_env_data(m);
  const double d0 = (m.map().goals[0] - m.map().starts[0]).norm();
  double a[4] = {0, 0, 0, 0};
  env_step(m, d, a);
  const double d1 = (m.map().goals[0] - d.drones[0].state.pos).norm();
  const double r_trans = (d0 - d1) + std::max(0.0, 2 - d1 * d1);
  EXPECT_DOUBLE_EQ(d.r_trans[0], r_trans);
  EXPECT_EQ(d.r_col[0], 0.0);
  EXPECT_EQ(d.r_free[0], 0.04);  // empty arena, start far from the walls
  EXPECT_DOUBLE_EQ(d.reward[0], 0.45 * r_trans + 0.25 * 0.04);
}

TEST(simEnv, ArrivalTerminatesAndTimeLimitTruncates) {
  SimDef def = DefaultSimDef();
  def.episode.on_arrival = ArrivalResponse::Terminate;
  def.episode.max_seconds = 0.5;  // 24 decision steps
  const WorldModel m(def, open_map(2));
  EnvData d = make_env_data(m);
  d.drones[0].state.pos = m.map().goals[0] + Eigen::Vector3d(0.1, 0, 0);  // inside the goal radius
  double a[8] = {0};
  env_step(m, d, a);
  EXPECT_EQ(d.terminated[0], 1);
  EXPECT_EQ(d.truncated[0], 0);
  EXPECT_TRUE(d.drones[0].stats.success);
  EXPECT_FALSE(d.drones[0].active);
  EXPECT_FALSE(d.done);
  int steps = 1;
  while (!d.done) {
    env_step(m, d, a);
    ++steps;
    EXPECT_EQ(d.terminated[0], 0);
  }
  EXPECT_EQ(steps, 24);
  EXPECT_EQ(d.truncated[1], 1);
  EXPECT_EQ(d.terminated[1], 0);
  EXPECT_TRUE(d.metrics.truncated);
  EXPECT_DOUBLE_EQ(d.metrics.success_rate, 0.5);
  EXPECT_NEAR(d.metrics.mean_time_to_goal, 1.0 / 48, 1e-15);
}

TEST(simEnv, HoverArrivalKeepsFlyingAndEndsWhenAllArrived) {
  SimDef def = DefaultSimDef();   // on_arrival = Hover
  def.episode.max_seconds = 0.5;  // 24 decision steps
  const WorldModel m(def, open_map(2));
  EnvData d = make_env_data(m);
  d.drones[0].state.pos = m.map().goals[0] + Eigen::Vector3d(0.1, 0, 0);  // inside the goal radius
  double a[8] = {0};
  env_step(m, d, a);
  EXPECT_EQ(d.terminated[0], 0);
  EXPECT_EQ(d.truncated[0], 0);
  EXPECT_TRUE(d.drones[0].stats.success);
  EXPECT_TRUE(d.drones[0].active);  // still flying, still an obstacle for the others
  EXPECT_GT(d.r_trans[0], 1.9);     // and still earning the near-goal term
  EXPECT_FALSE(d.done);
  // Drone 1 arrives too: nobody is en route any more, the episode ends, both are truncated (bootstrap).
  d.drones[1].state.pos = m.map().goals[1] + Eigen::Vector3d(0, 0.1, 0);
  env_step(m, d, a);
  EXPECT_TRUE(d.done);
  EXPECT_EQ(d.truncated[0], 1);
  EXPECT_EQ(d.truncated[1], 1);
  EXPECT_EQ(d.terminated[0] + d.terminated[1], 0);
  EXPECT_DOUBLE_EQ(d.metrics.success_rate, 1.0);
  EXPECT_NEAR(d.metrics.mean_time_to_goal, (1.0 / 48 + 2.0 / 48) / 2, 1e-12);
}

TEST(simEnv, BounceKeepsDronesOutOfObstaclesAndCountsContacts) {
  SimDef def = DefaultSimDef();
  const WorldModel m(def, generate_map(preset_map("III-50")));
  EnvData d = make_env_data(m);
  std::vector<double> a(static_cast<size_t>(4 * m.drones()));
  int contacts = 0;
  for (int t = 0; t < 480; ++t) {
    for (int i = 0; i < m.drones(); ++i) {  // straight at the goal, full speed
      const Eigen::Vector3d g =
          m.map().goals[static_cast<size_t>(i)] - d.drones[static_cast<size_t>(i)].state.pos;
      for (int k = 0; k < 3; ++k) a[static_cast<size_t>(4 * i + k)] = g[k];
      a[static_cast<size_t>(4 * i + 3)] = 1;
    }
    env_step(m, d, a.data());
    for (int i = 0; i < m.drones(); ++i) {
      contacts += d.collided[static_cast<size_t>(i)];
      double sd = 1e9;
      for (const auto& o : m.map().obstacles)
        sd = std::min(sd, signed_distance(o, d.drones[static_cast<size_t>(i)].state.pos));
      EXPECT_GT(sd, 0.0) << "drone " << i << " centre inside an obstacle at step " << t;
    }
    if (d.done) break;
  }
  EXPECT_GT(contacts, 0);
}

TEST(simEnv, TerminateResponseEndsTheDroneOnContact) {
  SimDef def = DefaultSimDef();
  def.episode.response = CollisionResponse::Terminate;
  const WorldModel m(def, open_map(1));
  EnvData d = make_env_data(m);
  d.drones[0].state.pos[2] = 0.05;  // touching the floor
  double a[4] = {0};
  env_step(m, d, a);
  EXPECT_EQ(d.collided[0], 1);
  EXPECT_EQ(d.terminated[0], 1);
  EXPECT_EQ(d.r_col[0], -1.0);
  EXPECT_TRUE(d.done);
}

// The crash metrics say what was hit: a drone that touches the floor crashed into the arena, two drones
// flown into each other crashed into a drone, and a drone flying on in open air did not crash.
TEST(simEnv, CrashCauseSplitsObstacleFromDrone) {
  SimDef def = DefaultSimDef();
  def.episode.response = CollisionResponse::Terminate;
  const WorldModel m(def, open_map(3));
  EnvData d = make_env_data(m);
  const Eigen::Vector3d mid(5.0, 5.0, 1.5);
  d.drones[0].state.pos = mid + Eigen::Vector3d(-0.05, 0, 0);
  d.drones[1].state.pos = mid + Eigen::Vector3d(0.05, 0, 0);  // 0.1 m apart: the 0.06 m spheres overlap
  d.drones[2].state.pos[2] = 0.05;                            // touching the floor
  std::vector<double> a(12, 0.0);
  env_step(m, d, a.data());
  EXPECT_EQ(d.drone_contact[0], 1);
  EXPECT_EQ(d.drone_contact[1], 1);
  EXPECT_EQ(d.drone_contact[2], 0);
  EXPECT_EQ(d.collided[2], 1);
  ASSERT_TRUE(d.done);
  EXPECT_TRUE(d.drones[0].stats.crashed_into_drone);
  EXPECT_FALSE(d.drones[2].stats.crashed_into_drone);
  EXPECT_DOUBLE_EQ(d.metrics.crash_rate, 1.0);
  EXPECT_DOUBLE_EQ(d.metrics.crash_drone_rate, 2.0 / 3.0);
}

TEST(simEnv, BadSimDefinitionsAreClearErrors) {
  SimDef def = DefaultSimDef();
  def.flight.rates.ctrl_hz = 100;  // does not divide 240
  EXPECT_THROW(WorldModel(def, open_map(1)), std::invalid_argument);
  def = DefaultSimDef();
  def.flight.rates.decision_hz = 50;
  try {
    WorldModel w(def, open_map(1));
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("sim.decision_hz"), std::string::npos);
  }
  def = DefaultSimDef();
  def.flight.speed_limit = -1;
  EXPECT_THROW(WorldModel(def, open_map(1)), std::invalid_argument);
}

TEST(simEnv, BatchedAutoResetKeepsFinalFeatures) {
  SimDef def = DefaultSimDef();
  def.episode.max_seconds = 0.25;  // 12 steps
  MapDef a = preset_map("I-10"), b = preset_map("II-25");
  a.drones = 3;
  b.drones = 5;
  BatchedEnv env(def, {a, b});
  EXPECT_EQ(env.total_drones(), 8);
  EXPECT_EQ(env.drone_offset(1), 3);
  std::vector<double> act(8 * 4, 0.0);
  for (int i = 0; i < 8; ++i) act[static_cast<size_t>(4 * i)] = act[static_cast<size_t>(4 * i + 3)] = 1.0;
  for (int t = 0; t < 12; ++t) env.step(act.data());
  EXPECT_TRUE(env.episode_ended(0));
  EXPECT_EQ(env.truncated()[0], 1);
  EXPECT_EQ(env.episode_metrics(1).steps, 12);
  EXPECT_EQ(env.data(0).step, 0);  // auto-reset
  // After the reset, obs are the first observation of the new episode again.
  const Eigen::Vector3d g = env.model(0).map().goals[0] - env.model(0).map().starts[0];
  EXPECT_DOUBLE_EQ(env.obs()[0], g[0]);
  EXPECT_NE(env.final_features()[kSlotObs], env.features()[kSlotObs]);
}

}  // namespace
}  // namespace dtppo::sim

namespace dtppo::sim {
namespace {

TEST(simEnv, NanActionsAreNoCommand) {
  const WorldModel m(DefaultSimDef(), open_map(1));
  EnvData d = make_env_data(m);
  const double a[4] = {std::nan(""), 1, 0, std::nan("")};
  env_step(m, d, a);
  EXPECT_EQ(d.drones[0].prev_action[0], 0.0);
  EXPECT_EQ(d.drones[0].prev_action[3], 0.0);
  for (int k = 0; k < 3; ++k) EXPECT_TRUE(std::isfinite(d.drones[0].state.pos[k]));
}

}  // namespace
}  // namespace dtppo::sim

namespace dtppo::sim {
namespace {

TEST(simEnv, RandomStartsAreSeededDistinctAndFromTheSlots) {
  SimDef def = DefaultSimDef();
  def.episode.random_starts = true;
  const WorldModel m(def, generate_map(preset_map("II-25")));
  EnvData a = make_env_data(m), b = make_env_data(m);
  env_reset(m, a, 11);
  env_reset(m, b, 11);
  for (int i = 0; i < m.drones(); ++i)
    EXPECT_EQ(a.starts[static_cast<size_t>(i)], b.starts[static_cast<size_t>(i)]);
  env_reset(m, b, 12);
  int moved = 0;
  for (int i = 0; i < m.drones(); ++i)
    moved += a.starts[static_cast<size_t>(i)] != b.starts[static_cast<size_t>(i)];
  EXPECT_GT(moved, 0);
  for (int i = 0; i < m.drones(); ++i) {
    const auto u = static_cast<size_t>(i);
    EXPECT_EQ(a.drones[u].state.pos, a.starts[u]);
    EXPECT_DOUBLE_EQ(a.obs[u * 91 + 0], a.goals[u][0] - a.starts[u][0]);
    bool found = false;
    for (size_t s = 0; s < m.map().slot_starts.size(); ++s)
      found = found || (m.map().slot_starts[s] == a.starts[u] && m.map().slot_goals[s] == a.goals[u]);
    EXPECT_TRUE(found);
    for (size_t j = 0; j < u; ++j) EXPECT_GE((a.starts[u] - a.starts[j]).norm(), 0.2);
  }
}

}  // namespace
}  // namespace dtppo::sim

namespace dtppo::sim {
namespace {

TEST(simEnv, GymPybulletDronesRateProfileFlies) {
  SimDef def = DefaultSimDef();
  def.flight.rates = GymPybulletDronesRates();  // 240 / 48 / 48: 5 sub-steps per control step
  def.episode.max_seconds = 2;
  BatchedEnv env(def, {preset_map("III-50")});
  std::vector<double> a(static_cast<size_t>(4 * env.total_drones()), 0.0);
  for (int i = 0; i < env.total_drones(); ++i)
    a[static_cast<size_t>(4 * i)] = a[static_cast<size_t>(4 * i + 3)] = 1;
  int steps = 0;
  while (!env.episode_ended(0)) {
    env.step(a.data());
    ++steps;
  }
  EXPECT_EQ(steps, 96);
  for (int i = 0; i < env.total_drones(); ++i) EXPECT_EQ(env.truncated()[i] + env.terminated()[i] <= 1, true);
}

}  // namespace
}  // namespace dtppo::sim
