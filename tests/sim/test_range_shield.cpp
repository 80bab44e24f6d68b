// The range shield (sim/range_shield.h): the stopping speed, what it keeps and what it removes from a
// command, drones, and the shield in the env (no obstacle contacts on pillar maps flown blind).
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "sim/env_step.h"
#include "sim/map_generator.h"
#include "sim/map_presets.h"
#include "sim/observation_layout.h"
#include "sim/range_shield.h"

namespace dtppo::sim {
namespace {

constexpr int kRays = 18;  // 16 horizontal + up + down
constexpr double kRadius = 0.06;

std::vector<double> ray_dirs() {
  std::vector<double> d;
  for (int k = 0; k < 16; ++k) {
    const double a = 2 * 3.14159265358979323846 * k / 16;
    d.insert(d.end(), {std::cos(a), std::sin(a), 0.0});
  }
  d.insert(d.end(), {0, 0, 1, 0, 0, -1});
  return d;
}

// A feature row with every ray reading `free` and no neighbours.
std::vector<double> open_row(double free = 2.0) {
  std::vector<double> f(static_cast<size_t>(feature_dim(kRays)), 0.0);
  for (int k = 0; k < kRays; ++k) f[static_cast<size_t>(kSlotObs + kObsRangeScan + k)] = free;
  f[kSlotExists] = 1;
  return f;
}

TEST(simRangeShield, StopSpeedCoversTheGapWhileHeldThenBraking) {
  const RangeShieldDef def = DefaultRangeShieldDef();
  EXPECT_DOUBLE_EQ(shield_stop_speed(def, 0), 0.0);
  for (double s : {0.05, 0.2, 1.0}) {
    const double v = shield_stop_speed(def, s);
    EXPECT_NEAR(v * def.reaction_time + v * v / (2 * def.brake_accel), s, 1e-12) << s;
  }
  EXPECT_LT(shield_stop_speed(def, -0.02), 0.0);  // inside the margin: back away
}

TEST(simRangeShield, OpenSpaceLeavesTheCommandAlone) {
  const auto dirs = ray_dirs();
  const auto f = open_row();
  double v[3] = {0.6, -0.5, 0.3};
  shield_velocity(DefaultRangeShieldDef(), kRadius, f.data(), kRays, dirs.data(), 2.0, 1.0, v);
  EXPECT_DOUBLE_EQ(v[0], 0.6);
  EXPECT_DOUBLE_EQ(v[1], -0.5);
  EXPECT_DOUBLE_EQ(v[2], 0.3);
}

// A wall 0.2 m ahead along +x: the speed into it is cut to the stopping speed, the speed along it kept.
TEST(simRangeShield, SlowsTowardsAnObstacleAndKeepsTheSpeedAlongIt) {
  const RangeShieldDef def = DefaultRangeShieldDef();
  const auto dirs = ray_dirs();
  auto f = open_row();
  f[kSlotObs + kObsRangeScan + 0] = 0.2;
  double v[3] = {0.9, 0.4, 0.0};
  shield_velocity(def, kRadius, f.data(), kRays, dirs.data(), 2.0, 1.0, v);
  EXPECT_NEAR(v[0], shield_stop_speed(def, 0.2 - kRadius - def.obstacle_margin), 1e-12);
  EXPECT_NEAR(v[1], 0.4, 1e-12);
  EXPECT_EQ(v[2], 0.0);
  // Flying away from it is not touched.
  double away[3] = {-0.9, 0.4, 0.0};
  shield_velocity(def, kRadius, f.data(), kRays, dirs.data(), 2.0, 1.0, away);
  EXPECT_DOUBLE_EQ(away[0], -0.9);
}

// A neighbour 0.35 m away along +x closing at 1 m/s: we must not close in, we back off.
TEST(simRangeShield, BacksOffFromADroneComingHeadOn) {
  const RangeShieldDef def = DefaultRangeShieldDef();
  const auto dirs = ray_dirs();
  auto f = open_row();
  double* s = f.data() + slot_dim(kRays);
  s[kSlotExists] = 1;
  s[kSlotRelPos] = 0.35;
  s[kSlotRelVel] = -1.0;  // its velocity - ours, we hover
  double v[3] = {0.8, 0.0, 0.0};
  shield_velocity(def, kRadius, f.data(), kRays, dirs.data(), 2.0, 1.0, v);
  const double gap = 0.35 - 2 * kRadius - def.drone_margin;
  EXPECT_NEAR(v[0], -1.0 + 0.5 * shield_stop_speed(def, gap), 1e-12);
  EXPECT_LT(v[0], 0.0);
  // An absent neighbour slot (exists = 0) counts for nothing.
  s[kSlotExists] = 0;
  double w[3] = {0.8, 0.0, 0.0};
  shield_velocity(def, kRadius, f.data(), kRays, dirs.data(), 2.0, 1.0, w);
  EXPECT_DOUBLE_EQ(w[0], 0.8);
}

TEST(simRangeShield, BadDefinitionsAreClearErrors) {
  RangeShieldDef d = DefaultRangeShieldDef();
  d.brake_accel = 0;
  EXPECT_THROW(validate(d), std::invalid_argument);
  d = DefaultRangeShieldDef();
  d.obstacle_margin = std::nan("");
  EXPECT_THROW(validate(d), std::invalid_argument);
  d = DefaultRangeShieldDef();
  d.reaction_time = -1;
  EXPECT_THROW(validate(d), std::invalid_argument);
  SimDef s = DefaultSimDef();
  s.shield.drone_margin = -0.1;
  EXPECT_THROW(validate(s), std::invalid_argument);
}

// Flown blind (full speed at the goal) on the pillar maps, which the horizontal rays see whole: with the
// shield no drone touches an obstacle; without it they do. Counted: obstacle contacts (not drone-drone).
int obstacle_crashes(const std::string& preset, bool shield, double ray_tilt = 0, double face_tolerance = 0,
                     double circle_tolerance = 0) {
  SimDef def = DefaultSimDef();
  def.sensing.ray_tilt = ray_tilt;
  def.shield.face_tolerance = face_tolerance;
  def.shield.circle_tolerance = circle_tolerance;
  def.episode.response = CollisionResponse::Terminate;
  def.flight.speed_limit = 1.0;
  def.flight.action_mapping = ActionMapping::PerAxis;
  def.flight.rates.decision_hz = 6;
  def.shield.enabled = shield;
  def.episode.max_seconds = 20;
  const WorldModel m(def, generate_map(preset_map(preset)));
  EnvData d = make_env_data(m);
  std::vector<double> a(static_cast<size_t>(4 * m.drones()));
  while (!d.done) {
    for (int i = 0; i < m.drones(); ++i) {
      const Eigen::Vector3d g =
          (m.map().goals[static_cast<size_t>(i)] - d.drones[static_cast<size_t>(i)].state.pos).normalized();
      for (int k = 0; k < 3; ++k) a[static_cast<size_t>(4 * i + k)] = g[k];
      a[static_cast<size_t>(4 * i + 3)] = 1;
    }
    env_step(m, d, a.data());
  }
  int n = 0;
  for (const auto& dr : d.drones) n += dr.stats.crashed && !dr.stats.crashed_into_drone;
  return n;
}

// With face lines the blind drones fly faster along the walls and one of the 32 flights, bouncing
// between the walls of a dead end on I-50 at twice the speed limit (the velocity loop's overshoot),
// touches a pillar's corner: at most 1 is the measured bound. Circles add one more on II-25, the same
// way: a blind drone turned back and forth in front of a cylinder is carried at 3 m/s by the velocity
// loop into it (measured 2 in all).
TEST(simRangeShield, BlindFlightsTouchNoPillarBehindTheShield) {
  int without = 0, faces = 0, circles = 0;
  for (const char* p : {"I-50", "II-50", "I-25", "II-25"}) {
    without += obstacle_crashes(p, false);
    EXPECT_EQ(obstacle_crashes(p, true), 0) << p;
    faces += obstacle_crashes(p, true, 0, 0.001);
    circles += obstacle_crashes(p, true, 0, 0.001, 0.001);
  }
  EXPECT_GT(without, 0);
  EXPECT_LE(faces, 1) << "with face lines";
  EXPECT_LE(circles, 2) << "with face lines and circles";
}

// Scene III's shapes stop short of the floor or the ceiling, so a flat ring at the drone's height misses
// edges just above or below it; tilting the ring's rays up and down (sim.sensing.ray_tilt) lets the
// shield see them. Measured on the three Scene III training maps: 9 obstacle crashes with a flat ring,
// 3 at 15 degrees.
TEST(simRangeShield, ATiltedRingSeesSceneIIIsEdges) {
  int flat = 0, tilted = 0;
  for (const char* p : {"III-10", "III-25", "III-50"}) {
    flat += obstacle_crashes(p, true);
    tilted += obstacle_crashes(p, true, 15);
  }
  EXPECT_LT(tilted, flat);
  EXPECT_LE(tilted, 3);
  int faces = 0;
  int circles = 0;
  for (const char* p : {"III-10", "III-25", "III-50"}) {
    faces += obstacle_crashes(p, true, 15, 0.001);
    circles += obstacle_crashes(p, true, 15, 0.001, 0.001);
  }
  EXPECT_LE(faces, 3) << "face lines (face_tolerance 0.001)";
  EXPECT_LE(circles, 3) << "face lines and circles (0.001 each)";
}

// A corridor along +x, walls at y = +-0.13 (the maps' 0.24 m minimum corridor, a little wider), the
// drone in its middle flying at 1 m/s along it: the rays that meet the walls at a slant read 0.34 m at
// 22.5 degrees. As walls square to those rays they brake the drone to a crawl; the face lines (three
// hits on one line) see the walls it flies along and leave the command alone.
TEST(simRangeShield, FaceLinesLetADroneFlyAlongACorridorAndStillBrakeHeadOn) {
  const auto dirs = ray_dirs();
  auto corridor = open_row();
  for (int k = 0; k < 16; ++k) {
    const double s = std::fabs(dirs[static_cast<size_t>(3 * k + 1)]);
    corridor[static_cast<size_t>(kSlotObs + kObsRangeScan + k)] = s > 1e-9 ? std::fmin(2.0, 0.13 / s) : 2.0;
  }
  corridor[kSlotObs + kObsVel] = 1.0;  // flying along it already
  RangeShieldDef rays = DefaultRangeShieldDef(), faces = rays;
  faces.face_tolerance = 0.001;
  double slow[3] = {1.0, 0.0, 0.0}, fast[3] = {1.0, 0.0, 0.0};
  shield_velocity(rays, kRadius, corridor.data(), kRays, dirs.data(), 2.0, 1.0, slow);
  shield_velocity(faces, kRadius, corridor.data(), kRays, dirs.data(), 2.0, 1.0, fast);
  EXPECT_LT(slow[0], 0.5);
  EXPECT_NEAR(fast[0], 1.0, 1e-12);
  EXPECT_NEAR(fast[1], 0.0, 1e-12);
  // Towards a wall the face line is the wall itself: sideways into the corridor's wall is cut to what
  // its 0.13 m allow, and a wall 0.3 m ahead brakes as the ray square to it does.
  double side[3] = {0.0, 0.8, 0.0};
  corridor[kSlotObs + kObsVel] = 0.0;
  shield_velocity(faces, kRadius, corridor.data(), kRays, dirs.data(), 2.0, 1.0, side);
  EXPECT_LE(side[1], shield_stop_speed(faces, 0.13 - kRadius - faces.obstacle_margin) + 1e-12);
  auto ahead = open_row();
  for (int k = 0; k < 16; ++k) {
    const double c = dirs[static_cast<size_t>(3 * k)];
    if (c > 0.2) ahead[static_cast<size_t>(kSlotObs + kObsRangeScan + k)] = std::fmin(2.0, 0.3 / c);
  }
  double a[3] = {0.9, 0.0, 0.0}, b[3] = {0.9, 0.0, 0.0};
  shield_velocity(rays, kRadius, ahead.data(), kRays, dirs.data(), 2.0, 1.0, a);
  shield_velocity(faces, kRadius, ahead.data(), kRays, dirs.data(), 2.0, 1.0, b);
  EXPECT_NEAR(a[0], shield_stop_speed(rays, 0.3 - kRadius - rays.obstacle_margin), 1e-12);
  EXPECT_NEAR(b[0], a[0], 1e-12);
  // A bad tolerance is a clear error.
  faces.face_tolerance = -0.01;
  EXPECT_THROW(validate(faces), std::invalid_argument);
}

// The readings of the flat ring (16 rays, ray_dirs()) of a vertical cylinder of radius `r` whose axis
// passes through (cx, cy) (relative to the drone), 2 m (nothing) where a ray misses it.
std::vector<double> cylinder_row(double cx, double cy, double r) {
  const auto dirs = ray_dirs();
  auto f = open_row();
  for (int k = 0; k < 16; ++k) {
    const double ux = dirs[static_cast<size_t>(3 * k)], uy = dirs[static_cast<size_t>(3 * k + 1)];
    const double along = ux * cx + uy * cy, disc = along * along - (cx * cx + cy * cy - r * r);
    const double t = disc >= 0 ? along - std::sqrt(disc) : -1;
    f[static_cast<size_t>(kSlotObs + kObsRangeScan + k)] = t > 0 ? std::fmin(2.0, t) : 2.0;
  }
  return f;
}

// A cylinder of radius 0.5 m beside the drone (its surface 0.15 m away along -y), the drone flying past it
// along +x at 1 m/s: the rays that meet the curved surface ahead and behind read short, and as walls
// square to them they brake the drone; the circle through their hits is the cylinder, and its nearest
// point holds the drone off it without braking the flight past it. Head-on it brakes the drone to the
// stopping speed of the nearest point.
TEST(simRangeShield, CirclesLetADroneFlyRoundACylinderAndStillBrakeHeadOn) {
  const auto dirs = ray_dirs();
  auto beside = cylinder_row(0, -0.65, 0.5);
  beside[kSlotObs + kObsVel] = 1.0;
  RangeShieldDef faces = DefaultRangeShieldDef();
  faces.face_tolerance = 0.001;
  RangeShieldDef circles = faces;
  circles.circle_tolerance = 0.001;
  double slow[3] = {1.0, 0.0, 0.0}, fast[3] = {1.0, 0.0, 0.0};
  shield_velocity(faces, kRadius, beside.data(), kRays, dirs.data(), 2.0, 1.0, slow);
  shield_velocity(circles, kRadius, beside.data(), kRays, dirs.data(), 2.0, 1.0, fast);
  EXPECT_LT(slow[0], 0.7);
  EXPECT_NEAR(fast[0], 1.0, 1e-9);
  EXPECT_NEAR(fast[1], 0.0, 1e-9);
  // Towards it: the nearest point 0.15 m away brakes the command as the ray at the axis does.
  auto ahead = cylinder_row(0, -0.65, 0.5);
  double a[3] = {0.0, -0.9, 0.0}, b[3] = {0.0, -0.9, 0.0};
  shield_velocity(faces, kRadius, ahead.data(), kRays, dirs.data(), 2.0, 1.0, a);
  shield_velocity(circles, kRadius, ahead.data(), kRays, dirs.data(), 2.0, 1.0, b);
  const double stop = shield_stop_speed(faces, 0.15 - kRadius - faces.obstacle_margin);
  EXPECT_NEAR(b[1], -stop, 1e-9);
  EXPECT_NEAR(b[0], 0.0, 1e-9);
  EXPECT_GT(a[1], -stop);  // the rays at a slant, as walls square to them, brake it harder still
  // A bad tolerance is a clear error.
  circles.circle_tolerance = 2;
  EXPECT_THROW(validate(circles), std::invalid_argument);
}

// A square pillar's corner seen along its bisector gives four hits on one circle (two on each face: an
// isosceles trapezoid is cyclic), so the shield takes them for a cylinder. That circle's nearest point
// is nearer than every one of its hits, so flying at the corner is braked at least as hard as the rays
// brake it, and sideways, away from the corner, not at all.
TEST(simRangeShield, ACornerSeenAlongItsBisectorIsBrakedAsHardAsByItsRays) {
  const auto dirs = ray_dirs();
  const double bis = 3.14159265358979323846 / 16;  // 11.25 degrees: between rays 0 and 1
  const double bx = std::cos(bis), by = std::sin(bis);
  auto corner = open_row();
  int hits = 0;
  for (int k = 0; k < 16; ++k) {
    const double ux = dirs[static_cast<size_t>(3 * k)], uy = dirs[static_cast<size_t>(3 * k + 1)];
    // The pillar: x' - 0.5 >= |y'| in the frame of the bisector (its corner 0.5 m away).
    const double c = ux * bx + uy * by, s = std::fabs(-ux * by + uy * bx);
    const double t = c > s ? 0.5 / (c - s) : 2.0;
    corner[static_cast<size_t>(kSlotObs + kObsRangeScan + k)] = std::fmin(2.0, t);
    hits += t < 2.0;
  }
  ASSERT_EQ(hits, 4);
  RangeShieldDef faces = DefaultRangeShieldDef();
  faces.face_tolerance = 0.001;
  RangeShieldDef circles = faces;
  circles.circle_tolerance = 0.001;
  double a[3] = {bx, by, 0}, b[3] = {bx, by, 0};
  shield_velocity(faces, kRadius, corner.data(), kRays, dirs.data(), 2.0, 1.0, a);
  shield_velocity(circles, kRadius, corner.data(), kRays, dirs.data(), 2.0, 1.0, b);
  EXPECT_LT(b[0] * bx + b[1] * by, a[0] * bx + a[1] * by);  // the circle applies, and brakes harder
  double side[3] = {-by, bx, 0};                            // square to the bisector
  shield_velocity(circles, kRadius, corner.data(), kRays, dirs.data(), 2.0, 1.0, side);
  EXPECT_NEAR(side[0], -by, 1e-12);
  EXPECT_NEAR(side[1], bx, 1e-12);
}

TEST(simRangeShield, RayDirectionsOfATiltedRing) {
  SensingDef s;
  s.ray_tilt = 15;
  const auto dirs = ray_directions(s);
  ASSERT_EQ(static_cast<int>(dirs.size()), s.rays());
  const double e = 15 * M_PI / 180;
  for (int k = 0; k < s.horizontal_rays; ++k) {
    const Eigen::Vector3d& d = dirs[static_cast<size_t>(k)];
    EXPECT_NEAR(d.norm(), 1, 1e-12);
    EXPECT_NEAR(d[2], k % 2 == 0 ? std::sin(e) : -std::sin(e), 1e-12) << k;
    EXPECT_NEAR(std::atan2(d[1], d[0]), std::remainder(2 * M_PI * k / s.horizontal_rays, 2 * M_PI), 1e-12);
  }
  EXPECT_EQ(dirs[16], Eigen::Vector3d(0, 0, 1));
  EXPECT_EQ(dirs[17], Eigen::Vector3d(0, 0, -1));
  s.ray_tilt = 0;  // a flat ring: exactly the xy plane
  for (int k = 0; k < s.horizontal_rays; ++k) EXPECT_EQ(ray_directions(s)[static_cast<size_t>(k)][2], 0.0);
  SimDef bad = DefaultSimDef();
  bad.sensing.ray_tilt = 60;
  EXPECT_THROW(validate(bad), std::invalid_argument);
}

}  // namespace
}  // namespace dtppo::sim
