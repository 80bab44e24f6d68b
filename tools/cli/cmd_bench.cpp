// `dtppo bench`: run the speed benchmarks (sim, runtime, trainer)
#include <iostream>
#include <memory>

#include "command.h"

namespace dtppo::cli {

void add_bench_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand("bench", "run the speed benchmarks (sim, runtime, trainer)");
  auto opts = std::make_shared<ConfigOptions>();  // outlives parsing: the runner reads it
  add_config_options(cmd, *opts);
  cmd->callback([&run, opts] {
    run = [opts] {
      bool printed = false;
      load_config(*opts, &printed);
      if (printed) return kExitOk;
      std::cerr << "dtppo bench: not implemented yet (issue #3)\n";
      return kExitFailure;
    };
  });
}

}  // namespace dtppo::cli
