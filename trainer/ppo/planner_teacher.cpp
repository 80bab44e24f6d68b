#include "ppo/planner_teacher.h"

#include <algorithm>
#include <stdexcept>

namespace dtppo::ppo {

sim::PlannerDef teacher_def() {
  sim::PlannerDef d = sim::DefaultPlannerDef();
  d.drone_horizon = 1.0;
  return d;
}

PlannerTeacher::PlannerTeacher(const sim::PlannerDef& def, const sim::BatchedEnv& env, double replan_distance,
                               int replan_every, sim::YieldRule yield)
    : def_(def), replan_distance_(replan_distance), replan_every_(replan_every), yield_(yield) {
  sim::validate(def_);
  planners_.reserve(static_cast<std::size_t>(env.num_envs()));
  envs_.resize(static_cast<std::size_t>(env.num_envs()));
  for (int b = 0; b < env.num_envs(); ++b) {
    planners_.emplace_back(def_, env.model(b).map(), env.model(b).world());
    const auto n = static_cast<std::size_t>(env.drones(b));
    Env& e = envs_[static_cast<std::size_t>(b)];
    e.paths.resize(n);
    e.follow.resize(n);
    e.others.resize(n);
    e.planned.assign(n, false);
    e.since_plan.assign(n, 0);
  }
}

PlannerTeacher PlannerTeacher::goal_field(const sim::PlannerDef& def, const sim::BatchedEnv& env,
                                          double lookahead) {
  if (!(lookahead > 0)) throw std::invalid_argument("goal-field teacher: lookahead must be > 0");
  PlannerTeacher t(def, env);
  t.field_ = true;
  t.field_lookahead_ = lookahead;
  return t;
}

void PlannerTeacher::reset(int b) {
  Env& e = envs_[static_cast<std::size_t>(b)];
  std::fill(e.planned.begin(), e.planned.end(), false);
}

void PlannerTeacher::label(int b, const sim::WorldModel& m, const sim::EnvData& d, double* out,
                           unsigned char* has_label) {
  Env& e = envs_[static_cast<std::size_t>(b)];
  const sim::Planner& planner = planners_[static_cast<std::size_t>(b)];
  const int n = static_cast<int>(d.drones.size());
  const sim::FlightDef& f = m.def().flight;
  for (int i = 0; i < n; ++i) {
    const auto u = static_cast<std::size_t>(i);
    double* a = out + 4 * i;
    a[0] = a[1] = a[2] = a[3] = 0;
    has_label[i] = 0;
    const sim::DroneData& dr = d.drones[u];
    if (!dr.active) continue;
    if (field_) {
      const Eigen::Vector3d& g = d.goals[u];
      const std::array<double, 3> key = {g[0], g[1], g[2]};
      auto it = e.fields.find(key);
      if (it == e.fields.end()) it = e.fields.emplace(key, planner.goal_field(g)).first;
      bool ok = false;
      const Eigen::Vector3d v = sim::field_velocity(planner, it->second, dr.state.pos, field_lookahead_,
                                                    def_.goal_gain, f.speed_limit, &ok);
      if (!ok) continue;
      sim::velocity_to_action(v, f.speed_limit, f.action_mapping, a);
      has_label[i] = 1;
      continue;
    }
    ++e.since_plan[u];
    const bool due = e.since_plan[u] >= replan_every_;
    const bool strayed = e.planned[u] && due && e.paths[u].found &&
                         sim::distance_to_path(e.paths[u], dr.state.pos) > replan_distance_;
    const bool retry = e.planned[u] && due && !e.paths[u].found;
    if (!e.planned[u]) {
      const Eigen::Vector3d& p = dr.state.pos;
      const Eigen::Vector3d& g = d.goals[u];
      const std::array<double, 6> key = {p[0], p[1], p[2], g[0], g[1], g[2]};
      auto it = e.start_routes.find(key);
      if (it == e.start_routes.end()) it = e.start_routes.emplace(key, planner.plan(p, g)).first;
      e.paths[u] = it->second;
      e.follow[u] = sim::FollowState{};
      e.planned[u] = true;
      e.since_plan[u] = 0;
    } else if (strayed || retry) {
      e.paths[u] = planner.plan(dr.state.pos, d.goals[u]);
      e.follow[u] = sim::FollowState{};
      e.planned[u] = true;  // no route from here (inside the margin): try again when due
      e.since_plan[u] = 0;
    }
    if (!e.paths[u].found) continue;  // e.g. pushed inside the inflated margin: no label this step
    // A priority by drone index (the baseline's rule) would give labels a decentralised policy cannot
    // reproduce, since it does not know its index; the drone nearer its goal goes first instead.
    const int k = sim::other_drones(d, i, yield_, e.others.data());
    const Eigen::Vector3d v =
        sim::follow_safe(def_, f, m.world(), e.paths[u], e.follow[u], dr.state, dr.ctrl, e.others.data(), k);
    sim::velocity_to_action(v, f.speed_limit, f.action_mapping, a);
    has_label[i] = 1;
  }
}

}  // namespace dtppo::ppo
