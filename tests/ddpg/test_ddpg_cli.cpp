// `dtppo train` with algo: maddpg: bad input is one line and exit 2; a stopped and resumed run ends
// bit-identical to an uninterrupted one; its checkpoint goes through `dtppo eval` and `dtppo convert`.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "../support/run_dtppo.h"
#include "../support/temp_dir.h"
#include "model/checkpoint.h"

namespace fs = std::filesystem;
using dtppo_test::lines;
using dtppo_test::run;

namespace {

const char* kTiny =
    "threads: 1\nseed: 3\nalgo: maddpg\nmodel: {preset: mcu, encoder: mlp}\n"
    "sim:\n  decision_hz: 12\n  speed_limit: 1.0\n  drones: 2\n  arena: {size: [6.0, 6.0, 3.0]}\n"
    "  episode: {max_seconds: 1.5}\n  map: {train: [I-10, III-25]}\n"
    "train: {updates: 3, checkpoint_every: 1}\n"
    "maddpg: {buffer_size: 200, batch_envs: 4, warmup_steps: 40, critic_hidden: 16}\n";

}  // namespace

TEST(DdpgCli, BadInputIsOneLineAndExit2) {
  const auto base = dtppo_test::fresh_dir_with_file("dtppo_ddpg_bad", "tiny.yaml", kTiny);
  const std::string cfg = "--config " + base + "/tiny.yaml --set run.dir=" + base + "/r ";
  for (const char* set : {"--set algo=sac", "--set model.encoder=dual_t", "--set maddpg.tau=2",
                          "--set maddpg.batch_envs=0", "--set maddpg.buffer_size=100000000"}) {
    const auto r = run("train " + cfg + std::string(set));
    EXPECT_EQ(r.code, 2) << set << ": " << r.out;
    EXPECT_EQ(lines(r.out), 1) << set << ": " << r.out;
  }
  const auto r = run("train " + cfg + "--set algo=sac");
  EXPECT_NE(r.out.find("unknown algorithm 'sac'"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(base + "/r/checkpoint.safetensors"));
}

TEST(DdpgCli, ResumedRunIsBitIdenticalAndItsCheckpointFlies) {
  const auto base = dtppo_test::fresh_dir_with_file("dtppo_ddpg_cli", "tiny.yaml", kTiny);
  const std::string cfg = "--config " + base + "/tiny.yaml --quiet ";
  ASSERT_EQ(run("train " + cfg + "--set run.dir=" + base + "/full").code, 0);
  ASSERT_EQ(run("train " + cfg + "--set run.dir=" + base + "/part --updates 2").code, 0);
  const auto r = run("train --resume " + base + "/part --quiet");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto a = dtppo::trainer::load_checkpoint(base + "/full/checkpoint.safetensors");
  const auto b = dtppo::trainer::load_checkpoint(base + "/part/checkpoint.safetensors");
  ASSERT_EQ(a.model.params.size(), b.model.params.size());
  EXPECT_EQ(0,
            std::memcmp(a.model.params.data(), b.model.params.data(), a.model.params.size() * sizeof(float)));
  EXPECT_EQ(a.meta.extra.at("trainer_state"), b.meta.extra.at("trainer_state"));
  EXPECT_EQ(a.meta.extra.at("algo"), "maddpg");
  std::ifstream csv(base + "/part/metrics.csv");
  int rows = 0;
  std::string header;
  std::getline(csv, header);
  for (std::string line; std::getline(csv, line);) ++rows;
  EXPECT_EQ(rows, 3);
  EXPECT_NE(header.find("cf_success_rate"), std::string::npos);
  // The actor is the MAPPO-style model: eval flies the checkpoint, convert makes a blob of it.
  const auto e = run("eval " + base + "/full/checkpoint.safetensors --maps I-10 --episodes 1 --crash");
  EXPECT_EQ(e.code, 0) << e.out;
  const auto c = run("convert " + base + "/full/checkpoint.safetensors -o " + base + "/full/policy.blob");
  EXPECT_EQ(c.code, 0) << c.out;
  EXPECT_TRUE(fs::exists(base + "/full/policy.blob"));
  // --overwrite removes the companion files too.
  ASSERT_EQ(run("train " + cfg + "--set run.dir=" + base + "/part --updates 1 --overwrite").code, 0);
  EXPECT_FALSE(fs::exists(base + "/part/maddpg_state.1.safetensors"));
}
