// The obstacle-avoidance training options of ppo/train_def.h: the planner teacher's labels fly the
// drones to their goals (so imitating them is worth something), the imitation term pulls the policy
// towards them, and a run that crosses the crash-curriculum switch and imitates resumes bit for bit.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "../support/run_dtppo.h"
#include "ppo/planner_teacher.h"
#include "safetensors/safetensors.h"
#include "sim/batched_env.h"
#include "sim/map_presets.h"

namespace fs = std::filesystem;
using dtppo_test::run;

namespace {

// The quick flight (1 m/s, 6 Hz, per_axis) with crash semantics.
dtppo::sim::SimDef quick_flight() {
  dtppo::sim::SimDef d = dtppo::sim::DefaultSimDef();
  d.flight.rates.ctrl_hz = 240;
  d.flight.rates.decision_hz = 6;
  d.flight.speed_limit = 1.0;
  d.flight.action_mapping = dtppo::sim::ActionMapping::PerAxis;
  d.episode.max_seconds = 20;
  d.episode.random_starts = true;
  d.episode.response = dtppo::sim::CollisionResponse::Terminate;
  return d;
}

// The teacher's labels flown as the actions on I-10, II-25 and III-50 (4 episodes x 4 drones): how many
// of the 48 flights arrive collision-free.
template <class MakeTeacher>
std::pair<double, double> teacher_flights(const dtppo::sim::SimDef& def, MakeTeacher make) {
  std::vector<dtppo::sim::MapDef> maps;
  dtppo::sim::MapDef base = dtppo::sim::DefaultMapDef();
  base.drones = 4;
  for (const char* name : {"I-10", "II-25", "III-50"}) maps.push_back(dtppo::sim::preset_map(name, base));
  dtppo::sim::BatchedEnv env(def, maps, /*auto_reset=*/false);
  dtppo::ppo::PlannerTeacher teacher = make(env);
  double cf = 0, flights = 0;
  for (int episode = 0; episode < 4; ++episode) {
    env.reset();
    for (int b = 0; b < env.num_envs(); ++b) teacher.reset(b);
    std::vector<double> act(static_cast<std::size_t>(env.total_drones()) * 4);
    std::vector<unsigned char> has(static_cast<std::size_t>(env.total_drones()));
    std::vector<bool> ended(static_cast<std::size_t>(env.num_envs()), false);
    for (int left = env.num_envs(); left > 0;) {
      for (int b = 0; b < env.num_envs(); ++b)
        teacher.label(b, env.model(b), env.data(b), act.data() + 4 * env.drone_offset(b),
                      has.data() + env.drone_offset(b));
      env.step(act.data());
      for (int b = 0; b < env.num_envs(); ++b)
        if (!ended[static_cast<std::size_t>(b)] && env.episode_ended(b)) {
          ended[static_cast<std::size_t>(b)] = true;
          --left;
          cf += env.episode_metrics(b).collision_free_success_rate * env.drones(b);
          flights += env.drones(b);
        }
    }
  }
  return {cf, flights};
}

TEST(PlannerTeacher, ItsLabelsFlownAsActionsReachTheGoalsCollisionFree) {
  const auto [cf, flights] = teacher_flights(quick_flight(), [](const dtppo::sim::BatchedEnv& env) {
    return dtppo::ppo::PlannerTeacher(dtppo::ppo::teacher_def(), env);
  });
  // Measured: 46 of 48 flights (0.96); without dodging other drones (yielding only to arrived ones)
  // 36 of 48, nearly all the crashes drone-drone. Blind straight flight crashes most flights here.
  std::cout << "teacher: " << cf << " of " << flights << " flights collision-free\n";
  EXPECT_GE(cf / flights, 0.85) << cf << " of " << flights;
}

TEST(PlannerTeacher, GoalFieldLabelsFlownBehindTheShieldReachTheGoalsCollisionFree) {
  dtppo::sim::SimDef def = quick_flight();
  def.shield.enabled = true;
  const auto [cf, flights] = teacher_flights(def, [](const dtppo::sim::BatchedEnv& env) {
    return dtppo::ppo::PlannerTeacher::goal_field(dtppo::sim::DefaultPlannerDef(), env);
  });
  // Measured: 43 of 48 flights (flat ring).
  std::cout << "goal-field teacher behind the shield: " << cf << " of " << flights
            << " flights collision-free\n";
  EXPECT_GE(cf / flights, 0.85) << cf << " of " << flights;
}

std::string small(const std::string& run_dir) {
  return "--config " DTPPO_SOURCE_DIR
         "/configs/quick.yaml --set threads=1 --set 'sim.map.train=[I-10, II-25]' --set sim.drones=2 "
         "--set sim.episode.max_seconds=2 --set ppo.epochs=1 --set ppo.minibatches=2 --quiet --set run.dir=" +
         run_dir;
}

std::string base_dir() {
  const fs::path d = fs::temp_directory_path() / ("dtppo_obstacle_recipes." + std::to_string(::getpid()));
  fs::create_directories(d);
  return d.string();
}

TEST(Imitation, PullsThePolicyTowardsThePlannersActions) {
  const std::string dir = base_dir() + "/imitate";
  fs::remove_all(dir);
  // Imitation alone (no PPO actor term, no entropy bonus): its loss must fall. The head gain, noise and
  // contact response are pinned, and the range shield is off: with quick's unit-gain head, crash
  // semantics or the shield the 2 s flights of this tiny setting visit different states every update
  // and the loss of 8 updates is not monotone.
  const auto r =
      run("train " + small(dir) +
          " --set ppo.imitation_coef=1 --set ppo.imitation_until=1 --set ppo.actor_coef=0 "
          "--set ppo.policy_head_gain=0.01 --set ppo.init_log_std=-0.5 --set sim.collision.response=bounce "
          "--set sim.shield.enabled=false --set ppo.teacher_field=false "
          "--set ppo.ent_coef=0 --set ppo.epochs=4 --set train.updates=8 --set train.checkpoint_every=8");
  ASSERT_EQ(r.code, 0) << r.out;
  std::ifstream in(dir + "/metrics.jsonl");
  std::vector<double> loss;
  for (std::string line; std::getline(in, line);)
    loss.push_back(nlohmann::json::parse(line).at("imitation_loss"));
  ASSERT_EQ(loss.size(), 8u);
  EXPECT_GT(loss.front(), 0.05);  // the untrained policy is far from the planner
  // Measured 0.462 -> 0.449 over these 64 Adam steps: the actor's output layer starts at gain 0.01 and
  // Adam moves each weight by at most ~lr per step, so the fit is slow; a sign error would raise it.
  EXPECT_LT(loss.back(), loss.front()) << loss.front() << " -> " << loss.back();
}

TEST(CrashCurriculum, ARunAcrossTheSwitchResumesBitForBit) {
  const std::string b = base_dir();
  const std::string opts =
      " --set ppo.crash_from=0.5 --set ppo.imitation_coef=1 --set train.updates=4 --set "
      "train.checkpoint_every=2";
  fs::remove_all(b + "/full");
  fs::remove_all(b + "/split");
  ASSERT_EQ(run("train " + small(b + "/full") + opts).code, 0);
  ASSERT_EQ(run("train " + small(b + "/split") + opts + " --updates 3").code, 0);  // past the switch at 2
  const auto r = run("train --resume " + b + "/split --quiet");
  ASSERT_EQ(r.code, 0) << r.out;
  const auto x = dtppo::formats::read_safetensors(b + "/full/checkpoint.safetensors");
  const auto y = dtppo::formats::read_safetensors(b + "/split/checkpoint.safetensors");
  ASSERT_EQ(x.tensors.size(), y.tensors.size());
  int differ = 0;
  for (std::size_t i = 0; i < x.tensors.size(); ++i) differ += x.tensors[i].data != y.tensors[i].data;
  EXPECT_EQ(differ, 0) << "of " << x.tensors.size() << " tensors";
  EXPECT_EQ(x.metadata.at("trainer_state"), y.metadata.at("trainer_state"));
}

}  // namespace
