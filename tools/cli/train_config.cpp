#include "train_config.h"

#include <cmath>
#include <sstream>

#include "command.h"
#include "sim/observation_layout.h"
#include "sim_config.h"

namespace dtppo::cli {
namespace {

std::string text_of(const config::Config& cfg, const config::KeyDef& k) {
  switch (k.type) {
    case config::Type::Int: return std::to_string(cfg.get_int(k.key));
    case config::Type::Bool: return cfg.get_bool(k.key) ? "true" : "false";
    case config::Type::String: return cfg.get_string(k.key);
    case config::Type::Double: {
      std::ostringstream o;
      o.precision(17);
      o << cfg.get_double(k.key);
      return o.str();
    }
    default: return "";
  }
}

int positive_int(const config::Config& cfg, const std::string& key) {
  const auto v = cfg.get_int(key);
  if (v <= 0 || v > 1'000'000'000)
    throw UsageError(key + " must be a positive integer (got " + std::to_string(v) + ")");
  return static_cast<int>(v);
}

}  // namespace

trainer::ModelConfig model_config_from_config(const config::Config& cfg) {
  trainer::ModelConfig m;
  try {
    m = trainer::model_preset(cfg.get_string("model.preset"));
    // Integer fields: 0 keeps the preset's value (schema_model.cpp); the variant fields always apply.
    for (const auto& [key, def] : cfg.schema().keys()) {
      if (key.rfind("model.", 0) != 0 || key == "model.preset") continue;
      if (def.type == config::Type::Int && cfg.get_int(key) == 0) continue;
      set_model_field(m, key.substr(6), text_of(cfg, def));
    }
    if (cfg.get_int("model.obs_dim") == 0) {  // follows the sim's ray count
      const int rays = static_cast<int>(cfg.get_int("sim.sensing.horizontal_rays")) +
                       (cfg.get_bool("sim.sensing.vertical_rays") ? 2 : 0);
      m.obs_dim = sim::obs_dim(rays);
    }
    m.validate();
  } catch (const std::invalid_argument& e) {
    throw UsageError(std::string("model: ") + e.what());
  }
  return m;
}

ppo::TrainDef train_def_from_config(const config::Config& cfg) {
  ppo::TrainDef d;
  d.sim = sim_def_from_config(cfg);
  d.map_base = map_base_from_config(cfg);
  d.maps = cfg.get_strings("sim.map.train");
  d.model = model_config_from_config(cfg);
  auto& p = d.ppo;
  p.rollout_steps = static_cast<int>(cfg.get_int("ppo.rollout_steps"));
  p.epochs = positive_int(cfg, "ppo.epochs");
  p.minibatches = positive_int(cfg, "ppo.minibatches");
  p.chunk_steps = static_cast<int>(cfg.get_int("ppo.chunk_steps"));
  if (cfg.get_int("ppo.minibatch_samples") < 0 || cfg.get_int("ppo.minibatch_samples") > 1'000'000'000)
    throw UsageError("ppo.minibatch_samples must be in [0, 1e9] (0: ppo.minibatches)");
  p.minibatch_samples = static_cast<int>(cfg.get_int("ppo.minibatch_samples"));
  p.lr = cfg.get_double("ppo.lr");
  p.anneal_lr = cfg.get_bool("ppo.anneal_lr");
  p.anneal_from = cfg.get_double("ppo.anneal_from");
  p.gamma = cfg.get_double("ppo.gamma");
  p.gae_lambda = cfg.get_double("ppo.gae_lambda");
  p.clip = cfg.get_double("ppo.clip");
  p.actor_coef = cfg.get_double("ppo.actor_coef");
  p.critic_coef = cfg.get_double("ppo.critic_coef");
  p.pred_coef = cfg.get_double("ppo.pred_coef");
  p.ent_coef = cfg.get_double("ppo.ent_coef");
  p.max_grad_norm = cfg.get_double("ppo.max_grad_norm");
  p.clip_value = cfg.get_bool("ppo.clip_value");
  p.norm_adv = cfg.get_bool("ppo.norm_adv");
  p.obs_norm = cfg.get_bool("ppo.obs_norm");
  p.init_log_std = cfg.get_double("ppo.init_log_std");
  p.policy_head_gain = cfg.get_double("ppo.policy_head_gain");
  p.init_speed_action = cfg.get_double("ppo.init_speed_action");
  p.imitation_coef = cfg.get_double("ppo.imitation_coef");
  p.imitation_until = cfg.get_double("ppo.imitation_until");
  p.teacher_dodge = cfg.get_bool("ppo.teacher_dodge");
  p.teacher_field = cfg.get_bool("ppo.teacher_field");
  p.crash_from = cfg.get_double("ppo.crash_from");
  d.total_updates = positive_int(cfg, "train.updates");
  d.checkpoint_every = positive_int(cfg, "train.checkpoint_every");
  if (cfg.get_int("train.replica_check_every") < 0 ||
      cfg.get_int("train.replica_check_every") > 1'000'000'000)
    throw UsageError("train.replica_check_every must be in [0, 1e9] (0: never), got " +
                     std::to_string(cfg.get_int("train.replica_check_every")));
  d.replica_check_every = static_cast<int>(cfg.get_int("train.replica_check_every"));
  d.threads = positive_int(cfg, "threads");
  if (cfg.get_int("seed") < 0)
    throw UsageError("seed must be >= 0, got " + std::to_string(cfg.get_int("seed")));
  d.seed = static_cast<std::uint64_t>(cfg.get_int("seed"));
  d.run_dir = cfg.get_string("run.dir");
  d.config_text = cfg.to_json();
  try {
    ppo::validate(d);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return d;
}

std::string train_algo(const config::Config& cfg) {
  const std::string a = cfg.get_string("algo");
  if (a != "ppo" && a != "maddpg" && a != "mardpg")
    throw UsageError("algo: unknown algorithm '" + a + "' (" + cfg.source_of("algo") +
                     "); known: ppo, maddpg, mardpg");
  return a;
}

ddpg::DdpgDef ddpg_def_from_config(const config::Config& cfg) {
  ddpg::DdpgDef d;
  d.buffer_size = static_cast<long>(cfg.get_int("maddpg.buffer_size"));
  d.batch_envs = positive_int(cfg, "maddpg.batch_envs");
  d.lr_actor = cfg.get_double("maddpg.lr_actor");
  d.lr_critic = cfg.get_double("maddpg.lr_critic");
  d.tau = cfg.get_double("maddpg.tau");
  d.noise_start = cfg.get_double("maddpg.noise_start");
  d.noise_end = cfg.get_double("maddpg.noise_end");
  d.noise_decay = cfg.get_double("maddpg.noise_decay");
  d.warmup_steps = static_cast<long>(cfg.get_int("maddpg.warmup_steps"));
  const auto g = cfg.get_int("maddpg.grad_steps_per_env_step");
  if (g < 0 || g > 1000) throw UsageError("maddpg.grad_steps_per_env_step must be in [0, 1000]");
  d.grad_steps_per_env_step = static_cast<int>(g);
  d.policy_every = positive_int(cfg, "maddpg.policy_every");
  d.max_grad_norm = cfg.get_double("maddpg.max_grad_norm");
  d.action_reg = cfg.get_double("maddpg.action_reg");
  d.critic_hidden = positive_int(cfg, "maddpg.critic_hidden");
  d.imitation_coef = cfg.get_double("maddpg.imitation_coef");
  d.policy_head_gain = cfg.get_double("maddpg.policy_head_gain");
  if (cfg.get_int("maddpg.buffer_size") <= 0 || cfg.get_int("maddpg.buffer_size") > 100'000'000)
    throw UsageError("maddpg.buffer_size must be in [1, 1e8]");
  d.recurrent = cfg.get_string("algo") == "mardpg";
  const auto bounded = [&](const std::string& key, std::int64_t lo, std::int64_t hi) {
    const auto v = cfg.get_int(key);
    if (v < lo || v > hi)
      throw UsageError(key + " must be in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " +
                       std::to_string(v) + " (" + cfg.source_of(key) + ")");
    return static_cast<int>(v);
  };
  d.chunk_len = bounded("mardpg.chunk_len", 1, 1000);
  d.burn_in = bounded("mardpg.burn_in", 0, 1000);
  d.batch_chunks = bounded("mardpg.batch_chunks", 1, 4096);
  d.grad_every = bounded("mardpg.grad_every", 1, 100000);
  d.rcritic_hidden = bounded("mardpg.critic_hidden", 1, 4096);
  try {
    ddpg::validate(d);
  } catch (const std::invalid_argument& e) {
    throw UsageError(e.what());
  }
  return d;
}

}  // namespace dtppo::cli
