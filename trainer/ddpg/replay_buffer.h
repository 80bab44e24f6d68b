// MADDPG's replay buffer: a ring of joint transitions of one env (all N drones at once, as MADDPG's
// critic sees them). Per transition and drone: the actor's input row before and after the step (the
// model's per-step layout: feat [n_agents, feat_dim], act_prev [n_agents, act_dim], rew_prev [n_agents],
// exists [n_agents]), the executed action, reward, the episode's goal, the planner teacher's label, and
// flags; and per joint transition its episode link (the previous transition of the same env's episode,
// and the step's index in its episode), from which MARDPG cuts its episode chunks. When full, the oldest
// transition is overwritten. Sampling is uniform with replacement from the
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

  // Claims the next slot (the oldest when full) and returns its index; the caller fills it. prev_serial:
  // the serial of the same env's previous transition of this episode (-1 at the episode's first step),
  // ep_step: this step's index in its episode.
  long add(std::int64_t prev_serial = -1, int ep_step = 0);
  // Transitions added so far; transition number s (its serial) lives in slot s % capacity while held,
  // i.e. while s >= added - size.
  std::int64_t added() const { return added_; }
  std::int64_t serial(long k) const {
    return added_ - 1 - static_cast<std::int64_t>((head_ - 1 - k + 2 * capacity_) % capacity_);
  }
  long slot_of(std::int64_t s) const {
    return s >= 0 && s >= added_ - size_ && s < added_ ? static_cast<long>(s % capacity_) : -1;
  }
  // The slot of k's previous transition in its episode, or -1 (k starts its episode, or it was
  // overwritten).
  long prev(long k) const { return slot_of(prev_[static_cast<std::size_t>(k)]); }
  std::int64_t prev_serial(long k) const { return prev_[static_cast<std::size_t>(k)]; }
  int ep_step(long k) const { return ep_step_[static_cast<std::size_t>(k)]; }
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
  // added: added() at the time of to_tensors (episode links; a file without link tensors, written
  // before they existed, reads as links -1 / step 0).
  void from_tensors(const std::string& prefix, const std::vector<formats::StTensor>& in, long size, long head,
                    std::int64_t added);

  // The held transitions with serials [first, end), in serial order, as tensors named prefix + field (the
  // fields of to_tensors), and back: read_range puts each transition of a range written by write_range
  // into its slot (serial % capacity), skipping serials older than added - capacity; set_counts then
  // sets size, head and added (throws std::runtime_error when they do not fit the capacity). The
  // trainer's checkpoints write the buffer this way, as segments of the transitions added since the last
  // save (docs/BASELINES.md, "Checkpoints").
  void write_range(const std::string& prefix, std::int64_t first, std::int64_t end,
                   std::vector<formats::StTensor>& out) const;
  void read_range(const std::string& prefix, const std::vector<formats::StTensor>& in, std::int64_t first,
                  std::int64_t end, std::int64_t added);
  void set_counts(long size, long head, std::int64_t added);

  // FNV-1a of the stored transitions, head and size (determinism tests).
  std::uint64_t hash() const;

 private:
  struct Field;
  std::vector<Field> fields();
  std::size_t off(long k, int j) const {
    return static_cast<std::size_t>(k) * static_cast<std::size_t>(drones_) + static_cast<std::size_t>(j);
  }
  long capacity_, size_ = 0, head_ = 0;
  std::int64_t added_ = 0;
  int drones_, row_, act_dim_;
  trainer::AVec<float> rows_, next_, act_, teacher_, goal_, rew_;
  std::vector<std::uint8_t> flags_;
  std::vector<std::int64_t> prev_;     // [capacity] serials
  std::vector<std::int32_t> ep_step_;  // [capacity]
};

}  // namespace dtppo::ddpg
