#include "safetensors.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string_view>

#include "dtppo/formats/blob.h"
#include "dtppo/formats/host/atomic_file.h"

namespace dtppo::formats {
namespace {

// A header larger than this is not a checkpoint of ours (the paper model's is ~30 kB).
constexpr std::uint64_t kMaxHeaderBytes = 64u << 20;

[[noreturn]] void fail(const std::string& source, const std::string& what) {
  throw std::runtime_error(source + ": " + what);
}

// Where the 8 hex digits of the checksum start in the header text: right after `"dtppo_crc32":"`. That
// pattern (with unescaped quotes) cannot occur inside another JSON string, and a tensor entry's value is
// an object, so there is at most one; npos if absent or ambiguous.
std::size_t checksum_position(const std::uint8_t* text, std::size_t n) {
  const std::string pattern = std::string("\"") + kChecksumKey + "\":\"";
  const std::string_view h(reinterpret_cast<const char*>(text), n);
  const std::size_t k = h.find(pattern);
  if (k == std::string_view::npos || h.find(pattern, k + 1) != std::string_view::npos)
    return std::string::npos;
  if (k + pattern.size() + 9 > n || h[k + pattern.size() + 8] != '"') return std::string::npos;
  return k + pattern.size();
}

bool dtype_from_name(const std::string& s, StDtype& d) {
  static const std::pair<const char*, StDtype> kNames[] = {
      {"F32", StDtype::F32}, {"F64", StDtype::F64}, {"I8", StDtype::I8}, {"I16", StDtype::I16},
      {"I32", StDtype::I32}, {"I64", StDtype::I64}, {"U8", StDtype::U8}};
  for (const auto& [name, dt] : kNames)
    if (s == name) {
      d = dt;
      return true;
    }
  return false;
}

template <class T>
StTensor make_tensor(std::string name, StDtype dtype, std::vector<std::int64_t> shape, const T* values) {
  StTensor t;
  t.name = std::move(name);
  t.dtype = dtype;
  t.shape = std::move(shape);
  const auto n = static_cast<std::size_t>(t.numel());
  t.data.resize(n * sizeof(T));
  if (n > 0) std::memcpy(t.data.data(), values, n * sizeof(T));  // host is little-endian (x86-64, aarch64)
  return t;
}

template <class Out, class In>
std::vector<Out> convert_values(const StTensor& t) {
  std::vector<Out> out(static_cast<std::size_t>(t.numel()));
  for (std::size_t i = 0; i < out.size(); ++i) {
    In v;
    std::memcpy(&v, t.data.data() + i * sizeof(In), sizeof(In));
    out[i] = static_cast<Out>(v);
  }
  return out;
}

}  // namespace

std::int64_t StTensor::numel() const {
  std::int64_t n = 1;
  for (auto d : shape) n *= d;
  return n;
}

const StTensor* Safetensors::find(const std::string& name) const {
  for (const auto& t : tensors)
    if (t.name == name) return &t;
  return nullptr;
}

std::size_t dtype_size(StDtype d) {
  switch (d) {
    case StDtype::F32: return 4;
    case StDtype::F64: return 8;
    case StDtype::I8: return 1;
    case StDtype::I16: return 2;
    case StDtype::I32: return 4;
    case StDtype::I64: return 8;
    case StDtype::U8: return 1;
  }
  return 0;
}

const char* dtype_name(StDtype d) {
  switch (d) {
    case StDtype::F32: return "F32";
    case StDtype::F64: return "F64";
    case StDtype::I8: return "I8";
    case StDtype::I16: return "I16";
    case StDtype::I32: return "I32";
    case StDtype::I64: return "I64";
    case StDtype::U8: return "U8";
  }
  return "?";
}

std::vector<std::uint8_t> serialize_safetensors(const Safetensors& file) {
  nlohmann::json header = nlohmann::json::object();
  header["__metadata__"] = file.metadata;
  header["__metadata__"][kChecksumKey] = std::string(8, '0');  // placeholder, patched below
  std::uint64_t offset = 0;
  for (const auto& t : file.tensors) {
    if (t.data.size() != static_cast<std::size_t>(t.numel()) * dtype_size(t.dtype))
      throw std::runtime_error("safetensors: tensor '" + t.name + "' has " + std::to_string(t.data.size()) +
                               " bytes, its shape needs " +
                               std::to_string(t.numel() * static_cast<std::int64_t>(dtype_size(t.dtype))));
    if (header.contains(t.name)) throw std::runtime_error("safetensors: duplicate tensor '" + t.name + "'");
    header[t.name] = {{"dtype", dtype_name(t.dtype)},
                      {"shape", t.shape},
                      {"data_offsets", {offset, offset + t.data.size()}}};
    offset += t.data.size();
  }
  std::string text = header.dump();
  while (text.size() % 8 != 0) text.push_back(' ');  // keeps the data buffer 8-byte aligned

  std::vector<std::uint8_t> out(8 + text.size() + offset);
  const std::uint64_t n = text.size();
  for (int i = 0; i < 8; ++i) out[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(n >> (8 * i));
  std::memcpy(out.data() + 8, text.data(), text.size());
  std::size_t pos = 8 + text.size();
  for (const auto& t : file.tensors) {
    if (!t.data.empty()) std::memcpy(out.data() + pos, t.data.data(), t.data.size());
    pos += t.data.size();
  }
  // The checksum: CRC-32 of every byte of the file with its own 8 hex digits read as "00000000".
  const std::size_t at = checksum_position(out.data() + 8, text.size());
  if (at == std::string::npos) throw std::runtime_error("safetensors: checksum placeholder not found");
  const std::uint32_t crc = dtppo_crc32(0, out.data(), out.size());
  static const char* const kHex = "0123456789abcdef";
  for (int i = 0; i < 8; ++i)
    out[8 + at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(kHex[(crc >> (28 - 4 * i)) & 0xFu]);
  return out;
}

void write_safetensors(const std::string& path, const Safetensors& file) {
  const auto bytes = serialize_safetensors(file);
  write_file_atomic(path, bytes.data(), bytes.size());  // its errors start with the path
}

Safetensors parse_safetensors(const std::uint8_t* bytes, std::size_t size, const std::string& source) {
  if (size < 8) fail(source, "not a safetensors file (shorter than its 8-byte header length)");
  std::uint64_t n = 0;
  for (int i = 0; i < 8; ++i) n |= static_cast<std::uint64_t>(bytes[i]) << (8 * i);
  if (n > kMaxHeaderBytes) fail(source, "safetensors header length " + std::to_string(n) + " is absurd");
  if (n > size - 8)
    fail(source,
         "truncated: header needs " + std::to_string(n) + " bytes, file has " + std::to_string(size - 8));
  nlohmann::json header;
  try {
    header = nlohmann::json::parse(bytes + 8, bytes + 8 + n);
  } catch (const nlohmann::json::exception& e) {
    fail(source, std::string("invalid safetensors JSON header: ") + e.what());
  }
  if (!header.is_object()) fail(source, "safetensors header is not a JSON object");

  const std::uint64_t data_size = size - 8 - n;
  const std::uint8_t* data = bytes + 8 + n;
  Safetensors out;
  std::string checksum_text;
  std::vector<std::pair<std::uint64_t, std::uint64_t>> ranges;
  try {
    for (const auto& [name, entry] : header.items()) {
      if (name == "__metadata__") {
        if (!entry.is_object()) fail(source, "__metadata__ is not an object");
        for (const auto& [k, v] : entry.items()) {
          if (!v.is_string()) fail(source, "metadata '" + k + "' is not a string");
          if (k == kChecksumKey) {
            out.has_checksum = true;
            checksum_text = v.get<std::string>();
          } else {
            out.metadata[k] = v.get<std::string>();
          }
        }
        continue;
      }
      const std::string where = "tensor '" + name + "'";
      if (!entry.is_object() || !entry.contains("dtype") || !entry.contains("shape") ||
          !entry.contains("data_offsets"))
        fail(source, where + " lacks dtype, shape or data_offsets");
      StTensor t;
      t.name = name;
      if (!entry["dtype"].is_string() || !dtype_from_name(entry["dtype"].get<std::string>(), t.dtype))
        fail(source, where + " has an unsupported dtype " + entry["dtype"].dump());
      std::uint64_t count = 1;
      for (const auto& d : entry["shape"]) {
        if (!d.is_number_unsigned()) fail(source, where + " has a bad shape " + entry["shape"].dump());
        const auto v = d.get<std::uint64_t>();
        if (v != 0 && count > (std::uint64_t{1} << 40) / v) fail(source, where + " has an absurd shape");
        count *= v;
        t.shape.push_back(static_cast<std::int64_t>(v));
      }
      const auto& off = entry["data_offsets"];
      if (!off.is_array() || off.size() != 2 || !off[0].is_number_unsigned() || !off[1].is_number_unsigned())
        fail(source, where + " has bad data_offsets");
      const auto begin = off[0].get<std::uint64_t>(), end = off[1].get<std::uint64_t>();
      if (begin > end || end > data_size)
        fail(source, where + " data [" + std::to_string(begin) + ", " + std::to_string(end) +
                         ") lies outside the " + std::to_string(data_size) + "-byte data buffer");
      if (end - begin != count * dtype_size(t.dtype))
        fail(source, where + " has " + std::to_string(end - begin) + " bytes but its shape needs " +
                         std::to_string(count * dtype_size(t.dtype)));
      ranges.emplace_back(begin, end);
      t.data.assign(data + begin, data + end);
      out.tensors.push_back(std::move(t));
    }
  } catch (const nlohmann::json::exception& e) {
    fail(source, std::string("bad safetensors header: ") + e.what());
  }
  std::sort(ranges.begin(), ranges.end());
  for (std::size_t i = 1; i < ranges.size(); ++i)
    if (ranges[i].first < ranges[i - 1].second) fail(source, "tensors overlap in the data buffer");
  if (out.has_checksum) {
    const std::size_t at = checksum_position(bytes + 8, static_cast<std::size_t>(n));
    char* end = nullptr;
    const unsigned long stored = std::strtoul(checksum_text.c_str(), &end, 16);
    if (at == std::string::npos || checksum_text.size() != 8 || end != checksum_text.c_str() + 8)
      fail(source, "malformed dtppo_crc32 checksum entry");
    const char zeros[8] = {'0', '0', '0', '0', '0', '0', '0', '0'};
    std::uint32_t crc = dtppo_crc32(0, bytes, 8 + at);
    crc = dtppo_crc32(crc, zeros, 8);
    crc = dtppo_crc32(crc, bytes + 8 + at + 8, size - (8 + at + 8));
    if (crc != static_cast<std::uint32_t>(stored)) {
      char msg[160];
      std::snprintf(
          msg, sizeof msg,
          "checksum mismatch (stored crc32 %08lx, computed %08x): the file is corrupt or was edited", stored,
          static_cast<unsigned>(crc));
      fail(source, msg);
    }
  }
  return out;
}

Safetensors read_safetensors(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) fail(path, "is a directory, not a safetensors file");
  std::ifstream in(path, std::ios::binary);
  if (!in) fail(path, "cannot open");
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return parse_safetensors(bytes.data(), bytes.size(), path);
}

StTensor tensor_f32(std::string name, std::vector<std::int64_t> shape, const float* values) {
  return make_tensor(std::move(name), StDtype::F32, std::move(shape), values);
}
StTensor tensor_f64(std::string name, std::vector<std::int64_t> shape, const double* values) {
  return make_tensor(std::move(name), StDtype::F64, std::move(shape), values);
}
StTensor tensor_i64(std::string name, std::vector<std::int64_t> shape, const std::int64_t* values) {
  return make_tensor(std::move(name), StDtype::I64, std::move(shape), values);
}

std::vector<float> to_f32(const StTensor& t) {
  if (t.dtype == StDtype::F32) return convert_values<float, float>(t);
  if (t.dtype == StDtype::F64) return convert_values<float, double>(t);
  throw std::runtime_error("tensor '" + t.name + "' is " + dtype_name(t.dtype) + ", expected F32 or F64");
}
std::vector<double> to_f64(const StTensor& t) {
  if (t.dtype == StDtype::F32) return convert_values<double, float>(t);
  if (t.dtype == StDtype::F64) return convert_values<double, double>(t);
  throw std::runtime_error("tensor '" + t.name + "' is " + dtype_name(t.dtype) + ", expected F32 or F64");
}
std::vector<std::int64_t> to_i64(const StTensor& t) {
  if (t.dtype == StDtype::I64) return convert_values<std::int64_t, std::int64_t>(t);
  if (t.dtype == StDtype::I32) return convert_values<std::int64_t, std::int32_t>(t);
  throw std::runtime_error("tensor '" + t.name + "' is " + dtype_name(t.dtype) + ", expected I64 or I32");
}

}  // namespace dtppo::formats
