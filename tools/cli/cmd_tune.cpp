// `dtppo tune`: Ceres/NLopt tuning: sysid, map generator, reward weights
#include <iostream>
#include <memory>

#include "command.h"

namespace dtppo::cli {

void add_tune_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand("tune", "Ceres/NLopt tuning: sysid, map generator, reward weights");
  auto opts = std::make_shared<ConfigOptions>();  // outlives parsing: the runner reads it
  add_config_options(cmd, *opts);
  cmd->callback([&run, opts] {
    run = [opts] {
      bool printed = false;
      load_config(*opts, &printed);
      if (printed) return kExitOk;
      std::cerr << "dtppo tune: not implemented yet (issue #8)\n";
      return kExitFailure;
    };
  });
}

}  // namespace dtppo::cli
