// Map generation: density, determinism, feasibility, presets, bad definitions.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <stdexcept>

#include "sim/map_generator.h"
#include "sim/map_presets.h"
#include "sim/path_check.h"
#include "sim/rng.h"

namespace dtppo::sim {
namespace {

// Monte Carlo volume fraction, independent of the analytic volumes.
double sampled_density(const Map& m, int samples) {
  Rng rng(12345);
  const ArenaDef& a = m.def.arena;
  int inside = 0;
  for (int s = 0; s < samples; ++s) {
    const Eigen::Vector3d p(rng.uniform(0, a.size_x), rng.uniform(0, a.size_y), rng.uniform(0, a.size_z));
    for (const auto& o : m.obstacles)
      if (signed_distance(o, p) <= 0) {
        ++inside;
        break;
      }
  }
  return static_cast<double>(inside) / samples;
}

void expect_obstacles_disjoint_and_inside(const Map& m) {
  const ArenaDef& a = m.def.arena;
  for (size_t i = 0; i < m.obstacles.size(); ++i) {
    const auto& o = m.obstacles[i];
    EXPECT_GE(o.center[0] - o.half[0], -1e-12);
    EXPECT_LE(o.center[0] + o.half[0], a.size_x + 1e-12);
    EXPECT_GE(o.center[2] - o.half[2], -1e-12);
    EXPECT_LE(o.center[2] + o.half[2], a.size_z + 1e-12);
    for (size_t j = i + 1; j < m.obstacles.size(); ++j) {
      const auto& p = m.obstacles[j];
      const bool apart = std::fabs(o.center[0] - p.center[0]) >= o.half[0] + p.half[0] ||
                         std::fabs(o.center[1] - p.center[1]) >= o.half[1] + p.half[1] ||
                         std::fabs(o.center[2] - p.center[2]) >= o.half[2] + p.half[2];
      EXPECT_TRUE(apart) << "obstacles " << i << " and " << j << " overlap (volume would be double counted)";
    }
  }
}

TEST(simMaps, PresetNames) {
  const auto train = training_map_names(), test = test_map_names();
  ASSERT_EQ(train.size(), 9u);
  ASSERT_EQ(test.size(), 6u);
  EXPECT_EQ(train[0], "I-10");
  EXPECT_EQ(train[8], "III-50");
  EXPECT_EQ(test[5], "III-50-test");
  EXPECT_NE(preset_map("I-10").seed, preset_map("I-10-test").seed);
  EXPECT_EQ(preset_map("II-25").scene, Scene::II);
  EXPECT_EQ(preset_map("III-50-test").density_pct, 50);
  for (const char* bad : {"IV-10", "I-61", "I", "I-", "II-1x", "I-10-train", "i-10"})
    EXPECT_THROW(preset_map(bad), std::invalid_argument) << bad;
}

TEST(simMaps, EveryPresetHitsItsDensityAndHasPaths) {
  std::vector<std::string> names = training_map_names();
  for (const auto& n : test_map_names()) names.push_back(n);
  for (const auto& name : names) {
    const Map m = generate_map(preset_map(name));
    const double err_pp = 100 * std::fabs(m.density - m.def.density_pct / 100);
    const double mc = sampled_density(m, 200000);
    std::printf("%-12s obstacles %3zu  density %.6f%%  |err| %.2e pp  sampled %.2f%%\n", name.c_str(),
                m.obstacles.size(), 100 * m.density, err_pp, 100 * mc);
    EXPECT_LE(err_pp, 1.0) << name;
    EXPECT_NEAR(100 * mc, m.def.density_pct, 1.0) << name;  // independent check of the volumes
    expect_obstacles_disjoint_and_inside(m);
    const PathCheckResult pc = check_paths(m);
    EXPECT_TRUE(pc.all_connected) << name;
    ASSERT_EQ(m.starts.size(), 8u);
  }
}

TEST(simMaps, AnyDensityUpTo60PercentInEveryScene) {
  for (Scene s : {Scene::I, Scene::II, Scene::III})
    for (double pct : {0.0, 1.0, 17.5, 33.0, 45.0, 60.0}) {
      MapDef d = DefaultMapDef();
      d.scene = s;
      d.density_pct = pct;
      d.seed = 7;
      const Map m = generate_map(d);
      EXPECT_NEAR(100 * m.density, pct, 1.0) << scene_name(s) << " " << pct;
    }
}

TEST(simMaps, SameSeedSameMapBitForBit) {
  const MapDef d = preset_map("III-50");
  const Map a = generate_map(d), b = generate_map(d);
  ASSERT_EQ(a.obstacles.size(), b.obstacles.size());
  for (size_t i = 0; i < a.obstacles.size(); ++i) {
    EXPECT_EQ(a.obstacles[i].kind, b.obstacles[i].kind);
    EXPECT_EQ(std::memcmp(a.obstacles[i].center.data(), b.obstacles[i].center.data(), sizeof(double) * 3), 0);
    EXPECT_EQ(std::memcmp(a.obstacles[i].half.data(), b.obstacles[i].half.data(), sizeof(double) * 3), 0);
  }
  for (size_t i = 0; i < a.starts.size(); ++i) EXPECT_EQ(a.starts[i], b.starts[i]);
  MapDef other = d;
  other.seed += 1;
  EXPECT_NE(generate_map(other).obstacles[0].center, a.obstacles[0].center);
}

TEST(simMaps, StartsAndGoalsCrossAndAreClear) {
  const Map m = generate_map(preset_map("II-50"));
  const Eigen::Vector3d centre(5, 5, 1.5);
  for (size_t i = 0; i < m.starts.size(); ++i) {
    // Every straight path passes through the arena centre: they all cross.
    EXPECT_NEAR(((m.starts[i] + m.goals[i]) / 2 - centre).norm(), 0, 1e-12);
    for (const auto& o : m.obstacles) {
      EXPECT_GE(signed_distance(o, m.starts[i]), m.def.drone_radius + m.def.path_margin);
      EXPECT_GE(signed_distance(o, m.goals[i]), m.def.drone_radius + m.def.path_margin);
    }
    for (size_t j = 0; j < i; ++j) EXPECT_GT((m.starts[i] - m.starts[j]).norm(), 2 * m.def.drone_radius);
  }
}

TEST(simMaps, PathCheckDetectsABlockedGoal) {
  Map m = generate_map(preset_map("I-10"));
  Obstacle wall;  // a box enclosing goal 0
  wall.kind = ShapeKind::Sphere;
  wall.center = m.goals[0];
  wall.half = {0.05, 0.05, 0.05};
  m.obstacles.push_back(wall);
  const PathCheckResult pc = check_paths(m);
  EXPECT_FALSE(pc.all_connected);
  EXPECT_FALSE(pc.connected[0]);
}

TEST(simMaps, BadDefinitionsAreClearErrors) {
  auto msg = [](MapDef d) {
    try {
      generate_map(d);
    } catch (const std::invalid_argument& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  MapDef d = DefaultMapDef();
  d.density_pct = -1;
  EXPECT_NE(msg(d).find("density"), std::string::npos) << msg(d);
  d = DefaultMapDef();
  d.density_pct = 70;
  EXPECT_NE(msg(d).find("density"), std::string::npos);
  d = DefaultMapDef();
  d.drones = 0;
  EXPECT_NE(msg(d).find("sim.drones"), std::string::npos);
  d = DefaultMapDef();
  d.drones = 1000;
  EXPECT_NE(msg(d).find("sim.drones"), std::string::npos);
  d = DefaultMapDef();
  d.corridor = 0.1;
  EXPECT_NE(msg(d).find("corridor"), std::string::npos);
  d = DefaultMapDef();
  d.arena.size_z = -3;
  EXPECT_NE(msg(d).find("sim.arena.size"), std::string::npos);
}

}  // namespace
}  // namespace dtppo::sim
