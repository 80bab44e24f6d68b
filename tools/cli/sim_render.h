// `dtppo sim render`: a PNG with a top view (x-y) and a side view (x-z) of a
// map, its starts (green), goals (red) and optional drone paths with their contacts.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "sim/map_def.h"

namespace dtppo::cli {

// One drone's flown path. `contact[i]` marks a contact in the step that ended at pos[i] (empty: none
// recorded); `goal` is drawn when has_goal (eval traces carry it; with random starts the map's own
// layout is not what was flown).
struct DronePath {
  int drone = 0;
  std::vector<Eigen::Vector3d> pos;
  std::vector<bool> contact;
  bool has_goal = false;
  Eigen::Vector3d goal = Eigen::Vector3d::Zero();
};

// Paths are drawn in palette colours, each labelled with its drone number at its start and its goal;
// contacts are black crosses on the path. Without paths, the map's own starts (green) and goals (red).
void render_map_png(const sim::Map& map, const std::vector<DronePath>& paths, const std::string& png_path,
                    int px_per_m = 60);

}  // namespace dtppo::cli
