// The config a Python caller names (YAML files + key=value overrides), resolved exactly as the CLI's
// --config / --set do (tools/cli/config_options.cpp): the same schema, merge order and error messages.
#pragma once

#include <string>
#include <vector>

#include "config/config.h"
#include "sim/map_def.h"
#include "sim/sim_def.h"

namespace dtppo::python {

// Files are merged in order, then each "key=value" override; throws config::ConfigError.
config::Config resolve_config(const std::vector<std::string>& files,
                              const std::vector<std::string>& overrides);

// What `dtppo train` builds from a config: the SimDef and one MapDef per name of `maps` (empty:
// sim.map.train). Throws std::invalid_argument naming the bad field or map.
struct EnvDefs {
  sim::SimDef sim;
  std::vector<std::string> map_names;
  std::vector<sim::MapDef> maps;
};
EnvDefs env_defs_from_config(const config::Config& cfg, const std::vector<std::string>& maps);

}  // namespace dtppo::python
