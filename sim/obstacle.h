// Obstacle shapes of the maps: axis-aligned boxes, vertical cylinders, spheres.
// Analytic volume, distance and ray hits (libccd support lives in collision_world.cpp).
#pragma once

#include <Eigen/Core>
#include <cstdint>

namespace dtppo::sim {

enum class ShapeKind : std::uint8_t { Box, Cylinder, Sphere };

struct Obstacle {
  ShapeKind kind = ShapeKind::Box;
  Eigen::Vector3d center = Eigen::Vector3d::Zero();
  // Box: half extents. Cylinder (axis z): (radius, radius, half height). Sphere: (radius, radius, radius).
  Eigen::Vector3d half = Eigen::Vector3d::Zero();
};

double volume(const Obstacle& o);
// Distance from p to the shape's surface, negative inside (exact for all three shapes).
double signed_distance(const Obstacle& o, const Eigen::Vector3d& p);
// Outward unit normal of the surface point nearest p (exact); with
// signed_distance this gives the depth and direction to push a sphere out.
Eigen::Vector3d surface_normal(const Obstacle& o, const Eigen::Vector3d& p);
// Smallest t in [0, t_max] with p + t d on the shape (|d| = 1); t_max when there is none.
// A ray starting inside hits at t = 0.
double ray_hit(const Obstacle& o, const Eigen::Vector3d& p, const Eigen::Vector3d& d, double t_max);

}  // namespace dtppo::sim
