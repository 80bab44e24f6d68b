// A 3D clearance grid over a map's arena, shared by the generator's path check
// (sim/path_check.h) and the planner baseline (sim/planner.h). Nodes ("voxel
// centres") sit at (i hx, j hy, k hz), 0 <= i <= nx etc., with the xy spacing
// chosen to divide a map cell, so the corridor centre lines along the cell
// borders are sampled exactly. Each node stores its distance to the nearest
// obstacle surface or arena face, capped at `cap`; a node is blocked when that
// distance is below `clear` (drone radius + margin).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "sim/map_def.h"

namespace dtppo::sim {

struct OccupancyGrid {
  int nx = 0, ny = 0, nz = 0;  // nodes per axis are nx + 1, ny + 1, nz + 1
  double hx = 0, hy = 0, hz = 0;
  double clear = 0;               // blocked below this distance (m)
  double cap = 0;                 // stored distances are capped here (m)
  std::vector<double> clearance;  // per node, index() order

  long nodes() const { return static_cast<long>(nx + 1) * (ny + 1) * (nz + 1); }
  long index(int i, int j, int k) const { return (static_cast<long>(k) * (ny + 1) + j) * (nx + 1) + i; }
  void coords(long v, int* i, int* j, int* k) const {
    *i = static_cast<int>(v % (nx + 1));
    *j = static_cast<int>((v / (nx + 1)) % (ny + 1));
    *k = static_cast<int>(v / (static_cast<long>(nx + 1) * (ny + 1)));
  }
  bool inside(int i, int j, int k) const {
    return i >= 0 && i <= nx && j >= 0 && j <= ny && k >= 0 && k <= nz;
  }
  bool blocked(long v) const { return clearance[static_cast<std::size_t>(v)] < clear; }
  Eigen::Vector3d centre(long v) const {
    int i, j, k;
    coords(v, &i, &j, &k);
    return {i * hx, j * hy, k * hz};
  }
  // The node nearest p, or -1 when p is outside the arena.
  long nearest(const Eigen::Vector3d& p) const;
};

// voxel: target spacing (m, > 0); clear: blocking distance; cap >= clear: where
// distances stop being computed. Exact signed distances (sim/obstacle.h).
OccupancyGrid build_occupancy_grid(const Map& map, double voxel, double clear, double cap);

}  // namespace dtppo::sim
