/* The model config of docs/MODEL.md as a plain C struct: shared by the blob
 * reader (freestanding), the runtime, the converter and the trainer.
 * Every field is a uint32_t so the struct has no padding and maps 1:1 onto the
 * 15 little-endian words of the blob header (formats/SPEC.md). */
#ifndef DTPPO_FORMATS_MODEL_CONFIG_H
#define DTPPO_FORMATS_MODEL_CONFIG_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

enum dtppo_encoder {
  DTPPO_ENCODER_DUAL_T = 0,
  DTPPO_ENCODER_MLP = 1,
  DTPPO_ENCODER_NO_SPATIAL = 2,
  DTPPO_ENCODER_GRU_TEMPORAL = 3
};

enum dtppo_temporal_mode { DTPPO_TEMPORAL_WINDOW = 0, DTPPO_TEMPORAL_CAUSAL = 1 };

typedef struct dtppo_model_config {
  uint32_t obs_dim;
  uint32_t act_dim;
  uint32_t n_neighbors;
  uint32_t d_model;
  uint32_t n_heads;
  uint32_t head_dim;
  uint32_t mlp_ratio;
  uint32_t n_spatial_layers;
  uint32_t d_temporal;
  uint32_t n_temporal_layers;
  uint32_t window;
  uint32_t head_hidden;
  uint32_t encoder;       /* enum dtppo_encoder */
  uint32_t temporal_mode; /* enum dtppo_temporal_mode */
  uint32_t residual;      /* 0 or 1 */
} dtppo_model_config;

#define DTPPO_MODEL_CONFIG_WORDS 15u

#ifdef __cplusplus
}
#endif

#ifdef __cplusplus
#include <cstddef>
#include <cstdint>

#include "dtppo/formats/policy_input.h"

namespace dtppo::formats {

using ModelConfig = dtppo_model_config;

// Upper bounds the reader enforces ("absurd sizes" are rejected before any
// product is formed, so no size computation can overflow 32 bits).
constexpr std::uint32_t kMaxDim = 4096;  // obs_dim, d_model, d_temporal, head_hidden, inner
constexpr std::uint32_t kMaxActDim = 64;
constexpr std::uint32_t kMaxNeighbors = 16;
constexpr std::uint32_t kMaxHeads = 64;
constexpr std::uint32_t kMaxLayers = 16;
constexpr std::uint32_t kMaxWindow = 256;
constexpr std::uint32_t kMaxMlpRatio = 8;

// Derived sizes (MODEL.md; the input sizes from the policy-input contract).
constexpr std::uint32_t feat_dim(const ModelConfig& c) {
  return feat_dim_for(c.obs_dim);
}
constexpr std::uint32_t n_agents(const ModelConfig& c) {
  return 1u + c.n_neighbors;
}
constexpr std::uint32_t n_tokens(const ModelConfig& c) {
  return n_tokens_for(n_agents(c));
}
constexpr std::uint32_t inner_dim(const ModelConfig& c) {
  return c.n_heads * c.head_dim;
}
// Length of the concatenation c of the mlp / no_spatial encoders.
constexpr std::uint32_t concat_dim(const ModelConfig& c) {
  return n_agents(c) * (feat_dim(c) + c.act_dim + 2u);
}
constexpr bool has_spatial(const ModelConfig& c) {
  return c.encoder == DTPPO_ENCODER_DUAL_T || c.encoder == DTPPO_ENCODER_GRU_TEMPORAL;
}
constexpr bool has_temporal_transformer(const ModelConfig& c) {
  return c.encoder == DTPPO_ENCODER_DUAL_T || c.encoder == DTPPO_ENCODER_NO_SPATIAL;
}

// The presets of MODEL.md ("paper", "quick", "mcu"); false for an unknown name.
bool config_preset(const char* name, ModelConfig* out);

// Checks ranges and consistency; returns 0 or a dtppo_fmt_error code
// (DTPPO_FMT_E_CONFIG for a value that is not allowed, DTPPO_FMT_E_ABSURD for
// a size beyond the limits above).
int validate_config(const ModelConfig& c);

const char* encoder_name(std::uint32_t encoder);     // "dual_t", ... or "?"
const char* temporal_mode_name(std::uint32_t mode);  // "window" / "causal" / "?"

}  // namespace dtppo::formats
#endif

#endif
