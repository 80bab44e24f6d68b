// What the flight app steps: a policy behind a function-pointer struct. The
// runtime adapter (dtppo_rt_step) and the built-in test policy implement it.
#pragma once

#include <cstdint>
#include <cstring>

#include "dtppo/fw/protocol.h"

namespace dtppo::fw {

constexpr int kAgents = 1 + kMaxNeighbors;

// One agent of a decision, in the order of docs/MODEL.md: k = 0 self, 1..4
// neighbours nearest first. Padding agents are all zero with exists = 0.
struct AgentInput {
  float obs[kObsDim];
  float rel_pos[3];  // p_k - p_i, ENU, m (0 for self)
  float rel_vel[3];  // v_k - v_i, ENU, m/s (0 for self)
  float prev_action[kActDim];
  float prev_reward;
  uint8_t exists;
};

// A present neighbour's frame as its agent of the decision (the flight app, and the host peer's
// expected actions).
inline void neighbor_agent(const NeighborFrame& n, AgentInput& a) {
  std::memcpy(a.obs, n.obs, sizeof a.obs);
  std::memcpy(a.rel_pos, n.rel_pos, sizeof a.rel_pos);
  std::memcpy(a.rel_vel, n.rel_vel, sizeof a.rel_vel);
  std::memcpy(a.prev_action, n.prev_action, sizeof a.prev_action);
  a.prev_reward = n.prev_reward;
  a.exists = 1;
}

struct DecisionInput {
  uint32_t tick;
  bool episode_start;  // the app calls reset() before step() when set
  AgentInput agents[kAgents];
};

struct Policy {
  void* ctx = nullptr;
  // Computes the action (ENU VelocityAviary action, clipped to [-1, 1]).
  // Returns 0, or a nonzero error code (the app then commands the safe action).
  int32_t (*step)(void* ctx, const DecisionInput& in, float action[kActDim]) = nullptr;
  // Forgets temporal state (new episode).
  void (*reset)(void* ctx) = nullptr;
  const char* name = "none";
};

// A deterministic stand-in used until a model is linked in (and by the tests
// that check actions bit for bit across targets): each action component is a
// clipped, fixed-weight sum over all inputs, plus a step counter so the
// temporal state (reset) is observable. IEEE float32 only, no libm.
struct TestPolicyState {
  uint32_t steps_since_reset = 0;
};
Policy make_test_policy(TestPolicyState* state);
// The pure function behind it (the host peer recomputes expected actions).
void test_policy_action(const DecisionInput& in, uint32_t steps_since_reset, float action[kActDim]);

}  // namespace dtppo::fw
