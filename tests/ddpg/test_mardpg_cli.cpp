// `dtppo train` with algo: mardpg: bad input is one line and exit 2; a stopped and resumed run ends
// bit-identical to an uninterrupted one; its recurrent actor deploys as DTPPO's does: `dtppo convert` makes
// f32 and fixed-point blobs of it, `dtppo eval` flies the checkpoint and both blobs, `dtppo hil` flies both
// blobs in firmware instances, setpoint for setpoint equal to the in-process runtime (--compare).
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>

#include "../support/run_dtppo.h"
#include "../support/temp_dir.h"
#include "model/checkpoint.h"

namespace fs = std::filesystem;
using dtppo_test::lines;
using dtppo_test::run;

namespace {

const char* kTiny =
    "threads: 1\nseed: 3\nalgo: mardpg\nmodel: {preset: mcu, encoder: gru_temporal}\n"
    "sim:\n  decision_hz: 12\n  speed_limit: 1.0\n  drones: 2\n  arena: {size: [6.0, 6.0, 3.0]}\n"
    "  episode: {max_seconds: 1.5}\n  map: {train: [I-10, III-25]}\n"
    "train: {updates: 3, checkpoint_every: 1}\n"
    "maddpg: {buffer_size: 200, warmup_steps: 40}\n"
    "mardpg: {chunk_len: 6, burn_in: 3, batch_chunks: 2, grad_every: 2, critic_hidden: 16}\n";

}  // namespace

TEST(MardpgCli, BadInputIsOneLineAndExit2) {
  const auto base = dtppo_test::fresh_dir_with_file("dtppo_mardpg_bad", "tiny.yaml", kTiny);
  const std::string cfg = "--config " + base + "/tiny.yaml --set run.dir=" + base + "/r ";
  for (const char* set :
       {"--set algo=mardpgx", "--set model.encoder=mlp", "--set model.encoder=dual_t",
        "--set mardpg.chunk_len=0", "--set mardpg.burn_in=-1", "--set mardpg.batch_chunks=0",
        "--set mardpg.grad_every=0", "--set mardpg.chunk_len=1001", "--set mardpg.critic_hidden=0",
        "--set maddpg.tau=0"}) {
    const auto r = run("train " + cfg + std::string(set));
    EXPECT_EQ(r.code, 2) << set << ": " << r.out;
    EXPECT_EQ(lines(r.out), 1) << set << ": " << r.out;
  }
  const auto r = run("train " + cfg + "--set model.encoder=mlp");
  EXPECT_NE(r.out.find("gru_temporal"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(base + "/r/checkpoint.safetensors"));
  fs::remove_all(base);
}

TEST(MardpgCli, ResumedRunIsBitIdenticalAndItsActorDeploys) {
  const auto base = dtppo_test::fresh_dir_with_file("dtppo_mardpg_cli", "tiny.yaml", kTiny);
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
  EXPECT_EQ(a.meta.extra.at("algo"), "mardpg");
  EXPECT_TRUE(fs::is_directory(base + "/full/replay"));

  const std::string run_dir = base + "/full", ckpt = run_dir + "/checkpoint.safetensors";
  const std::string cfg_yaml = run_dir + "/config.yaml";
  // The checkpoint flies in eval; convert makes an f32 blob and, with calibration data eval records, a
  // fixed-point one. (A 3-update actor is far from its converged ranges: the fixed blob is written past
  // the action budget; accuracy on trained checkpoints is docs/RESULTS.md's.)
  const auto e = run("eval " + ckpt + " --maps I-10 --episodes 1 --crash");
  EXPECT_EQ(e.code, 0) << e.out;
  const auto c = run("convert " + ckpt + " -o " + run_dir + "/policy.blob");
  ASSERT_EQ(c.code, 0) << c.out;
  const auto rec =
      run("eval " + ckpt + " --maps I-10 --episodes 1 --record-calib " + run_dir + "/calib.safetensors");
  ASSERT_EQ(rec.code, 0) << rec.out;
  const auto q = run("convert " + ckpt + " -o " + run_dir + "/fixed.blob --dtype fixed --calib " + run_dir +
                     "/calib.safetensors --allow-over-budget");
  ASSERT_EQ(q.code, 0) << q.out;
  const auto inspect = run("inspect " + run_dir + "/fixed.blob");
  EXPECT_NE(inspect.out.find("gru_temporal"), std::string::npos) << inspect.out;
  EXPECT_NE(inspect.out.find("(fixed point)"), std::string::npos) << inspect.out;
  for (const char* blob : {"/policy.blob", "/fixed.blob"}) {
    const auto eb =
        run("eval " + run_dir + blob + " --config " + cfg_yaml + " --maps I-10 --episodes 1 --crash");
    EXPECT_EQ(eb.code, 0) << blob << ": " << eb.out;
    const auto h = run("hil --blob " + run_dir + blob + " --config " + cfg_yaml +
                       " --fw host --drones 2 --max-steps 12 --compare");
    EXPECT_EQ(h.code, 0) << blob << ": " << h.out;
    EXPECT_NE(h.out.find("24 setpoints checked against the in-process runtime, 0 differ"), std::string::npos)
        << blob << ": " << h.out;
  }
  // --overwrite removes the companions and the replay segments too.
  ASSERT_EQ(run("train " + cfg + "--set run.dir=" + base + "/part --updates 1 --overwrite").code, 0);
  EXPECT_FALSE(fs::exists(base + "/part/maddpg_state.1.safetensors"));
  EXPECT_EQ(std::distance(fs::directory_iterator(base + "/part/replay"), fs::directory_iterator{}), 1);
  fs::remove_all(base);
}
