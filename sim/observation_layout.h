// The observation and feature layouts other stages rely on (the runtime blob
// carries kObsLayoutVersion; the trainer builds its tokens from these offsets).
// Change a layout -> bump the version.
#pragma once

namespace dtppo::sim {

constexpr int kObsLayoutVersion = 1;
constexpr int kActionDim = 4;       // vx, vy, vz, vM in [-1, 1]
constexpr int kActionHistory = 15;  // the last 15 executed actions, oldest first
constexpr int kNeighbours = 4;      // top-4 nearest other drones within sensing range

// Observation o_t of one drone (world ENU frame, SI units, not normalised).
struct ObsField {
  const char* name;
  int offset, size;
};
constexpr int kObsGoalRel = 0;         // goal - position (3)
constexpr int kObsRpy = 3;             // roll, pitch, yaw (3), Bullet Euler
constexpr int kObsVel = 6;             // velocity (3)
constexpr int kObsAngVel = 9;          // world angular velocity (3)
constexpr int kObsAltitude = 12;       // z (1)
constexpr int kObsActionHistory = 13;  // kActionHistory x kActionDim
constexpr int kObsRangeScan = kObsActionHistory + kActionHistory * kActionDim;  // = 73, n_rays

constexpr int obs_dim(int n_rays) {
  return kObsRangeScan + n_rays;
}  // 91 for 18 rays

struct ObsLayout {
  int version, n_rays, dim;
  ObsField fields[7];
};

constexpr ObsLayout obs_layout(int n_rays) {
  return {kObsLayoutVersion,
          n_rays,
          obs_dim(n_rays),
          {{"goal_rel", kObsGoalRel, 3},
           {"rpy", kObsRpy, 3},
           {"vel", kObsVel, 3},
           {"ang_vel", kObsAngVel, 3},
           {"altitude", kObsAltitude, 1},
           {"action_history", kObsActionHistory, kActionHistory * kActionDim},
           {"range_scan", kObsRangeScan, n_rays}}};
}

// MDP features of one drone per decision step: 1 + kNeighbours slots (slot 0
// = the drone itself, then neighbours nearest first). Each slot:
//   exists (1) | rel_pos (3) | rel_vel (3) | o (obs_dim) | a_prev (4) | r_prev (1)
// rel_* = neighbour - self (zero for slot 0); absent neighbours are all zero.
constexpr int kSlotExists = 0;
constexpr int kSlotRelPos = 1;
constexpr int kSlotRelVel = 4;
constexpr int kSlotObs = 7;
constexpr int slot_action_offset(int n_rays) {
  return kSlotObs + obs_dim(n_rays);
}
constexpr int slot_reward_offset(int n_rays) {
  return slot_action_offset(n_rays) + kActionDim;
}
constexpr int slot_dim(int n_rays) {
  return slot_reward_offset(n_rays) + 1;
}  // 103 for 18 rays
constexpr int feature_dim(int n_rays) {
  return (1 + kNeighbours) * slot_dim(n_rays);
}

static_assert(obs_dim(18) == 91, "the default observation is 91 wide");

}  // namespace dtppo::sim
