// Range shield: an onboard safety filter on the policy's velocity command, in the spirit of PX4's
// Collision Prevention. It reads only what the drone itself senses and the policy is given (its range
// scan, its velocity, its neighbours' relative positions and velocities: the policy's feature row,
// sim/observation_layout.h) and limits the command's speed towards whatever is near, so that the drone
// could still stop in front of it; the speed along obstacles (sliding past them) is kept.
//
// The constraints and their projection are the blob format's range shield
// (formats/include/dtppo/formats/range_shield.h, one implementation for the sim and the drone); this
// header holds the sim's definition of it (config sim.shield.*).
//
// What it cannot see it cannot avoid: an obstacle between two rays, or above or below the horizontal
// ray fan (scene III's floating blocks), is invisible until a ray hits it. It is a filter, not a
// guarantee: flown blind at the goal on the pillar maps it still lets a few flights touch (docs/SIM.md).
#pragma once

#include "dtppo/formats/range_shield.h"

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
  // m; > 0: a ring ray's hit in line (within this) with two neighbouring hits lies on a face, and the
  // face's line holds the drone off instead of a wall square to the ray, so a drone flying along a wall
  // is not braked by the rays that meet it at a slant (SIM.md). 0: every ray is a wall square to it.
  double face_tolerance = 0.0;
  // m; > 0: a ring ray's hit on a circle through four consecutive ring hits (within this) lies on a
  // vertical cylinder, and the circle's nearest point holds the drone off instead of a wall square to the
  // ray, so a drone flying round a cylinder is not braked (SIM.md). 0: no circles.
  double circle_tolerance = 0.0;
};

RangeShieldDef DefaultRangeShieldDef();
void validate(const RangeShieldDef& d);  // throws std::invalid_argument naming the field

// Filters the target velocity v (m/s, ENU, in/out) of the drone of collision radius `radius` whose
// feature row is `features` (slot layout for n_rays rays; ray_dirs: n_rays unit vectors, 3 doubles each,
// as the sensing def draws them; a reading of `range` hit nothing). Never allocates.
void shield_velocity(const RangeShieldDef& def, double radius, const double* features, int n_rays,
                     const double* ray_dirs, double range, double speed_limit, double v[3]);

// The speed c(s) of the constraints, exposed for tests.
double shield_stop_speed(const RangeShieldDef& def, double gap);

// The format's parameters of this definition for a drone of collision radius `radius` (what a blob
// stores, SPEC.md "Range shield").
formats::RangeShieldParams<double> shield_params(const RangeShieldDef& def, double radius, int n_rays,
                                                 const double* ray_dirs, double range, double speed_limit);

}  // namespace dtppo::sim
