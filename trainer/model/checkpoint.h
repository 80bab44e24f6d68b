// Trainer checkpoints as safetensors (formats/safetensors), written atomically.
// Metadata: "model" = ModelConfig JSON (exactly the MODEL.md table fields), "obs_layout_version" = "1",
// "decision_hz", "speed_limit", "action_mapping", "config" = the full training config JSON (when given),
// "optimizer" = the Adam hyper-parameters JSON, plus any extra entries of the caller (RNG state, counters,
// ...). Tensors (f32): every model tensor under its MODEL.md name (only those of the variant), norm.mean and
// norm.var [feat_dim], pred.*; with optimizer state also opt.m.<name> / opt.v.<name> (same shapes) and
// opt.step (i64 [1]). Loading rebuilds the flat buffers bit-for-bit.
#pragma once

#include <map>
#include <string>

#include "model.h"
#include "optimizer.h"

namespace dtppo::trainer {

struct CheckpointMeta {
  double decision_hz = 48.0;
  double speed_limit = 0.25;
  std::string action_mapping = "velocity_aviary";  // sim::action_mapping_name; absent in old checkpoints
  std::string config_json;                         // full training config ("config"); empty = not stored
  std::map<std::string, std::string> extra;        // further metadata entries (must not clash with the above)
};

// Throws std::runtime_error.
void save_checkpoint(const std::string& path, const Model<float>& m, const AdamState<float>* opt,
                     const AdamConfig* opt_cfg, const CheckpointMeta& meta);

struct Checkpoint {
  Model<float> model;
  bool has_optimizer = false;
  AdamState<float> opt;
  AdamConfig opt_cfg;
  CheckpointMeta meta;
  // The file carried a checksum (formats/safetensors: dtppo_crc32) and it matched. Checkpoints written
  // before checksums existed load with this false; a mismatch is an error, never a false here.
  bool checksummed = false;
};

// Throws std::runtime_error naming the path: missing / extra / mis-shaped tensors, bad metadata.
Checkpoint load_checkpoint(const std::string& path);

}  // namespace dtppo::trainer
