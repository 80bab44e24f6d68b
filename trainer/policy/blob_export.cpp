#include "blob_export.h"

#include <cmath>
#include <stdexcept>

#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/tensors.h"

namespace dtppo::policy {

formats::ModelConfig to_blob_config(const trainer::ModelConfig& c) {
  // Both sides speak MODEL.md's JSON; going through it keeps one mapping.
  return formats::config_from_json(c.to_json());
}

std::uint32_t action_mapping_code(const std::string& name) {
  if (name == "per_axis") return DTPPO_ACTION_MAPPING_PER_AXIS;
  if (name == "velocity_aviary") return DTPPO_ACTION_MAPPING_VELOCITY_AVIARY;
  throw std::invalid_argument("action_mapping must be velocity_aviary or per_axis, not '" + name + "'");
}

formats::BlobBundle read_blob_bundle(const std::vector<std::uint8_t>& blob) {
  const formats::AlignedBlob a = formats::aligned_copy(blob.data(), blob.size());
  formats::BlobView v;
  if (const int rc = v.open(a.data(), a.size); rc != DTPPO_FMT_OK)
    throw std::runtime_error(std::string("policy blob: ") + dtppo_fmt_strerror(rc));
  return v.bundle();
}

std::vector<std::uint8_t> export_blob(const trainer::Model<float>& m, const BundleDef& b) {
  formats::BlobContents bc;
  bc.config = to_blob_config(m.config());
  bc.bundle.obs_layout_version = b.obs_layout_version;
  bc.bundle.decision_mhz = static_cast<std::uint32_t>(std::lround(b.decision_hz * 1000.0));
  bc.bundle.speed_limit = static_cast<float>(b.speed_limit);
  bc.bundle.action_clip = static_cast<float>(b.action_clip);
  bc.bundle.action_mapping = b.action_mapping;
  bc.arena_bytes = static_cast<std::uint32_t>(dtppo_rt_arena_bytes_for_config(&bc.config));
  // Exactly the tensors the blob holds (formats/tensors.h): the encoder, the
  // residual link, the actor mean and the normaliser; not the critic, the
  // predictor or log_std, which only training needs.
  formats::for_each_tensor(bc.config, [&](std::uint32_t, const formats::TensorSpec& spec) {
    const std::string name = spec.name;
    if (name == formats::tn::kNormMean) {
      bc.tensors[name].assign(m.norm_mean.begin(), m.norm_mean.end());
    } else if (name == formats::tn::kNormVar) {
      bc.tensors[name].assign(m.norm_var.begin(), m.norm_var.end());
    } else {
      const auto& e = m.table().at(name);
      const float* p = m.params.data() + e.offset;
      bc.tensors[name].assign(p, p + e.size);
    }
  });
  return formats::write_blob(bc);
}

}  // namespace dtppo::policy
