// MADDPG's replay buffer: a ring of joint transitions of one env (all N drones at once, as MADDPG's
// critic sees them). Per transition and drone: the actor's input row before and after the step (the
// model's per-step layout: feat [n_agents, feat_dim], act_prev [n_agents, act_dim], rew_prev [n_agents],
// exists [n_agents]), the executed action, reward, the episode's goal, the planner teacher's label, and
// flags. When full, the oldest transition is overwritten. Sampling is uniform with replacement from the
// caller's random stream (CleanRL/SB3's ReplayBuffer.sample). The buffer's contents, head and size are part
// of the trainer's checkpoint, so a resumed run samples what the uninterrupted one does.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "dtppo/formats/primitives.h"
#include "model/aligned.h"

namespace dtppo::formats {
struct StTensor;
}

namespace dtppo::ddpg {

enum ReplayFlag : std::uint8_t { kActive = 1, kTerminated = 2, kNextActive = 4, kHasTeacher = 8 };

class ReplayBuffer {
 public:
  // capacity: joint transitions; drones: N; row: floats of one actor input row; act_dim: action length.
  ReplayBuffer(long capacity, int drones, int row, int act_dim);

  long capacity() const { return capacity_; }
  long size() const { return size_; }
  long head() const { return head_; }  // where the next transition goes
  int drones() const { return drones_; }
  int row_floats() const { return row_; }
  int act_dim() const { return act_dim_; }

  // Claims the next slot (the oldest when full) and returns its index; the caller fills it.
  long add();
  float* row(long k, int j) { return rows_.data() + off(k, j) * static_cast<std::size_t>(row_); }
  float* next_row(long k, int j) { return next_.data() + off(k, j) * static_cast<std::size_t>(row_); }
  float* action(long k, int j) { return act_.data() + off(k, j) * static_cast<std::size_t>(act_dim_); }
  float* teacher(long k, int j) { return teacher_.data() + off(k, j) * static_cast<std::size_t>(act_dim_); }
  float* goal(long k, int j) { return goal_.data() + off(k, j) * 3; }
  float& reward(long k, int j) { return rew_[off(k, j)]; }
  std::uint8_t& flags(long k, int j) { return flags_[off(k, j)]; }
  const float* row(long k, int j) const { return rows_.data() + off(k, j) * static_cast<std::size_t>(row_); }
  const float* next_row(long k, int j) const {
    return next_.data() + off(k, j) * static_cast<std::size_t>(row_);
  }
  const float* action(long k, int j) const {
    return act_.data() + off(k, j) * static_cast<std::size_t>(act_dim_);
  }
  const float* teacher(long k, int j) const {
    return teacher_.data() + off(k, j) * static_cast<std::size_t>(act_dim_);
  }
  const float* goal(long k, int j) const { return goal_.data() + off(k, j) * 3; }
  float reward(long k, int j) const { return rew_[off(k, j)]; }
  std::uint8_t flags(long k, int j) const { return flags_[off(k, j)]; }

  // n indices uniform in [0, size()) with replacement, drawn from `rng` (SplitMix64 words).
  void sample(std::uint64_t& rng, int n, std::vector<long>& out) const;

  // The stored transitions [0, size) as tensors named prefix + field, and back (throws
  // std::runtime_error when a tensor is missing or its shape does not match this buffer).
  void to_tensors(const std::string& prefix, std::vector<formats::StTensor>& out) const;
  void from_tensors(const std::string& prefix, const std::vector<formats::StTensor>& in, long size,
                    long head);

  // FNV-1a of the stored transitions, head and size (determinism tests).
  std::uint64_t hash() const;

 private:
  std::size_t off(long k, int j) const {
    return static_cast<std::size_t>(k) * static_cast<std::size_t>(drones_) + static_cast<std::size_t>(j);
  }
  long capacity_, size_ = 0, head_ = 0;
  int drones_, row_, act_dim_;
  trainer::AVec<float> rows_, next_, act_, teacher_, goal_, rew_;
  std::vector<std::uint8_t> flags_;
};

}  // namespace dtppo::ddpg
