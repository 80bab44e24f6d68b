// The privileged planner baseline: it knows the map. A* on a 3D occupancy grid
// inflated by drone radius + margin, shortcut with swept-sphere line-of-sight
// checks, and a path follower that turns (state, path) into the same velocity
// action a learned policy emits (sim/velocity_action.h), one per decision step.
// Pure algorithm library: no I/O, no globals, no threads; Planner and plan()
// allocate, follow() does not.
//
// Other drones: the planner is centralised and prioritised. Drone 0 plans first,
// then drone 1, ...; each route is planned against the static map (the only hard
// constraint) and pays extra for passing near the routes already planned and near
// the other drones' starts and goals (an arrived drone hovers at its goal), so the
// routes are kept apart in space where the map allows it (in the floor-to-ceiling
// corridors they pass over or under each other). Timing is not planned. At run time
// a drone yields by priority: it brakes to stop short of a drone of higher priority
// (lower index) en route, or of any drone hovering at its goal, when that drone is
// within yield_clearance of the stretch of its own path it could reach before
// stopping. Lower-priority drones are ignored (they yield).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/collision_world.h"
#include "sim/env_data.h"
#include "sim/map_def.h"
#include "sim/occupancy_grid.h"
#include "sim/quad_flight.h"
#include "sim/velocity_action.h"

namespace dtppo::sim {

struct PlannerDef {
  // Grid and path.
  double voxel = 0.1;    // m, grid spacing target (xy spacing divides the map cell, see occupancy_grid.h)
  double margin = 0.04;  // m beyond the drone radius: the inflated radius nodes and segments must keep
  // Route preference: a node with clearance c < preferred_clearance costs (1 + clearance_weight *
  // (preferred - c) / (preferred - inflated)) per metre, so routes keep to corridor centres and wide gaps.
  double preferred_clearance = 0.3;  // m
  double clearance_weight = 4.0;
  // Other drones (see the header comment): nodes within avoid_radius of another drone's start or goal,
  // or of the route of a drone planned before (higher priority), cost avoid_weight more per metre.
  double avoid_radius = 0.3;  // m
  double avoid_weight = 10.0;
  // Shortcuts may not bring the path closer to obstacles than the grid route was (down to the inflated
  // radius): required clearance = max(inflated, min(preferred, route clearance) - shortcut_slack).
  double shortcut_slack = 0.02;  // m
  // Follower.
  double lookahead = 0.3;         // m, carrot distance along the path
  double corner_angle = 3.2;      // rad: the carrot stops at turns sharper than this (3.2: never) ...
  double corner_reach = 0.05;     // ... until the drone is this close to them (m along the path)
  double cross_track_gain = 2.0;  // 1/s, velocity towards the path per metre off it
  double max_accel = 1.5;         // m/s^2, braking rate for corners, the goal and yielding
  double corner_speed = 0.35;     // m/s through a 90 degree turn (linear in the angle, full speed at 0)
  double tight_speed = 0.5;       // m/s when the drone's own clearance is at the inflated radius ...
  double tight_clearance = 0.25;  // ... rising linearly to full speed at this clearance (m)
  double goal_gain = 2.0;         // 1/s, velocity per metre of goal error on the final approach
  // Safety filter (follow_safe): the command is flown ahead through the drone's own controller and
  // dynamics (a copy of its state) for safety_horizon decisions; the fastest of the speed scales
  // 1, 0.7, 0.45, 0.2, 0 whose predicted flight keeps clearance >= drone radius + safety_margin is
  // sent (none: the one with the most clearance).
  double safety_margin = 0.025;   // m
  int safety_horizon = 2;         // decisions
  double yield_clearance = 0.25;  // m, a drone this close to the path ahead blocks it
  double yield_stop = 0.3;        // m, how far before the blocked point the yielding drone stops
  // Getting out of the way (0 = off, the baseline's setting: its routes are kept apart when planned,
  // and it yields by priority). When > 0 (PPO's imitation teacher, which has no centralised priorities),
  // the safety filter also refuses a command that would bring the drone within 2 radius + drone_margin
  // of any other drone within drone_horizon seconds (both flying straight at their velocities, the
  // other's measured, its own commanded), and when slowing down does not help, it tries sidesteps (the
  // path direction turned by 45-180 degrees, then up and down).
  double drone_horizon = 0;    // s
  double drone_margin = 0.08;  // m
};

inline PlannerDef DefaultPlannerDef() {
  return PlannerDef{};
}
// Throws std::invalid_argument naming the bad field.
void validate(const PlannerDef& d);

// A drone's route: polyline from start to goal, and the grid route before shortcutting.
struct PlannedPath {
  bool found = false;
  std::vector<Eigen::Vector3d> points;  // start ... goal (the exact start and goal)
  std::vector<Eigen::Vector3d> grid_route;
  std::vector<double> s;  // arc length at each point
  double inflated = 0;    // m, drone radius + margin the path keeps
  double length() const { return s.empty() ? 0 : s.back(); }
};

// Every grid node's next step on its cheapest static route to one goal (plan()'s costs without the
// other drones): a route for every start at once, and one that depends on where the drone is, not on
// where it started. Allocates (a 32-bit index per node).
struct GoalField {
  Eigen::Vector3d goal = Eigen::Vector3d::Zero();
  long goal_node = -1;             // -1: the goal is blocked or outside the arena
  std::vector<std::int32_t> next;  // per node: the next node towards the goal, -1 unreachable
};

// The inflated grid of one map: build once (allocates), plan every drone on it; plan() is const.
class Planner {
 public:
  Planner(const PlannerDef& def, const Map& map, const CollisionWorld& world);

