// The privileged teacher of PPO's imitation term (ppo.imitation_coef): the planner of sim/planner.h
// labels every state the learning policy visits with the velocity action the planner would fly there.
// The policy flies the rollout and the teacher only labels it (DAgger), so the labels cover the states
// the policy's own mistakes lead to. The teacher knows the map; the policy never sees the labels at
// flight time, only its own sensors.
// One planner grid per training map, built once. A drone's route from its start is planned against the
// static map alone and cached per (start, goal) pair (episodes draw them from the map's slots, and
// early in training, episodes last a few decisions); at run time the follower yields to other drones
// as the planner baseline does. A route is and planned again from where it is when it strays more than
// replan_distance from the route (a bounce, a detour), at most once every replan_every decisions (a plan
// costs milliseconds; between plans the follower steers back to the route). Labels of different envs may run
// in parallel.
#pragma once

#include <array>
#include <map>
#include <vector>

#include "sim/batched_env.h"
#include "sim/planner.h"

namespace dtppo::ppo {

// The teacher's planner settings: the baseline's, plus dodging other drones (sim/planner.h,
// drone_horizon), since the teacher yields by a rule a decentralised drone can follow instead of the
// baseline's centralised priorities. Measured flying the teacher itself on the 6 unseen maps (64 flights
// each, tests/trainer/planner_breakdown): collision-free 0.88-0.97 against 0.64-0.78 yielding only to
// arrived drones without dodging.
sim::PlannerDef teacher_def();

class PlannerTeacher {
 public:
  PlannerTeacher(const sim::PlannerDef& def, const sim::BatchedEnv& env, double replan_distance = 0.5,
                 int replan_every = 12, sim::YieldRule yield = sim::YieldRule::NearerGoal);

  // The goal-field teacher (ppo.teacher_field): instead of following one route planned from the
  // drone's start, it labels each state with the direction of the cheapest static route from where the
  // drone is (sim::GoalField, one per goal of the map, built on first use) at full speed, and leaves
  // braking and other drones to the onboard shield. Its labels depend on the state alone, not on
  // where the episode started, so a policy that sees only the state can fit them.
  static PlannerTeacher goal_field(const sim::PlannerDef& def, const sim::BatchedEnv& env,
                                   double lookahead = 0.5);

  // Env b starts a new episode: its routes are planned again at the next label.
  void reset(int b);
  // Teacher actions for env b's drones in its current state: 4 per drone into `out` (zeros for drones
  // that are not flying or have no route). Sets `has_label[i]` to whether drone i got a label.
  void label(int b, const sim::WorldModel& m, const sim::EnvData& d, double* out, unsigned char* has_label);

 private:
  struct Env {
    std::vector<sim::PlannedPath> paths;
    std::vector<sim::FollowState> follow;
    std::vector<sim::OtherDrone> others;
    std::vector<bool> planned;
    std::vector<int> since_plan;                                     // decisions since the drone's last plan
    std::map<std::array<double, 6>, sim::PlannedPath> start_routes;  // (start, goal) -> route
    std::map<std::array<double, 3>, sim::GoalField> fields;          // goal -> field (goal-field teacher)
  };
  bool field_ = false;
  double field_lookahead_ = 0.5;
  sim::PlannerDef def_;
  double replan_distance_;
  int replan_every_;
  sim::YieldRule yield_;
  std::vector<sim::Planner> planners_;  // one per env (its map)
  std::vector<Env> envs_;
};

}  // namespace dtppo::ppo
