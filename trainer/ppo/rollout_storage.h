// What one PPO rollout keeps: for every drone, its T decision steps (every
// rollout starts from an env reset) as model inputs, plus per new step the sampled action, its
// log-probability, the value, reward and episode flags. Rows are stored in the model's own layout
// (trainer::Batch), so building a minibatch is a copy of ranges.
#pragma once

#include <cstdint>
#include <vector>

#include "dtppo/formats/policy_input.h"
#include "model/model.h"

namespace dtppo::ppo {

// The sim's per-drone feature row (dtppo/formats/policy_input.h) in model terms.
struct FeatureLayout {
  int obs_dim = 91;
  int n_agents = 5;
  int slot_dim() const { return formats::slot_dim_for(obs_dim); }
  int feature_dim() const { return n_agents * slot_dim(); }
};

// One decision step of one drone, as the model consumes it.
struct StepRow {
  std::vector<float> feat;      // [n_agents, obs_dim + 6]: o, rel_pos, rel_vel
  std::vector<float> act_prev;  // [n_agents, 4]
  std::vector<float> rew_prev;  // [n_agents]
  std::vector<float> exists;    // [n_agents]
  int ep_step = 0;              // index of the step within its episode
};

// Converts a sim feature row (exists | rel_pos | rel_vel | o | a_prev | r_prev per slot).
void features_to_row(const FeatureLayout& l, const double* features, int ep_step, StepRow& row);

struct DroneTrack {
  std::vector<StepRow> rows;  // this rollout's steps, in time order
};

struct RolloutStorage {
  int steps = 0;   // T
  int drones = 0;  // E, over all envs
  std::vector<DroneTrack> tracks;
  // Per new step, [T][E] row-major.
  std::vector<float> actions;  // [T][E][4] sampled (unclipped)
  std::vector<double> logp, values, next_values, rewards;
  std::vector<std::uint8_t> terminated, truncated;
  std::vector<std::uint8_t> active;  // the drone was flying at the start of the step (a valid sample)
  // With imitation (ppo.imitation_coef): the teacher's action for the step's state and whether it has one.
  std::vector<float> teacher;  // [T][E][4]
  std::vector<std::uint8_t> has_teacher;

  void resize(int t, int e);
  std::size_t at(int t, int e) const {
    return static_cast<std::size_t>(t) * static_cast<std::size_t>(drones) + static_cast<std::size_t>(e);
  }
};

// Appends rows [first, last) of a track as one segment of `b`; marks the rows
// in `sample_rows` (indices into the track) as samples.
void append_segment(const DroneTrack& track, int first, int last, const std::vector<int>& sample_rows,
                    trainer::Batch<float>& b);
// Appends the last `history` rows before `end` (exclusive) and `extra` as a
// one-sample segment whose sample is `extra` (value bootstrap of a state that
// is not in the track: the final state of a truncated episode, or the state
// after the rollout).
void append_bootstrap_segment(const DroneTrack& track, int end, int history, const StepRow& extra,
                              trainer::Batch<float>& b);
void clear_batch(trainer::Batch<float>& b);

}  // namespace dtppo::ppo
