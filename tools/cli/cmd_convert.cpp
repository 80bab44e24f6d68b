// `dtppo convert`: turn a checkpoint into a runtime blob (f32 or fixed point) or a C array
#include <iostream>
#include <memory>

#include "command.h"

namespace dtppo::cli {

void add_convert_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand("convert",
                                 "turn a checkpoint into a runtime blob (f32 or fixed point) or a C array");
  auto opts = std::make_shared<ConfigOptions>();  // outlives parsing: the runner reads it
  add_config_options(cmd, *opts);
  cmd->callback([&run, opts] {
    run = [opts] {
      bool printed = false;
      load_config(*opts, &printed);
      if (printed) return kExitOk;
      std::cerr << "dtppo convert: not implemented yet (issue #4)\n";
      return kExitFailure;
    };
  });
}

}  // namespace dtppo::cli
