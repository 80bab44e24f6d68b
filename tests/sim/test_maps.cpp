// Map generation: density, determinism, feasibility, presets, bad definitions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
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

// Twice the smallest gap between an obstacle's footprint and the border of its cell.
double min_corridor(const Map& m) {
  const double c = m.def.cell_size;
  double gap = c / 2;
  for (const auto& o : m.obstacles) {
    const double i = std::floor(o.center[0] / c), j = std::floor(o.center[1] / c);
    gap = std::min({gap, o.center[0] - o.half[0] - i * c, (i + 1) * c - o.center[0] - o.half[0],
                    o.center[1] - o.half[1] - j * c, (j + 1) * c - o.center[1] - o.half[1]});
  }
  return 2 * gap;
}

// A weighted sum of every obstacle and start coordinate: pins a layout to 1e-9
// (bit-for-bit hashes would differ between -O levels, which may contract
// multiply-adds differently).
double layout_sum(const Map& m) {
  double s = 0;
  for (const auto& o : m.obstacles) {
    for (int i = 0; i < 3; ++i) s += (i + 1) * o.center[i] + (i + 4) * o.half[i];
    s += 7 * static_cast<int>(o.kind);
  }
  for (const auto& st : m.starts) s += st.sum();
  return s;
}

// The 15 presets use the checked-in `dtppo tune map` parameters: each layout as
// drawn (no fix-up) is within 0.25 pp of its density, keeps the corridor, and
// every start reaches its goal.
TEST(simMaps, EveryPresetHitsItsDensityAsDrawnAndHasPaths) {
  std::vector<std::string> names = training_map_names();
  for (const auto& n : test_map_names()) names.push_back(n);
  for (const auto& name : names) {
    const MapDef d = preset_map(name);
    ASSERT_NE(tuned_obstacle_gen(name), nullptr) << name;
    EXPECT_GT(d.gen.count, 0) << name;
    const Map m = generate_map(d);
    const double err_pp = 100 * std::fabs(m.density - m.def.density_pct / 100);
    const double mc = sampled_density(m, 200000);
    std::printf(
        "%-12s obstacles %3zu (pillars %2d)  density %.4f%%  |err| %.3f pp  sampled %.2f%%  corridor %.3f "
        "m\n",
        name.c_str(), m.obstacles.size(), d.gen.pillars, 100 * m.density, err_pp, 100 * mc, min_corridor(m));
    EXPECT_LE(err_pp, 0.25) << name;
    EXPECT_EQ(m.growth, 1.0) << name << ": the tuned layout needed the fix-up";
    EXPECT_FALSE(m.fallback) << name;
    EXPECT_EQ(static_cast<int>(m.obstacles.size()), d.gen.count) << name;
    EXPECT_NEAR(100 * mc, m.def.density_pct, 0.5) << name;  // independent check of the volumes
    EXPECT_GE(min_corridor(m), m.def.corridor - 1e-12) << name;
    expect_obstacles_disjoint_and_inside(m);
    const PathCheckResult pc = check_paths(m);
    EXPECT_TRUE(pc.all_connected) << name;
    ASSERT_EQ(m.starts.size(), 8u);
  }
}

// The automatic mode (other densities, other geometries) is the generator of
// before the tuned presets: obstacle counts and layout sums of maps made by that
// code (git show 49cce54:sim/map_generator.cpp).
TEST(simMaps, AutomaticModeIsUnchanged) {
  MapDef paper = DefaultMapDef();
  paper.arena = {20, 20, 5};
  const struct {
    const char* name;
    bool paper;
    size_t obstacles;
    double sum;
  } pins[] = {{"II-33", false, 22, 1004.734123180755},       {"III-45", false, 25, 1108.377698495627},
              {"I-3", false, 2, 148.724436350774},           {"I-50", true, 100, 6060.495081774647},
              {"III-50-test", true, 100, 6267.016777399805}, {"II-10", true, 30, 2180.350719595591}};
  for (const auto& p : pins) {
    const MapDef d = preset_map(p.name, p.paper ? paper : DefaultMapDef());
    EXPECT_EQ(d.gen.count, 0) << p.name;
    const Map m = generate_map(d);
    EXPECT_EQ(m.obstacles.size(), p.obstacles) << p.name;
    EXPECT_NEAR(layout_sum(m), p.sum, 1e-9) << p.name << (p.paper ? " on 20 x 20 x 5" : "");
  }
}

// Other seeds of a tuned preset (the layouts `dtppo eval` flies) keep the
// distribution and get the exact fix-up when they miss the tolerance.
TEST(simMaps, TunedPresetsOnOtherSeedsAreFixedUpExactly) {
  int fixed = 0;
  for (const char* name : {"I-10", "II-50", "III-25", "III-50-test"})
    for (std::uint64_t k = 1; k <= 8; ++k) {
      MapDef d = preset_map(name);
      d.seed += 7919 * k;
      const Map m = generate_map(d);
      const double err_pp = 100 * std::fabs(m.density - d.density_pct / 100);
      EXPECT_LE(err_pp, 0.25) << name << " k " << k;
      if (m.growth != 1.0) {
        ++fixed;
        EXPECT_LE(err_pp, 1e-9) << name << " k " << k;
      }
      EXPECT_GE(min_corridor(m), d.corridor - 1e-12);
      EXPECT_TRUE(check_paths(m).all_connected);
    }
  std::printf("%d of 32 eval layouts needed the fix-up\n", fixed);
  // Too few obstacles for the density: the next cells of the order join.
  MapDef d = preset_map("I-50");
  d.gen.count = 3;
  const Map m = generate_map(d);
  EXPECT_FALSE(m.fallback);
  EXPECT_GT(m.obstacles.size(), 3u);
  EXPECT_NEAR(100 * m.density, 50, 1e-9);
  // Scene III without pillars cannot reach 60 %: the automatic mode (which converts cells to boxes) runs.
  d = preset_map("III-60");
  d.gen.count = 25;
  const Map f = generate_map(d);
  EXPECT_TRUE(f.fallback);
  EXPECT_NEAR(100 * f.density, 60, 1e-9);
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
  d = DefaultMapDef();
  d.gen.count = 26;  // 25 cells
  EXPECT_NE(msg(d).find("sim.map.gen.count"), std::string::npos) << msg(d);
  d = DefaultMapDef();
  d.gen.count = 4;
  d.gen.pillars = 5;
  EXPECT_NE(msg(d).find("sim.map.gen.pillars"), std::string::npos);
  d = DefaultMapDef();
  d.gen.count = 4;
  d.gen.size_lo = 0.9;
  d.gen.size_hi = 0.5;
  EXPECT_NE(msg(d).find("sim.map.gen.size"), std::string::npos);
  d = DefaultMapDef();
  d.gen.size_hi = 1.2;  // would eat the corridor
  EXPECT_NE(msg(d).find("sim.map.gen.size"), std::string::npos);
}

}  // namespace
}  // namespace dtppo::sim
