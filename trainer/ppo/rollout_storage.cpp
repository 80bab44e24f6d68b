#include "rollout_storage.h"

#include <algorithm>

#include "dtppo/formats/policy_input.h"

namespace dtppo::ppo {

namespace {
// The agent fields of one slot besides its observation (what formats::unpack_slot fills).
struct SlotAgent {
  float rel_pos[3], rel_vel[3], prev_action[4], prev_reward;
};
}  // namespace

void features_to_row(const FeatureLayout& l, const double* f, int ep_step, StepRow& row) {
  const int fd = static_cast<int>(formats::feat_dim_for(static_cast<std::uint32_t>(l.obs_dim)));
  row.feat.assign(static_cast<std::size_t>(l.n_agents * fd), 0.0f);
  row.act_prev.assign(static_cast<std::size_t>(l.n_agents * 4), 0.0f);
  row.rew_prev.assign(static_cast<std::size_t>(l.n_agents), 0.0f);
  row.exists.assign(static_cast<std::size_t>(l.n_agents), 0.0f);
  row.ep_step = ep_step;
  for (int k = 0; k < l.n_agents; ++k) {
    const double* s = f + k * l.slot_dim();
    float* o = row.feat.data() + k * fd;  // o, then rel_pos and rel_vel (the model's feature row)
    SlotAgent a;
    formats::unpack_slot(s, l.obs_dim, o, a);
    for (int j = 0; j < 3; ++j) {
      o[l.obs_dim + j] = a.rel_pos[j];
      o[l.obs_dim + 3 + j] = a.rel_vel[j];
    }
    for (int j = 0; j < 4; ++j) row.act_prev[static_cast<std::size_t>(k * 4 + j)] = a.prev_action[j];
    row.rew_prev[static_cast<std::size_t>(k)] = a.prev_reward;
    row.exists[static_cast<std::size_t>(k)] = k == 0 ? 1.0f : static_cast<float>(s[formats::kSlotExists]);
  }
}

void RolloutStorage::resize(int t, int e) {
  steps = t;
  drones = e;
  tracks.resize(static_cast<std::size_t>(e));
  const std::size_t n = static_cast<std::size_t>(t) * static_cast<std::size_t>(e);
  actions.assign(n * 4, 0.0f);
  logp.assign(n, 0.0);
  values.assign(n, 0.0);
  next_values.assign(n, 0.0);
  rewards.assign(n, 0.0);
  terminated.assign(n, 0);
  truncated.assign(n, 0);
  active.assign(n, 0);
  teacher.assign(n * 4, 0.0f);
  has_teacher.assign(n, 0);
}

namespace {

void append_row(const StepRow& r, trainer::Batch<float>& b) {
  b.feat.insert(b.feat.end(), r.feat.begin(), r.feat.end());
  b.act_prev.insert(b.act_prev.end(), r.act_prev.begin(), r.act_prev.end());
  b.rew_prev.insert(b.rew_prev.end(), r.rew_prev.begin(), r.rew_prev.end());
  b.exists.insert(b.exists.end(), r.exists.begin(), r.exists.end());
  b.ep_step.push_back(r.ep_step);
  ++b.n_steps;
}

void begin_segment(trainer::Batch<float>& b) {
  if (b.seg_offsets.empty()) b.seg_offsets.push_back(0);
}

}  // namespace

void clear_batch(trainer::Batch<float>& b) {
  b.n_steps = 0;
  b.seg_offsets.clear();
  b.feat.clear();
  b.act_prev.clear();
  b.rew_prev.clear();
  b.exists.clear();
  b.ep_step.clear();
  b.samples.clear();
}

void append_segment(const DroneTrack& track, int first, int last, const std::vector<int>& sample_rows,
                    trainer::Batch<float>& b) {
  begin_segment(b);
  const int base = b.n_steps - first;
  for (int i = first; i < last; ++i) append_row(track.rows[static_cast<std::size_t>(i)], b);
  for (int r : sample_rows) b.samples.push_back(base + r);
  b.seg_offsets.push_back(b.n_steps);
}

void append_bootstrap_segment(const DroneTrack& track, int end, int history, const StepRow& extra,
                              trainer::Batch<float>& b) {
  begin_segment(b);
  // Rows of the same episode only: older ones would be masked anyway.
  int first = std::max(0, end - history);
  if (extra.ep_step == 0) first = end;
  for (int i = first; i < end; ++i) append_row(track.rows[static_cast<std::size_t>(i)], b);
  append_row(extra, b);
  b.samples.push_back(b.n_steps - 1);
  b.seg_offsets.push_back(b.n_steps);
}

}  // namespace dtppo::ppo
