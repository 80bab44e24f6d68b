// The planner baseline's library (sim/planner.h): routes, clearance, no-path detection, actions.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "sim/map_generator.h"
#include "sim/map_presets.h"
#include "sim/planner.h"

namespace dtppo::sim {
namespace {

Map empty_map() {
  Map m;
  m.def = DefaultMapDef();
  return m;
}

// Lowest exact clearance along the polyline, sampled every millimetre.
double min_clearance(const CollisionWorld& w, const std::vector<Eigen::Vector3d>& pts) {
  double c = 1e9;
  for (std::size_t k = 0; k + 1 < pts.size(); ++k) {
    const Eigen::Vector3d d = pts[k + 1] - pts[k];
    const int n = std::max(1, static_cast<int>(std::ceil(d.norm() / 0.001)));
    for (int m = 0; m <= n; ++m) c = std::min(c, w.clearance(pts[k] + (double(m) / n) * d, 1.0));
  }
  return c;
}

TEST(simPlanner, StraightRouteOnAnEmptyMap) {
  const Map m = empty_map();
  const CollisionWorld w(m);
  const Planner p(DefaultPlannerDef(), m, w);
  const Eigen::Vector3d a(2, 2, 1), b(8, 7, 1.5);
  const PlannedPath r = p.plan(a, b);
  ASSERT_TRUE(r.found);
  ASSERT_EQ(r.points.size(), 2u);  // the grid route shortcut to one segment
  EXPECT_EQ(r.points.front(), a);
  EXPECT_EQ(r.points.back(), b);
  EXPECT_NEAR(r.length(), (b - a).norm(), 1e-12);
  EXPECT_GT(r.grid_route.size(), 10u);
}

TEST(simPlanner, RoutesKeepTheInflatedClearanceOnGeneratedMaps) {
  for (const char* name : {"I-50", "II-50", "III-50", "III-25-test"}) {
    const Map m = generate_map(preset_map(name));
    const CollisionWorld w(m);
    const Planner p(DefaultPlannerDef(), m, w);
    EXPECT_DOUBLE_EQ(p.inflated(), 0.10);
    for (std::size_t i = 0; i < m.starts.size(); ++i) {
      const PlannedPath r = p.plan(m.starts[i], m.goals[i]);
      ASSERT_TRUE(r.found) << name << " drone " << i;
      EXPECT_EQ(r.points.front(), m.starts[i]);
      EXPECT_EQ(r.points.back(), m.goals[i]);
      // Shortcut segments are sphere-traced at the inflated radius + half a step; grid edges join
      // nodes that keep it. Exact clearance along the flown polyline, 1 mm samples:
      EXPECT_GE(min_clearance(w, r.points), p.inflated() - 1e-9) << name << " drone " << i;
      EXPECT_LE(r.length(), 1.6 * (m.goals[i] - m.starts[i]).norm() + 2.0) << name;
    }
  }
}

TEST(simPlanner, RoutesOfLaterDronesKeepAwayFromEarlierRoutes) {
  // Two crossing flights at the same altitude in an empty arena: the second route leaves the first
  // one's avoid_radius where they cross (it climbs or descends).
  const Map m = empty_map();
  const CollisionWorld w(m);
  const PlannerDef def = DefaultPlannerDef();
  const Planner p(def, m, w);
  const PlannedPath r0 = p.plan({2, 5, 1.5}, {8, 5, 1.5});
  Planner::Avoid avoid;
  avoid.routes.push_back(&r0.points);
  const PlannedPath r1 = p.plan({5, 2, 1.5}, {5, 8, 1.5}, avoid);
  ASSERT_TRUE(r0.found && r1.found);
  double closest = 1e9;
  for (std::size_t k = 0; k + 1 < r1.points.size(); ++k)
    for (int s = 0; s <= 1000; ++s) {
      const Eigen::Vector3d q = r1.points[k] + (s / 1000.0) * (r1.points[k + 1] - r1.points[k]);
      closest = std::min(closest, std::hypot(q[1] - 5.0, q[2] - 1.5));  // distance to the line of r0
    }
  EXPECT_GE(closest, def.avoid_radius - 0.06);  // grid resolution
}

TEST(simPlanner, NoRouteThroughAWall) {
  Map m = empty_map();
  Obstacle wall;
  wall.kind = ShapeKind::Box;
  wall.center = {5, 5, 1.5};
  wall.half = {0.1, 5, 1.5};  // floor to ceiling, wall to wall
  m.obstacles.push_back(wall);
  const CollisionWorld w(m);
  const Planner p(DefaultPlannerDef(), m, w);
  EXPECT_FALSE(p.plan({2, 5, 1.5}, {8, 5, 1.5}).found);
  EXPECT_TRUE(p.plan({2, 2, 1.5}, {2, 8, 1.0}).found);  // same side
  // A start inside the wall, or outside the arena: no route either.
  EXPECT_FALSE(p.plan({5, 5, 1.5}, {2, 2, 1.5}).found);
  EXPECT_FALSE(p.plan({-1, 5, 1.5}, {2, 2, 1.5}).found);
  // A gap narrower than the inflated diameter does not count.
  Map g = empty_map();
  for (double y : {2.5 - 0.09, 7.5 + 0.09}) {  // two halves leaving an 0.18 m slot at y = 5
    Obstacle o = wall;
    o.half = {0.1, 2.5, 1.5};
    o.center = {5, y, 1.5};
    g.obstacles.push_back(o);
  }
  const CollisionWorld gw(g);
  EXPECT_FALSE(Planner(DefaultPlannerDef(), g, gw).plan({2, 5, 1.5}, {8, 5, 1.5}).found);
  PlannerDef thin = DefaultPlannerDef();
  thin.margin = 0.02;  // inflated 0.08 < 0.09: the slot is passable
  EXPECT_TRUE(Planner(thin, g, gw).plan({2, 5, 1.5}, {8, 5, 1.5}).found);
}

TEST(simPlanner, GoalFieldWalksEveryReachableNodeToTheGoalAsCheaplyAsPlan) {
  const Map m = generate_map(preset_map("II-50"));
  const CollisionWorld w(m);
  const Planner p(DefaultPlannerDef(), m, w);
  const OccupancyGrid& g = p.grid();
  for (std::size_t i = 0; i < 3; ++i) {
    const GoalField f = p.goal_field(m.goals[i]);
    ASSERT_GE(f.goal_node, 0);
    // From the start: every step stays on free nodes and reaches the goal, not much longer than the
    // shortcut route of plan() (the field's route is the grid route before shortcutting).
    long v = p.snap(m.starts[i]);
    ASSERT_GE(v, 0);
    double walked = 0;
    int steps = 0;
    while (v != f.goal_node && steps < 100000) {
      const long n = f.next[static_cast<std::size_t>(v)];
      ASSERT_GE(n, 0) << "drone " << i << " step " << steps;
      EXPECT_FALSE(g.blocked(n));
      walked += (g.centre(n) - g.centre(v)).norm();
      v = n;
      ++steps;
    }
    ASSERT_EQ(v, f.goal_node);
    const PlannedPath r = p.plan(m.starts[i], m.goals[i]);
    ASSERT_TRUE(r.found);
    EXPECT_LE(walked, 1.15 * r.length() + 0.3) << "drone " << i;
    EXPECT_GE(walked, r.length() - 0.3) << "drone " << i;
    // The velocity: full speed towards a node down the field, P-control at the goal itself.
    bool ok = false;
    const Eigen::Vector3d v0 = field_velocity(p, f, m.starts[i], 0.5, 2.0, 1.0, &ok);
    EXPECT_TRUE(ok);
    EXPECT_NEAR(v0.norm(), 1.0, 1e-12);
    const Eigen::Vector3d near_goal = m.goals[i] + Eigen::Vector3d(0.1, 0, 0);
    const Eigen::Vector3d v1 = field_velocity(p, f, near_goal, 0.5, 2.0, 1.0, &ok);
    EXPECT_TRUE(ok);
    EXPECT_NEAR(v1[0], -0.2, 1e-12);
  }
  // Behind a floor-to-ceiling wall there is no route: no velocity.
  Map e = empty_map();
  Obstacle wall;
  wall.kind = ShapeKind::Box;
  wall.center = {5, 5, 1.5};
  wall.half = {0.1, 5, 1.5};
  e.obstacles.push_back(wall);
  const CollisionWorld ew(e);
  const Planner ep(DefaultPlannerDef(), e, ew);
  const GoalField f = ep.goal_field({8, 5, 1.5});
  bool ok = true;
  EXPECT_EQ(field_velocity(ep, f, {2, 5, 1.5}, 0.5, 2.0, 1.0, &ok), Eigen::Vector3d::Zero());
  EXPECT_FALSE(ok);
  EXPECT_TRUE((field_velocity(ep, f, {7, 2, 1.5}, 0.5, 2.0, 1.0, &ok), ok));
}

TEST(simPlanner, ActionsFlyTheCommandedVelocityUnderBothMappings) {
  for (ActionMapping mp : {ActionMapping::PerAxis, ActionMapping::VelocityAviary})
    for (const Eigen::Vector3d& v :
         {Eigen::Vector3d(0.3, -0.4, 0.1), Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(0.6, 0.8, 0)}) {
      double a[4];
      velocity_to_action(v, 1.0, mp, a);
      for (double x : a) EXPECT_LE(std::fabs(x), 1.0);
      EXPECT_LT((target_velocity(a, 1.0, mp) - v).norm(), 1e-12);
    }
}

TEST(simPlanner, FollowerStaysUnderTheSpeedLimitAndStopsForADroneItYieldsTo) {
  const Map m = empty_map();
  const CollisionWorld w(m);
  const PlannerDef def = DefaultPlannerDef();
  const PlannedPath r = Planner(def, m, w).plan({2, 5, 1.5}, {8, 5, 1.5});
  FollowState st;
  const Eigen::Vector3d v = follow(def, w, r, st, {2.5, 5.02, 1.5}, nullptr, 0, 1.0, 1.0 / 6);
  EXPECT_LE(v.norm(), 1.0 + 1e-12);
  EXPECT_GT(v[0], 0.5);
  EXPECT_LT(v[1], 0);  // pulled back onto the path
  OtherDrone blocker;
  blocker.pos = {2.7, 5, 1.5};
  blocker.yield_to = true;
  st = {};
  EXPECT_LT(follow(def, w, r, st, {2.5, 5, 1.5}, &blocker, 1, 1.0, 1.0 / 6).norm(), 1e-12);
  blocker.yield_to = false;  // lower priority: ignored
  st = {};
  EXPECT_GT(follow(def, w, r, st, {2.5, 5, 1.5}, &blocker, 1, 1.0, 1.0 / 6).norm(), 0.5);
}

// Two drones flying the same line towards each other: without dodging, the follower flies into the
// other drone; with drone_horizon, the safety filter sidesteps (or stops) so the straight-line closest
// approach over the horizon keeps 2 radius + drone_margin.
TEST(simPlanner, SafetyFilterDodgesADroneComingHeadOn) {
  const Map m = empty_map();
  const CollisionWorld w(m);
  FlightDef f = DefaultFlightDef();
  f.rates = {240, 240, 6};
  f.speed_limit = 1.0;
  f.action_mapping = ActionMapping::PerAxis;
  PlannerDef def = DefaultPlannerDef();
  const PlannedPath r = Planner(def, m, w).plan({2, 5, 1.5}, {8, 5, 1.5});
  QuadState s = state_at_rest({4.0, 5, 1.5});
  s.vel = {1.0, 0, 0};
  const DslPidState c{};
  OtherDrone other;
  other.pos = {4.8, 5, 1.5};
  other.vel = {-1.0, 0, 0};
  const double apart = 2 * f.drone.collision_radius + def.drone_margin;
  auto closest = [&](const Eigen::Vector3d& cmd) {
    const Eigen::Vector3d dp = other.pos - s.pos, dv = other.vel - cmd;
    const double t = std::clamp(-dp.dot(dv) / dv.squaredNorm(), 0.0, 1.0);
    return (dp + t * dv).norm();
  };
  FollowState st;
  const Eigen::Vector3d straight = follow_safe(def, f, w, r, st, s, c, &other, 1);
  EXPECT_LT(closest(straight), apart) << "without dodging the follower keeps to the path";
  def.drone_horizon = 1.0;
  st = {};
  const Eigen::Vector3d dodge = follow_safe(def, f, w, r, st, s, c, &other, 1);
  EXPECT_GE(closest(dodge), apart);
  EXPECT_LE(dodge.norm(), f.speed_limit + 1e-12);
  def.drone_horizon = -1;
  EXPECT_THROW(validate(def), std::invalid_argument);
}

TEST(simPlanner, BadDefinitionIsAnError) {
  PlannerDef d = DefaultPlannerDef();
  d.voxel = 0;
  EXPECT_THROW(validate(d), std::invalid_argument);
  const Map m = empty_map();
  const CollisionWorld w(m);
  EXPECT_THROW(Planner(d, m, w), std::invalid_argument);
}

}  // namespace
}  // namespace dtppo::sim
