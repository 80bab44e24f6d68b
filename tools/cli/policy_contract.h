// The policy's contract: the sim settings a policy was trained for and must be flown with (docs/RUNTIME.md,
// "The policy's contract"). eval and hil check a policy against the sim they fly it in with these
// functions, so a mismatch is refused the same way everywhere, naming the key.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "config/config.h"
#include "dtppo/formats/blob.h"
#include "sim/sim_def.h"

namespace dtppo::cli {

// What a blob's bundle and model config fix: sim.decision_hz, sim.speed_limit, sim.action_mapping and
// the observation (layout version 1; obs_dim, i.e. sim.sensing.horizontal_rays / vertical_rays). Throws
// UsageError("<what>: sim.speed_limit is 0.25 here, the policy was trained with 1 ...") on a mismatch.
// check_mapping = false leaves the action mapping to the caller (eval flies a blob the way its bundle
// maps actions, and says so). A blob that asks for the range shield (formats/SPEC.md) needs
// sim.shield.enabled and the rays it was trained with. Returns the blob's bundle.
formats::BlobBundle check_blob_contract(const std::vector<std::uint8_t>& blob, const sim::SimDef& sim,
                                        const std::string& what, bool check_mapping = true);

// The sim keys of a training config that are part of the contract (the blob's keys above, plus what the
// blob cannot carry: the ray range, the neighbour sensing range, the arena, the physics and control rates).
const std::vector<std::string>& contract_keys();

// A checkpoint's training config (JSON, as stored in it) against the config it is flown with: every
// contract key must agree. Throws UsageError naming the first key that differs.
void check_training_config(const std::string& training_config_json, const config::Config& flight,
                           const std::string& what);

}  // namespace dtppo::cli