  // What a route should keep away from (soft costs, never walls).
  struct Avoid {
    std::vector<Eigen::Vector3d> points;                      // other drones' starts and goals
    std::vector<const std::vector<Eigen::Vector3d>*> routes;  // routes planned before (polylines)
  };
  // Route from start to goal. found = false when no route keeps the inflated clearance (start or goal
  // blocked, or no connection).
  PlannedPath plan(const Eigen::Vector3d& start, const Eigen::Vector3d& goal, const Avoid& avoid = {}) const;
  // Whether the straight segment a-b keeps clearance >= required (sphere-traced against the exact
  // shapes; between samples the clearance can dip by at most kSegmentStep / 2 below a sample's).
  bool segment_clear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double required) const;
  // The field of the cheapest static routes to goal from every node (Dijkstra from the goal).
  GoalField goal_field(const Eigen::Vector3d& goal) const;
  // The nearest node to p, or the freest node within two voxels that p sees when it is blocked; -1 if
  // none.
  long snap(const Eigen::Vector3d& p) const;
  double inflated() const { return inflated_; }
  const OccupancyGrid& grid() const { return grid_; }
  static constexpr double kSegmentStep = 0.005;  // m, smallest sphere-tracing step

 private:
  PlannerDef def_;
  const CollisionWorld& world_;
  double inflated_;
  OccupancyGrid grid_;

  double preferred() const;                // preferred clearance, above the inflated radius
  double clearance_penalty(long v) const;  // extra cost per metre at node v for its low clearance
  // Calls f(w, metres) for every 26-neighbour w of v that is free; no corner cutting (a diagonal move
  // needs every node of its unit box free).
  template <class F>
  void for_each_move(long v, F&& f) const;
};

// The velocity along a goal field from pos: speed_limit at the node `lookahead` metres down the field,
// or, when the goal is within that, goal_gain times the goal error (capped at speed_limit). ok = false
// (and zero) when pos has no route to the goal. No braking, no other drones: what the drone's own
// onboard shield handles (sim/range_shield.h). Allocation-free.
Eigen::Vector3d field_velocity(const Planner& planner, const GoalField& field, const Eigen::Vector3d& pos,
                               double lookahead, double goal_gain, double speed_limit, bool* ok);

// What a drone following a path sees of another drone.
struct OtherDrone {
  Eigen::Vector3d pos = Eigen::Vector3d::Zero();
  Eigen::Vector3d vel = Eigen::Vector3d::Zero();
  bool yield_to = false;  // higher priority and en route, or hovering at its goal
};

// Whom a drone en route yields to (drones hovering at their goals always are).
enum class YieldRule {
  ArrivedOnly,  // nobody else
  ByIndex,      // drones of lower index (the planner baseline: centralised priorities)
  // Drones nearer their own goals: a priority a decentralised drone can evaluate from what it senses
  // (its goal vector and each neighbour's, which the neighbour tokens carry). It is a total order, so
  // two drones never both yield to each other.
  NearerGoal,
};

// The other active drones of env data `d` as drone `self` sees them, into out (room for every drone);
// returns how many.
int other_drones(const EnvData& d, int self, YieldRule rule, OtherDrone* out);

// Distance from pos to the path's polyline (infinity without a route).
double distance_to_path(const PlannedPath& path, const Eigen::Vector3d& pos);

// Per-drone follower state: progress along its path.
struct FollowState {
  double s = 0;  // arc length of the last projection onto the path
};

// One decision: the velocity (m/s, |v| <= speed_limit) for a drone at `pos` following `path` to its end
// (the goal), to be held for dt seconds (1 / decision rate). Speed rule: full speed_limit, lowered to
// the braking speed (max_accel, with a dt reaction delay) for the next corners (corner_speed at 90
// degrees), the goal and drones to yield to, and to tight_speed where the clearance of the path
// within braking reach is near the inflated radius. Allocation-free.
Eigen::Vector3d follow(const PlannerDef& def, const CollisionWorld& world, const PlannedPath& path,
                       FollowState& st, const Eigen::Vector3d& pos, const OtherDrone* others, int n_others,
                       double speed_limit, double dt);

// follow() through the safety filter above: the same velocity, or a slower one, never faster.
// `flight` is the drone's flight definition, s and c its current state and controller state (copied,
// not changed). Allocation-free.
Eigen::Vector3d follow_safe(const PlannerDef& def, const FlightDef& flight, const CollisionWorld& world,
                            const PlannedPath& path, FollowState& st, const QuadState& s,
                            const DslPidState& c, const OtherDrone* others, int n_others);

}  // namespace dtppo::sim
