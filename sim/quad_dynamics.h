// gym-pybullet-drones' Physics.DYN: one explicit sub-step of the CF2X rigid
// body (BaseAviary._dynamics + _integrateQ + the Bullet state round trip).
#pragma once

#include "sim/drone_model.h"
#include "sim/quad_state.h"

namespace dtppo::sim {

// Advances `s` by dt under the motor RPMs `rpm` (held over the sub-step).
void dyn_substep(const DroneParams& p, const double rpm[4], double dt, QuadState& s);

// _integrateQ: the exact exponential map of a constant body rate w over dt.
Quat integrate_quaternion(const Quat& q, const Eigen::Vector3d& w, double dt);

}  // namespace dtppo::sim
