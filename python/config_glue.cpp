#include "config_glue.h"

#include "sim_config.h"

namespace dtppo::python {

config::Config resolve_config(const std::vector<std::string>& files,
                              const std::vector<std::string>& overrides) {
  config::Config cfg(config::toolkit_schema());
  for (const auto& f : files) cfg.merge_file(f);
  for (const auto& o : overrides) cfg.set(o);
  return cfg;
}

EnvDefs env_defs_from_config(const config::Config& cfg, const std::vector<std::string>& maps) {
  EnvDefs d;
  d.sim = cli::sim_def_from_config(cfg);
  d.map_names = maps.empty() ? cfg.get_strings("sim.map.train") : maps;
  if (d.map_names.empty()) throw std::invalid_argument("sim.map.train names no map");
  for (const auto& name : d.map_names) d.maps.push_back(cli::map_from_config(cfg, name));
  return d;
}

}  // namespace dtppo::python
