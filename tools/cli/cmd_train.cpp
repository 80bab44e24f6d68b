// `dtppo train`: train a policy with PPO on the co-training maps (configs/<name>.yaml)
#include <iostream>
#include <memory>

#include "command.h"

namespace dtppo::cli {

void add_train_command(CLI::App& app, Runner& run) {
  auto* cmd =
      app.add_subcommand("train", "train a policy with PPO on the co-training maps (configs/<name>.yaml)");
  auto opts = std::make_shared<ConfigOptions>();  // outlives parsing: the runner reads it
  add_config_options(cmd, *opts);
  cmd->callback([&run, opts] {
    run = [opts] {
      bool printed = false;
      load_config(*opts, &printed);
      if (printed) return kExitOk;
      std::cerr << "dtppo train: not implemented yet (issue #6)\n";
      return kExitFailure;
    };
  });
}

}  // namespace dtppo::cli
