// safetensors files (https://github.com/huggingface/safetensors): the trainer's
// checkpoint format and the converter's input. Host only (uses the heap and
// exceptions); the freestanding runtime reads its own blob format instead.
//
// Layout: u64 little-endian header length N, N bytes of JSON header
// {"__metadata__": {str: str}, name: {"dtype", "shape", "data_offsets": [begin, end]}},
// then the data buffer (offsets are relative to its start).
#pragma once

#include <cstdint>
#include <map>
#include <string>
#include <vector>

namespace dtppo::formats {

enum class StDtype { F32, F64, I8, I16, I32, I64, U8 };

struct StTensor {
  std::string name;
  StDtype dtype = StDtype::F32;
  std::vector<std::int64_t> shape;
  std::vector<std::uint8_t> data;  // little-endian, row-major

  std::int64_t numel() const;
};

// Every file this writer makes carries metadata "dtppo_crc32": 8 lowercase hex digits, the CRC-32 of the
// whole file with those 8 digits read as "00000000" (header, padding and data: one flipped bit anywhere
// fails). The reader verifies it when present and leaves it out of `metadata`.
constexpr const char* kChecksumKey = "dtppo_crc32";

struct Safetensors {
  std::map<std::string, std::string> metadata;
  bool has_checksum = false;  // read: the file carried a dtppo_crc32 checksum (and it matched)
  std::vector<StTensor> tensors;  // written in this order

  const StTensor* find(const std::string& name) const;
};

// Bytes per element of a dtype; its safetensors name ("F32", ...).
std::size_t dtype_size(StDtype d);
const char* dtype_name(StDtype d);

// Writes atomically: a temporary file next to `path`, fsync, then rename, so a
// crash never leaves a half-written checkpoint in place. Throws std::runtime_error.
void write_safetensors(const std::string& path, const Safetensors& file);

// Reads and validates (header size, JSON, dtypes, shapes against byte ranges,
// offsets inside the file, no overlaps, unique names). Throws std::runtime_error
// with a one-line message that starts with the path.
Safetensors read_safetensors(const std::string& path);
// Same, from bytes in memory; `source` names them in error messages.
Safetensors parse_safetensors(const std::uint8_t* bytes, std::size_t size, const std::string& source);
std::vector<std::uint8_t> serialize_safetensors(const Safetensors& file);

StTensor tensor_f32(std::string name, std::vector<std::int64_t> shape, const float* values);
StTensor tensor_f64(std::string name, std::vector<std::int64_t> shape, const double* values);
StTensor tensor_i64(std::string name, std::vector<std::int64_t> shape, const std::int64_t* values);

// Element values converted from F32 or F64 (any other dtype throws).
std::vector<float> to_f32(const StTensor& t);
std::vector<double> to_f64(const StTensor& t);
std::vector<std::int64_t> to_i64(const StTensor& t);  // from I64 or I32

}  // namespace dtppo::formats
