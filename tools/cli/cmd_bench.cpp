// `dtppo bench`: runs the Google Benchmark executables that sit next to dtppo
// (bench_sim, bench_runtime, bench_trainer). Speed targets are checked with
// these, never with timed unit tests.
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <vector>

#include "command.h"

namespace dtppo::cli {
namespace {

struct BenchOptions {
  std::vector<std::string> suites{"sim", "runtime", "trainer"};
  std::string filter;
  std::string out_json;
  double min_time = 0;
};

std::filesystem::path bin_dir() {
  return std::filesystem::read_symlink("/proc/self/exe").parent_path();
}

int run_suite(const std::string& suite, const BenchOptions& o) {
  const auto exe = bin_dir() / ("bench_" + suite);
  if (!std::filesystem::exists(exe)) {
    std::cerr << "dtppo bench: " << exe.string() << " is not built (build the release preset)\n";
    return kExitFailure;
  }
  std::vector<std::string> args{exe.string()};
  if (!o.filter.empty()) args.push_back("--benchmark_filter=" + o.filter);
  if (o.min_time > 0) args.push_back("--benchmark_min_time=" + std::to_string(o.min_time));
  if (!o.out_json.empty()) {
    args.push_back("--benchmark_out=" + o.out_json + "." + suite + ".json");
    args.push_back("--benchmark_out_format=json");
  }
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::cerr << "dtppo bench: running " << exe.filename().string() << "\n";
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    execv(argv[0], argv.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) && WEXITSTATUS(status) == 0 ? kExitOk : kExitFailure;
}

}  // namespace

void add_bench_command(CLI::App& app, Runner& run) {
  auto* cmd =
      app.add_subcommand("bench", "run the speed benchmarks (Google Benchmark: sim, runtime, trainer)");
  auto o = std::make_shared<BenchOptions>();
  cmd->add_option("--suite", o->suites, "suites to run")
      ->check(CLI::IsMember({"sim", "runtime", "trainer"}))
      ->capture_default_str();
  cmd->add_option("--filter", o->filter, "regex of benchmarks to run (--benchmark_filter)");
  cmd->add_option("--min-time", o->min_time, "minimum seconds per benchmark");
  cmd->add_option("--json", o->out_json, "also write results to <prefix>.<suite>.json");
  cmd->callback([&run, o] {
    run = [o] {
      int rc = kExitOk;
      for (const auto& s : o->suites)
        if (run_suite(s, *o) != kExitOk) rc = kExitFailure;
      return rc;
    };
  });
}

}  // namespace dtppo::cli
