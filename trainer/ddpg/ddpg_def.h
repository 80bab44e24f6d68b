// MADDPG settings (`algo: maddpg`, the maddpg.* config keys; docs/BASELINES.md). Every default names the
// reference implementation it comes from:
//   CleanRL  = vwxyzjn/cleanrl cleanrl/ddpg_continuous_action.py (continuous-control DDPG),
//   MADDPG   = openai/maddpg maddpg/trainer/maddpg.py + experiments/train.py (Lowe et al. 2017),
//   paper    = the DTPPO paper's table (the learning rate our PPO uses).
// The discount is ppo.gamma (the same per-decision discount as our PPO); the imitation teacher's kind
// follows ppo.teacher_field / ppo.teacher_dodge (trainer/ppo/planner_teacher.h).
#pragma once

#include <cstdint>

namespace dtppo::ddpg {

struct DdpgDef {
  // Replay capacity in drone transitions (held as joint transitions of one env: capacity / sim.drones of
  // them). CleanRL and MADDPG keep 1e6; 1e5 here: a joint transition of 4 drones with the actor's inputs
  // before and after is ~16 KB, and the buffer is part of the checkpoint (bit-exact resume).
  long buffer_size = 100000;
  // Joint transitions per gradient step; every drone of each is an ego sample of the shared critic, so
  // 64 x 4 drones = 256 samples (CleanRL batch_size 256).
  int batch_envs = 64;
  double lr_actor = 5e-4, lr_critic = 5e-4;  // paper (and our PPO); CleanRL 3e-4, MADDPG 1e-2
  double tau = 0.005;                        // Polyak coefficient (CleanRL; MADDPG 0.01)
  // Gaussian exploration noise (std, in action units) on the deterministic action: linear from
  // noise_start to noise_end over the first noise_decay fraction of train.updates. 0.1: CleanRL
  // exploration_noise; the decay to 0.05 is ours.
  double noise_start = 0.1, noise_end = 0.05, noise_decay = 1.0;
  // Uniform random actions (and no learning) for the first warmup_steps drone decision steps (CleanRL
  // learning_starts 25e3).
  long warmup_steps = 25000;
  int grad_steps_per_env_step = 1;  // gradient steps per step of all envs (CleanRL: 1 per env step)
  int policy_every = 2;        // actor and target updates every N critic steps (CleanRL policy_frequency)
  double max_grad_norm = 0.5;  // global gradient-norm clip of actor and critic (MADDPG)
  double action_reg = 1e-3;    // + action_reg * mean(mu^2) in the actor loss (MADDPG p_reg * 1e-3)
  int critic_hidden = 256;     // two ReLU layers of this width (CleanRL QNetwork 256; MADDPG 64)
  // Imitation of the planner teacher (DDPG-from-demonstrations / TD3+BC style): actor loss =
  // -mean Q + imitation_coef * 0.5 * mean |mu - a_teacher|^2 (flown components, labelled samples), the
  // same term as ppo.imitation_coef. 0 = pure MADDPG.
  double imitation_coef = 0.0;
  double policy_head_gain = 0.01;  // orthogonal-init gain of the actor's output layer (CleanRL PPO 0.01)

  // ---- MARDPG (`algo: mardpg`, the mardpg.* keys): MADDPG with a recurrent actor (the gru_temporal
  // encoder: a GRU over the model's window of L steps) and a recurrent critic (rcritic.h), trained on
  // replayed episode chunks with truncated backpropagation through time. Every other field above applies
  // as it does to MADDPG, except batch_envs, grad_steps_per_env_step and critic_hidden (replaced by
  // batch_chunks, grad_every and rcritic_hidden). R2D2 = Kapturowski et al. 2019, "Recurrent Experience
  // Replay in Distributed RL", Table 2.
  bool recurrent = false;
  // Chunk length in decision steps: the critic's TBPTT length (the actor's is the model's window L, as in
  // flight). R2D2 trains on sequences of 80 agent steps at 15 Hz (Atari, frame skip 4) = 5.3 s; at our
  // 6 Hz decisions the same span is 32 steps.
  int chunk_len = 32;
  // Critic burn-in steps before a chunk (the state is unrolled from zero over them, no gradient). R2D2:
  // 40 steps = 2.7 s -> 16 steps at 6 Hz. (The actor always gets the L-1 steps before the chunk, so its
  // windows are those it flies with.)
  int burn_in = 16;
  // Chunks (of one env: every flying drone of it is an ego sequence) per gradient step: 2 x 4 drones x 32
  // steps = 256 ego steps, MADDPG's 256 ego samples (CleanRL batch_size).
  int batch_chunks = 2;
  // Env steps (of all envs) per gradient step: 1, one gradient step per env step, as MADDPG here (CleanRL).
  // (4 learned next to nothing on the empty map in the learning test's budget; docs/BASELINES.md.)
  int grad_every = 1;
  // Width of the recurrent critic (its input layer, GRU and head): openai/maddpg's num_units 64 (the
  // feed-forward critic keeps CleanRL's 256, critic_hidden; a GRU of 256 over 8-sequence batches doubled
  // the cost of a gradient step).
  int rcritic_hidden = 64;
};

// Throws std::invalid_argument naming the first bad field.
void validate(const DdpgDef& d);

}  // namespace dtppo::ddpg
