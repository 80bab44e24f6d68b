// Zero-shot evaluation (`dtppo eval`): fly a policy on maps it was not trained
// on and report the paper's per-episode metrics per map (Table 1: average
// transfer reward, average collision penalty, average free-space reward, plus
// success rate and time to goal). Episode k of a map class flies the layout
// generated with seed (preset seed + 7919 k): k = 0 is the named preset itself,
// so K episodes are K distinct unseen layouts of the same scene and density.
// Every episode runs as its own env of one batch: the result is a fixed
// function of the seeds, whatever the thread count.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "sim/map_def.h"
#include "sim/sim_def.h"

namespace dtppo::eval {

struct EvalDef {
  sim::SimDef sim = sim::DefaultSimDef();
  sim::MapDef map_base = sim::DefaultMapDef();
  std::vector<std::string> maps;  // map preset names
  int episodes = 4;               // per map
  int threads = 2;
  std::string trace_csv;  // if set: the drone positions of the first episode of the first map (drone,t,x,y,z)
};

struct MapResult {
  std::string map;
  int episodes = 0;
  double r_trans = 0, abs_r_col = 0, r_free = 0, reward = 0;  // per drone per episode, averaged
  double success_rate = 0;
  double collision_free_success_rate = 0;  // arrived without any contact
  double time_to_goal = -1;                // s, over drones that arrived; -1 when none did
  double collision_steps = 0;
};

// A policy under evaluation: called once per env at episode start (reset) and
// once per decision step for all drones of one env (act). Implementations
// must keep per-drone state keyed by the global drone index they are given.
struct EvalPolicy {
  std::function<void(int first_drone, int drones)> reset;
  // features: drones x feature_dim rows (sim/observation_layout.h); actions: drones x 4 out.
  std::function<void(int first_drone, int drones, const double* features, double* actions)> act;
};

// `make_policy(total_drones)` builds the policy once the batch size is known.
std::vector<MapResult> evaluate(
    const EvalDef& def, const std::function<EvalPolicy(int total_drones, int feature_dim)>& make_policy);

// The paper's Table 1 layout: rows = metric x method, columns = maps.
struct MethodResults {
  std::string method;
  std::vector<MapResult> maps;
};
std::string table_markdown(const std::vector<MethodResults>& methods);
std::string table_csv(const std::vector<MethodResults>& methods);

}  // namespace dtppo::eval
