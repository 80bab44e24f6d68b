// The feasibility check of generated maps: a 3D occupancy grid of voxels whose
// centres are closer than drone_radius + path_margin to an obstacle or the arena
// boundary, and a 6-connected flood fill; start and goal must share a component.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "sim/map_def.h"

namespace dtppo::sim {

struct PathCheckResult {
  bool all_connected = false;   // every drone and every slot of Map::slot_starts
  std::vector<bool> connected;  // per drone
  long free_voxels = 0, total_voxels = 0;
};

// Voxel centres lie on the cell borders (spacing cell/round(cell/voxel)), so the
// corridor centre lines are sampled exactly.
PathCheckResult check_paths(const Map& map, double voxel = 0.1);

}  // namespace dtppo::sim
