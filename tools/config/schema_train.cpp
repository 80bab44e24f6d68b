#include "schema_parts.h"

namespace dtppo::config {

// The train.* and ppo.* keys (tools/cli/train_config.cpp maps them onto
// ppo::TrainDef). The co-training maps are sim.map.train.
void add_train_keys(Schema& s) {
  s.add("algo", Type::String, std::string("ppo"),
        "training algorithm: ppo (DTPPO and its variants) | maddpg (the MADDPG baseline) | mardpg (MADDPG "
        "with a recurrent actor and critic; docs/BASELINES.md)");
  // MADDPG (trainer/ddpg/ddpg_def.h names the reference of every default).
  s.add("maddpg.buffer_size", Type::Int, std::int64_t{100000}, "replay capacity in drone transitions");
  s.add("maddpg.batch_envs", Type::Int, std::int64_t{64},
        "joint env transitions per gradient step (every drone of each is a critic sample)");
  s.add("maddpg.lr_actor", Type::Double, 5e-4, "actor Adam learning rate");
  s.add("maddpg.lr_critic", Type::Double, 5e-4, "critic Adam learning rate");
  s.add("maddpg.tau", Type::Double, 0.005, "Polyak coefficient of the target networks");
  s.add("maddpg.noise_start", Type::Double, 0.1, "Gaussian exploration std at the first update");
  s.add("maddpg.noise_end", Type::Double, 0.05, "exploration std at the end of the schedule");
  s.add("maddpg.noise_decay", Type::Double, 1.0,
        "fraction of train.updates over which the exploration std falls linearly to noise_end");
  s.add("maddpg.warmup_steps", Type::Int, std::int64_t{25000},
        "drone decision steps of uniform random actions (and no learning) at the start");
  s.add("maddpg.grad_steps_per_env_step", Type::Int, std::int64_t{1},
        "gradient steps after each step of all envs");
  s.add("maddpg.policy_every", Type::Int, std::int64_t{2}, "actor and target updates every N critic steps");
  s.add("maddpg.max_grad_norm", Type::Double, 0.5, "global gradient-norm clip of actor and critic");
  s.add("maddpg.action_reg", Type::Double, 1e-3, "weight of mean(mu^2) in the actor loss");
  s.add("maddpg.critic_hidden", Type::Int, std::int64_t{256}, "width of the critic's two ReLU layers");
  s.add("maddpg.imitation_coef", Type::Double, 0.0,
        "weight of 0.5 |mu - a_teacher|^2 in the actor loss (the planner teacher of ppo.teacher_field)");
  s.add("maddpg.policy_head_gain", Type::Double, 0.01, "orthogonal-init gain of the actor's output layer");
  // MARDPG (algo: mardpg): the maddpg.* keys above apply, but for batch_envs, grad_steps_per_env_step and
  // critic_hidden.
  s.add("mardpg.chunk_len", Type::Int, std::int64_t{32},
        "decision steps per replayed episode chunk (the recurrent critic's TBPTT length)");
  s.add("mardpg.burn_in", Type::Int, std::int64_t{16},
        "critic burn-in steps before each chunk (state from zero, no gradient)");
  s.add("mardpg.batch_chunks", Type::Int, std::int64_t{2},
        "episode chunks (of one env; each flying drone an ego sequence) per gradient step");
  s.add("mardpg.grad_every", Type::Int, std::int64_t{1}, "steps of all envs per gradient step");
  s.add("mardpg.critic_hidden", Type::Int, std::int64_t{64},
        "width of the recurrent critic (input layer, GRU, head; maddpg.critic_hidden is the feed-forward "
        "one's)");
  s.add("train.updates", Type::Int, std::int64_t{50}, "PPO updates (one rollout + epochs each)");
  s.add("train.checkpoint_every", Type::Int, std::int64_t{5}, "write the checkpoint every N updates");
  s.add("train.replica_check_every", Type::Int, std::int64_t{10},
        "distributed runs (mpiexec): compare a hash of every rank's parameters every N updates and stop "
        "on a mismatch (0: never)");
  s.add("ppo.rollout_steps", Type::Int, std::int64_t{0},
        "decision steps per drone per rollout (0: the episode time limit)");
  s.add("ppo.epochs", Type::Int, std::int64_t{4}, "epochs over each rollout");
  s.add("ppo.minibatches", Type::Int, std::int64_t{4},
        "minibatches per epoch (groups of drone trajectories, or of chunks with ppo.chunk_steps)");
  s.add("ppo.chunk_steps", Type::Int, std::int64_t{0},
        "epoch minibatches from chunks of this many steps of one drone (0: whole rollouts)");
  s.add("ppo.minibatch_samples", Type::Int, std::int64_t{0},
        "at most this many samples per learner batch (bounds the learner's memory; the minibatch count "
        "then follows from the rollout); 0: ppo.minibatches");
  s.add("ppo.lr", Type::Double, 5e-4, "Adam learning rate (paper: 5e-4)");
  s.add("ppo.anneal_lr", Type::Bool, true, "anneal the learning rate linearly to 0");
  s.add("ppo.anneal_from", Type::Double, 0.0,
        "fraction of train.updates at the full learning rate before the annealing starts (0: CleanRL)");
  s.add("ppo.gamma", Type::Double, 0.99, "discount (paper: 0.99)");
  s.add("ppo.gae_lambda", Type::Double, 0.95, "GAE lambda");
  s.add("ppo.clip", Type::Double, 0.2, "PPO clip epsilon (paper: 0.2)");
  s.add("ppo.actor_coef", Type::Double, 1.0, "actor loss weight (paper: 1.0)");
  s.add("ppo.critic_coef", Type::Double, 1.0, "critic loss weight (paper: 1.0)");
  s.add("ppo.pred_coef", Type::Double, 0.01, "dynamic-predictor loss weight (paper: 0.01)");
  s.add("ppo.ent_coef", Type::Double, 0.01, "entropy bonus weight (paper: 0.01)");
  s.add("ppo.max_grad_norm", Type::Double, 0.5, "global gradient-norm clip");
  s.add("ppo.clip_value", Type::Bool, false, "clip the value loss (CleanRL clip_vloss)");
  s.add("ppo.norm_adv", Type::Bool, true, "normalise advantages per minibatch");
  s.add("ppo.obs_norm", Type::Bool, true, "running observation normaliser (saved in the model)");
  s.add("ppo.init_log_std", Type::Double, -0.5, "initial log standard deviation of the policy");
  s.add("ppo.init_speed_action", Type::Double, 0.0,
        "initial mean of the speed action a[3] (actor output bias; |a[3]| scales the speed)");
  s.add("ppo.policy_head_gain", Type::Double, 0.01,
        "orthogonal-init gain of the actor's output layer (CleanRL 0.01)");
  s.add("ppo.imitation_coef", Type::Double, 0.0,
        "weight of the imitation term towards the privileged planner's actions (0 = pure PPO, the paper)");
  s.add("ppo.crash_from", Type::Double, 1.0,
        "fraction of train.updates from which the training envs fly with crash semantics (1 = never)");
  s.add("ppo.imitation_until", Type::Double, 0.5,
        "fraction of train.updates over which the imitation weight falls linearly to 0");
  s.add("ppo.teacher_dodge", Type::Bool, true,
        "the imitation teacher yields to drones nearer their goals and dodges the others (false: it yields "
        "only to arrived drones)");
  s.add("ppo.teacher_field", Type::Bool, false,
        "the imitation teacher labels the direction of the cheapest static route from where the drone is, "
        "at full speed, leaving braking and other drones to the shield (needs sim.shield.enabled)");
}

}  // namespace dtppo::config
