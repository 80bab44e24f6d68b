// Builds a Map from a MapDef: obstacles at the requested density, start/goal
// pairs that cross, and a checked collision-free path for every pair.
#pragma once

#include "sim/map_def.h"

namespace dtppo::sim {

// Deterministic: the same MapDef gives the same Map, bit for bit. Throws
// std::invalid_argument for a bad or unreachable definition (e.g. a density the
// scene cannot reach with the given corridor) and std::runtime_error if the
// path check fails.
Map generate_map(const MapDef& def);

// The obstacles of a tuned definition (def.gen.count > 0) exactly as drawn,
// before any density fix-up, and their density (fraction of the arena volume).
// No drones, no path check: what `dtppo tune map` evaluates thousands of times.
struct ObstacleDraft {
  std::vector<Obstacle> obstacles;
  double density = 0;
};
ObstacleDraft draft_obstacles(const MapDef& def);

}  // namespace dtppo::sim
