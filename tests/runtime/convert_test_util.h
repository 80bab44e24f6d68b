// The reference model as the converter's input (convert/convert.h): its weights as a checkpoint, and
// calibration data from reference episodes, for the tests and tools that convert a reference model.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include "convert.h"
#include "dtppo/formats/host/blob_writer.h"
#include "dtppo/formats/tensors.h"
#include "reference_model.h"

namespace dtppo::test {

// The tensors of for_each_tensor(cfg) from w, with the metadata the converter needs (observation layout
// 1, 48 Hz, speed limit 0.25).
inline formats::Safetensors reference_checkpoint(const formats::ModelConfig& cfg,
                                                 const reference::Weights& w) {
  formats::Safetensors ck;
  ck.metadata[formats::kMetaModel] = formats::config_to_json(cfg);
  ck.metadata[formats::kMetaObsLayout] = "1";
  ck.metadata[formats::kMetaDecisionHz] = "48";
  ck.metadata[formats::kMetaSpeedLimit] = "0.25";
  formats::for_each_tensor(cfg, [&](std::uint32_t, const formats::TensorSpec& s) {
    ck.tensors.push_back(formats::tensor_f64(s.name, std::vector<std::int64_t>(s.shape, s.shape + s.ndim),
                                             w.at(s.name).data()));
  });
  return ck;
}

inline formats::CalibData calib_from(const formats::ModelConfig& cfg,
                                     const std::vector<std::vector<reference::StepInput>>& episodes) {
  formats::CalibData d;
  d.agents = formats::n_agents(cfg);
  d.obs_dim = cfg.obs_dim;
  for (const auto& ep : episodes) {
    for (std::size_t t = 0; t < ep.size(); ++t) {
      d.episode_start.push_back(t == 0 ? 1.0f : 0.0f);
      for (const auto& a : ep[t]) {
        for (double v : a.obs) d.obs.push_back(static_cast<float>(v));
        for (int i = 0; i < 3; ++i) d.rel.push_back(static_cast<float>(a.rel_pos[i]));
        for (int i = 0; i < 3; ++i) d.rel.push_back(static_cast<float>(a.rel_vel[i]));
        for (double v : a.prev_action) d.prev_action.push_back(static_cast<float>(v));
        d.prev_reward.push_back(static_cast<float>(a.prev_reward));
        d.exists.push_back(a.exists ? 1.0f : 0.0f);
      }
      ++d.n;
    }
  }
  return d;
}

}  // namespace dtppo::test
