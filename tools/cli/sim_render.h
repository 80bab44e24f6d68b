// `dtppo sim render`: a PNG with a top view (x-y) and a side view (x-z) of a
// map, its starts (green), goals (red) and optional drone paths.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "sim/map_def.h"

namespace dtppo::cli {

// paths[k]: the positions of one drone over time.
void render_map_png(const sim::Map& map, const std::vector<std::vector<Eigen::Vector3d>>& paths,
                    const std::string& png_path, int px_per_m = 60);

}  // namespace dtppo::cli
