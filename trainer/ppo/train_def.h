// Everything a training run is made of (Box2D-style definition structs with
// defaults). The CLI fills these from the YAML config; the resolved config
// text is stored in every checkpoint.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "model/model_config.h"
#include "sim/map_def.h"
#include "sim/sim_def.h"

namespace dtppo::ppo {

struct PpoDef {
  int rollout_steps = 0;  // T decision steps per drone per update (0: the episode time limit); envs reset at
                          // each rollout start
  int epochs = 4;
  int minibatches = 4;  // drones (or drone chunks) are split into this many groups per epoch
  // Epoch minibatches are made of chunks of this many steps of one drone (each with the temporal context
  // it needs before it), not of whole rollouts; 0 = whole rollouts. More, smaller minibatches = more Adam
  // steps per update at the price of recomputing the context rows.
  int chunk_steps = 0;
  // Bounds the learner's memory: when > 0, each minibatch (and each batch of the values pass) holds at
  // most this many samples (whole units of one drone's chunk), and the number of minibatches per epoch
  // follows from the rollout (ceil(units / units per batch)) instead of `minibatches`. 0: `minibatches`.
  int minibatch_samples = 0;
  double lr = 5e-4;  // paper
  bool anneal_lr = true;
  double anneal_from = 0.0;  // fraction of the updates run at the full lr before the linear annealing starts
  double gamma = 0.99;       // paper
  double gae_lambda = 0.95;
  double clip = 0.2;                                                              // paper
  double actor_coef = 1.0, critic_coef = 1.0, pred_coef = 0.01, ent_coef = 0.01;  // paper's loss weights
  double max_grad_norm = 0.5;
  bool clip_value = false;
  bool norm_adv = true;
  bool obs_norm = true;  // running observation normaliser, stored in the model
  double adam_beta1 = 0.9, adam_beta2 = 0.999, adam_eps = 1e-5;
  double init_log_std = -0.5;  // initial exploration noise (log sigma)
  // Gain of the orthogonal init of the actor's output layer (CleanRL: 0.01, so the first mean actions are
  // ~0). For the velocity action, whose direction is a[0:3] / |a[0:3]|, a mean near 0 leaves the direction
  // to the noise alone; a larger gain starts from state-dependent directions the policy can refine.
  double policy_head_gain = 0.01;
  // Initial mean of the speed action a[3] (the actor's output bias). The velocity mapping uses |a[3]|, so
  // expected progress is an even function of its mean: at the usual 0 the gradient on it vanishes and the
  // policy sits at a saddle (flying slowly, whatever it learns about direction). A positive start breaks
  // the symmetry: the policy starts at that fraction of the speed limit and learns where to slow down.
  double init_speed_action = 0.0;
  // Imitation of the privileged planner (ppo/planner_teacher.h, DAgger-style: the policy flies, the
  // planner labels the states it visits). Adds imitation_coef * 0.5 * mean |mu - a_teacher|^2 (over the
  // flown action components) to the loss, its weight falling linearly to 0 at imitation_until (a fraction
  // of train.updates); PPO's own objective runs throughout. 0 = pure PPO (the paper).
  double imitation_coef = 0.0;
  double imitation_until = 0.5;
  // The teacher's way with other drones (docs/PLANNER.md): true = it yields to drones nearer their goals
  // and dodges the others (ppo::teacher_def()); false = it yields only to drones hovering at their goals
  // and never dodges.
  bool teacher_dodge = true;
  // The goal-field teacher (PlannerTeacher::goal_field): labels the direction of the cheapest static
  // route from where the drone is, at full speed; braking and other drones are the shield's
  // (sim.shield.enabled must be true). teacher_dodge does not apply.
  bool teacher_field = false;
  // Crash curriculum: from this fraction of train.updates on, the training envs fly with crash semantics
  // (sim.collision.response = terminate: a contact ends that drone's flight) whatever the sim config
  // says; before it, with the config's response. 1 = never switch.
  double crash_from = 1.0;
};

inline PpoDef DefaultPpoDef() {
  return PpoDef{};
}

struct TrainDef {
  sim::SimDef sim = sim::DefaultSimDef();
  sim::MapDef map_base = sim::DefaultMapDef();  // arena, drones, corridor; scene/density/seed from each name
  std::vector<std::string> maps;                // co-training set (map preset names)
  trainer::ModelConfig model;
  PpoDef ppo = DefaultPpoDef();
  long total_updates = 50;
  int threads = 2;
  std::uint64_t seed = 1;
  std::string run_dir = "runs/default";
  int checkpoint_every = 5;  // updates
  // Data-parallel runs: every this many updates the ranks compare replica_hash() and stop on a mismatch.
  int replica_check_every = 10;
  std::string config_text;  // the resolved config (JSON), stored in checkpoints
};

// Throws std::invalid_argument naming the first bad field.
void validate(const TrainDef& d);

// How one update's rollout is cut for the learner: T steps per drone, E drones, units of `chunk` steps of
// one drone (U = E x ceil(T / chunk)), `groups` minibatches per epoch of at most `units_per_group` units.
struct BatchGeometry {
  int T = 0, E = 0, chunk = 0, n_chunks = 0, units = 0, groups = 0, units_per_group = 0;
  long max_batch_samples() const { return static_cast<long>(units_per_group) * chunk; }
};
BatchGeometry batch_geometry(const TrainDef& d);

// The trainer's peak memory, estimated from the definition before anything is built (bytes): the
// rollout's storage and the learner's largest batch (forward cache and backward scratch of every block),
// the model with its gradients and Adam moments. An estimate: within ~30% of the measured peak on the
// configs in configs/ (docs/RUNS.md).
struct MemoryEstimate {
  double rollout_bytes = 0, learner_bytes = 0, model_bytes = 0;
  long batch_samples = 0;  // samples in the largest learner batch
  double total() const { return rollout_bytes + learner_bytes + model_bytes; }
};
MemoryEstimate estimate_memory(const TrainDef& d);

}  // namespace dtppo::ppo
