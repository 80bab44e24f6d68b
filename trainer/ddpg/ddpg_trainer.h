// MADDPG (Lowe et al. 2017) co-training of one shared deterministic actor for every drone of every
// training map (`dtppo train` with `algo: maddpg`; docs/BASELINES.md).
//  - Actor: the toolkit's model (trainer/model) with the actor head's mean as the deterministic action;
//    its parameters are shared by every drone (as our PPO's are). With the `mlp` encoder it is the
//    MAPPO-style network, so `dtppo convert`, the runtime, `dtppo eval` and `dtppo hil` fly it unchanged.
//  - Critic: centralized over the drones of one env, Q(o_1..o_N, a_1..a_N) from the ego's view
//    (joint_input.h), a ReLU MLP (critic.h), one network shared by the drones (the ego is slot 0).
//  - Target actor and critic (Polyak averaging), replay of joint transitions (replay_buffer.h), Gaussian
//    exploration noise with a linear schedule, uniform random actions during warm-up, global grad-norm
//    clipping, Adam; optional imitation of the planner teacher in the actor loss.
// One update = every env reset and flown for one episode (as a PPO rollout: train.updates x maps x drones
// x episode steps env steps), with grad_steps_per_env_step gradient steps after each step of all envs.
// The checkpoint is the PPO trainer's format (the actor, its Adam moments, the normaliser, counters,
// the random stream; metadata "algo": "maddpg"), so convert and eval take it; the rest of the training
// state (critic, targets, the critic's Adam moments, the replay buffer) goes to a companion file beside
// it (two alternating slots, the checkpoint names the one it belongs to), so --resume is bit-identical.
// MARDPG (`algo: mardpg`, DdpgDef::recurrent) is the same trainer with a recurrent actor (the gru_temporal
// encoder: the runtime's GRU over the model's window), a recurrent critic (rcritic.h), behaviour actions
// from the actor as of the update's start flown through the runtime, and gradient steps on replayed
// episode chunks with truncated BPTT (grad_step_recurrent; docs/BASELINES.md, "MARDPG").
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "ddpg/ddpg_def.h"
#include "ddpg/losses.h"
#include "ddpg/replay_buffer.h"
#include "model/model.h"
#include "model/optimizer.h"
#include "ppo/ppo_trainer.h"
#include "ppo/train_def.h"

namespace dtppo::ddpg {

struct DdpgStats {
  ppo::UpdateStats base;  // the columns PPO writes (those that do not apply are NaN)
  double q_mean = 0;      // mean Q of the actor's actions over the update's actor steps
  double noise = 0;       // exploration std this update
  long replay_size = 0;   // drone transitions held
  long grad_steps = 0;    // critic steps so far
  bool warmup = false;    // the update was (partly) random actions without learning
};

class DdpgTrainer {
 public:
  // Throws std::invalid_argument for a bad definition.
  DdpgTrainer(ppo::TrainDef def, DdpgDef ddpg);
  ~DdpgTrainer();
  DdpgTrainer(const DdpgTrainer&) = delete;
  DdpgTrainer& operator=(const DdpgTrainer&) = delete;

  const ppo::TrainDef& def() const { return def_; }
  const DdpgDef& ddpg() const { return ddpg_; }
  long updates_done() const { return update_; }
  long env_steps() const { return env_steps_; }
  const trainer::Model<float>& model() const { return *actor_; }
  const ReplayBuffer& replay() const { return *replay_; }
  // "maddpg", or "mardpg" (ddpg().recurrent): the checkpoint's metadata "algo".
  const char* algo_name() const { return ddpg_.recurrent ? "mardpg" : "maddpg"; }

  DdpgStats run_update();

  // The checkpoint at `path` and its companion (companion_path) beside it; both atomic.
  void save(const std::string& path);
  void load(const std::string& path);
  // The companion file of slot 0 or 1 of a checkpoint path: <dir>/maddpg_state.<slot>.safetensors. The
  // replay buffer is not in it: each save adds one segment file, <dir>/replay/<first>-<end>.safetensors,
  // of the transitions added since the last save (serials [first, end)), and the companion names the
  // segments that hold the buffer; segments wholly overwritten are deleted (docs/BASELINES.md).
  static std::string replay_dir(const std::string& checkpoint);
  static std::string companion_path(const std::string& checkpoint, int slot);

  // The replay buffer's memory (bytes) for a definition, before anything is built; the companion file
  // holds the same when the buffer is full.
  static double replay_bytes(const ppo::TrainDef& def, const DdpgDef& ddpg);

  // FNV-1a of everything a resumed run must restore (parameters, targets, moments, replay, normaliser,
  // random stream, counters, env episode counters).
  std::uint64_t state_hash() const;

 private:
  struct Impl;
  void grad_step(DdpgStats& st, double& actor_steps);
  void grad_step_recurrent(DdpgStats& st, double& actor_steps);  // MARDPG (episode chunks, TBPTT)
  ActorLossTerms actor_terms() const;
  bool critic_step(ppo::UpdateStats& st, double closs);
  void actor_step(DdpgStats& out, const ActorLossResult& r, int n, std::chrono::steady_clock::time_point t0,
                  double& actor_steps);
  ppo::TrainDef def_;
  DdpgDef ddpg_;
  std::unique_ptr<trainer::Model<float>> actor_, actor_target_;
  trainer::AdamState<float> actor_opt_, critic_opt_;
  trainer::AVec<float> critic_, critic_target_, critic_grad_;
  std::unique_ptr<ReplayBuffer> replay_;
  ppo::RunningStats norm_stats_;
  std::uint64_t rng_state_;
  long update_ = 0, env_steps_ = 0, grad_steps_ = 0;
  int next_slot_ = 0;
  // The replay segments (files under <run>/replay/, serial ranges) the last save's or load's companion
  // names, and those the companion before it named (kept until the next save: a kill before a save's
  // checkpoint leaves the previous checkpoint whole).
  struct ReplaySegment {
    std::string file;  // relative to the checkpoint's directory
    std::int64_t first = 0, end = 0;
  };
  std::vector<ReplaySegment> segments_, prev_segments_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dtppo::ddpg
