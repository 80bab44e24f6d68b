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

// `name` is <scene>-<density>[-test]: scene I, II or III, density an integer
// percent in [0, 60] (the 15 presets above, or any other density). The scene,
// density and seed come from the name; everything else (arena, drones, corridor)
// from `base`. Training seed 100*scene + density, test seed 100000 + 100*scene +
// density. Throws std::invalid_argument for a bad name.
MapDef preset_map(const std::string& name, const MapDef& base = DefaultMapDef());

}  // namespace dtppo::sim
