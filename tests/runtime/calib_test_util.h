// Calibration data (convert/convert.h) from reference episodes, for the tests and tools that convert a
// reference model to fixed point.
#pragma once

#include <cstddef>
#include <vector>

#include "convert.h"
#include "reference_model.h"

namespace dtppo::test {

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
