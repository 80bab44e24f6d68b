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
  std::string dtype = "f32";  // "f32" (fixed point: not in blob version 1)
  std::string calib_path;     // --calib (fixed point only)
};

struct ConvertResult {
  std::vector<std::uint8_t> blob;
  ModelConfig config{};
  BlobBundle bundle{};
  std::vector<std::string> ignored;  // checkpoint tensors the blob does not hold
};

// Metadata keys of the checkpoint the converter reads.
constexpr const char* kMetaModel = "model";                   // JSON of MODEL.md's table
constexpr const char* kMetaObsLayout = "obs_layout_version";  // integer, e.g. "1"
constexpr const char* kMetaDecisionHz = "decision_hz";        // number, e.g. "48"
constexpr const char* kMetaSpeedLimit = "speed_limit";        // m/s, e.g. "0.25"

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
