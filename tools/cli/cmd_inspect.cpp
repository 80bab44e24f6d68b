// `dtppo inspect`: print what a checkpoint or blob holds: config, tensors, sizes, arena
#include <iostream>
#include <memory>

#include "command.h"

namespace dtppo::cli {

void add_inspect_command(CLI::App& app, Runner& run) {
  auto* cmd =
      app.add_subcommand("inspect", "print what a checkpoint or blob holds: config, tensors, sizes, arena");
  auto opts = std::make_shared<ConfigOptions>();  // outlives parsing: the runner reads it
  add_config_options(cmd, *opts);
  cmd->callback([&run, opts] {
    run = [opts] {
      bool printed = false;
      load_config(*opts, &printed);
      if (printed) return kExitOk;
      std::cerr << "dtppo inspect: not implemented yet (issue #4)\n";
      return kExitFailure;
    };
  });
}

}  // namespace dtppo::cli
