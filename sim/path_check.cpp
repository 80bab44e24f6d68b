#include "sim/path_check.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "sim/occupancy_grid.h"

namespace dtppo::sim {

PathCheckResult check_paths(const Map& map, double voxel) {
  const MapDef& d = map.def;
  const double clear = d.drone_radius + d.path_margin;
  const OccupancyGrid g = build_occupancy_grid(map, voxel, clear, clear);
  const int nx = g.nx, ny = g.ny, nz = g.nz;
  auto index = [&](int i, int j, int k) { return g.index(i, j, k); };
  const long total = g.nodes();
  std::vector<std::uint8_t> blocked(static_cast<size_t>(total), 0);
  for (long v = 0; v < total; ++v) blocked[static_cast<size_t>(v)] = g.blocked(v) ? 1 : 0;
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
    const long v = g.nearest(p);
    return v < 0 ? -1 : label[static_cast<size_t>(v)];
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
