#include "ppo/planner_teacher.h"

#include <algorithm>
#include <cmath>

namespace dtppo::ppo {
namespace {

// Distance from p to the polyline.
double distance_to_path(const std::vector<Eigen::Vector3d>& pts, const Eigen::Vector3d& p) {
  if (pts.empty()) return INFINITY;
  double best = (pts[0] - p).norm();
  for (std::size_t k = 1; k < pts.size(); ++k) {
    const Eigen::Vector3d ab = pts[k] - pts[k - 1];
    const double len2 = ab.squaredNorm();
    const double t = len2 > 0 ? std::clamp((p - pts[k - 1]).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (pts[k - 1] + t * ab - p).norm());
  }
  return best;
}

}  // namespace

PlannerTeacher::PlannerTeacher(const sim::PlannerDef& def, const sim::BatchedEnv& env, double replan_distance,
                               int replan_every)
    : def_(def), replan_distance_(replan_distance), replan_every_(replan_every) {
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
    ++e.since_plan[u];
    const bool due = e.since_plan[u] >= replan_every_;
    const bool strayed = e.planned[u] && due && e.paths[u].found &&
                         distance_to_path(e.paths[u].points, dr.state.pos) > replan_distance_;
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
      ++e.replans;
    }
    if (!e.paths[u].found) continue;  // e.g. pushed inside the inflated margin: no label this step
    int k = 0;
    for (int j = 0; j < n; ++j) {
      const sim::DroneData& o = d.drones[static_cast<std::size_t>(j)];
      if (j == i || !o.active) continue;
      sim::OtherDrone& od = e.others[static_cast<std::size_t>(k++)];
      od.pos = o.state.pos;
      // Yield only to drones hovering at their goals: a priority by drone index (the baseline's rule)
      // would give labels a decentralised policy cannot reproduce, since it does not know its index.
      od.yield_to = o.stats.success;
    }
    const Eigen::Vector3d v =
        sim::follow_safe(def_, f, m.world(), e.paths[u], e.follow[u], dr.state, dr.ctrl, e.others.data(), k);
    sim::velocity_to_action(v, f.speed_limit, f.action_mapping, a);
    has_label[i] = 1;
  }
}

long PlannerTeacher::replans() const {
  long r = 0;
  for (const auto& e : envs_) r += e.replans;
  return r;
}

}  // namespace dtppo::ppo
