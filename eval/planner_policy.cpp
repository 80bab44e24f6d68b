#include "eval/planner_policy.h"

#include <stdexcept>

namespace dtppo::eval {

PlannerBaseline::PlannerBaseline(const sim::PlannerDef& def) : def_(def) {
  sim::validate(def_);
}

EvalPolicy PlannerBaseline::policy(int total_drones) {
  envs_.assign(static_cast<std::size_t>(total_drones), Env{});
  EvalPolicy p;
  p.reset = [this](int first, int) {
    Env& e = envs_[static_cast<std::size_t>(first)];
    e.planned = false;
    e.failed = false;
  };
  p.act = [](int, int n, const double*, double* a) {
    for (int i = 0; i < 4 * n; ++i) a[i] = 0;
  };
  p.act_env = [this](int first, const sim::WorldModel& m, const sim::EnvData& d, double* a) {
    act(first, m, d, a);
  };
  return p;
}

void PlannerBaseline::act(int first, const sim::WorldModel& model, const sim::EnvData& data,
                          double* actions) {
  Env& e = envs_[static_cast<std::size_t>(first)];
  const int n = static_cast<int>(data.drones.size());
  if (!e.planned) {
    // Plan every drone from where it is now (its start) to its goal; the grid lives only for this.
    const sim::Planner planner(def_, model.map(), model.world());
    e.paths.assign(static_cast<std::size_t>(n), {});
    e.follow.assign(static_cast<std::size_t>(n), {});
    e.others.assign(static_cast<std::size_t>(n), {});
    // Priority order: drone 0 first; each later route keeps away from the routes before it and from
    // every other drone's start and goal.
    sim::Planner::Avoid avoid;
    for (int i = 0; i < n; ++i) {
      const auto u = static_cast<std::size_t>(i);
      avoid.points.clear();
      for (int j = 0; j < n; ++j)
        if (j != i) {
          avoid.points.push_back(data.drones[static_cast<std::size_t>(j)].state.pos);
          avoid.points.push_back(data.goals[static_cast<std::size_t>(j)]);
        }
      e.paths[u] = planner.plan(data.drones[u].state.pos, data.goals[u], avoid);
      if (!e.paths[u].found && !e.failed) {
        e.failed = true;
        e.failure = {model.map().def.seed, i};
      }
      if (e.paths[u].found) avoid.routes.push_back(&e.paths[u].points);
    }
    e.planned = true;
  }
  const sim::FlightDef& f = model.def().flight;
  for (int i = 0; i < n; ++i) {
    double* a = actions + 4 * i;
    const sim::DroneData& dr = data.drones[static_cast<std::size_t>(i)];
    if (!dr.active) {
      a[0] = a[1] = a[2] = a[3] = 0;
      continue;
    }
    // Yield to higher-priority drones en route and to drones hovering at their goals.
    const int k = sim::other_drones(data, i, sim::YieldRule::ByIndex, e.others.data());
    const Eigen::Vector3d v =
        sim::follow_safe(def_, f, model.world(), e.paths[static_cast<std::size_t>(i)],
                         e.follow[static_cast<std::size_t>(i)], dr.state, dr.ctrl, e.others.data(), k);
    sim::velocity_to_action(v, f.speed_limit, f.action_mapping, a);
  }
}

std::vector<PlannerNoPath> PlannerBaseline::failures() const {
  std::vector<PlannerNoPath> out;
  for (const auto& e : envs_)
    if (e.failed) out.push_back(e.failure);
  return out;
}

const std::vector<sim::PlannedPath>& PlannerBaseline::paths(int first_drone) const {
  return envs_.at(static_cast<std::size_t>(first_drone)).paths;
}

std::vector<MapResult> evaluate_planner(const EvalDef& def, const sim::PlannerDef& pdef,
                                        std::vector<PlannerNoPath>* no_path) {
  PlannerBaseline pb(pdef);
  auto r = evaluate(def, [&](int drones, int) { return pb.policy(drones); });
  if (no_path) *no_path = pb.failures();
  return r;
}

}  // namespace dtppo::eval
