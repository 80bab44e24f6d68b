// The constant model of one env (MuJoCo's mjModel): the sim definition, the
// generated map, its collision world and precomputed ray directions. Built once
// (this allocates), then shared read-only by any number of envs and threads.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "sim/collision_world.h"
#include "sim/map_def.h"
#include "sim/sim_def.h"

namespace dtppo::sim {

// The unit direction of every reading of the range scan (world frame), in scan order: the ring
// (horizontal_rays evenly spaced counter-clockwise from +x, alternating ray_tilt degrees up and down),
// then straight up and straight down when vertical_rays.
std::vector<Eigen::Vector3d> ray_directions(const SensingDef& s);

class WorldModel {
 public:
  // Validates `def` and builds the collision world. The map's drone radius
  // must equal the drone's collision radius.
  WorldModel(const SimDef& def, Map map);

  const SimDef& def() const { return def_; }
  const Map& map() const { return map_; }
  const CollisionWorld& world() const { return world_; }
  int drones() const { return static_cast<int>(map_.starts.size()); }
  int rays() const { return def_.sensing.rays(); }
  int obs_dim() const;
  int feature_dim() const;
  const std::vector<Eigen::Vector3d>& ray_dirs() const { return ray_dirs_; }

 private:
  SimDef def_;
  Map map_;
  CollisionWorld world_;
  std::vector<Eigen::Vector3d> ray_dirs_;
};

}  // namespace dtppo::sim
