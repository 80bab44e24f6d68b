// VelocityAviary._preprocessAction: a = [vx, vy, vz, vM] -> target velocity.
// Only the direction of a[0:3] counts; the speed is speed_limit * |a[3]|.
#pragma once

#include <Eigen/Core>
#include <cmath>

namespace dtppo::sim {

inline Eigen::Vector3d target_velocity(const double a[4], double speed_limit) {
  const double n = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  if (n == 0) return Eigen::Vector3d::Zero();
  const double k = speed_limit * std::fabs(a[3]);
  return {k * (a[0] / n), k * (a[1] / n), k * (a[2] / n)};
}

// gym-pybullet-drones: 3 % of the CF2X's 30 km/h = 0.25 m/s.
inline double gpd_speed_limit(double max_speed_kmh) {
  return 0.03 * max_speed_kmh * (1000.0 / 3600.0);
}

}  // namespace dtppo::sim
