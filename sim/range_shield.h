// Range shield: an onboard safety filter on the policy's velocity command, in the spirit of PX4's
// Collision Prevention. It reads only what the drone itself senses and the policy is given (its range
// scan, its velocity, its neighbours' relative positions and velocities: the policy's feature row,
// sim/observation_layout.h) and limits the command's speed towards whatever is near, so that the drone
// could still stop in front of it; the speed along obstacles (sliding past them) is kept.
//
// For every ray k with unit direction u_k and reading d_k, and every neighbour at distance |p| in
// direction n, the command v must satisfy a half-space constraint
//   v . u_k <= c(d_k - radius - margin - lag max(0, v_0 . u_k))  (obstacles, arena faces)
//   v . n   <= v_n . n + c(|p| - 2 radius - drone_margin) / 2   (drones: each takes half the gap)
// where c(s) is the largest speed from which the drone covers at most s metres when it holds the command
// for reaction_time and then brakes at brake_accel: c(s) = -a T + sqrt(a^2 T^2 + 2 a s); a gap already
// closed (s < 0) asks for s / T, i.e. backing away. v_0 is the drone's present velocity: the velocity
// loop lags a new command and overshoots it (measured: up to 2x the command on abrupt changes), so the
// distance it carries the drone before braking starts is taken off the gap. Between two neighbouring
// horizontal rays that both hit, the chord between the hit points adds one more constraint (a wall at
// an angle to both rays is nearer than either reading). The filtered command is the point nearest to v that
// meets every constraint and the speed limit, found by cyclic projection (a few passes over the
// half-spaces, then a last scale towards zero if a constraint is still broken).
//
// What it cannot see it cannot avoid: an obstacle between two rays, or above or below the horizontal
// ray fan (scene III's floating blocks), is invisible until a ray hits it. It is a filter, not a
// guarantee: flown blind at the goal on the pillar maps it still lets a few flights touch (docs/SIM.md).
#pragma once

namespace dtppo::sim {

// Part of the simulated flight stack (SimDef::shield, config sim.shield.*), like PX4's Collision
// Prevention in the autopilot: between the policy's action and the velocity controller.
struct RangeShieldDef {
  bool enabled = false;            // off: the paper's setting, actions go straight to the controller
  double obstacle_margin = 0.04;   // m kept beyond the radius from what a ray hits (the maps' path margin)
  double drone_margin = 0.08;      // m kept beyond two radii from another drone
  double brake_accel = 2.0;        // m/s^2 the drone is assumed to brake at
  double reaction_time = 1.0 / 3;  // s: the command is held one decision (1/6 s at 6 Hz) + controller lag
  double lag = 0.2;                // s the present velocity is assumed to carry on before braking
  int passes = 16;                 // cyclic projection passes
};

RangeShieldDef DefaultRangeShieldDef();
void validate(const RangeShieldDef& d);  // throws std::invalid_argument naming the field

// Filters the target velocity v (m/s, ENU, in/out) of the drone of collision radius `radius` whose
// feature row is `features` (slot layout for n_rays rays; ray_dirs: n_rays unit vectors, 3 doubles each,
// as the sensing def draws them; a reading of `range` hit nothing). Never allocates.
void shield_velocity(const RangeShieldDef& def, double radius, const double* features, int n_rays,
                     const double* ray_dirs, double range, double speed_limit, double v[3]);

// The speed c(s) above, exposed for tests.
double shield_stop_speed(const RangeShieldDef& def, double gap);

}  // namespace dtppo::sim
