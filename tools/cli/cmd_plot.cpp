// `dtppo plot`: learning curves of one or more training runs (their metrics.csv)
// as one PNG: a grid of panels against env_steps, one line per run.
#include <iostream>
#include <memory>

#include "command.h"
#include "file_guard.h"
#include "learning_curves.h"

namespace dtppo::cli {
namespace {

struct PlotOptions {
  std::vector<std::string> files;
  std::vector<std::string> labels;
  std::string out;
};

int run_plot(const PlotOptions& o) {
  refuse_overwriting_input("plot --output", o.out, o.files);
  if (!o.labels.empty() && o.labels.size() != o.files.size())
    throw UsageError("--label given " + std::to_string(o.labels.size()) + " times for " +
                     std::to_string(o.files.size()) + " metrics files (give one per file, or none)");
  std::vector<MetricsRun> runs;
  const auto columns = learning_curve_columns();
  for (size_t k = 0; k < o.files.size(); ++k) {
    const std::string label = o.labels.empty() ? default_run_label(o.files[k]) : o.labels[k];
    try {
      runs.push_back(read_metrics_csv(o.files[k], columns, label));  // malformed: invalid_argument, exit 2
    } catch (const std::runtime_error& e) {
      throw UsageError(e.what());  // an unreadable input file is bad input too
    }
  }
  plot_learning_curves(runs, o.out);
  std::cerr << "plot: " << runs.size() << (runs.size() == 1 ? " run" : " runs") << " -> " << o.out << "\n";
  return kExitOk;
}

}  // namespace

void add_plot_command(CLI::App& app, Runner& run) {
  auto* cmd = app.add_subcommand("plot", "draw learning curves (metrics.csv of dtppo train runs) to a PNG");
  auto o = std::make_shared<PlotOptions>();  // outlives parsing: the runner reads it
  cmd->add_option("metrics", o->files, "metrics.csv files, one per run (runs/<name>/metrics.csv)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--label", o->labels,
                  "legend label, once per file in the same order (default: each file's directory name)")
      ->allow_extra_args(false);  // one value per --label, repeated
  cmd->add_option("-o,--output", o->out, "the PNG to write")->required();
  cmd->callback([&run, o] { run = [o] { return run_plot(*o); }; });
}

}  // namespace dtppo::cli
