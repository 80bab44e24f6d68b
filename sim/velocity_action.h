// Policy action a = [a0, a1, a2, a3] in [-1, 1] -> target velocity (ENU, m/s).
// Two mappings; the runtime blob records which one a policy was trained with (formats/SPEC.md).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <string>

namespace dtppo::sim {

enum class ActionMapping : std::uint8_t {
  // gym-pybullet-drones VelocityAviary._preprocessAction (the paper's): only the direction of a[0:3]
  // counts, the speed is speed_limit |a3|; zero velocity when a[0:3] = 0.
  VelocityAviary = 0,
  // target_vel = speed_limit a[0:3], scaled back to speed_limit when |a[0:3]| > 1; a3 is not used.
  // The velocity is then linear in the action, so Gaussian exploration around the mean is zero-mean
  // velocity noise and a mean of 0 hovers (docs/TRAINING.md: learns far faster than VelocityAviary).
  PerAxis = 1,
};

inline Eigen::Vector3d target_velocity(const double a[4], double speed_limit,
                                       ActionMapping m = ActionMapping::VelocityAviary) {
  const double n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  if (n == 0) return Eigen::Vector3d::Zero();
  const double k =
      m == ActionMapping::PerAxis ? speed_limit / std::fmax(1.0, n) : speed_limit * std::fabs(a[3]) / n;
  return {k * a[0], k * a[1], k * a[2]};
}

// The action that flies velocity v under `mapping`: per_axis a[0:3] = v / speed_limit, a3 = |v| /
// speed_limit; velocity_aviary a[0:3] = v / |v|, a3 = |v| / speed_limit (all zero for v = 0).
// target_velocity(action) == v for |v| <= speed_limit.
inline void velocity_to_action(const Eigen::Vector3d& v, double speed_limit, ActionMapping mapping,
                               double action[4]) {
  const double n = v.norm();
  if (n == 0 || speed_limit <= 0) {
    action[0] = action[1] = action[2] = action[3] = 0;
    return;
  }
  const double frac = std::fmin(1.0, n / speed_limit);
  for (int k = 0; k < 3; ++k) action[k] = mapping == ActionMapping::PerAxis ? v[k] / speed_limit : v[k] / n;
  if (mapping == ActionMapping::PerAxis && n > speed_limit)
    for (int k = 0; k < 3; ++k) action[k] *= speed_limit / n;
  action[3] = frac;
}

// Config / checkpoint names: "velocity_aviary", "per_axis".
inline const char* action_mapping_name(ActionMapping m) {
  return m == ActionMapping::PerAxis ? "per_axis" : "velocity_aviary";
}
inline bool parse_action_mapping(const std::string& s, ActionMapping* m) {
  if (s == "velocity_aviary")
    *m = ActionMapping::VelocityAviary;
  else if (s == "per_axis")
    *m = ActionMapping::PerAxis;
  else
    return false;
  return true;
}

// gym-pybullet-drones: 3 % of the CF2X's 30 km/h = 0.25 m/s.
inline double gpd_speed_limit(double max_speed_kmh) {
  return 0.03 * max_speed_kmh * (1000.0 / 3600.0);
}

}  // namespace dtppo::sim
