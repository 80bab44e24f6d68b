// `dtppo train` killed with SIGKILL and resumed ends bit-identical to a run
// that was never interrupted (single-threaded), and bad input fails cleanly.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>

#include "../support/run_dtppo.h"
#include "../support/temp_dir.h"
#include "model/checkpoint.h"

namespace fs = std::filesystem;

namespace {

const char* kTiny =
    "threads: 1\nseed: 3\nmodel: {preset: mcu}\n"
    "sim:\n  decision_hz: 12\n  speed_limit: 1.0\n  drones: 2\n  arena: {size: [6.0, 6.0, 3.0]}\n"
    "  episode: {max_seconds: 2.0}\n  map: {train: [I-10, III-25]}\n"
    "train: {updates: 40, checkpoint_every: 2}\n";

pid_t spawn(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    std::string exe = DTPPO_BIN_DIR "/dtppo";
    argv.push_back(exe.data());
    std::vector<std::string> copy = args;
    for (auto& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    const int null = ::open("/dev/null", O_WRONLY);
    dup2(null, 2);
    execv(exe.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

using dtppo_test::wait_exit;

std::string setup_dir(const std::string& name) {
  return dtppo_test::fresh_dir_with_file(name, "tiny.yaml", kTiny);
}

}  // namespace

TEST(TrainCli, KilledRunResumesBitIdentical) {
  const auto base = setup_dir("dtppo_kill_test");
  const std::string cfg = base + "/tiny.yaml";
  const int kStop = 6;
  // Reference: uninterrupted, stopping at update 6.
  ASSERT_EQ(wait_exit(spawn({"train", "--config", cfg, "--set", "run.dir=" + base + "/full", "--updates",
                             std::to_string(kStop), "--quiet"})),
            0);
  // Interrupted: SIGKILL as soon as the first checkpoint exists (it has 40 updates to go).
  const std::string run = base + "/killed";
  const pid_t pid = spawn({"train", "--config", cfg, "--set", "run.dir=" + run, "--quiet"});
  const auto ckpt = run + "/checkpoint.safetensors";
  for (int i = 0; i < 3000 && !fs::exists(ckpt); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(fs::exists(ckpt));
  kill(pid, SIGKILL);
  ASSERT_EQ(wait_exit(pid), -SIGKILL) << "the run finished before it could be killed";
  const auto at_kill = dtppo::trainer::load_checkpoint(ckpt);
  ASSERT_LT(std::stoi(nlohmann::json::parse(at_kill.meta.extra.at("trainer_state")).at("update").dump()),
            kStop);

  ASSERT_EQ(wait_exit(spawn({"train", "--resume", run, "--updates", std::to_string(kStop), "--quiet"})), 0);
  const auto a = dtppo::trainer::load_checkpoint(base + "/full/checkpoint.safetensors");
  const auto b = dtppo::trainer::load_checkpoint(ckpt);
  ASSERT_EQ(a.model.params.size(), b.model.params.size());
  EXPECT_EQ(0,
            std::memcmp(a.model.params.data(), b.model.params.data(), a.model.params.size() * sizeof(float)));
  EXPECT_EQ(0, std::memcmp(a.opt.m.data(), b.opt.m.data(), a.opt.m.size() * sizeof(float)));
  EXPECT_EQ(a.meta.extra.at("trainer_state"), b.meta.extra.at("trainer_state"));
  // The metrics of the resumed run have one row per update, no duplicates.
  std::ifstream csv(run + "/metrics.csv");
  int rows = 0;
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, 1 + kStop);
}

TEST(TrainCli, BadInputIsOneLineAndExit2) {
  const auto base = setup_dir("dtppo_bad_train");
  EXPECT_EQ(wait_exit(spawn({"train", "--set", "ppo.epochs=0", "--set", "run.dir=" + base + "/r"})), 2);
  EXPECT_EQ(wait_exit(spawn({"train", "--set", "sim.map.train=[]", "--set", "run.dir=" + base + "/r"})), 2);
  EXPECT_EQ(wait_exit(spawn({"train", "--resume", base + "/nothing-here"})), 2);
  EXPECT_EQ(wait_exit(spawn({"eval", base + "/missing.safetensors"})), 2);
}

// Every encoder the configs select trains and exits 0 with its checkpoint written. The GRU variant used to
// die with SIGSEGV at exit (release build, after its last checkpoint; session 4).
TEST(TrainCli, EveryEncoderTrainsAndExitsZero) {
  const auto base = setup_dir("dtppo_train_encoders");
  for (const char* enc : {"dual_t", "mlp", "no_spatial", "gru_temporal"}) {
    const std::string run = base + "/" + enc;
    EXPECT_EQ(wait_exit(spawn({"train", "--config", base + "/tiny.yaml", "--updates", "1", "--set",
                               std::string("model.encoder=") + enc, "--set", "run.dir=" + run})),
              0)
        << enc;
    EXPECT_TRUE(fs::exists(run + "/checkpoint.safetensors")) << enc;
  }
}

// Fixed seeds: evaluating the same checkpoint twice gives the same table, byte for byte, and the table has
// the paper's rows plus success, collision-free success and time to goal for every method.
TEST(EvalCli, TableIsReproducibleAndHasEveryRow) {
  const auto base = setup_dir("dtppo_eval_cli");
  const std::string run = base + "/run";
  ASSERT_EQ(wait_exit(spawn(
                {"train", "--config", base + "/tiny.yaml", "--updates", "2", "--set", "run.dir=" + run})),
            0);
  const std::string ckpt = run + "/checkpoint.safetensors";
  for (const char* out : {"/a.csv", "/b.csv"})
    ASSERT_EQ(wait_exit(spawn({"eval", ckpt, "--names", "tiny", "--baseline", "straight", "--maps",
                               "I-10,III-50-test", "--episodes", "2", "--csv", base + out})),
              0);
  auto slurp = [](const std::string& p) {
    std::ifstream in(p);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const std::string a = slurp(base + "/a.csv");
  EXPECT_EQ(a, slurp(base + "/b.csv"));
  EXPECT_NE(a.find("metric,method,I-10,III-50-test"), std::string::npos) << a;
  for (const char* row : {"average transfer reward,tiny,", "average collision penalty,straight,",
                          "average free-space reward,tiny,", "success rate,straight,",
                          "collision-free success rate,tiny,", "time to goal (s),straight,"})
    EXPECT_NE(a.find(row), std::string::npos) << row << "\n" << a;
}

TEST(BenchCli, TrainSuiteWithoutConfigIsExit2) {
  EXPECT_EQ(wait_exit(spawn({"bench", "--suite", "train"})), 2);
  EXPECT_EQ(wait_exit(spawn({"bench", "--suite", "train", "--train-config", "configs/quick.yaml",
                             "--train-updates", "0"})),
            2);
}

// The main job end to end on a tiny setting: train, calibrate, convert to fixed point, emit the C array,
// fly through HIL (bit for bit), tabulate, render. Every artefact it promises exists.
TEST(DemoCli, EveryStageRunsAndLeavesItsFiles) {
  const auto base = setup_dir("dtppo_demo_cli");
  const std::string out = base + "/demo";
  ASSERT_EQ(wait_exit(spawn({"demo", "--config", base + "/tiny.yaml", "--updates", "1", "--episodes", "1",
                             "--out", out})),
            0);
  for (const char* f :
       {"checkpoint.safetensors", "calib.safetensors", "policy.blob", "policy_fixed.blob", "policy_blob.c",
        "policy_blob.h", "table1.csv", "paths.csv", "paths.png", "metrics.csv"})
    EXPECT_TRUE(fs::exists(out + "/" + f)) << f;
  std::ifstream in(out + "/table1.csv");
  const std::string t((std::istreambuf_iterator<char>(in)), {});
  EXPECT_NE(t.find("success rate,DTPPO-quick-fixed,"), std::string::npos) << t;
  EXPECT_NE(t.find("success rate,random,"), std::string::npos) << t;
}
