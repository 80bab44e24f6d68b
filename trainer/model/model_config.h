// The Dual-T model configuration (docs/MODEL.md, "Sizes"): presets paper / quick / mcu,
// per-field overrides, validation and the JSON form stored in checkpoints.
#pragma once

#include <cstdint>
#include <string>

#include "dtppo/formats/policy_input.h"

namespace dtppo::trainer {

enum class Encoder { DualT, Mlp, NoSpatial, GruTemporal };
enum class TemporalMode { Window, Causal };

const char* to_string(Encoder e);
const char* to_string(TemporalMode m);
Encoder encoder_from_string(const std::string& s);  // throws std::invalid_argument
TemporalMode temporal_mode_from_string(const std::string& s);

struct ModelConfig {
  int obs_dim = 91;
  int act_dim = 4;
  int n_neighbors = 4;
  int d_model = 64;
  int n_heads = 4;
  int head_dim = 16;
  int mlp_ratio = 4;
  int n_spatial_layers = 2;
  int d_temporal = 64;
  int n_temporal_layers = 2;
  int window = 20;
  int head_hidden = 64;
  Encoder encoder = Encoder::DualT;
  TemporalMode temporal_mode = TemporalMode::Window;
  bool residual = true;

  // Derived (MODEL.md; the input sizes from the policy-input contract).
  int feat_dim() const {
    return static_cast<int>(formats::feat_dim_for(static_cast<std::uint32_t>(obs_dim)));
  }
  int n_agents() const { return 1 + n_neighbors; }
  int n_tokens() const {
    return static_cast<int>(formats::n_tokens_for(static_cast<std::uint32_t>(n_agents())));
  }
  int inner() const { return n_heads * head_dim; }
  int concat_dim() const { return n_agents() * (feat_dim() + act_dim + 2); }  // mlp / no_spatial input c
  int pred_in_dim() const { return d_temporal + n_agents() * (act_dim + 1); }
  bool has_spatial() const { return encoder == Encoder::DualT || encoder == Encoder::GruTemporal; }
  bool has_temporal_transformer() const { return encoder == Encoder::DualT || encoder == Encoder::NoSpatial; }

  void validate() const;  // throws std::invalid_argument naming the field

  // The checkpoint "model" metadata: exactly the fields of the MODEL.md table.
  std::string to_json() const;
  static ModelConfig from_json(const std::string& json);  // throws std::invalid_argument

  bool operator==(const ModelConfig& o) const;
  bool operator!=(const ModelConfig& o) const { return !(*this == o); }
};

// "paper", "quick", "mcu" (MODEL.md table). Throws std::invalid_argument for other names.
ModelConfig model_preset(const std::string& name);

// Set one field by its MODEL.md name from text ("149", "causal", "true"). Used by the CLI to apply
// the model.* config keys over a preset. Throws std::invalid_argument for an unknown field or bad value.
void set_model_field(ModelConfig& c, const std::string& field, const std::string& value);

// The integer fields, in table order (for the config schema and the CLI mapping).
extern const char* const kModelIntFields[12];

// The CLI mapping of the model.* config keys (tools/config/schema_model.cpp):
//   ModelConfig c = model_preset(cfg.get_string("model.preset"));
//   for (const char* f : kModelIntFields)
//     if (auto v = cfg.get_int(std::string("model.") + f); v != 0) set_model_field(c, f, std::to_string(v));
//   set_model_field(c, "encoder", cfg.get_string("model.encoder"));
//   set_model_field(c, "temporal_mode", cfg.get_string("model.temporal_mode"));
//   c.residual = cfg.get_bool("model.residual");
//   c.validate();

}  // namespace dtppo::trainer
