// `dtppo bench`: runs the Google Benchmark executables that sit next to dtppo
// (bench_sim, bench_runtime, bench_trainer), and `--suite train`: whole PPO
// updates (rollout + learning) of a config, in environment steps per second
// with the share of each phase. Speed targets are checked with these, never
// with timed unit tests.
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <vector>

#include "command.h"
#include "mpi_job.h"
#include "ppo/ppo_trainer.h"
#include "train_config.h"

namespace dtppo::cli {
namespace {

struct BenchOptions {
  std::vector<std::string> suites{"sim", "runtime", "trainer"};
  std::string filter;
  std::string out_json;
  double min_time = 0;
  std::vector<std::string> train_configs;    // --suite train
  std::vector<std::string> train_overrides;  // --set, applied to every train config
  int train_updates = 2;
  int rollout_steps = 240;
};

double process_cpu_seconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// One warm-up update (first-touch allocations), then `train_updates` timed ones. Shares come from the
// trainer's own phase clocks; "rollout policy" is the runtime inference that chooses the actions,
// "teacher" the planner labelling the rollout's states (ppo.imitation_coef), "forward" the learner's forward
// passes (values, log-probs, epochs), "comm" the collectives of a distributed run (`mpiexec -n N dtppo bench
// --suite train`; waiting for the slowest rank included), "other" GAE, batching, bookkeeping. In a job every
// rank runs the updates; rank 0 reports the run's env steps per second and its own shares.
int run_train_suite(const BenchOptions& o, MpiJob& job) {
  if (o.train_configs.empty())
    throw UsageError("--suite train needs --train-config FILE (e.g. configs/quick.yaml)");
  if (o.train_updates < 1) throw UsageError("--train-updates must be at least 1");
  if (o.rollout_steps < 1) throw UsageError("--rollout-steps must be at least 1");
  if (job.lead())
    std::printf(
        "| config | model | ranks x threads | drones | rollout steps | env steps/s (wall) | env steps per "
        "CPU-s | sim | rollout policy | teacher | forward | backward | optimizer | comm | other "
        "|\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const auto& file : o.train_configs) {
    ConfigOptions co;
    co.files = {file};
    co.overrides = o.train_overrides;
    co.overrides.push_back("ppo.rollout_steps=" + std::to_string(o.rollout_steps));
    bool printed = false;
    config::Config cfg = load_config(co, &printed);
    ppo::TrainDef def = train_def_from_config(cfg);
    def.total_updates = o.train_updates + 1;
    if (job.lead()) std::cerr << "bench train: " << file << ": building " << def.maps.size() << " maps\n";
    ppo::PpoTrainer trainer(def, job.peers());
    trainer.run_update();  // warm-up
    ppo::UpdateStats sum;
    long steps = 0;
    const double cpu0 = process_cpu_seconds();
    const auto w0 = std::chrono::steady_clock::now();
    for (int u = 0; u < o.train_updates; ++u) {
      const long before = trainer.env_steps();
      const ppo::UpdateStats s = trainer.run_update();
      steps += trainer.env_steps() - before;
      sum.seconds_sim += s.seconds_sim;
      sum.seconds_policy += s.seconds_policy;
      sum.seconds_forward += s.seconds_forward;
      sum.seconds_backward += s.seconds_backward;
      sum.seconds_optim += s.seconds_optim;
      sum.seconds_comm += s.seconds_comm;
      sum.seconds_teacher += s.seconds_teacher;
      sum.seconds_total += s.seconds_total;
    }
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    // CPU seconds of every rank: the run's steps per CPU-second.
    double cpu = process_cpu_seconds() - cpu0;
    if (job.peers()) job.peers()->sum(&cpu, 1);
    const double t = sum.seconds_total > 0 ? sum.seconds_total : 1;
    const double other = t - sum.seconds_sim - sum.seconds_policy - sum.seconds_forward -
                         sum.seconds_backward - sum.seconds_optim - sum.seconds_comm - sum.seconds_teacher;
    auto pct = [&](double x) { return 100.0 * x / t; };
    if (!job.lead()) continue;
    std::printf(
        "| %s | %s | %d x %d | %d | %d | %.0f | %.0f | %.1f%% | %.1f%% | %.1f%% | %.1f%% | %.1f%% | %.1f%% | "
        "%.1f%% | %.1f%% |\n",
        file.c_str(), cfg.get_string("model.preset").c_str(), job.size(), def.threads, trainer.all_drones(),
        o.rollout_steps, static_cast<double>(steps) / wall, static_cast<double>(steps) / cpu,
        pct(sum.seconds_sim), pct(sum.seconds_policy), pct(sum.seconds_teacher), pct(sum.seconds_forward),
        pct(sum.seconds_backward), pct(sum.seconds_optim), pct(sum.seconds_comm), pct(other));
    std::fflush(stdout);
  }
  return kExitOk;
}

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
  if (!(std::isfinite(o.min_time) && o.min_time >= 0 && o.min_time <= 3600))
    throw UsageError("bench: --min-time must be in [0, 3600] seconds, got " + std::to_string(o.min_time));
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
      ->check(CLI::IsMember({"sim", "runtime", "trainer", "train"}))
      ->capture_default_str();
  cmd->add_option(
      "--train-config", o->train_configs,
      "--suite train: configs to time whole PPO updates of (e.g. configs/quick.yaml configs/paper.yaml)");
  cmd->add_option("--train-updates", o->train_updates,
                  "--suite train: timed updates per config (after one warm-up)")
      ->capture_default_str();
  cmd->add_option("--rollout-steps", o->rollout_steps, "--suite train: decision steps per rollout")
      ->capture_default_str();
  cmd->add_option("--set", o->train_overrides,
                  "--suite train: KEY=VALUE applied to every train config (e.g. threads=1)");
  cmd->add_option("--filter", o->filter, "regex of benchmarks to run (--benchmark_filter)");
  cmd->add_option("--min-time", o->min_time, "minimum seconds per benchmark");
  cmd->add_option("--json", o->out_json, "also write results to <prefix>.<suite>.json");
  cmd->callback([&run, o] {
    run = [o] {
      MpiJob job;  // `mpiexec -n N dtppo bench --suite train`: a distributed run's updates
      if (job.distributed())
        for (const auto& s : o->suites)
          if (s != "train")
            throw UsageError("bench: under mpiexec only --suite train runs (the " + s +
                             " suite is one process)");
      int rc = kExitOk;
      for (const auto& s : o->suites)
        if ((s == "train" ? run_train_suite(*o, job) : run_suite(s, *o)) != kExitOk) rc = kExitFailure;
      return rc;
    };
  });
}

}  // namespace dtppo::cli
