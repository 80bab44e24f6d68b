// Learning is tested: a small fixed-seed training run through the CLI (the `quick` recipe on one 10%
// map, the MLP encoder so it fits in under two minutes on 2 cores) must fly that map's unseen layouts with
// crash semantics to a stated collision-free success, well above blind straight flight on the same
// flights. A change that breaks learning (reward, PPO, the sim, the runtime that flies the rollouts)
// fails here. The range shield is off in this run: behind it, blind straight flight is collision-free on
// all 64 of these flights (docs/TRAINING.md), so it would hide a policy that learned nothing; so it
// imitates the route teacher (ppo.teacher_field=false), since the goal-field teacher leaves braking to the
// shield.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "../support/run_dtppo.h"
#include "../support/temp_dir.h"

namespace fs = std::filesystem;
using dtppo_test::run;

namespace {

// Measured with this recipe (one run, seed 1, 300 updates on six copies of I-10, about 85 s on 2 idle
// cores): collision-free success 0.55 on the 64 unseen I-10-test flights, straight flight 0.17; a policy
// that learned nothing scores at most straight's. The thresholds leave room for float-rounding changes.
constexpr int kUpdates = 300;
constexpr double kMinCollisionFree = 0.35;
constexpr double kMinAboveStraight = 0.25;

// The value of `metric` for `method` in the first map column of an eval CSV.
double csv_value(const std::string& path, const std::string& metric, const std::string& method) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    const std::string prefix = metric + "," + method + ",";
    if (line.rfind(prefix, 0) == 0) return std::stod(line.substr(prefix.size()));
  }
  ADD_FAILURE() << path << ": no row '" << metric << "' for " << method;
  return -1;
}

TEST(Learning, QuickRecipeLearnsCollisionFreeFlightOnOneMap) {
  const fs::path dir = dtppo_test::unique_temp_dir("dtppo_learning");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string cfg = DTPPO_SOURCE_DIR "/configs/quick.yaml";
  const auto train = run(
      "train --config " + cfg +
      " --config " DTPPO_SOURCE_DIR "/configs/ablations/mappo_quick.yaml --set run.dir=" +
      (dir / "run").string() + " --set sim.map.train=[I-10,I-10,I-10,I-10,I-10,I-10] --set train.updates=" +
      std::to_string(kUpdates) + " --set sim.shield.enabled=false --set ppo.teacher_field=false --quiet");
  ASSERT_EQ(train.code, 0) << train.out;
  const std::string csv = (dir / "eval.csv").string();
  const auto eval =
      run("eval " + (dir / "run" / "checkpoint.safetensors").string() +
          " --names policy --crash --maps I-10-test --episodes 16 --baseline straight --csv " + csv);
  ASSERT_EQ(eval.code, 0) << eval.out;
  const double cf = csv_value(csv, "collision-free success rate", "policy");
  const double straight = csv_value(csv, "collision-free success rate", "straight");
  std::cout << "collision-free success over 64 unseen flights: policy " << cf << ", straight " << straight
            << "\n";
  EXPECT_GE(cf, kMinCollisionFree) << eval.out;
  EXPECT_GE(cf - straight, kMinAboveStraight) << eval.out;
  fs::remove_all(dir);
}

