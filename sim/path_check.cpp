#include "sim/path_check.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace dtppo::sim {

PathCheckResult check_paths(const Map& map, double voxel) {
  const MapDef& d = map.def;
  const double W = d.arena.size_x, D = d.arena.size_y, H = d.arena.size_z;
  const int ncx = std::max(1, static_cast<int>(std::lround(W / d.cell_size)));
  const int ncy = std::max(1, static_cast<int>(std::lround(D / d.cell_size)));
  // Spacing that divides a cell, so voxel centres fall on the cell borders.
  const int kx = std::max(1, static_cast<int>(std::lround(W / ncx / voxel)));
  const int ky = std::max(1, static_cast<int>(std::lround(D / ncy / voxel)));
  const int nx = ncx * kx, ny = ncy * ky, nz = std::max(2, static_cast<int>(std::lround(H / voxel)));
  const double hx = W / nx, hy = D / ny, hz = H / nz;
  const double clear = d.drone_radius + d.path_margin;
  // Voxel (i, j, k) has its centre at (i hx, j hy, k hz), 0 < i < nx etc.
  auto index = [&](int i, int j, int k) { return (static_cast<long>(k) * (ny + 1) + j) * (nx + 1) + i; };
  const long total = static_cast<long>(nx + 1) * (ny + 1) * (nz + 1);
  std::vector<std::uint8_t> blocked(static_cast<size_t>(total), 0);
  for (int k = 0; k <= nz; ++k)
    for (int j = 0; j <= ny; ++j)
      for (int i = 0; i <= nx; ++i) {
        const double x = i * hx, y = j * hy, z = k * hz;
        if (x < clear || W - x < clear || y < clear || D - y < clear || z < clear || H - z < clear)
          blocked[static_cast<size_t>(index(i, j, k))] = 1;
      }
  for (const auto& o : map.obstacles) {
    const Eigen::Vector3d lo = o.center - o.half - Eigen::Vector3d::Constant(clear);
    const Eigen::Vector3d hi = o.center + o.half + Eigen::Vector3d::Constant(clear);
    const int i0 = std::max(0, static_cast<int>(std::floor(lo[0] / hx))),
              i1 = std::min(nx, static_cast<int>(std::ceil(hi[0] / hx)));
    const int j0 = std::max(0, static_cast<int>(std::floor(lo[1] / hy))),
              j1 = std::min(ny, static_cast<int>(std::ceil(hi[1] / hy)));
    const int k0 = std::max(0, static_cast<int>(std::floor(lo[2] / hz))),
              k1 = std::min(nz, static_cast<int>(std::ceil(hi[2] / hz)));
    for (int k = k0; k <= k1; ++k)
      for (int j = j0; j <= j1; ++j)
        for (int i = i0; i <= i1; ++i) {
          auto& b = blocked[static_cast<size_t>(index(i, j, k))];
          if (!b && signed_distance(o, {i * hx, j * hy, k * hz}) < clear) b = 1;
        }
  }
  // Flood fill: label the connected free components.
  std::vector<std::int32_t> label(static_cast<size_t>(total), -1);
  std::vector<long> queue;
  PathCheckResult r;
  r.total_voxels = total;
  std::int32_t next = 0;
  for (long s = 0; s < total; ++s) {
    if (blocked[static_cast<size_t>(s)] || label[static_cast<size_t>(s)] >= 0) continue;
    queue.clear();
    queue.push_back(s);
    label[static_cast<size_t>(s)] = next;
    for (size_t q = 0; q < queue.size(); ++q) {
      const long v = queue[q];
      ++r.free_voxels;
      const int i = static_cast<int>(v % (nx + 1)), j = static_cast<int>((v / (nx + 1)) % (ny + 1)),
                k = static_cast<int>(v / (static_cast<long>(nx + 1) * (ny + 1)));
      const int nb[6][3] = {{i - 1, j, k}, {i + 1, j, k}, {i, j - 1, k},
                            {i, j + 1, k}, {i, j, k - 1}, {i, j, k + 1}};
      for (const auto& n : nb) {
        if (n[0] < 0 || n[0] > nx || n[1] < 0 || n[1] > ny || n[2] < 0 || n[2] > nz) continue;
        const long w = index(n[0], n[1], n[2]);
        if (blocked[static_cast<size_t>(w)] || label[static_cast<size_t>(w)] >= 0) continue;
        label[static_cast<size_t>(w)] = next;
        queue.push_back(w);
      }
    }
    ++next;
  }
  auto label_at = [&](const Eigen::Vector3d& p) {
    const int i = static_cast<int>(std::lround(p[0] / hx)), j = static_cast<int>(std::lround(p[1] / hy)),
              k = static_cast<int>(std::lround(p[2] / hz));
    if (i < 0 || i > nx || j < 0 || j > ny || k < 0 || k > nz) return -1;
    return label[static_cast<size_t>(index(i, j, k))];
  };
  r.all_connected = true;
  for (size_t n = 0; n < map.slot_starts.size(); ++n) {
    const int a = label_at(map.slot_starts[n]), b = label_at(map.slot_goals[n]);
    r.all_connected = r.all_connected && a >= 0 && a == b;
  }
  for (size_t n = 0; n < map.starts.size(); ++n) {
    const int a = label_at(map.starts[n]), b = label_at(map.goals[n]);
    const bool ok = a >= 0 && a == b;
    r.connected.push_back(ok);
    r.all_connected = r.all_connected && ok;
  }
  return r;
}

}  // namespace dtppo::sim
