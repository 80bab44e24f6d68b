// The planner baseline of `dtppo eval --baseline planner` as an eval::EvalPolicy: the privileged
// planner of sim/planner.h (it reads the map and every drone's state through act_env), flown through
// the same velocity actions, controller, decision rate and speed limit as a learned policy.
// Each env plans lazily on its first decision after a reset: one grid per map, one route per drone
// (start -> goal, against the static map), then the grid is dropped. Drones yield by priority (see
// sim/planner.h). A drone without a route hovers, and the failure is recorded for the caller to report.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "eval/evaluate.h"
#include "sim/planner.h"

namespace dtppo::eval {

struct PlannerNoPath {
  std::uint64_t map_seed = 0;  // the layout's seed (MapDef::seed)
  int drone = 0;               // index within its env
};

// State shared by the policy's callbacks; read it after evaluate() returns.
class PlannerBaseline {
 public:
  explicit PlannerBaseline(const sim::PlannerDef& def = sim::DefaultPlannerDef());
  // The policy for a batch of total_drones drones (evaluate's make_policy). Keeps this object alive.
  EvalPolicy policy(int total_drones);
  // Drones without a route, in env order (each env reports its first failing drone).
  std::vector<PlannerNoPath> failures() const;
  // Routes of the env whose first drone is first_drone (after its first decision), for tests.
  const std::vector<sim::PlannedPath>& paths(int first_drone) const;

 private:
  struct Env {
    bool planned = false;
    std::vector<sim::PlannedPath> paths;
    std::vector<sim::FollowState> follow;
    std::vector<sim::OtherDrone> others;
    bool failed = false;
    PlannerNoPath failure;
  };
  void act(int first, const sim::WorldModel& model, const sim::EnvData& data, double* actions);

  sim::PlannerDef def_;
  std::vector<Env> envs_;  // indexed by the env's first drone
};

// evaluate() with the planner: the results, and the failures through *no_path (may be null).
std::vector<MapResult> evaluate_planner(const EvalDef& def, const sim::PlannerDef& pdef,
                                        std::vector<PlannerNoPath>* no_path);

}  // namespace dtppo::eval
