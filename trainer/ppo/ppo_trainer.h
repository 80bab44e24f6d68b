// PPO co-training of one shared policy for every drone of every training map
// (`dtppo train`). One update = one rollout + several epochs of minibatch SGD:
//  - rollout: every env is reset, then stepped T decision steps (one episode,
//    plus restarts for envs that finish early); the policy runs in the runtime
//    (policy/runtime_policy.h), one context per drone, in parallel on the pool;
//  - values and old log-probabilities: one batched trainer forward over the
//    rollout; GAE with termination and time-limit truncation kept apart;
//  - epochs x minibatches (groups of drone trajectories): forward, PPO loss,
//    predictor loss, entropy; backward; global grad-norm clip; Adam.
// Because each rollout starts from a reset, a checkpoint taken between updates
// holds the whole training state: resuming is bit-identical at a given thread
// count (the test kills a run with SIGKILL and compares).
// Data-parallel (DD-PPO style, docs/DISTRIBUTED.md): given a Collective of N ranks, each rank flies its
// shard of the maps (ppo/shard.h) and the ranks reduce what a one-process update would compute over all
// maps: one sum of the flat gradient buffer per minibatch step, plus small sums of the minibatch
// statistics (advantage normalisation, sample counts), the normaliser's moments and the logged metrics.
// The random stream is replicated: every rank draws the noise of every drone and keeps its own.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "model/model.h"
#include "model/optimizer.h"
#include "ppo/collective.h"
#include "ppo/running_stats.h"
#include "ppo/shard.h"
#include "ppo/train_def.h"

namespace dtppo::ppo {

// A NaN or Inf in the loss or the parameters: training stops, nothing is saved.
class NonFiniteError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The ranks of a data-parallel run no longer hold the same parameters (TrainDef::replica_check_every);
// the message names the ranks that differ from rank 0. Every rank throws it.
class ReplicaMismatchError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct UpdateStats {
  long update = 0;     // 1-based index of the update just done
  long env_steps = 0;  // drone decision steps so far
  int episodes = 0;    // env episodes that ended in this rollout
  double mean_reward = 0, success_rate = 0, r_trans = 0, abs_r_col = 0, r_free = 0;  // per drone, averaged
  // Flight outcomes of the training flights (sim/episode_metrics.h): arrived before any contact, crashed.
  double cf_success_rate = 0, crash_rate = 0;
  double actor_loss = 0, critic_loss = 0, pred_loss = 0, entropy = 0, approx_kl = 0, clip_fraction = 0;
  // Imitation term (ppo.imitation_coef): its weight this update and 0.5 mean |mu - a_teacher|^2.
  double imitation_coef = 0, imitation_loss = 0;
  double imitation_labelled = 0;  // fraction of the rollout's flying steps the teacher labelled
  double teacher_speed = 0;       // mean |a_teacher[0:3]| over the labels
  double seconds_teacher = 0;     // labelling the rollout's states
  double grad_norm = 0, lr = 0, explained_variance = 0;
  // max |mu| difference between the runtime that chose the rollout's actions and the learner's forward
  // over the same histories: ~1e-6 (float rounding); anything larger means the two disagree.
  double rollout_mu_gap = 0;
  double seconds_sim = 0, seconds_policy = 0, seconds_forward = 0, seconds_backward = 0, seconds_optim = 0;
  // Time in the collectives (a data-parallel run), waiting for the slowest rank included.
  double seconds_comm = 0;
  double seconds_total = 0;
};

class PpoTrainer {
 public:
  // `peers` (not owned, outlives the trainer): the ranks of a data-parallel run; null: this process alone.
  // Every rank must construct its trainer with the same definition. Throws std::invalid_argument when the
  // maps cannot be split across the ranks.
  explicit PpoTrainer(TrainDef def, Collective* peers = nullptr);
  ~PpoTrainer();
  PpoTrainer(const PpoTrainer&) = delete;
  PpoTrainer& operator=(const PpoTrainer&) = delete;

  const TrainDef& def() const { return def_; }
  long updates_done() const { return update_; }
  long env_steps() const { return env_steps_; }
  int drones() const;  // this rank's drones
  int all_drones() const { return static_cast<int>(def_.maps.size()) * def_.map_base.drones; }
  const MapShard& shard() const { return shard_; }
  int rank() const { return peers_->rank(); }
  int ranks() const { return peers_->size(); }
  const trainer::Model<float>& model() const { return *model_; }

  UpdateStats run_update();

  // Checkpoint (safetensors): model, normaliser, optimizer moments, RNG and
  // counters, the resolved config. Written atomically. Collective: every rank calls it (the per-env
  // episode counters are gathered), rank 0 alone writes. Nothing in it depends on the number of ranks.
  void save(const std::string& path) const;
  // Restores a checkpoint of the same model config; throws std::runtime_error. Every rank reads the file.
  void load(const std::string& path);

  // FNV-1a of parameters, optimizer moments and normaliser, and this rank's env counters (determinism
  // tests).
  std::uint64_t state_hash() const;
  // FNV-1a of what every rank must hold identically: parameters, optimizer moments, normaliser, random
  // stream and counters.
  std::uint64_t replica_hash() const;

 private:
  struct Impl;
  // run_update(), phase by phase (ppo_trainer.cpp). An Update carries what one phase hands the next.
  struct Update;
  struct MinibatchLoss;
  void apply_crash_curriculum();  // ppo.crash_from: switch the envs to crash semantics once
  Update begin_update() const;    // the update's sizes and batch geometry
  // Rollout: reset every env, fly T decision steps through the runtime policy, store what PPO needs.
  void collect_rollout(Update& u);
  void store_step_inputs(Update& u, int t);
  void label_with_teacher(Update& u, int t);  // the imitation term's planner labels
  void draw_actions(Update& u, int t);        // Gaussian noise from the one random stream
  void store_step_outcome(Update& u, int t);  // rewards, termination, truncation
  void end_episodes(Update& u, int t);        // episode metrics, bootstrap states, restarts
  void sum_rollout_metrics(Update& u);        // over every rank
  // Values and advantages.
  void build_unit_batch(Update& u, const std::vector<int>& units);
  void sample_logp(Update& u, const float* log_std_now) const;
  void compute_values(Update& u);  // values and old log-probabilities: one forward over the rollout
  std::vector<double> bootstrap_values(const Update& u);
  void compute_advantages(Update& u) const;  // GAE
  // Epochs x minibatches: forward, losses, backward, one gradient allreduce, clip, Adam.
  void run_epochs(Update& u);
  void draw_minibatch_orders(Update& u);
  void minibatch_statistics(Update& u);  // samples, advantage mean and spread, labels, pairs: every rank's
  void minibatch_step(Update& u, int epoch, int g);
  MinibatchLoss minibatch_gradients(Update& u, std::size_t q, double entropy);
  // After the epochs.
  void explained_variance(Update& u);
  void update_normaliser(Update& u);
  void average_episode_metrics(Update& u) const;
  void check_replicas() const;  // train.replica_check_every

  TrainDef def_;
  SoloCollective solo_;
  Collective* peers_;
  MapShard shard_;
  std::unique_ptr<trainer::Model<float>> model_;
  trainer::AdamState<float> opt_;
  RunningStats norm_stats_;
  std::uint64_t rng_state_;
  long update_ = 0, env_steps_ = 0;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dtppo::ppo
