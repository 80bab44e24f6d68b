#include "dtppo/fw/runtime_policy.h"

#include "dtppo/formats/blob.h"
#include "dtppo/fw/ned.h"

static_assert(dtppo::fw::kActionMappingVelocityAviary == DTPPO_ACTION_MAPPING_VELOCITY_AVIARY &&
                  dtppo::fw::kActionMappingPerAxis == DTPPO_ACTION_MAPPING_PER_AXIS,
              "ned.h action mapping codes must equal the blob bundle codes");

extern "C" {
// Defined by the generated .c of `dtppo convert --emit c` (default --name).
extern const unsigned char dtppo_policy_blob[] __attribute__((weak));
extern const size_t dtppo_policy_blob_len __attribute__((weak));
}

namespace dtppo::fw {
namespace {

void to_agent(const AgentInput& a, dtppo_rt_agent& r) {
  r.obs = a.obs;
  for (int i = 0; i < 3; ++i) {
    r.rel_pos[i] = a.rel_pos[i];
    r.rel_vel[i] = a.rel_vel[i];
  }
  for (int i = 0; i < kActDim; ++i) r.prev_action[i] = a.prev_action[i];
  r.prev_reward = a.prev_reward;
}

int32_t step(void* ctx, const DecisionInput& in, float action[kActDim]) {
  auto* p = static_cast<RuntimePolicy*>(ctx);
  dtppo_rt_agent self{};
  dtppo_rt_agent nb[kMaxNeighbors] = {};
  to_agent(in.agents[0], self);
  uint32_t n = 0;
  for (int k = 1; k < kAgents; ++k) {
    if (in.agents[k].exists) to_agent(in.agents[k], nb[n++]);
  }
  const int32_t rc = dtppo_rt_step(&p->ctx, &self, n ? nb : nullptr, n, action);
  if (rc != DTPPO_RT_OK) return rc;
  // A policy trained behind the range shield flies behind it here too: this firmware is the drone's
  // flight stack (a no-op for a blob without one).
  return dtppo_rt_shield(&p->ctx, &self, n ? nb : nullptr, n, action);
}

void reset(void* ctx) {
  dtppo_rt_reset(&static_cast<RuntimePolicy*>(ctx)->ctx);
}

}  // namespace

int RuntimePolicy::init(const void* blob, size_t blob_len, void* arena, size_t arena_len,
                        uint32_t decision_mhz) {
  if (decision_mhz == 0u) {
    formats::BlobView view;
    if (view.open(blob, blob_len) == 0) decision_mhz = view.bundle().decision_mhz;  // else init reports it
  }
  const dtppo_rt_feed feed{1u, static_cast<uint32_t>(kObsDim), static_cast<uint32_t>(kMaxNeighbors),
                           decision_mhz};
  const int rc = dtppo_rt_init(&ctx, blob, blob_len, arena, arena_len, &feed);
  ready = rc == DTPPO_RT_OK;
  return rc;
}

Policy RuntimePolicy::policy() {
  Policy p;
  p.ctx = this;
  p.step = step;
  p.reset = reset;
  p.name = "dtppo_rt";
  return p;
}

const uint8_t* linked_blob(size_t* len) {
  if (&dtppo_policy_blob_len == nullptr || dtppo_policy_blob == nullptr) {
    *len = 0;
    return nullptr;
  }
  *len = dtppo_policy_blob_len;
  return dtppo_policy_blob;
}

}  // namespace dtppo::fw
