// Collision world: libccd contacts and Box2D ray casts against the analytic shapes; no tunnelling.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/collision_world.h"
#include "sim/env_step.h"
#include "sim/map_generator.h"
#include "sim/map_presets.h"
#include "sim/rng.h"

namespace dtppo::sim {
namespace {

double brute_ray(const Map& m, const Eigen::Vector3d& p, const Eigen::Vector3d& d, double range) {
  double best = range;
  const double size[3] = {m.def.arena.size_x, m.def.arena.size_y, m.def.arena.size_z};
  for (int i = 0; i < 3; ++i) {
    if (d[i] > 0) best = std::min(best, std::max(0.0, (size[i] - p[i]) / d[i]));
    if (d[i] < 0) best = std::min(best, std::max(0.0, -p[i] / d[i]));
  }
  for (const auto& o : m.obstacles) best = std::min(best, ray_hit(o, p, d, best));
  return best;
}

TEST(simCollision, ContactsAgreeWithAnalyticDistance) {
  const Map m = generate_map(preset_map("III-50"));
  const CollisionWorld w(m);
  Rng rng(3);
  const double r = 0.06;
  int touching = 0;
  double worst_depth = 0;
  for (int s = 0; s < 20000; ++s) {
    const Eigen::Vector3d p(rng.uniform(0, 10), rng.uniform(0, 10), rng.uniform(0, 3));
    double sd = 1e9;
    for (const auto& o : m.obstacles) sd = std::min(sd, signed_distance(o, p));
    Contact c[16];
    const int n = w.obstacle_contacts(p, r, c, 16);
    if (sd < r - 1e-6) {
      ASSERT_GT(n, 0) << "missed contact at distance " << sd;
      ++touching;
      double deepest = 0;
      for (int k = 0; k < n; ++k) deepest = std::max(deepest, c[k].depth);
      worst_depth = std::max(worst_depth, std::fabs(deepest - (r - sd)));
    }
    if (sd > r + 1e-6) {
      ASSERT_EQ(n, 0) << "false contact at distance " << sd;
    }
  }
  std::printf("contacts %d of 20000 samples; worst |depth - exact| %.3g m\n", touching, worst_depth);
  EXPECT_GT(touching, 1000);
  EXPECT_LE(worst_depth, 1e-12);
}

TEST(simCollision, RayCastsAgreeWithBruteForce) {
  for (const char* name : {"I-50", "II-25", "III-50"}) {
    const Map m = generate_map(preset_map(name));
    const CollisionWorld w(m);
    Rng rng(5);
    double worst = 0;
    for (int s = 0; s < 5000; ++s) {
      const Eigen::Vector3d p(rng.uniform(0, 10), rng.uniform(0, 10), rng.uniform(0, 3));
      const double a = rng.uniform(0, 6.283185307179586);
      Eigen::Vector3d d(std::cos(a), std::sin(a), s % 7 == 0 ? 0.3 : 0.0);
      if (s % 11 == 0) d = Eigen::Vector3d(0, 0, s % 2 ? 1 : -1);
      d.normalize();
      worst = std::max(worst, std::fabs(w.ray(p, d, 2.0) - brute_ray(m, p, d, 2.0)));
    }
    EXPECT_LE(worst, 1e-12) << name;
  }
}

TEST(simCollision, FastDroneNeverTunnelsThroughTheThinnestObstacle) {
  // A 1 cm thick wall and a drone shot at it at 30 m/s (120x the speed limit).
  SimDef def = DefaultSimDef();
  MapDef md = DefaultMapDef();
  md.density_pct = 0;
  md.drones = 1;
  Map map = generate_map(md);
  Obstacle wall;
  wall.kind = ShapeKind::Box;
  wall.center = {map.starts[0][0] + 1.0, 5, 1.5};
  wall.half = {0.005, 5, 1.5};
  map.obstacles.push_back(wall);
  for (auto response : {CollisionResponse::Bounce, CollisionResponse::Terminate}) {
    def.episode.response = response;
    const WorldModel model(def, map);
    EnvData d = make_env_data(model);
    d.drones[0].state.vel = {30, 0, 0};
    const double a[4] = {0, 0, 0, 0};
    bool hit = false;
    for (int k = 0; k < 20 && !d.done; ++k) {
      env_step(model, d, a);
      hit = hit || d.collided[0];
      EXPECT_LT(d.drones[0].state.pos[0], wall.center[0]) << "tunnelled";
    }
    EXPECT_TRUE(hit);
  }
}

}  // namespace
}  // namespace dtppo::sim

namespace dtppo::sim {
namespace {

TEST(simCollision, FastDronesDoNotPassThroughEachOther) {
  MapDef md = DefaultMapDef();
  md.density_pct = 0;
  md.drones = 2;
  Map map = generate_map(md);
  map.starts[0] = {3.925, 5, 1.5};  // 2.15 m apart: samples at 0.15 m and -0.18 m
  map.starts[1] = {6.075, 5, 1.5};
  const WorldModel model(DefaultSimDef(), map);
  EnvData d = make_env_data(model);
  d.drones[0].state.vel = {40, 0, 0};  // closing at 80 m/s: 0.33 m per control step > 2 r
  d.drones[1].state.vel = {-40, 0, 0};
  const double a[8] = {0};
  bool hit = false;
  for (int k = 0; k < 4 && !d.done; ++k) {
    env_step(model, d, a);
    hit = hit || d.collided[0];
    EXPECT_LT(d.drones[0].state.pos[0], d.drones[1].state.pos[0]) << "passed through";
  }
  EXPECT_TRUE(hit);
}

}  // namespace
}  // namespace dtppo::sim
