// Host-only half of formats/: the blob writer and the model config <-> JSON
// helpers (the "model" metadata of the trainer's safetensors checkpoint).
// Uses the heap and throws std::runtime_error with a one-line message.
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "dtppo/formats/blob.h"
#include "dtppo/formats/host/atomic_file.h"
#include "dtppo/formats/model_config.h"

namespace dtppo::formats {

struct BlobContents {
  ModelConfig config{};
  BlobBundle bundle{1u, 48000u, 0.25f, 1.0f, DTPPO_ACTION_MAPPING_VELOCITY_AVIARY};
  std::uint32_t arena_bytes = 0;  // what the runtime needs (runtime: dtppo_rt_arena_bytes_for_config)
  // Every tensor of for_each_tensor(config), by name, row-major values.
  // Extra names are an error (the converter drops what the blob does not hold).
  // In a fixed blob only the float32 tensors (norm.*) are here.
  std::map<std::string, std::vector<float>> tensors;

  // Fixed-point blob (format version 3, flag bit 0): int8 / int32 tensors by
  // name (fixed_dtype() says which; a weight matrix may be in i16 instead of
  // i8), their {m, e} scale records, and i32["fx.params"].
  bool fixed = false;
  std::map<std::string, std::vector<std::int8_t>> i8;
  std::map<std::string, std::vector<std::int16_t>> i16;
  std::map<std::string, std::vector<std::int32_t>> i32;
  std::map<std::string, std::vector<std::int32_t>> scales;
};

// Serialises per formats/SPEC.md (canonical order, 16-byte aligned data,
// CRC32). Throws if a tensor is missing, extra or has the wrong element count.
std::vector<std::uint8_t> write_blob(const BlobContents& contents);

// Model config as the JSON object of MODEL.md's table (the checkpoint's "model"
// metadata): integers, "encoder"/"temporal_mode" as strings, "residual" as bool.
std::string config_to_json(const ModelConfig& c);
// Parses that JSON; every field is required, unknown fields are an error.
// The result has passed validate_config(). Throws std::runtime_error.
ModelConfig config_from_json(const std::string& json);

// 16-byte aligned owning buffer for a blob read from disk (tests, tools).
struct AlignedBlob {
  std::vector<std::uint8_t> storage;
  std::size_t size = 0;
  std::size_t offset = 0;
  const std::uint8_t* data() const { return storage.data() + offset; }
  std::uint8_t* data() { return storage.data() + offset; }
};
AlignedBlob aligned_copy(const std::uint8_t* bytes, std::size_t size);
AlignedBlob read_blob_file(const std::string& path);  // throws on I/O errors only

}  // namespace dtppo::formats
