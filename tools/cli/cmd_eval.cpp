// `dtppo eval`: evaluate a checkpoint on seen or unseen maps; prints the paper's Table 1
#include <iostream>
#include <memory>

#include "command.h"

namespace dtppo::cli {

void add_eval_command(CLI::App& app, Runner& run) {
  auto* cmd =
      app.add_subcommand("eval", "evaluate a checkpoint on seen or unseen maps; prints the paper's Table 1");
  auto opts = std::make_shared<ConfigOptions>();  // outlives parsing: the runner reads it
  add_config_options(cmd, *opts);
  cmd->callback([&run, opts] {
    run = [opts] {
      bool printed = false;
      load_config(*opts, &printed);
      if (printed) return kExitOk;
      std::cerr << "dtppo eval: not implemented yet (issue #6)\n";
      return kExitFailure;
    };
  });
}

}  // namespace dtppo::cli