// MADDPG (algo: maddpg, docs/BASELINES.md) without imitation: its actor learns from the critic alone, so
// a broken critic, dQ/da, target or replay shows here. Six copies of the empty map I-0 (no shield; other
// drones are the only obstacles), 60 updates (172,800 env steps: 55 s of CPU, 13 min of wall time on the
// 2-core machine at load 9), evaluated on I-0-test with crash semantics. Measured (seed 1): average
// transfer reward 63.1 over the 64 unseen flights (after 45 updates: 32.5), crash rate 0.25; the
// untrained actor: -0.07 and 1.00; uniform random actions 1.1 and 0.84; blind straight flight 15.4 and
// 0.62 (its drones meet head on).
TEST(Learning, MaddpgLearnsToFlyToTheGoalOnAnEmptyMap) {
  const fs::path dir = dtppo_test::unique_temp_dir("dtppo_learning_maddpg");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto train =
      run("train --config " DTPPO_SOURCE_DIR "/configs/quick.yaml --config " DTPPO_SOURCE_DIR
          "/configs/baselines/maddpg_quick.yaml --set run.dir=" +
          (dir / "run").string() +
          " --set sim.map.train=[I-0,I-0,I-0,I-0,I-0,I-0] --set sim.shield.enabled=false"
          " --set ppo.teacher_field=false --set train.updates=60 --set maddpg.warmup_steps=5000"
          " --quiet");
  ASSERT_EQ(train.code, 0) << train.out;
  const std::string csv = (dir / "eval.csv").string();
  const auto eval = run("eval " + (dir / "run" / "checkpoint.safetensors").string() +
                        " --names policy --crash --maps I-0-test --episodes 16 --csv " + csv);
  ASSERT_EQ(eval.code, 0) << eval.out;
  const double r_trans = csv_value(csv, "average transfer reward", "policy");
  const double crash = csv_value(csv, "crash rate", "policy");
  std::cout << "MADDPG on 64 unseen I-0 flights: transfer reward " << r_trans << ", crash rate " << crash
            << "\n";
  EXPECT_GE(r_trans, 25.0) << eval.out;
  EXPECT_LE(crash, 0.6) << eval.out;
  fs::remove_all(dir);
}

// MARDPG (algo: mardpg, docs/BASELINES.md) without imitation: the recurrent actor (gru_temporal, flown
// through the runtime) learns from the recurrent critic alone, so a broken chunk cut, TBPTT, target,
// window or episode link shows here. MADDPG's test recipe: six copies of I-0 (no shield), 60 updates
// (172,800 env steps, 7,200 gradient steps on chunks: 3.4 min of CPU, 3.6 min of wall time at load 2-4),
// evaluated on I-0-test with crash semantics. Measured (seed 1): average transfer reward 27.1 over the 64
// unseen flights (after 40 updates: 16.4), crash rate 0.58 (0.20); the untrained actor, uniform random
// actions and blind straight flight score -0.07 / 1.00, 1.1 / 0.84 and 15.4 / 0.62 (MADDPG's test above).
TEST(Learning, MardpgLearnsToFlyToTheGoalOnAnEmptyMap) {
  const fs::path dir = dtppo_test::unique_temp_dir("dtppo_learning_mardpg");
  fs::remove_all(dir);
  fs::create_directories(dir);
  const auto train =
      run("train --config " DTPPO_SOURCE_DIR "/configs/quick.yaml --config " DTPPO_SOURCE_DIR
          "/configs/baselines/mardpg_quick.yaml --set run.dir=" +
          (dir / "run").string() +
          " --set sim.map.train=[I-0,I-0,I-0,I-0,I-0,I-0] --set sim.shield.enabled=false"
          " --set ppo.teacher_field=false --set train.updates=60 --set maddpg.warmup_steps=5000"
          " --set train.checkpoint_every=20 --quiet");
  ASSERT_EQ(train.code, 0) << train.out;
  const std::string csv = (dir / "eval.csv").string();
  const auto eval = run("eval " + (dir / "run" / "checkpoint.safetensors").string() +
                        " --names policy --crash --maps I-0-test --episodes 16 --csv " + csv);
  ASSERT_EQ(eval.code, 0) << eval.out;
  const double r_trans = csv_value(csv, "average transfer reward", "policy");
  const double crash = csv_value(csv, "crash rate", "policy");
  std::cout << "MARDPG on 64 unseen I-0 flights: transfer reward " << r_trans << ", crash rate " << crash
            << "\n";
  EXPECT_GE(r_trans, 20.0) << eval.out;  // straight flight 15.4, random 1.1
  EXPECT_LE(crash, 0.7) << eval.out;     // untrained 1.00, random 0.84
  fs::remove_all(dir);
}

}  // namespace
