// The DTPPO runtime (runtime/, dtppo_rt.h) behind the flight app's Policy.
// The blob decides the numeric mode (f32 or fixed point); this adapter only
// maps a DecisionInput onto dtppo_rt_agent structs.
#pragma once

#include <cstddef>
#include <cstdint>

#include "dtppo/dtppo_rt.h"
#include "dtppo/fw/policy.h"

namespace dtppo::fw {

struct RuntimePolicy {
  dtppo_rt_ctx ctx{};
  bool ready = false;

  // dtppo_rt_init with the feed the link carries (layout 1, 91 floats, 4
  // neighbour slots) at `decision_mhz`; 0 takes the rate the blob was trained
  // for (the firmware flies at the rate of the policy it ships with).
  // Returns a dtppo_rt_error (0 = ok).
  int init(const void* blob, size_t blob_len, void* arena, size_t arena_len, uint32_t decision_mhz = 0u);
  // Step/reset through dtppo_rt_step/dtppo_rt_reset. Present neighbours are
  // passed nearest first, compacted (a padding slot between two present ones
  // is skipped); the runtime pads the rest.
  Policy policy();
};

// The weights linked into a firmware image as the C array from
// `dtppo convert --emit c --name dtppo_policy_blob`; weak, so an image without
// a model links and falls back to the built-in test policy. Null when absent.
const uint8_t* linked_blob(size_t* len);

}  // namespace dtppo::fw
