// The policy-input contract: what a drone's policy is fed each decision, in one place for every stage.
// The simulator packs it (pack_slot), the trainer's rollouts, evaluation and `dtppo hil` unpack it into
// the runtime's agent inputs (unpack_slot), the blob's bundle and the runtime's feed carry
// kObsLayoutVersion, and the model's derived sizes (feat_dim, n_tokens) follow from it.
// Freestanding, header-only. Change a layout -> bump kObsLayoutVersion.
#pragma once

#include <stddef.h>
#include <stdint.h>

namespace dtppo::formats {

constexpr uint32_t kObsLayoutVersion = 1;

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
  return {static_cast<int>(kObsLayoutVersion),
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

// One drone's input per decision step: 1 + kNeighbours slots (slot 0 = the drone itself, then
// neighbours nearest first). Each slot:
//   exists (1) | rel_pos (3) | rel_vel (3) | o (obs_dim) | a_prev (4) | r_prev (1)
// rel_* = neighbour - self (zero for slot 0); absent neighbours are all zero.
constexpr int kSlotExists = 0;
constexpr int kSlotRelPos = 1;
constexpr int kSlotRelVel = 4;
constexpr int kSlotObs = 7;
constexpr int slot_action_offset_for(int obs_dim) {
  return kSlotObs + obs_dim;
}
constexpr int slot_reward_offset_for(int obs_dim) {
  return slot_action_offset_for(obs_dim) + kActionDim;
}
constexpr int slot_dim_for(int obs_dim) {
  return slot_reward_offset_for(obs_dim) + 1;
}  // 103 for obs_dim 91

// The model's per-agent feature row: o, then rel_pos and rel_vel (docs/MODEL.md).
constexpr int kRelDims = 6;
constexpr uint32_t feat_dim_for(uint32_t obs_dim) {
  return obs_dim + static_cast<uint32_t>(kRelDims);
}
// Tokens of the spatial transformer: the decision token, then o, a_prev, r_prev of every agent.
constexpr uint32_t n_tokens_for(uint32_t n_agents) {
  return 1u + 3u * n_agents;
}

// Writes one slot (exists = 1). T is the simulator's scalar.
template <class T>
void pack_slot(T* slot, int obs_dim, const T* obs, const T rel_pos[3], const T rel_vel[3],
               const T prev_action[kActionDim], T prev_reward) {
  slot[kSlotExists] = T(1);
  for (int k = 0; k < 3; ++k) {
    slot[kSlotRelPos + k] = rel_pos[k];
    slot[kSlotRelVel + k] = rel_vel[k];
  }
  for (int k = 0; k < obs_dim; ++k) slot[kSlotObs + k] = obs[k];
  for (int k = 0; k < kActionDim; ++k) slot[slot_action_offset_for(obs_dim) + k] = prev_action[k];
  slot[slot_reward_offset_for(obs_dim)] = prev_reward;
}

inline bool slot_exists(const double* slot) {
  return slot[kSlotExists] != 0.0;
}

// Reads one slot into an agent input as the runtime takes it (dtppo_rt_agent, fw::AgentInput, or any
// struct with float rel_pos[3], rel_vel[3], prev_action[4] and prev_reward): the observation goes to
// `obs` (obs_dim floats), which the caller points the agent at. Returns whether the slot is present.
template <class Agent>
bool unpack_slot(const double* slot, int obs_dim, float* obs, Agent& a) {
  for (int j = 0; j < obs_dim; ++j) obs[j] = static_cast<float>(slot[kSlotObs + j]);
  for (int j = 0; j < 3; ++j) {
    a.rel_pos[j] = static_cast<float>(slot[kSlotRelPos + j]);
    a.rel_vel[j] = static_cast<float>(slot[kSlotRelVel + j]);
  }
  for (int j = 0; j < kActionDim; ++j)
    a.prev_action[j] = static_cast<float>(slot[slot_action_offset_for(obs_dim) + j]);
  a.prev_reward = static_cast<float>(slot[slot_reward_offset_for(obs_dim)]);
  return slot_exists(slot);
}

}  // namespace dtppo::formats
