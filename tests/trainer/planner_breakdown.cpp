// Debug tool (not a test): flies the planner baseline as `dtppo eval --config configs/quick.yaml --crash
// --baseline planner` does (same layouts, seeds and start draws) and splits its crashes into obstacle or
// arena contacts and drone-drone contacts (with a drone en route, or with one hovering at its goal).
// With PLANNER_FLYER=teacher (or teacher-arrived) it flies PPO's imitation teacher instead
// (trainer/ppo/planner_teacher.h, yielding to drones nearer their goals, or only to arrived ones).
// Usage: planner_breakdown MAP[,MAP...] EPISODES [corridor_m]
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "eval/planner_policy.h"
#include "ppo/planner_teacher.h"
#include "sim/batched_env.h"
#include "sim/map_presets.h"
#include "sim/thread_pool.h"

using namespace dtppo;

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: planner_breakdown MAP[,MAP...] EPISODES [corridor_m]\n");
    return 2;
  }
  std::vector<std::string> names;
  std::stringstream ss(argv[1]);
  for (std::string t; std::getline(ss, t, ',');) names.push_back(t);
  const int episodes = std::atoi(argv[2]);
  sim::MapDef base = sim::DefaultMapDef();
  base.drones = 4;
  if (argc > 3) base.corridor = std::atof(argv[3]);
  // configs/quick.yaml's flight, with crash semantics.
  sim::SimDef def = sim::DefaultSimDef();
  def.flight.rates = {240, 240, 6};
  def.flight.speed_limit = 1.0;
  def.flight.action_mapping = sim::ActionMapping::PerAxis;
  def.episode.max_seconds = 20;
  def.episode.random_starts = true;
  def.episode.response = sim::CollisionResponse::Terminate;
  const double r = def.flight.drone.collision_radius;
  std::printf(
      "| map | flights | cf success | crash | obstacle | drone en route | drone hovering | timeout |\n");
  std::printf("|---|---:|---:|---:|---:|---:|---:|---:|\n");
  for (const auto& name : names) {
    std::vector<sim::MapDef> maps;
    for (int k = 0; k < episodes; ++k) {
      sim::MapDef m = sim::preset_map(name, base);
      m.seed += 7919u * static_cast<std::uint64_t>(k);
      maps.push_back(m);
    }
    sim::BatchedEnv env(def, maps, false);
    env.set_stream_ids(std::vector<std::uint64_t>(maps.size(), 0));
    sim::ThreadPool pool(2);
    eval::PlannerBaseline pb;
    eval::EvalPolicy pol = pb.policy(env.total_drones());
    const char* flyer = std::getenv("PLANNER_FLYER");
    const std::string who = flyer ? flyer : "planner";
    sim::PlannerDef tdef = ppo::teacher_def();
    if (const char* h = std::getenv("DRONE_HORIZON")) tdef.drone_horizon = std::atof(h);
    if (const char* h = std::getenv("DRONE_MARGIN")) tdef.drone_margin = std::atof(h);
    ppo::PlannerTeacher teacher(
        tdef, env, 0.5, 12,
        who == "teacher-arrived" ? sim::YieldRule::ArrivedOnly : sim::YieldRule::NearerGoal);
    std::vector<unsigned char> has(static_cast<std::size_t>(env.total_drones()));
    if (who != "planner")
      pol.act_env = [&](int first, const sim::WorldModel& m, const sim::EnvData& d, double* a) {
        for (int b = 0; b < env.num_envs(); ++b)
          if (env.drone_offset(b) == first) teacher.label(b, m, d, a, has.data() + first);
      };
    env.reset(&pool);
    for (int b = 0; b < env.num_envs(); ++b) {
      pol.reset(env.drone_offset(b), env.drones(b));
      teacher.reset(b);
    }
    std::vector<double> act(static_cast<std::size_t>(env.total_drones()) * 4, 0.0);
    std::vector<char> fin(static_cast<std::size_t>(env.num_envs()), 0);
    int left = env.num_envs(), obst = 0, drone_route = 0, drone_hover = 0, flights = 0, cf = 0, timeout = 0;
    while (left > 0) {
      auto step_env = [&](int b) {
        if (!fin[static_cast<std::size_t>(b)])
          pol.act_env(env.drone_offset(b), env.model(b), env.data(b), act.data() + 4 * env.drone_offset(b));
      };
      pool.parallel_for(env.num_envs(), step_env);
      env.step(act.data(), &pool);
      for (int b = 0; b < env.num_envs(); ++b) {
        if (fin[static_cast<std::size_t>(b)]) continue;
        const sim::EnvData& d = env.data(b);
        for (std::size_t i = 0; i < d.drones.size(); ++i) {
          if (!(d.terminated[i] && d.collided[i] && d.drones[i].stats.crashed)) continue;
          const auto& p = d.drones[i].state.pos;
          if (env.model(b).world().clearance(p, 1.0) < r + 1e-6) {
            ++obst;
            if (std::getenv("PLANNER_DEBUG")) {
              const auto& path = pb.paths(env.drone_offset(b))[i];
              double minc = 1e9, cross = 1e9;
              for (std::size_t k = 0; k + 1 < path.points.size(); ++k) {
                const Eigen::Vector3d a = path.points[k], dd = path.points[k + 1] - a;
                for (int m = 0; m <= 200; ++m) {
                  const Eigen::Vector3d q = a + (m / 200.0) * dd;
                  minc = std::min(minc, env.model(b).world().clearance(q, 1.0));
                  cross = std::min(cross, (q - p).norm());
                }
              }
              std::printf(
                  "crash env %d drone %zu step %d at (%.3f %.3f %.3f) speed %.2f off-path %.3f path-min-clr "
                  "%.3f pts %zu\n",
                  b, i, d.step, p[0], p[1], p[2], d.drones[i].state.vel.norm(), cross, minc,
                  path.points.size());
            }
            continue;
          }
          bool hover = false;
          for (std::size_t j = 0; j < d.drones.size(); ++j)
            if (j != i && (d.drones[j].state.pos - p).norm() < 2 * r + 1e-3 && d.drones[j].stats.success)
              hover = true;
          ++(hover ? drone_hover : drone_route);
        }
        if (env.episode_ended(b)) {
          fin[static_cast<std::size_t>(b)] = 1;
          --left;
          const auto& m = env.episode_metrics(b);
          flights += m.drones;
          cf += m.collision_free_arrivals;
          timeout += static_cast<int>(m.timeout_rate * m.drones + 0.5);
        }
      }
    }
    for (const auto& f : pb.failures())
      std::printf("no path: seed %llu drone %d\n", static_cast<unsigned long long>(f.map_seed), f.drone);
    std::printf("| %s | %d | %.3f | %.3f | %d | %d | %d | %d |\n", name.c_str(), flights,
                static_cast<double>(cf) / flights, static_cast<double>(flights - cf - timeout) / flights,
                obst, drone_route, drone_hover, timeout);
  }
  return 0;
}
