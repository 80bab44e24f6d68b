#include "dtppo/fw/policy.h"

namespace dtppo::fw {
namespace {

float clip1(float v) {
  return v > 1.0f ? 1.0f : (v < -1.0f ? -1.0f : v);
}

int32_t step(void* ctx, const DecisionInput& in, float action[kActDim]) {
  auto* s = static_cast<TestPolicyState*>(ctx);
  test_policy_action(in, s->steps_since_reset, action);
  ++s->steps_since_reset;
  return 0;
}

void reset(void* ctx) {
  static_cast<TestPolicyState*>(ctx)->steps_since_reset = 0;
}

}  // namespace

void test_policy_action(const DecisionInput& in, uint32_t steps_since_reset, float action[kActDim]) {
  for (int j = 0; j < kActDim; ++j) {
    float acc = 0.001f * static_cast<float>(steps_since_reset % 1000u);
    for (int k = 0; k < kAgents; ++k) {
      const AgentInput& a = in.agents[k];
      if (!a.exists) continue;
      const float wk = 1.0f / static_cast<float>(k + 1 + j);
      for (int i = 0; i < kObsDim; ++i) {
        const float w = ((i * 7 + j * 3) % 11 - 5) * 0.01f;
        acc += w * wk * a.obs[i];
      }
      for (int i = 0; i < 3; ++i) acc += 0.05f * wk * (a.rel_pos[i] - a.rel_vel[i]);
      acc += 0.1f * a.prev_action[j] + 0.01f * a.prev_reward;
    }
    action[j] = clip1(acc);
  }
}

Policy make_test_policy(TestPolicyState* state) {
  Policy p;
  p.ctx = state;
  p.step = step;
  p.reset = reset;
  p.name = "test";
  return p;
}

}  // namespace dtppo::fw
