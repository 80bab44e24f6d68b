// `dtppo inspect`: what a blob or a checkpoint holds.
#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <map>
#include <set>
#include <sstream>
#include <stdexcept>

#include "convert_internal.h"
#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"

namespace dtppo::formats {

using conv::shape_str;

namespace {

void describe_config(std::ostringstream& o, const ModelConfig& c) {
  o << "model: encoder " << encoder_name(c.encoder) << ", temporal_mode "
    << temporal_mode_name(c.temporal_mode) << ", residual " << (c.residual ? "on" : "off") << "\n"
    << "  obs_dim " << c.obs_dim << ", act_dim " << c.act_dim << ", n_neighbors " << c.n_neighbors
    << ", d_model " << c.d_model << ", n_heads " << c.n_heads << " x head_dim " << c.head_dim
    << ", mlp_ratio " << c.mlp_ratio << "\n  n_spatial_layers " << c.n_spatial_layers << ", d_temporal "
    << c.d_temporal << ", n_temporal_layers " << c.n_temporal_layers << ", window " << c.window
    << ", head_hidden " << c.head_hidden << "\n";
}

}  // namespace

std::string describe_blob(const std::uint8_t* bytes, std::size_t size) {
  AlignedBlob a = aligned_copy(bytes, size);
  BlobView v;
  const int rc = v.open(a.data(), a.size);
  if (rc != DTPPO_FMT_OK) throw std::runtime_error(dtppo_fmt_strerror(rc));
  std::ostringstream o;
  o << "DTPPO runtime blob, format version " << v.version() << ", " << v.total_bytes() << " bytes, crc32 0x"
    << std::hex << v.crc() << std::dec << ", flags " << v.flags()
    << (v.fixed() ? " (fixed point)\n" : " (float32)\n");
  describe_config(o, v.config());
  const auto& b = v.bundle();
  o << "bundle: obs_layout_version " << b.obs_layout_version << ", decision rate " << b.decision_mhz / 1000.0
    << " Hz, speed_limit " << b.speed_limit << " m/s, action clip +-" << b.action_clip << ", action mapping "
    << (b.action_mapping == DTPPO_ACTION_MAPPING_PER_AXIS ? "per_axis" : "velocity_aviary") << "\n";
  if (const float* p = v.find_f32(kShieldParamsName); b.shield == DTPPO_SHIELD_RANGE && p != nullptr) {
    const float face = v.shield_face_tolerance();
    o << "shield: range (the policy was trained behind it; fly it behind it): obstacle_margin " << p[0]
      << " m, drone_margin " << p[1] << " m, brake_accel " << p[2] << " m/s^2, reaction_time " << p[3]
      << " s, lag " << p[4] << " s, passes " << p[5] << ", radius " << p[6] << " m, range " << p[7]
      << " m, face_tolerance " << face << " m, circle_tolerance " << v.shield_circle_tolerance() << " m\n";
  } else
    o << "shield: none\n";
  std::size_t need = 0;
  dtppo_rt_arena_size(a.data(), a.size, &need);
  o << "arena: " << v.arena_bytes() << " bytes stated by the blob, " << need
    << " bytes needed by this runtime\n";
  o << "tensors: " << v.tensor_count() << "\n";
  std::uint64_t params = 0;
  static const char* const dtype_names[] = {"f32", "i8", "i16", "i32"};
  for (std::uint32_t i = 0; i < v.tensor_count(); ++i) {
    BlobTensor t{};
    v.tensor(i, &t);
    std::vector<std::int64_t> shape(t.shape, t.shape + t.ndim);
    char line[200];
    std::snprintf(line, sizeof line, "  %-22s %-3s %-12s %9u bytes at %u%s\n", t.name,
                  dtype_names[t.dtype & 3u], shape_str(shape).c_str(), t.bytes,
                  static_cast<unsigned>(static_cast<const std::uint8_t*>(t.data) - a.data()),
                  t.n_scales > 1 ? ", per-channel scales" : (t.n_scales == 1 ? ", per-tensor scale" : ""));
    o << line;
    params += t.bytes / (t.dtype == DTPPO_DTYPE_I8 ? 1u : t.dtype == DTPPO_DTYPE_I16 ? 2u : 4u);
  }
  o << "parameters: " << params << "\n";
  return o.str();
}

std::string describe_checkpoint(const Safetensors& ck) {
  std::ostringstream o;
  o << "safetensors checkpoint, " << ck.tensors.size() << " tensors\n";
  for (const auto& [k, val] : ck.metadata)
    o << "  metadata " << k << ": " << (val.size() > 200 ? val.substr(0, 200) + "..." : val) << "\n";
  std::uint64_t total = 0;
  for (const auto& t : ck.tensors) {
    char line[200];
    std::snprintf(line, sizeof line, "  %-26s %-4s %-14s %10zu bytes\n", t.name.c_str(), dtype_name(t.dtype),
                  shape_str(t.shape).c_str(), t.data.size());
    o << line;
    total += t.data.size();
  }
  o << "data: " << total << " bytes\n";
  auto it = ck.metadata.find(kMetaModel);
  if (it != ck.metadata.end()) {
    try {
      const ModelConfig c = config_from_json(it->second);
      describe_config(o, c);
      o << "blob tensors: " << tensor_count(c)
        << ", runtime arena for this config: " << dtppo_rt_arena_bytes_for_config(&c) << " bytes\n";
    } catch (const std::exception& e) {
      o << "model metadata: " << e.what() << "\n";
    }
  }
  return o.str();
}

}  // namespace dtppo::formats
