// The centralized critic's input for one ego drone of an env of N drones (docs/BASELINES.md): N slots,
// the ego first, then the other drones of its env in index order; slot j = [x_j, e_j, a_j] with
//   x_j = the model's normalised feature row of drone j as seen from the ego: clip((raw - mean) /
//         sqrt(var + 1e-8), -10, 10) of raw = [o_j, p_j - p_ego, v_j - v_ego] with the model's
//         normaliser (norm.mean / norm.var, docs/MODEL.md); the ego's relative entries are exactly 0;
//   e_j = 1 while drone j flies, 0 after it landed or crashed (its slot is then all zeros);
//   a_j = its action (the flown components; the others 0).
// Positions come from the observation itself (world frame: p = goal - o[goal_rel]), so the joint input
// needs nothing the drones' own rows and goals do not hold.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "dtppo/formats/policy_input.h"

namespace dtppo::ddpg {

struct JointLayout {
  int drones = 4;    // N, drones of one env
  int obs_dim = 91;  // o
  int act_dim = 4;
  int flown = 3;  // action components the drone flies (per_axis: 3)
  int feat_dim() const { return obs_dim + 6; }
  int slot() const { return feat_dim() + 1 + act_dim; }
  int in() const { return drones * slot(); }
  int ego_action() const { return feat_dim() + 1; }  // offset of the ego's action in x
};

// x[in] for ego `ego`. obs[j]: drone j's raw o (obs_dim), goals [N*3], exists [N], act [N*act_dim].
template <class T>
void joint_input(const JointLayout& L, const float* norm_mean, const float* norm_var, int ego,
                 const float* const* obs, const float* goals, const std::uint8_t* exists, const float* act,
                 T* x) {
  const int fd = L.feat_dim(), S = L.slot();
  const float* oe = obs[ego];
  const float* ge = goals + 3 * ego;
  for (int s = 0; s < L.drones; ++s) {
    const int j = s == 0 ? ego : (s <= ego ? s - 1 : s);
    T* xs = x + static_cast<long>(s) * S;
    if (!exists[j]) {
      std::fill(xs, xs + S, T(0));
      continue;
    }
    const float* oj = obs[j];
    const float* gj = goals + 3 * j;
    for (int k = 0; k < fd; ++k) {
      double raw;
      if (k < L.obs_dim) {
        raw = oj[k];
      } else if (s == 0) {
        xs[k] = T(0);  // the ego's own relative position and velocity: 0 by definition, not normalised
        continue;
      } else if (k < L.obs_dim + 3) {
        const int c = k - L.obs_dim;  // p_j - p_ego = (g_j - gr_j) - (g_ego - gr_ego)
        raw = (static_cast<double>(gj[c]) - oj[formats::kObsGoalRel + c]) -
              (static_cast<double>(ge[c]) - oe[formats::kObsGoalRel + c]);
      } else {
        const int c = k - L.obs_dim - 3;
        raw = static_cast<double>(oj[formats::kObsVel + c]) - oe[formats::kObsVel + c];
      }
      const double z = (raw - norm_mean[k]) / std::sqrt(static_cast<double>(norm_var[k]) + 1e-8);
      xs[k] = T(std::clamp(z, -10.0, 10.0));
    }
    xs[fd] = T(1);
    for (int c = 0; c < L.act_dim; ++c) xs[fd + 1 + c] = c < L.flown ? T(act[j * L.act_dim + c]) : T(0);
  }
}

}  // namespace dtppo::ddpg
