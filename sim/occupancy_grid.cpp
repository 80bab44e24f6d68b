#include "sim/occupancy_grid.h"

#include <algorithm>
#include <cmath>

namespace dtppo::sim {

long OccupancyGrid::nearest(const Eigen::Vector3d& p) const {
  const long i = std::lround(p[0] / hx), j = std::lround(p[1] / hy), k = std::lround(p[2] / hz);
  if (i < 0 || i > nx || j < 0 || j > ny || k < 0 || k > nz) return -1;
  return index(static_cast<int>(i), static_cast<int>(j), static_cast<int>(k));
}

OccupancyGrid build_occupancy_grid(const Map& map, double voxel, double clear, double cap) {
  const MapDef& d = map.def;
  const double W = d.arena.size_x, D = d.arena.size_y, H = d.arena.size_z;
  const int ncx = std::max(1, static_cast<int>(std::lround(W / d.cell_size)));
  const int ncy = std::max(1, static_cast<int>(std::lround(D / d.cell_size)));
  // Spacing that divides a cell, so node centres fall on the cell borders.
  const int kx = std::max(1, static_cast<int>(std::lround(W / ncx / voxel)));
  const int ky = std::max(1, static_cast<int>(std::lround(D / ncy / voxel)));
  OccupancyGrid g;
  g.nx = ncx * kx;
  g.ny = ncy * ky;
  g.nz = std::max(2, static_cast<int>(std::lround(H / voxel)));
  g.hx = W / g.nx;
  g.hy = D / g.ny;
  g.hz = H / g.nz;
  g.clear = clear;
  g.cap = std::max(cap, clear);
  g.clearance.assign(static_cast<std::size_t>(g.nodes()), g.cap);
  for (int k = 0; k <= g.nz; ++k)
    for (int j = 0; j <= g.ny; ++j)
      for (int i = 0; i <= g.nx; ++i) {
        const double x = i * g.hx, y = j * g.hy, z = k * g.hz;
        const double a = std::min({x, W - x, y, D - y, z, H - z});
        auto& c = g.clearance[static_cast<std::size_t>(g.index(i, j, k))];
        c = std::min(c, a);
      }
  for (const auto& o : map.obstacles) {
    const Eigen::Vector3d lo = o.center - o.half - Eigen::Vector3d::Constant(g.cap);
    const Eigen::Vector3d hi = o.center + o.half + Eigen::Vector3d::Constant(g.cap);
    const int i0 = std::max(0, static_cast<int>(std::floor(lo[0] / g.hx))),
              i1 = std::min(g.nx, static_cast<int>(std::ceil(hi[0] / g.hx)));
    const int j0 = std::max(0, static_cast<int>(std::floor(lo[1] / g.hy))),
              j1 = std::min(g.ny, static_cast<int>(std::ceil(hi[1] / g.hy)));
    const int k0 = std::max(0, static_cast<int>(std::floor(lo[2] / g.hz))),
              k1 = std::min(g.nz, static_cast<int>(std::ceil(hi[2] / g.hz)));
    for (int k = k0; k <= k1; ++k)
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          auto& c = g.clearance[static_cast<std::size_t>(g.index(i, j, k))];
          c = std::min(c, signed_distance(o, {i * g.hx, j * g.hy, k * g.hz}));
        }
  }
  return g;
}

}  // namespace dtppo::sim
