#include "dtppo/formats/host/blob_writer.h"

#include <fcntl.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "dtppo/formats/primitives.h"
#include "dtppo/formats/tensors.h"

namespace dtppo::formats {

namespace {

void put_u32(std::vector<std::uint8_t>& b, std::size_t at, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) b[at + i] = static_cast<std::uint8_t>(v >> (8 * i));
}
void put_f32(std::vector<std::uint8_t>& b, std::size_t at, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  put_u32(b, at, u);
}
std::size_t align16(std::size_t x) {
  return align_up(x, DTPPO_BLOB_ALIGN);
}

}  // namespace

std::vector<std::uint8_t> write_blob(const BlobContents& in) {
  if (const int e = validate_config(in.config); e != 0)
    throw std::runtime_error(std::string("write_blob: ") + dtppo_fmt_strerror(e));
  std::vector<TensorSpec> specs;
  for_each_tensor(in.config, [&](std::uint32_t, const TensorSpec& s) { specs.push_back(s); });
  if (in.fixed) {
    TensorSpec ps{};
    detail::NameBuf(ps).str(kFxParamsName);
    ps.ndim = 1;
    ps.shape[0] = fx_params_len(in.config);
    specs.push_back(ps);
  }
  const std::size_t n_model = specs.size();  // the shield's tensors follow, float32 in every blob
  if (in.bundle.shield == DTPPO_SHIELD_RANGE) {
    if (in.config.obs_dim <= DTPPO_OBS_RANGE_SCAN)
      throw std::runtime_error("write_blob: a shield needs a range scan (obs_dim > 73)");
    TensorSpec ps{}, rs{};
    detail::NameBuf(ps).str(kShieldParamsName);
    ps.ndim = 1;
    // 10 values; 8 or 9 write a blob as it was before face_tolerance or circle_tolerance (readers take
    // the missing ones as 0), for tests.
    const auto given = in.tensors.find(kShieldParamsName);
    const std::size_t n_given = given != in.tensors.end() ? given->second.size() : 0;
    ps.shape[0] = n_given == DTPPO_SHIELD_PARAMS_V1 || n_given == DTPPO_SHIELD_PARAMS_V2
                      ? static_cast<std::uint32_t>(n_given)
                      : DTPPO_SHIELD_PARAMS;
    detail::NameBuf(rs).str(kShieldRaysName);
    rs.ndim = 2;
    rs.shape[0] = in.config.obs_dim - DTPPO_OBS_RANGE_SCAN;
    rs.shape[1] = 3;
    specs.push_back(ps);
    specs.push_back(rs);
  } else if (in.bundle.shield != DTPPO_SHIELD_NONE) {
    throw std::runtime_error("write_blob: unknown shield " + std::to_string(in.bundle.shield));
  }
  auto known = [&](const std::string& name) {
    for (const auto& s : specs)
      if (name == s.name) return true;
    return false;
  };
  for (const auto& kv : in.tensors)
    if (!known(kv.first))
      throw std::runtime_error("write_blob: tensor '" + kv.first + "' is not part of this model config");
  for (const auto& kv : in.i8)
    if (!known(kv.first))
      throw std::runtime_error("write_blob: tensor '" + kv.first + "' is not part of this model config");
  for (const auto& kv : in.i16)
    if (!known(kv.first) || in.i8.count(kv.first) != 0)
      throw std::runtime_error("write_blob: tensor '" + kv.first +
                               "' is not part of this model config or given twice");
  for (const auto& kv : in.i32)
    if (!known(kv.first))
      throw std::runtime_error("write_blob: tensor '" + kv.first + "' is not part of this model config");

  struct Item {
    std::uint32_t dtype, kind, n_rec;
    std::vector<std::uint8_t> bytes;
    const std::vector<std::int32_t>* rec;
    std::size_t off, rec_off;
  };
  std::vector<Item> items;
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const TensorSpec& s = specs[i];
    const bool params = in.fixed && i + 1 == n_model;
    const bool shield = i >= n_model;
    std::uint32_t dtype = !in.fixed || shield ? 0u : params ? 3u : fixed_dtype(s);  // f32 / i32 / by name
    if (dtype == DTPPO_DTYPE_I8 && in.i16.count(s.name) != 0) dtype = DTPPO_DTYPE_I16;
    Item it{dtype, DTPPO_SCALE_NONE, 0, {}, nullptr, 0, 0};
    auto need = [&](std::size_t got) {
      if (got != spec_numel(s))
        throw std::runtime_error(std::string("write_blob: tensor '") + s.name + "' has " +
                                 std::to_string(got) + " values, the config needs " +
                                 std::to_string(spec_numel(s)));
    };
    auto missing = [&] {
      return std::runtime_error(std::string("write_blob: missing tensor '") + s.name + "'");
    };
    if (dtype == DTPPO_DTYPE_F32) {
      auto f = in.tensors.find(s.name);
      if (f == in.tensors.end()) throw missing();
      need(f->second.size());
      it.bytes.resize(4 * f->second.size());
      std::memcpy(it.bytes.data(), f->second.data(), it.bytes.size());
    } else if (dtype == DTPPO_DTYPE_I8) {
      auto f = in.i8.find(s.name);
      if (f == in.i8.end()) throw missing();
      need(f->second.size());
      it.bytes.resize(f->second.size());
      std::memcpy(it.bytes.data(), f->second.data(), it.bytes.size());
      it.kind = DTPPO_SCALE_CHANNEL;
      it.n_rec = s.shape[0];
    } else if (dtype == DTPPO_DTYPE_I16) {
      const auto& v = in.i16.at(s.name);
      need(v.size());
      it.bytes.resize(2 * v.size());
      std::memcpy(it.bytes.data(), v.data(), it.bytes.size());
      it.kind = DTPPO_SCALE_CHANNEL;
      it.n_rec = s.shape[0];
    } else {
      auto f = in.i32.find(s.name);
      if (f == in.i32.end()) throw missing();
      need(f->second.size());
      it.bytes.resize(4 * f->second.size());
      std::memcpy(it.bytes.data(), f->second.data(), it.bytes.size());
      if (!params) {
        it.kind = DTPPO_SCALE_TENSOR;
        it.n_rec = 1;
      }
    }
    if (it.kind != DTPPO_SCALE_NONE) {
      auto r = in.scales.find(s.name);
      if (r == in.scales.end() || r->second.size() != 2u * it.n_rec)
        throw std::runtime_error(std::string("write_blob: tensor '") + s.name + "' needs " +
                                 std::to_string(it.n_rec) + " scale records");
      it.rec = &r->second;
    }
    items.push_back(std::move(it));
  }
  std::size_t size = align16(DTPPO_BLOB_HEADER_BYTES + specs.size() * DTPPO_BLOB_ENTRY_BYTES);
  for (auto& it : items) {
    it.off = size;
    size = align16(size + it.bytes.size());
    if (it.rec != nullptr) {
      it.rec_off = size;
      size = align16(size + 4u * it.rec->size());
    }
  }
  if (size > 0xFFFFFFF0u) throw std::runtime_error("write_blob: blob larger than 4 GiB");
  std::vector<std::uint8_t> b(size, 0);
  std::memcpy(b.data(), DTPPO_BLOB_MAGIC, 4);
  put_u32(b, 4, in.fixed ? 3u : 1u);  // float32 blobs stay readable by version-1 readers
  put_u32(b, 8, DTPPO_BLOB_HEADER_BYTES);
  put_u32(b, 12, static_cast<std::uint32_t>(size));
  put_u32(b, 20, in.fixed ? DTPPO_BLOB_FLAG_FIXED : 0u);
  put_u32(b, 24, static_cast<std::uint32_t>(specs.size()));
  put_u32(b, 28, DTPPO_BLOB_HEADER_BYTES);
  put_u32(b, 32, in.arena_bytes);
  const std::uint32_t* words = &in.config.obs_dim;
  for (std::uint32_t i = 0; i < DTPPO_MODEL_CONFIG_WORDS; ++i) put_u32(b, 40 + 4 * i, words[i]);
  put_u32(b, 100, in.bundle.obs_layout_version);
  put_u32(b, 104, in.bundle.decision_mhz);
  put_f32(b, 108, in.bundle.speed_limit);
  put_f32(b, 112, in.bundle.action_clip);
  put_u32(b, 116, in.bundle.action_mapping);
  put_u32(b, 120, in.bundle.shield);
  for (std::size_t i = 0; i < specs.size(); ++i) {
    const auto& s = specs[i];
    const Item& it = items[i];
    const std::size_t e = DTPPO_BLOB_HEADER_BYTES + i * DTPPO_BLOB_ENTRY_BYTES;
    std::memcpy(b.data() + e, s.name, std::strlen(s.name));
    b[e + 32] = static_cast<std::uint8_t>(it.dtype);
    b[e + 33] = static_cast<std::uint8_t>(s.ndim);
    b[e + 34] = static_cast<std::uint8_t>(it.kind);
    for (std::uint32_t k = 0; k < kMaxDims; ++k) put_u32(b, e + 36 + 4 * k, k < s.ndim ? s.shape[k] : 0u);
    put_u32(b, e + 52, static_cast<std::uint32_t>(it.off));
    put_u32(b, e + 56, static_cast<std::uint32_t>(it.bytes.size()));
    put_u32(b, e + 60, static_cast<std::uint32_t>(it.rec_off));
    std::memcpy(b.data() + it.off, it.bytes.data(), it.bytes.size());
    if (it.rec != nullptr)
      for (std::size_t k = 0; k < it.rec->size(); ++k)
        put_u32(b, it.rec_off + 4 * k, static_cast<std::uint32_t>((*it.rec)[k]));
  }
  put_u32(b, 16, dtppo_crc32(0, b.data() + 20, b.size() - 20));
  return b;
}

