// `dtppo sim`: simulator tools: trace a flight, render a map
#include <iostream>
#include <memory>

#include "command.h"

namespace dtppo::cli {

void add_sim_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand("sim", "simulator tools: trace a flight, render a map");
  auto opts = std::make_shared<ConfigOptions>();  // outlives parsing: the runner reads it
  add_config_options(cmd, *opts);
  cmd->callback([&run, opts] {
    run = [opts] {
      bool printed = false;
      load_config(*opts, &printed);
      if (printed) return kExitOk;
      std::cerr << "dtppo sim: not implemented yet (issue #3)\n";
      return kExitFailure;
    };
  });
}

}  // namespace dtppo::cli
