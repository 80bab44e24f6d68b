// Trainer model -> runtime blob, in memory. Rollouts, evaluation and the demo
// fly the policy through the same runtime that flies on the drone, so what is
// trained and measured is what is deployed.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/policy_input.h"
#include "model/model.h"

namespace dtppo::policy {

struct BundleDef {
  std::uint32_t obs_layout_version = formats::kObsLayoutVersion;
  double decision_hz = 48;
  double speed_limit = 0.25;
  double action_clip = 1.0;  // the runtime outputs clip(mu, -clip, clip)
  std::uint32_t action_mapping = DTPPO_ACTION_MAPPING_VELOCITY_AVIARY;  // = sim::ActionMapping
};

// The blob code of a checkpoint's action_mapping name ("velocity_aviary" | "per_axis").
std::uint32_t action_mapping_code(const std::string& name);

formats::ModelConfig to_blob_config(const trainer::ModelConfig& c);

// Every tensor the blob holds (MODEL.md names; the predictor stays behind), the
// normaliser and the bundle, serialised per formats/SPEC.md (f32).
std::vector<std::uint8_t> export_blob(const trainer::Model<float>& m, const BundleDef& bundle);

// The bundle of a serialised blob (validated; throws std::runtime_error with the reader's message).
formats::BlobBundle read_blob_bundle(const std::vector<std::uint8_t>& blob);

}  // namespace dtppo::policy
