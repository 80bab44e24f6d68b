// The converter behind `dtppo convert` / `dtppo inspect` (host only): trainer
// checkpoint (safetensors + "model" JSON metadata) -> runtime blob, C array
// emission, human-readable summaries. Throws std::runtime_error (one line).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dtppo/formats/blob.h"
#include "dtppo/formats/model_config.h"
#include "safetensors/safetensors.h"

namespace dtppo::formats {

struct ConvertOptions {
  std::string dtype = "f32";                // "f32" or "fixed"
  std::string calib_path;                   // --calib (fixed point): recorded decision inputs, see CalibData
  const struct CalibData* calib = nullptr;  // in-memory alternative to calib_path (tests)
  // --weights (fixed point): "i8", "i16", or "auto": int8 weight matrices
  // unless the calibration action error exceeds weight_budget, then int16 for
  // the matrices whose int8 rounding moves the actions most until it does not.
  std::string weights = "auto";
  double weight_budget = 0.01;  // --budget: the max action error a fixed-point blob may have
  // --allow-over-budget: write a fixed-point blob whose measured max action error exceeds weight_budget
  // or whose error statistics are not finite (otherwise convert_checkpoint throws and writes nothing).
  bool allow_over_budget = false;
};

// Recorded decision inputs (the --calib file: a safetensors file with these
// tensors, F32 or F64; A = 1 + n_neighbors of the model, N decisions):
//   obs [N, A, obs_dim] raw, rel [N, A, 6] (p_k - p_i, v_k - v_i),
//   prev_action [N, A, 4], prev_reward [N, A], exists [N, A] (0/1; agent 0
//   always 1, present neighbours first), episode_start [N] (1 where an episode
//   starts; row 0 must be 1).
struct CalibData {
  std::uint32_t n = 0, agents = 0, obs_dim = 0;
  std::vector<float> obs, rel, prev_action, prev_reward, exists, episode_start;
};
CalibData read_calib(const std::string& path, const ModelConfig& cfg);
Safetensors calib_to_safetensors(const CalibData& d);

// Per (site, layer) error of the fixed-point path against float32 on the
// calibration inputs (real units), and the action error.
struct LayerError {
  std::string site;
  std::uint32_t layer = 0;
  int frac = 0;
  double max_abs_ref = 0, max_err = 0, mean_err = 0;
  std::uint64_t count = 0;
};

struct ConvertResult {
  std::vector<std::uint8_t> blob;
  ModelConfig config{};
  BlobBundle bundle{};
  std::vector<std::string> ignored;  // checkpoint tensors the blob does not hold
  // fixed point only:
  std::vector<LayerError> layers;
  std::vector<std::string> int16_weights;  // the weight matrices stored as int16
  double action_max_err = 0, action_mean_err = 0;
  std::string report;  // the table of `layers`, one line each
};

const char* fx_site_name(std::uint32_t site);

// Metadata keys of the checkpoint the converter reads.
constexpr const char* kMetaModel = "model";                   // JSON of MODEL.md's table
constexpr const char* kMetaObsLayout = "obs_layout_version";  // integer, e.g. "1"
constexpr const char* kMetaDecisionHz = "decision_hz";        // number, e.g. "48"
constexpr const char* kMetaSpeedLimit = "speed_limit";        // m/s, e.g. "0.25"
// "velocity_aviary" | "per_axis"; absent (checkpoints before it existed) = velocity_aviary.
constexpr const char* kMetaActionMapping = "action_mapping";
// JSON {obstacle_margin, drone_margin, brake_accel, reaction_time, lag, passes, radius, range, rays:
// [[x, y, z], ...]}: the run flew behind the range shield; absent: it did not.
constexpr const char* kMetaShield = "shield";

ConvertResult convert_checkpoint(const Safetensors& checkpoint, const ConvertOptions& options);

// `--emit c`: an alignas(16) C array and a header declaring it.
struct CArray {
  std::string source;
  std::string header;
};
CArray emit_c_array(const std::vector<std::uint8_t>& blob, const std::string& symbol,
                    const std::string& header_name, std::uint32_t arena_bytes);

// `dtppo inspect`: what a file holds (blob or safetensors checkpoint).
std::string describe_blob(const std::uint8_t* bytes, std::size_t size);  // throws on an invalid blob
std::string describe_checkpoint(const Safetensors& checkpoint);

}  // namespace dtppo::formats
