// The Crazyflie CF2X as gym-pybullet-drones models it (cf2x.urdf, BaseAviary
// derived constants). Part of the constant model: shared by every env.
#pragma once

#include <cmath>

namespace dtppo::sim {

struct DroneParams {
  double mass = 0.027;                               // kg
  double arm = 0.0397;                               // m, centre to motor
  double kf = 3.16e-10;                              // N / RPM^2
  double km = 7.94e-12;                              // N m / RPM^2
  double ixx = 1.4e-5, iyy = 1.4e-5, izz = 2.17e-5;  // kg m^2
  double thrust2weight = 2.25;
  double g = 9.8;                  // m/s^2
  double collision_radius = 0.06;  // m, the sphere used for collisions and clearance
  double max_speed_kmh = 30.0;

  double weight() const { return g * mass; }  // upstream GRAVITY
  double hover_rpm() const { return std::sqrt(weight() / (4 * kf)); }
  double max_rpm() const { return std::sqrt(thrust2weight * weight() / (4 * kf)); }
};

inline DroneParams DefaultCf2x() {
  return DroneParams{};
}

// Throws std::invalid_argument naming the first bad field.
void validate(const DroneParams& p);

}  // namespace dtppo::sim
