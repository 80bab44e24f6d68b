#include "dtppo/formats/model_config.h"

#include "dtppo/formats/blob.h"

namespace dtppo::formats {

namespace {

bool same(const char* a, const char* b) {
  while (*a != '\0' && *a == *b) {
    ++a;
    ++b;
  }
  return *a == *b;
}

}  // namespace

bool config_preset(const char* name, ModelConfig* out) {
  // obs act n d heads hd ratio Ls d' Lt L hidden encoder mode residual
  if (same(name, "paper")) {
    *out = ModelConfig{
        91, 4, 4, 149, 6, 25, 4, 3, 149, 3, 20, 149, DTPPO_ENCODER_DUAL_T, DTPPO_TEMPORAL_WINDOW, 1};
  } else if (same(name, "quick")) {
    *out =
        ModelConfig{91, 4, 4, 64, 4, 16, 4, 2, 64, 2, 20, 64, DTPPO_ENCODER_DUAL_T, DTPPO_TEMPORAL_WINDOW, 1};
  } else if (same(name, "mcu")) {
    *out =
        ModelConfig{91, 4, 4, 32, 2, 16, 2, 2, 32, 2, 20, 32, DTPPO_ENCODER_DUAL_T, DTPPO_TEMPORAL_WINDOW, 1};
  } else {
    return false;
  }
  return true;
}

int validate_config(const ModelConfig& c) {
  if (c.encoder > DTPPO_ENCODER_GRU_TEMPORAL || c.temporal_mode > DTPPO_TEMPORAL_CAUSAL || c.residual > 1u)
    return DTPPO_FMT_E_CONFIG;
  if (c.obs_dim > kMaxDim || c.act_dim > kMaxActDim || c.n_neighbors > kMaxNeighbors || c.d_model > kMaxDim ||
      c.n_heads > kMaxHeads || c.head_dim > kMaxDim || c.mlp_ratio > kMaxMlpRatio ||
      c.n_spatial_layers > kMaxLayers || c.d_temporal > kMaxDim || c.n_temporal_layers > kMaxLayers ||
      c.window > kMaxWindow || c.head_hidden > kMaxDim)
    return DTPPO_FMT_E_ABSURD;
  if (c.n_heads * c.head_dim > kMaxDim) return DTPPO_FMT_E_ABSURD;
  if (c.obs_dim == 0 || c.act_dim == 0 || c.d_model == 0 || c.d_temporal == 0 || c.head_hidden == 0 ||
      c.window == 0)
    return DTPPO_FMT_E_CONFIG;
  const bool attn = has_spatial(c) || has_temporal_transformer(c);
  if (attn && (c.n_heads == 0 || c.head_dim == 0 || c.mlp_ratio == 0)) return DTPPO_FMT_E_CONFIG;
  if (has_spatial(c) && c.n_spatial_layers == 0) return DTPPO_FMT_E_CONFIG;
  if (has_temporal_transformer(c) && c.n_temporal_layers == 0) return DTPPO_FMT_E_CONFIG;
  // temporal_mode matters only for dual_t and no_spatial; mlp and gru_temporal ignore it.
  return DTPPO_FMT_OK;
}

const char* encoder_name(std::uint32_t encoder) {
  switch (encoder) {
    case DTPPO_ENCODER_DUAL_T: return "dual_t";
    case DTPPO_ENCODER_MLP: return "mlp";
    case DTPPO_ENCODER_NO_SPATIAL: return "no_spatial";
    case DTPPO_ENCODER_GRU_TEMPORAL: return "gru_temporal";
    default: return "?";
  }
}

const char* temporal_mode_name(std::uint32_t mode) {
  switch (mode) {
    case DTPPO_TEMPORAL_WINDOW: return "window";
    case DTPPO_TEMPORAL_CAUSAL: return "causal";
    default: return "?";
  }
}

}  // namespace dtppo::formats
