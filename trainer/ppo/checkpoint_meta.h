// The metadata every training checkpoint of the toolkit carries about the flight it was trained for, whatever
// trained it (PPO, MADDPG): decision rate, speed limit, action mapping, the resolved config, and the range
// shield `dtppo convert` puts in the blob (formats/SPEC.md, "Range shield").
#pragma once

#include <string>

#include "model/checkpoint.h"
#include "ppo/train_def.h"
#include "sim/world_model.h"

namespace dtppo::ppo {

// decision_hz, speed_limit, action_mapping, config_json, and extra["shield"] when the shield is on
// (its rays from `m`, the model of any training env).
trainer::CheckpointMeta flight_metadata(const TrainDef& d, const sim::WorldModel& m);

// The trainer state (JSON) of a training checkpoint a run of `model` resumes from; throws
// std::runtime_error naming `path` when it holds another model, no optimizer state or no trainer state.
const std::string& resumable_trainer_state(const trainer::Checkpoint& c, const trainer::ModelConfig& model,
                                           const std::string& path);

}  // namespace dtppo::ppo