std::string config_to_json(const ModelConfig& c) {
  nlohmann::ordered_json j;
  j["obs_dim"] = c.obs_dim;
  j["act_dim"] = c.act_dim;
  j["n_neighbors"] = c.n_neighbors;
  j["d_model"] = c.d_model;
  j["n_heads"] = c.n_heads;
  j["head_dim"] = c.head_dim;
  j["mlp_ratio"] = c.mlp_ratio;
  j["n_spatial_layers"] = c.n_spatial_layers;
  j["d_temporal"] = c.d_temporal;
  j["n_temporal_layers"] = c.n_temporal_layers;
  j["window"] = c.window;
  j["head_hidden"] = c.head_hidden;
  j["encoder"] = encoder_name(c.encoder);
  j["temporal_mode"] = temporal_mode_name(c.temporal_mode);
  j["residual"] = c.residual != 0u;
  return j.dump();
}

ModelConfig config_from_json(const std::string& text) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const std::exception& e) {
    throw std::runtime_error(std::string("model config: not JSON: ") + e.what());
  }
  if (!j.is_object()) throw std::runtime_error("model config: not a JSON object");
  ModelConfig c{};
  const std::pair<const char*, std::uint32_t*> ints[] = {
      {"obs_dim", &c.obs_dim},         {"act_dim", &c.act_dim},
      {"n_neighbors", &c.n_neighbors}, {"d_model", &c.d_model},
      {"n_heads", &c.n_heads},         {"head_dim", &c.head_dim},
      {"mlp_ratio", &c.mlp_ratio},     {"n_spatial_layers", &c.n_spatial_layers},
      {"d_temporal", &c.d_temporal},   {"n_temporal_layers", &c.n_temporal_layers},
      {"window", &c.window},           {"head_hidden", &c.head_hidden}};
  std::size_t seen = 0;
  for (const auto& [key, dst] : ints) {
    auto it = j.find(key);
    if (it == j.end()) throw std::runtime_error(std::string("model config: missing field '") + key + "'");
    if (!it->is_number_unsigned() || it->get<std::uint64_t>() > 0xFFFFFFFFu)
      throw std::runtime_error(std::string("model config: field '") + key +
                               "' must be a non-negative integer");
    *dst = static_cast<std::uint32_t>(it->get<std::uint64_t>());
    ++seen;
  }
  auto str_field = [&](const char* key) {
    auto it = j.find(key);
    if (it == j.end() || !it->is_string())
      throw std::runtime_error(std::string("model config: field '") + key + "' must be a string");
    ++seen;
    return it->get<std::string>();
  };
  const std::string enc = str_field("encoder"), mode = str_field("temporal_mode");
  c.encoder = 99;
  for (std::uint32_t e = 0; e <= DTPPO_ENCODER_GRU_TEMPORAL; ++e)
    if (enc == encoder_name(e)) c.encoder = e;
  if (c.encoder == 99)
    throw std::runtime_error("model config: encoder '" + enc +
                             "' is not dual_t, mlp, no_spatial or gru_temporal");
  c.temporal_mode = 99;
  for (std::uint32_t m = 0; m <= DTPPO_TEMPORAL_CAUSAL; ++m)
    if (mode == temporal_mode_name(m)) c.temporal_mode = m;
  if (c.temporal_mode == 99)
    throw std::runtime_error("model config: temporal_mode '" + mode + "' is not window or causal");
  auto it = j.find("residual");
  if (it == j.end() || !it->is_boolean())
    throw std::runtime_error("model config: field 'residual' must be a bool");
  c.residual = it->get<bool>() ? 1u : 0u;
  ++seen;
  if (seen != j.size()) {
    for (const auto& item : j.items()) {
      bool known = item.key() == "encoder" || item.key() == "temporal_mode" || item.key() == "residual";
      for (const auto& [key, dst] : ints) known = known || item.key() == key;
      if (!known) throw std::runtime_error("model config: unknown field '" + item.key() + "'");
    }
  }
  if (const int e = validate_config(c); e != 0)
    throw std::runtime_error(std::string("model config: ") + dtppo_fmt_strerror(e));
  return c;
}

AlignedBlob aligned_copy(const std::uint8_t* bytes, std::size_t size) {
  AlignedBlob a;
  a.storage.resize(size + 16);
  a.offset = (16u - (reinterpret_cast<std::uintptr_t>(a.storage.data()) & 15u)) & 15u;
  a.size = size;
  if (size != 0) std::memcpy(a.data(), bytes, size);
  return a;
}

AlignedBlob read_blob_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error(path + ": cannot open");
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  return aligned_copy(bytes.data(), bytes.size());
}

}  // namespace dtppo::formats
