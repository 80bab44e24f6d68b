// sim_step: drone-decision-steps per second (one policy step of one drone,
// with all physics sub-steps, control, collision, sensing, reward, features)
// on Scene III 50 % with 8 drones, one thread. The sim_part_* benchmarks time
// the parts of that step on the same map (the per-part profile).
#include <benchmark/benchmark.h>

#include <cmath>

#include "sim/batched_env.h"
#include "sim/env_step.h"
#include "sim/map_generator.h"
#include "sim/map_presets.h"
#include "sim/rng.h"

namespace dtppo::sim {
namespace {

const WorldModel& scene3() {
  static const WorldModel m(DefaultSimDef(), generate_map(preset_map("III-50")));
  return m;
}

// Uniform points in the 10 x 10 x 3 arena: drone positions for the part benchmarks.
std::vector<Eigen::Vector3d> random_points(std::uint64_t seed) {
  Rng rng(seed);
  std::vector<Eigen::Vector3d> pts(4096);
  for (auto& p : pts) p = {rng.uniform(0, 10), rng.uniform(0, 10), rng.uniform(0, 3)};
  return pts;
}

void random_actions(Rng& rng, std::vector<double>& a) {
  for (auto& x : a) x = rng.uniform(-1, 1);
}

void sim_step(benchmark::State& st) {
  const WorldModel& m = scene3();
  EnvData d = make_env_data(m);
  Rng rng(1);
  std::vector<double> a(static_cast<size_t>(4 * m.drones()));
  long steps = 0;
  for (auto _ : st) {
    random_actions(rng, a);
    env_step(m, d, a.data());
    if (d.done) env_reset(m, d);
    ++steps;
  }
  st.SetItemsProcessed(steps * m.drones());
  st.counters["drone_steps_per_s"] =
      benchmark::Counter(static_cast<double>(steps * m.drones()), benchmark::Counter::kIsRate);
}
BENCHMARK(sim_step);

// Control + DYN for 8 drones over one decision step (5 control steps at 240 Hz).
void sim_part_control_physics(benchmark::State& st) {
  const WorldModel& m = scene3();
  EnvData d = make_env_data(m);
  const FlightDef& f = m.def().flight;
  double rpm[4], a[4] = {0.3, -0.2, 0.1, 0.8};
  for (auto _ : st) {
    for (int c = 0; c < f.rates.ctrl_per_decision(); ++c)
      for (auto& dr : d.drones) control_step(f, a, dr.state, dr.ctrl, rpm);
    for (size_t i = 0; i < d.drones.size(); ++i) d.drones[i].state = state_at_rest(m.map().starts[i]);
    benchmark::DoNotOptimize(rpm);
  }
  st.SetItemsProcessed(st.iterations() * m.drones());
}
BENCHMARK(sim_part_control_physics);

// Obstacle + arena contact queries for 8 drones x 5 control steps, at random spots.
void sim_part_collision(benchmark::State& st) {
  const WorldModel& m = scene3();
  const auto pts = random_points(2);
  Contact c[16];
  size_t k = 0;
  for (auto _ : st) {
    int n = 0;
    for (int q = 0; q < 5 * 8; ++q, ++k) {
      const auto& p = pts[k % pts.size()];
      n += m.world().obstacle_contacts(p, 0.06, c, 16) + m.world().arena_contacts(p, 0.06, c, 16);
    }
    benchmark::DoNotOptimize(n);
  }
  st.SetItemsProcessed(st.iterations() * 8);
}
BENCHMARK(sim_part_collision);

// The 18-ray range scan of 8 drones.
void sim_part_range_scan(benchmark::State& st) {
  const WorldModel& m = scene3();
  const auto pts = random_points(3);
  size_t k = 0;
  for (auto _ : st) {
    double s = 0;
    for (int q = 0; q < 8; ++q, ++k)
      for (const auto& dir : m.ray_dirs()) s += m.world().ray(pts[k % pts.size()], dir, 2.0);
    benchmark::DoNotOptimize(s);
  }
  st.SetItemsProcessed(st.iterations() * 8);
}
BENCHMARK(sim_part_range_scan);

// The free-space clearance query (reward) of 8 drones.
void sim_part_free_space(benchmark::State& st) {
  const WorldModel& m = scene3();
  const auto pts = random_points(4);
  size_t k = 0;
  for (auto _ : st) {
    double s = 0;
    for (int q = 0; q < 8; ++q, ++k) s += m.world().clearance(pts[k % pts.size()], 0.36);
    benchmark::DoNotOptimize(s);
  }
  st.SetItemsProcessed(st.iterations() * 8);
}
BENCHMARK(sim_part_free_space);

// The trainer's path: a BatchedEnv of 4 envs x 8 drones (I-50, II-50, III-50, III-50-test)
// on a pool of range(0) threads. Items = drone-decision-steps.
void sim_batched_step(benchmark::State& st) {
  SimDef def = DefaultSimDef();
  BatchedEnv env(def,
                 {preset_map("I-50"), preset_map("II-50"), preset_map("III-50"), preset_map("III-50-test")});
  ThreadPool pool(static_cast<int>(st.range(0)));
  Rng rng(7);
  std::vector<double> a(static_cast<size_t>(4 * env.total_drones()));
  for (auto _ : st) {
    random_actions(rng, a);
    env.step(a.data(), &pool);
  }
  st.SetItemsProcessed(st.iterations() * env.total_drones());
}
BENCHMARK(sim_batched_step)->Arg(1)->Arg(2)->UseRealTime();

}  // namespace
}  // namespace dtppo::sim

BENCHMARK_MAIN();
