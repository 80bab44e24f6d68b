// `dtppo demo`: the main job, end to end, each stage a `dtppo` subcommand so a
// user can rerun any of them by hand: train `quick` -> convert (blob + C array
// for firmware) -> fly the unseen maps through the HIL link (each drone's policy
// in its own firmware process) -> the metrics table under crash semantics
// (beside the privileged planner) -> a PNG of the flown paths and their contacts.
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <iostream>
#include <memory>
#include <vector>

#include "command.h"
#include "file_guard.h"

namespace dtppo::cli {
namespace {

struct DemoOptions {
  std::string config = "configs/quick.yaml";
  std::string out = "runs/demo";
  long updates = 0;  // 0: the config's train.updates
  int episodes = 4;
  std::string hil_map = "I-10-test";
  bool overwrite = false;  // replace the files of an earlier demo in --out
};

int run_self(std::vector<std::string> args) {
  args.insert(args.begin(), "dtppo");
  std::cerr << "  $";
  for (const auto& a : args) std::cerr << " " << a;
  std::cerr << "\n";
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = fork();
  if (pid < 0) throw std::runtime_error("demo: fork failed");
  if (pid == 0) {
    execv("/proc/self/exe", argv.data());
    _exit(127);
  }
  int status = 0;
  waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : kExitFailure;
}

void stage(int i, const char* what) {
  std::cerr << "\ndemo [" << i << "/5] " << what << "\n";
}

int run_demo(const DemoOptions& o) {
  if (o.updates < 0)
    throw UsageError("--updates must be >= 0 (0: the config's), got " + std::to_string(o.updates));
  if (o.episodes <= 0) throw UsageError("--episodes must be positive, got " + std::to_string(o.episodes));
  if (!o.overwrite && !run_dir_entries(o.out).empty())
    throw UsageError("--out " + o.out +
                     " is not empty (an earlier demo?); pass --overwrite to replace its files");
  std::string config = o.config;
  if (!std::filesystem::exists(config)) {
    // Run from elsewhere: the configs next to the build (build/<preset>/bin/dtppo).
    const auto here = std::filesystem::read_symlink("/proc/self/exe").parent_path() / "../../.." / o.config;
    if (!std::filesystem::exists(here)) throw UsageError("demo: no config " + o.config);
    config = here.lexically_normal().string();
  }
  const std::string ckpt = o.out + "/checkpoint.safetensors", blob = o.out + "/policy.blob";
  auto must = [](int rc, const char* what) {
    if (rc != 0)
      throw std::runtime_error(std::string("demo: ") + what + " failed (exit " + std::to_string(rc) + ")");
  };

  stage(1, "train the quick policy with PPO on the 9 training maps");
  std::vector<std::string> train = {"train", "--config", config, "--set", "run.dir=" + o.out};
  if (o.updates > 0) train.insert(train.end(), {"--updates", std::to_string(o.updates)});
  if (o.overwrite) train.push_back("--overwrite");
  must(run_self(train), "training");

  stage(
      2,
      "convert to fixed point (int8 weights, int16 activations), calibrated on flights of the training maps, "
      "and emit the C array firmware links in");
  const std::string calib = o.out + "/calib.safetensors", fixed = o.out + "/policy_fixed.blob";
  must(run_self({"eval", ckpt, "--names", "calibration", "--maps", "seen", "--episodes", "1",
                 "--record-calib", calib}),
       "recording calibration inputs");
  must(run_self({"convert", ckpt, "-o", blob}), "convert (f32)");
  must(run_self({"convert", ckpt, "--dtype", "fixed", "--calib", calib, "-o", fixed}),
       "convert (fixed point)");
  must(run_self({"convert", ckpt, "--dtype", "fixed", "--calib", calib, "--emit", "c", "-o",
                 o.out + "/policy_blob.c", "--name", "dtppo_policy_blob"}),
       "convert --emit c");
  must(run_self({"inspect", fixed}), "inspect");

  stage(3,
        "fly an unseen map through the HIL link: one host firmware process per drone running the fixed-point "
        "blob, checked step by step against the runtime in process (bit for bit)");
  const int hil = run_self({"hil", "--config", o.out + "/config.yaml", "--blob", fixed, "--fw", "host",
                            "--map", o.hil_map, "--episodes", "1", "--compare"});
  if (hil != 0) std::cerr << "demo: the HIL flight did not complete (exit " << hil << "); continuing\n";

  stage(
      4,
      "zero-shot evaluation on the 6 unseen maps with crash semantics (a contact ends the drone's flight, as "
      "on hardware): collision-free success, crash and timeout rates first, then the paper's Table 1; the "
      "fixed-point policy that flies, its f32 checkpoint, the privileged planner (the upper bound) and a "
      "random policy");
  must(run_self({"eval", fixed, ckpt, "--config", o.out + "/config.yaml", "--crash", "--names",
                 "DTPPO-quick-fixed,DTPPO-quick-f32", "--maps", "unseen", "--episodes",
                 std::to_string(o.episodes), "--baseline", "planner,straight,random", "--csv",
                 o.out + "/table1.csv", "--trace", o.out + "/paths.csv"}),
       "eval");

  stage(5, "render the flown paths of the first unseen map");
  must(run_self({"sim", "render", "--config", o.out + "/config.yaml", "--map", "I-10-test", "--trace",
                 o.out + "/paths.csv", "-o", o.out + "/paths.png"}),
       "render");
  std::cerr
      << "\ndemo: done. " << o.out
      << "/ holds the checkpoint, policy.blob (f32), policy_fixed.blob, policy_blob.c/.h (fixed point), "
      << "calib.safetensors, table1.csv, "
      << "paths.png and the training metrics (metrics.csv, metrics.jsonl)\n";
  return hil == 0 ? kExitOk : kExitFailure;
}

}  // namespace

void add_demo_command(CLI::App& app, Runner& run) {
  auto* cmd =
      app.add_subcommand("demo", "the main job: train quick, convert, fly through HIL, print metrics");
  auto o = std::make_shared<DemoOptions>();
  cmd->add_option("--config", o->config, "training config")->capture_default_str();
  cmd->add_option("--out", o->out, "output directory")->capture_default_str();
  cmd->add_option("--updates", o->updates, "PPO updates (default: the config's)");
  cmd->add_option("--episodes", o->episodes, "evaluation episodes per unseen map")->capture_default_str();
  cmd->add_option("--hil-map", o->hil_map, "map flown through the HIL link")->capture_default_str();
  cmd->add_flag("--overwrite", o->overwrite, "replace the files of an earlier demo in --out");
  cmd->callback([&run, o] { run = [o] { return run_demo(*o); }; });
}

}  // namespace dtppo::cli
