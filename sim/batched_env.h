// A batch of independent multi-drone envs stepped together, optionally on an
// explicit ThreadPool (the trainer's PPO rollouts call this). Each env has its
// own map (MapDef: scene, density, seed, drones) and its own data; results do
// not depend on the thread count. Outputs are flat arrays over all drones of all
// envs, env-major: env b's drones are rows [drone_offset(b), drone_offset(b) + drones(b)).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "sim/env_data.h"
#include "sim/map_def.h"
#include "sim/sim_def.h"
#include "sim/thread_pool.h"
#include "sim/world_model.h"

namespace dtppo::sim {

class BatchedEnv {
 public:
  // Generates every map (throws std::invalid_argument for a bad definition).
  // With SimDef::episode.random_starts, episode e of env b draws its start/goal
  // pairs with seed (map seed, b, e): deterministic, independent of threads.
  // With auto_reset, an env whose episode ended is reset inside step(): its rows
  // of obs()/features() are then the new episode's first observation, and
  // final_features() keeps the features of the state the episode ended in.
  BatchedEnv(const SimDef& def, const std::vector<MapDef>& maps, bool auto_reset = true);

  int num_envs() const { return static_cast<int>(models_.size()); }
  int total_drones() const { return total_drones_; }
  int drones(int b) const { return models_[static_cast<size_t>(b)]->drones(); }
  int drone_offset(int b) const { return offsets_[static_cast<size_t>(b)]; }
  int obs_dim() const { return obs_dim_; }
  int feature_dim() const { return feature_dim_; }

  // Episode seeds for random starts are keyed by (map seed, stream id, episode counter); the stream id of
  // env b is b unless set here. Evaluation gives every env stream 0, so an env's episodes depend on its
  // own map seed alone, not on its place in the batch. Takes effect from the next reset.
  void set_stream_ids(std::vector<std::uint64_t> ids);

  // Per env: how many episodes it has started (the counter in the random-start seeds). State that shapes
  // every later episode, so the trainer's checkpoint saves and restores it. The setter takes one counter
  // per env (throws std::invalid_argument otherwise); it takes effect from the next reset.
  const std::vector<std::uint64_t>& episode_counters() const { return episodes_; }
  void set_episode_counters(const std::vector<std::uint64_t>& counters);

  void reset(ThreadPool* pool = nullptr);
  // actions: total_drones() x 4, in [-1, 1] (clipped). Allocation-free.
  void step(const double* actions, ThreadPool* pool = nullptr);

  const double* obs() const { return obs_.data(); }            // total_drones x obs_dim
  const double* features() const { return features_.data(); }  // total_drones x feature_dim
  const double* final_features() const { return final_features_.data(); }
  const double* rewards() const { return rewards_.data(); }
  const std::uint8_t* terminated() const { return terminated_.data(); }  // arrived / terminating collision
  const std::uint8_t* truncated() const { return truncated_.data(); }    // time limit
  const std::uint8_t* collided() const { return collided_.data(); }      // any contact this step
  // Whether env b's episode ended in the last step, and its metrics.
  bool episode_ended(int b) const { return ended_[static_cast<size_t>(b)] != 0; }
  const EpisodeMetrics& episode_metrics(int b) const { return metrics_[static_cast<size_t>(b)]; }

  const WorldModel& model(int b) const { return *models_[static_cast<size_t>(b)]; }
  const EnvData& data(int b) const { return datas_[static_cast<size_t>(b)]; }

  // FNV-1a over every env's dynamic state and outputs (determinism tests).
  std::uint64_t state_hash() const;

 private:
  void step_env(int b, const double* actions);
  void gather(int b, bool final_only);
  std::uint64_t episode_seed(int b);  // advances env b's episode counter

  std::vector<std::shared_ptr<const WorldModel>> models_;
  std::vector<EnvData> datas_;
  std::vector<int> offsets_;
  int total_drones_ = 0, obs_dim_ = 0, feature_dim_ = 0;
  bool auto_reset_;
  std::vector<double> obs_, features_, final_features_, rewards_;
  std::vector<std::uint8_t> terminated_, truncated_, collided_, ended_;
  std::vector<EpisodeMetrics> metrics_;
  std::vector<std::uint64_t> episodes_;  // per env: episodes started (seeds random starts)
  std::vector<std::uint64_t> streams_;   // per env: stream id in the episode seed
};

// FNV-1a of one env's data (states, controllers, histories, outputs).
std::uint64_t hash_env_data(const EnvData& d, std::uint64_t h = 1469598103934665603ull);

}  // namespace dtppo::sim
