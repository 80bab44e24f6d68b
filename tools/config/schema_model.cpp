#include "schema_parts.h"

namespace dtppo::config {

// model.*: a preset of docs/MODEL.md's table, then per-field overrides (0 = the preset's value), then the
// variant. The CLI maps them onto dtppo::trainer::ModelConfig with model_preset() + set_model_field().
void add_model_keys(Schema& s) {
  s.add("model.preset", Type::String, std::string("quick"), "model size preset: paper | quick | mcu");
  const char* const ints[][2] = {
      {"obs_dim", "own observation length (0 = preset; sim layout 1: 91)"},
      {"act_dim", "action length (0 = preset: 4)"},
      {"n_neighbors", "neighbours per drone (0 = preset: 4)"},
      {"d_model", "spatial width d (0 = preset)"},
      {"n_heads", "attention heads of both transformers (0 = preset)"},
      {"head_dim", "width of one head (0 = preset; n_heads*head_dim need not equal d)"},
      {"mlp_ratio", "transformer MLP hidden = mlp_ratio * width (0 = preset)"},
      {"n_spatial_layers", "spatial transformer blocks (0 = preset)"},
      {"d_temporal", "temporal width d' (0 = preset)"},
      {"n_temporal_layers", "temporal transformer blocks (0 = preset)"},
      {"window", "temporal window L (0 = preset: 20)"},
      {"head_hidden", "hidden width of actor, critic and predictor (0 = preset)"},
  };
  for (const auto& k : ints) s.add(std::string("model.") + k[0], Type::Int, std::int64_t{0}, k[1]);
  s.add("model.encoder", Type::String, std::string("dual_t"), "encoder: dual_t | mlp | no_spatial | gru_temporal");
  s.add("model.temporal_mode", Type::String, std::string("window"),
        "temporal attention: window (paper, full attention in the last L steps) | causal (banded, KV-cacheable)");
  s.add("model.residual", Type::Bool, true, "residual link W_res s from the own observation to the heads");
}

}  // namespace dtppo::config
