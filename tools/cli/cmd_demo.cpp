// `dtppo demo`: the main job: train quick, convert, fly through HIL, print metrics
#include <iostream>
#include <memory>

#include "command.h"

namespace dtppo::cli {

void add_demo_command(CLI::App& app, Runner& run) {
  auto* cmd =
      app.add_subcommand("demo", "the main job: train quick, convert, fly through HIL, print metrics");
  auto opts = std::make_shared<ConfigOptions>();  // outlives parsing: the runner reads it
  add_config_options(cmd, *opts);
  cmd->callback([&run, opts] {
    run = [opts] {
      bool printed = false;
      load_config(*opts, &printed);
      if (printed) return kExitOk;
      std::cerr << "dtppo demo: not implemented yet (issue #7)\n";
      return kExitFailure;
    };
  });
}

}  // namespace dtppo::cli
