// The named maps: 9 training maps (3 scenes x {10, 25, 50} %) and 6 unseen test
// maps (3 scenes x {10, 50} %, other seeds).
#pragma once

#include <string>
#include <vector>

#include "sim/map_def.h"

namespace dtppo::sim {

// "I-10", "I-25", "I-50", "II-10", ..., "III-50".
std::vector<std::string> training_map_names();
// "I-10-test", "I-50-test", "II-10-test", "II-50-test", "III-10-test", "III-50-test".
std::vector<std::string> test_map_names();

// The 15 presets carry the obstacle count and size distribution that `dtppo
// tune map` solved for (ObstacleGenDef, checked in as a table in
// map_presets.cpp), so each one hits its density within 0.25 percentage point
// as drawn. The table holds for the geometry it was solved on: the default
// arena (10 x 10 x 3 m), cell (2 m) and corridor (0.24 m). Other geometries and
// other densities use the automatic mode (ObstacleGenDef::count = 0).
//
// `name` is <scene>-<density>[-test]: scene I, II or III, density an integer
// percent in [0, 60] (the 15 presets above, or any other density). The scene,
// density and seed come from the name; everything else (arena, drones, corridor)
// from `base`. Training seed 100*scene + density, test seed 100000 + 100*scene +
// density. Throws std::invalid_argument for a bad name.
// The tuned ObstacleGenDef applies when base has the tuned geometry and
// base.gen.count is 0 (a base with its own gen keeps it).
MapDef preset_map(const std::string& name, const MapDef& base = DefaultMapDef());

// The checked-in tuned parameters of one of the 15 presets, or nullptr.
const ObstacleGenDef* tuned_obstacle_gen(const std::string& name);
// Whether `base` has the arena, cell and corridor the table was tuned for.
bool has_tuned_geometry(const MapDef& base);

}  // namespace dtppo::sim
