// The planner baseline flown through eval::evaluate (eval/planner_policy.h) with crash
// semantics and configs/quick.yaml's flight: it reaches its goals without contact, the same way twice.
#include <gtest/gtest.h>

#include "eval/planner_policy.h"
#include "sim/map_presets.h"

namespace dtppo::eval {
namespace {

// configs/quick.yaml's flight (6 Hz decisions, 1 m/s, per_axis, 4 drones, 20 s, random starts), with
// crash semantics: the first contact ends a drone's flight.
EvalDef quick_crash(std::vector<std::string> maps, int episodes) {
  EvalDef d;
  d.sim.flight.rates = {240, 240, 6};
  d.sim.flight.speed_limit = 1.0;
  d.sim.flight.action_mapping = sim::ActionMapping::PerAxis;
  d.sim.episode.max_seconds = 20;
  d.sim.episode.random_starts = true;
  d.sim.episode.response = sim::CollisionResponse::Terminate;
  d.map_base.drones = 4;
  d.maps = std::move(maps);
  d.episodes = episodes;
  d.threads = 2;
  return d;
}

// Blind full speed at the goal: what the planner has to beat on the same flights.
EvalPolicy straight() {
  EvalPolicy p;
  p.reset = [](int, int) {};
  p.act_env = [](int, const sim::WorldModel& m, const sim::EnvData& d, double* a) {
    for (std::size_t i = 0; i < d.drones.size(); ++i) {
      const Eigen::Vector3d g = d.goals[i] - d.drones[i].state.pos;
      for (int k = 0; k < 3; ++k) a[4 * i + k] = g.norm() > 0 ? g[k] / g.norm() : 0;
      a[4 * i + 3] = 1;
    }
    (void)m;
  };
  return p;
}

TEST(trainerPlannerEval, ReachesItsGoalsWithoutContact) {
  // 32 flights per map. The planner measured 64/64 on both maps at 16 episodes (docs/PLANNER.md);
  // 0.95 allows one crash in 32, and blind straight flight must fail on the same flights (so the maps
  // are not trivially open).
  const EvalDef def = quick_crash({"I-25", "II-50"}, 8);
  std::vector<PlannerNoPath> no_path;
  const auto r = evaluate_planner(def, sim::DefaultPlannerDef(), &no_path);
  const auto s = evaluate(def, [](int, int) { return straight(); });
  EXPECT_TRUE(no_path.empty());
  ASSERT_EQ(r.size(), 2u);
  for (std::size_t m = 0; m < r.size(); ++m) {
    EXPECT_EQ(r[m].flights, 32);
    EXPECT_GE(r[m].collision_free_success_rate, 0.95) << r[m].map;
    EXPECT_LE(r[m].crash_rate, 0.05) << r[m].map;
    EXPECT_LT(s[m].collision_free_success_rate, r[m].collision_free_success_rate - 0.2) << r[m].map;
    EXPECT_GT(r[m].time_to_goal_cf, 0);
  }
}

TEST(trainerPlannerEval, SameResultTwiceAndOnOneThread) {
  EvalDef def = quick_crash({"III-50-test"}, 4);
  const auto a = evaluate_planner(def, sim::DefaultPlannerDef(), nullptr);
  const auto b = evaluate_planner(def, sim::DefaultPlannerDef(), nullptr);
  def.threads = 1;
  const auto c = evaluate_planner(def, sim::DefaultPlannerDef(), nullptr);
  for (const auto* x : {&b, &c}) {
    EXPECT_EQ((*x)[0].collision_free_success_rate, a[0].collision_free_success_rate);
    EXPECT_EQ((*x)[0].crash_rate, a[0].crash_rate);
    EXPECT_EQ((*x)[0].time_to_goal_cf, a[0].time_to_goal_cf);
    EXPECT_EQ((*x)[0].r_trans, a[0].r_trans);
    EXPECT_EQ((*x)[0].reward, a[0].reward);
  }
}

TEST(trainerPlannerEval, ReportsADroneWithoutARoute) {
  // A margin no corridor of a 50 % map can hold (inflated radius 0.36 m > corridor / 2 = 0.12 m).
  sim::PlannerDef wide = sim::DefaultPlannerDef();
  wide.margin = 0.3;
  std::vector<PlannerNoPath> no_path;
  const EvalDef def = quick_crash({"I-50"}, 2);
  evaluate_planner(def, wide, &no_path);
  ASSERT_FALSE(no_path.empty());
  EXPECT_EQ(no_path[0].map_seed, sim::preset_map("I-50", def.map_base).seed);
}

}  // namespace
}  // namespace dtppo::eval
