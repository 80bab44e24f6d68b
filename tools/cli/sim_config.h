// Maps the sim.* config keys onto the sim library's definition structs (the
// sim library itself never sees YAML or the config library).
#pragma once

#include <string>

#include "config/config.h"
#include "sim/map_def.h"
#include "sim/sim_def.h"

namespace dtppo::cli {

sim::SimDef sim_def_from_config(const config::Config& cfg);
// sim.action_mapping, checked.
sim::ActionMapping action_mapping_from_config(const config::Config& cfg);
// Arena, drones, corridor and the other map fields shared by every map.
sim::MapDef map_base_from_config(const config::Config& cfg);
// A named map preset (sim::preset_map) on top of map_base_from_config.
sim::MapDef map_from_config(const config::Config& cfg, const std::string& name);

}  // namespace dtppo::cli
