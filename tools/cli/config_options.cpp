#include <iostream>

#include "command.h"

namespace dtppo::cli {

void add_config_options(CLI::App* cmd, ConfigOptions& opts) {
  cmd->add_option("-c,--config", opts.files, "YAML config file(s) from configs/, merged in order");
  cmd->add_option("--set", opts.overrides, "override one key: --set sim.ctrl_hz=48 (repeatable)");
  cmd->add_flag("--print-config", opts.print, "print the fully resolved config and exit");
}

config::Config load_config(const ConfigOptions& opts, bool* printed_only) {
  config::Config cfg(config::toolkit_schema());
  for (const auto& f : opts.files) cfg.merge_file(f);
  for (const auto& o : opts.overrides) cfg.set(o);
  if (printed_only != nullptr) *printed_only = opts.print;
  if (opts.print) std::cout << cfg.to_yaml();
  return cfg;
}

}  // namespace dtppo::cli
