// gym-pybullet-drones' DSLPIDControl (CF2X), ported operation by operation.
// Gains are part of the constant model; integrals and last_rpy are per-drone data.
#pragma once

#include <Eigen/Core>

#include "sim/drone_model.h"
#include "sim/quad_state.h"

namespace dtppo::sim {

struct DslPidGains {
  Eigen::Vector3d p_for{.4, .4, 1.25}, i_for{.05, .05, .05}, d_for{.2, .2, .5};
  Eigen::Vector3d p_tor{70000., 70000., 60000.}, i_tor{0., 0., 500.}, d_tor{20000., 20000., 12000.};
  double pwm2rpm_scale = 0.2685, pwm2rpm_const = 4070.3;
  double min_pwm = 20000, max_pwm = 65535;
  double torque_clip = 3200;
};

inline DslPidGains DefaultDslPidGains() {
  return DslPidGains{};
}

struct DslPidState {
  Eigen::Vector3d integral_pos_e = Eigen::Vector3d::Zero();
  Eigen::Vector3d integral_rpy_e = Eigen::Vector3d::Zero();
  Eigen::Vector3d last_rpy = Eigen::Vector3d::Zero();
};

// computeControl with target_pos = cur_pos, target_rpy = (0, 0, target_yaw),
// target_rpy_rates = 0 (what VelocityAviary passes). Writes the 4 RPMs.
void dsl_pid_compute(const DroneParams& p, const DslPidGains& g, double dt, const QuadState& s,
                     const Eigen::Vector3d& target_pos, const Eigen::Vector3d& target_vel, double target_yaw,
                     DslPidState& c, double rpm_out[4]);

}  // namespace dtppo::sim
