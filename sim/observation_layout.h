// The sim's view of the policy-input contract (dtppo/formats/policy_input.h, its one home): the same
// names in the sim's namespace, and the slot offsets in the sim's terms (the number of rays).
#pragma once

#include "dtppo/formats/policy_input.h"

namespace dtppo::sim {

constexpr int kObsLayoutVersion = static_cast<int>(formats::kObsLayoutVersion);
using formats::kActionDim;
using formats::kActionHistory;
using formats::kNeighbours;

using formats::kObsActionHistory;
using formats::kObsAltitude;
using formats::kObsAngVel;
using formats::kObsGoalRel;
using formats::kObsRangeScan;
using formats::kObsRpy;
using formats::kObsVel;
using formats::obs_dim;
using formats::obs_layout;
using formats::ObsField;
using formats::ObsLayout;

using formats::kSlotExists;
using formats::kSlotObs;
using formats::kSlotRelPos;
using formats::kSlotRelVel;
constexpr int slot_action_offset(int n_rays) {
  return formats::slot_action_offset_for(obs_dim(n_rays));
}
constexpr int slot_reward_offset(int n_rays) {
  return formats::slot_reward_offset_for(obs_dim(n_rays));
}
constexpr int slot_dim(int n_rays) {
  return formats::slot_dim_for(obs_dim(n_rays));
}  // 103 for 18 rays
constexpr int feature_dim(int n_rays) {
  return (1 + kNeighbours) * slot_dim(n_rays);
}

static_assert(obs_dim(18) == 91, "the default observation is 91 wide");

}  // namespace dtppo::sim
