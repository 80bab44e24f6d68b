// The static obstacles of one map for collision and sensing queries: a Box2D
// b2DynamicTree over the obstacles' xy footprints (broad phase and ray casts),
// libccd MPR (narrow phase), exact closest-point depth and normal, and the arena box.
// Built once per map; every query is const and allocation-free.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "sim/map_def.h"

class b2DynamicTree;

namespace dtppo::sim {

struct Contact {
  double depth = 0;                                  // m
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();  // unit; moving the sphere by depth * normal separates it
};

class CollisionWorld {
 public:
  explicit CollisionWorld(const Map& map);
  ~CollisionWorld();
  CollisionWorld(const CollisionWorld&) = delete;
  CollisionWorld& operator=(const CollisionWorld&) = delete;

  // Obstacle contacts of the sphere (c, r); writes up to `max` and returns how many.
  int obstacle_contacts(const Eigen::Vector3d& c, double r, Contact* out, int max) const;
  // Arena boundary contacts (the sphere leaving [0,x]x[0,y]x[0,z]).
  int arena_contacts(const Eigen::Vector3d& c, double r, Contact* out, int max) const;
  // Distance from c to the nearest obstacle surface or arena face, capped at `cap`.
  double clearance(const Eigen::Vector3d& c, double cap) const;
  // Hit distance of the ray p + t d (|d| = 1) against obstacles and arena faces, capped at `range`.
  double ray(const Eigen::Vector3d& p, const Eigen::Vector3d& d, double range) const;

  const std::vector<Obstacle>& obstacles() const { return obstacles_; }

 private:
  std::vector<Obstacle> obstacles_;
  ArenaDef arena_;
  std::unique_ptr<b2DynamicTree> tree_;
};

}  // namespace dtppo::sim
