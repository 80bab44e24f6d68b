#include "ddpg/ddpg_trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "ddpg/critic.h"
#include "ddpg/joint_input.h"
#include "ddpg/losses.h"
#include "ddpg/rcritic.h"
#include "model/checkpoint.h"
#include "model/optimizer.h"
#include "model/random.h"
#include "policy/blob_export.h"
#include "policy/runtime_policy.h"
#include "ppo/checkpoint_meta.h"
#include "ppo/planner_teacher.h"
#include "ppo/rollout_storage.h"
#include "safetensors/safetensors.h"
#include "sim/batched_env.h"
#include "sim/map_presets.h"
#include "sim/observation_layout.h"
#include "sim/thread_pool.h"

namespace dtppo::ddpg {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

template <class V>
bool all_finite(const V& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

std::uint64_t hash_floats(std::uint64_t h, const trainer::AVec<float>& v) {
  return formats::fnv1a64(h, v.data(), v.size() * sizeof(float));
}

// torch.optim.Adam's defaults (CleanRL's DDPG passes only the learning rate).
trainer::AdamConfig adam_config(double lr) {
  trainer::AdamConfig c;
  c.lr = lr;
  c.eps = 1e-8;
  return c;
}

}  // namespace

void validate(const DdpgDef& d) {
  if (d.buffer_size <= 0) throw std::invalid_argument("maddpg.buffer_size must be positive");
  if (d.batch_envs <= 0) throw std::invalid_argument("maddpg.batch_envs must be positive");
  if (!(d.lr_actor > 0) || !(d.lr_critic > 0))
    throw std::invalid_argument("maddpg.lr_actor and lr_critic must be positive");
  if (!(d.tau > 0 && d.tau <= 1)) throw std::invalid_argument("maddpg.tau must be in (0, 1]");
  if (!(d.noise_start >= 0 && d.noise_end >= 0 && std::isfinite(d.noise_start) && std::isfinite(d.noise_end)))
    throw std::invalid_argument("maddpg.noise_start and noise_end must be finite and >= 0");
  if (!(d.noise_decay > 0 && d.noise_decay <= 1))
    throw std::invalid_argument("maddpg.noise_decay must be in (0, 1]");
  if (d.warmup_steps < 0) throw std::invalid_argument("maddpg.warmup_steps must be >= 0");
  if (d.grad_steps_per_env_step < 0)
    throw std::invalid_argument("maddpg.grad_steps_per_env_step must be >= 0");
  if (d.policy_every <= 0) throw std::invalid_argument("maddpg.policy_every must be positive");
  if (!(d.max_grad_norm > 0)) throw std::invalid_argument("maddpg.max_grad_norm must be positive");
  if (!(d.action_reg >= 0)) throw std::invalid_argument("maddpg.action_reg must be >= 0");
  if (d.critic_hidden <= 0 || d.critic_hidden > 4096)
    throw std::invalid_argument("maddpg.critic_hidden must be in [1, 4096]");
  if (!(d.imitation_coef >= 0 && std::isfinite(d.imitation_coef)))
    throw std::invalid_argument("maddpg.imitation_coef must be finite and >= 0");
  if (!(d.policy_head_gain > 0 && d.policy_head_gain < 100))
    throw std::invalid_argument("maddpg.policy_head_gain must be in (0, 100)");
  if (d.recurrent) {
    if (d.chunk_len < 1 || d.chunk_len > 1000)
      throw std::invalid_argument("mardpg.chunk_len must be in [1, 1000]");
    if (d.burn_in < 0 || d.burn_in > 1000) throw std::invalid_argument("mardpg.burn_in must be in [0, 1000]");
    if (d.batch_chunks < 1 || d.batch_chunks > 4096)
      throw std::invalid_argument("mardpg.batch_chunks must be in [1, 4096]");
    if (d.grad_every < 1 || d.grad_every > 100000)
      throw std::invalid_argument("mardpg.grad_every must be in [1, 100000]");
    if (d.rcritic_hidden < 1 || d.rcritic_hidden > 4096)
      throw std::invalid_argument("mardpg.critic_hidden must be in [1, 4096]");
  }
}

struct DdpgTrainer::Impl {
  sim::ThreadPool pool;
  sim::BatchedEnv env;
  ppo::FeatureLayout layout;
  JointLayout joint;
  CriticShape cs;
  RCriticShape rcs;  // MARDPG
  trainer::Workspace<float> ws;
  trainer::Batch<float> batch;
  trainer::Outputs<float> out;
  CriticCache<float> cc;
  std::unique_ptr<ppo::PlannerTeacher> teacher;
  int row_floats = 0;
  // Scratch of a gradient step.
  std::vector<long> idx;
  std::vector<std::pair<long, int>> egos;  // (transition, ego drone)
  trainer::AVec<float> x, x_next, y, q, dq, dx, tgt_act, dmu, teacher_s, scratch_q;
  std::vector<std::uint8_t> has_teacher_s;
  // MARDPG: the behaviour policy (the actor as of the update's start, through the runtime), the envs'
  // episode links, and the recurrent critic's caches and scratch.
  std::unique_ptr<policy::RuntimePolicy> pol;
  std::vector<std::int64_t> last_serial;
  std::vector<int> ep_step;
  RCriticCache<float> rc_burn, rc_seq, rc_tburn, rc_tseq, rc_branch;
  trainer::AVec<float> xb, xs, xn, gb, gt, vq, vdq, vy;
  std::vector<std::uint8_t> vb, vs, vmask;

  Impl(const ppo::TrainDef& d, const DdpgDef& g, const std::vector<sim::MapDef>& maps)
      : pool(d.threads), env(d.sim, maps, /*auto_reset=*/true), ws(d.threads) {
    std::vector<std::uint64_t> streams;
    for (int b = 0; b < env.num_envs(); ++b) streams.push_back(static_cast<std::uint64_t>(b));
    env.set_stream_ids(std::move(streams));
    layout.obs_dim = env.obs_dim();
    layout.n_agents = 1 + sim::kNeighbours;
    joint.drones = d.map_base.drones;
    joint.obs_dim = env.obs_dim();
    joint.act_dim = d.model.act_dim;
    joint.flown = d.sim.flight.action_mapping == sim::ActionMapping::PerAxis ? 3 : d.model.act_dim;
    cs.in = joint.in();
    cs.hidden = g.critic_hidden;
    rcs.in = joint.in();
    rcs.hidden = g.rcritic_hidden;
    const int na = d.model.n_agents();
    row_floats = na * (d.model.feat_dim() + d.model.act_dim + 2);
    if (g.imitation_coef > 0 && d.ppo.teacher_field)
      teacher = std::make_unique<ppo::PlannerTeacher>(
          ppo::PlannerTeacher::goal_field(sim::DefaultPlannerDef(), env));
    else if (g.imitation_coef > 0)
      teacher = d.ppo.teacher_dodge
                    ? std::make_unique<ppo::PlannerTeacher>(ppo::teacher_def(), env)
                    : std::make_unique<ppo::PlannerTeacher>(sim::DefaultPlannerDef(), env, 0.5, 12,
                                                            sim::YieldRule::ArrivedOnly);
  }
};

namespace {

// A replay row (feat, act_prev, rew_prev, exists: the model's per-step layout) from a sim feature row.
void pack_row(const ppo::FeatureLayout& l, const trainer::ModelConfig& m, const double* features,
              float* out) {
  ppo::StepRow r;
  ppo::features_to_row(l, features, 0, r);
  float* o = out;
  o = std::copy(r.feat.begin(), r.feat.end(), o);
  for (int k = 0; k < m.n_agents(); ++k)
    for (int j = 0; j < m.act_dim; ++j) *o++ = j < 4 ? r.act_prev[static_cast<std::size_t>(k * 4 + j)] : 0.0f;
  o = std::copy(r.rew_prev.begin(), r.rew_prev.end(), o);
  std::copy(r.exists.begin(), r.exists.end(), o);
}

// One-step segments (the mlp encoder reads a sample's own step): one per row.
void rows_to_batch(const trainer::ModelConfig& m, const std::vector<const float*>& rows,
                   trainer::Batch<float>& b) {
  const int na = m.n_agents(), fd = m.feat_dim(), A = m.act_dim;
  const int n = static_cast<int>(rows.size());
  b.n_steps = n;
  b.seg_offsets.resize(static_cast<std::size_t>(n) + 1);
  b.ep_step.assign(static_cast<std::size_t>(n), 0);
  b.samples.resize(static_cast<std::size_t>(n));
  b.feat.resize(static_cast<std::size_t>(n) * na * fd);
  b.act_prev.resize(static_cast<std::size_t>(n) * na * A);
  b.rew_prev.resize(static_cast<std::size_t>(n) * na);
  b.exists.resize(static_cast<std::size_t>(n) * na);
  for (int i = 0; i < n; ++i) {
    b.seg_offsets[static_cast<std::size_t>(i)] = i;
    b.samples[static_cast<std::size_t>(i)] = i;
    const float* r = rows[static_cast<std::size_t>(i)];
    std::copy_n(r, na * fd, b.feat.data() + static_cast<std::size_t>(i) * na * fd);
    r += na * fd;
    std::copy_n(r, na * A, b.act_prev.data() + static_cast<std::size_t>(i) * na * A);
    r += na * A;
    std::copy_n(r, na, b.rew_prev.data() + static_cast<std::size_t>(i) * na);
    r += na;
    std::copy_n(r, na, b.exists.data() + static_cast<std::size_t>(i) * na);
    b.exists[static_cast<std::size_t>(i) * na] = 1.0f;  // the deciding drone itself
  }
  b.seg_offsets[static_cast<std::size_t>(n)] = n;
}

std::vector<sim::MapDef> make_maps(const ppo::TrainDef& d) {
  std::vector<sim::MapDef> maps;
  for (const auto& name : d.maps) maps.push_back(sim::preset_map(name, d.map_base));
  return maps;
}

}  // namespace

DdpgTrainer::DdpgTrainer(ppo::TrainDef def, DdpgDef ddpg)
    : def_(std::move(def)),
      ddpg_(ddpg),
      norm_stats_(def_.model.feat_dim()),
      rng_state_(def_.seed * 0x2545F4914F6CDD1Dull + 7) {
  ppo::validate(def_);
  validate(ddpg_);
  if (!ddpg_.recurrent && def_.model.encoder != trainer::Encoder::Mlp)
    throw std::invalid_argument(
        "algo maddpg needs model.encoder: mlp (its actor reads one step; algo mardpg trains the recurrent "
        "gru_temporal actor)");
  if (ddpg_.recurrent && def_.model.encoder != trainer::Encoder::GruTemporal)
    throw std::invalid_argument(
        "algo mardpg needs model.encoder: gru_temporal (its recurrent actor; algo maddpg trains the mlp "
        "actor)");
  actor_ = std::make_unique<trainer::Model<float>>(def_.model);
  actor_->init(def_.seed);
  if (ddpg_.policy_head_gain != 0.01) {  // the model's init gives the actor's output layer gain 0.01
    float* w2 = actor_->param("actor.w2");
    const std::size_t n =
        static_cast<std::size_t>(def_.model.act_dim) * static_cast<std::size_t>(def_.model.head_hidden);
    for (std::size_t k = 0; k < n; ++k) w2[k] = static_cast<float>(w2[k] * (ddpg_.policy_head_gain / 0.01));
  }
  actor_target_ = std::make_unique<trainer::Model<float>>(def_.model);
  actor_target_->params = actor_->params;
  actor_target_->norm_mean = actor_->norm_mean;
  actor_target_->norm_var = actor_->norm_var;
  actor_opt_.reset(actor_->params.size());
  impl_ = std::make_unique<Impl>(def_, ddpg_, make_maps(def_));
  for (int b = 0; b < impl_->env.num_envs(); ++b)
    if (impl_->env.drones(b) != def_.map_base.drones)
      throw std::logic_error("DdpgTrainer: a map does not have sim.drones drones");
  if (ddpg_.recurrent) {
    critic_.assign(impl_->rcs.total(), 0.0f);
    init_rcritic(impl_->rcs, def_.seed + 1, critic_.data());
  } else {
    critic_.assign(impl_->cs.total(), 0.0f);
    init_critic(impl_->cs, def_.seed + 1, critic_.data());
  }
  critic_target_ = critic_;
  critic_grad_.assign(critic_.size(), 0.0f);
  critic_opt_.reset(critic_.size());
  const long cap = std::max(1L, ddpg_.buffer_size / def_.map_base.drones);
  replay_ = std::make_unique<ReplayBuffer>(cap, def_.map_base.drones, impl_->row_floats, def_.model.act_dim);
}

DdpgTrainer::~DdpgTrainer() = default;

double DdpgTrainer::replay_bytes(const ppo::TrainDef& def, const DdpgDef& ddpg) {
  const trainer::ModelConfig& m = def.model;
  const double row = m.n_agents() * (m.feat_dim() + m.act_dim + 2);
  const double per_drone =
      4.0 * (2 * row + 2 * m.act_dim + 3 + 1) + 1;  // rows, actions, teacher, goal, reward; flags
  const long joint = std::max(1L, ddpg.buffer_size / std::max(1, def.map_base.drones));
  return static_cast<double>(joint) * def.map_base.drones * per_drone;
}

DdpgStats DdpgTrainer::run_update() {
  const auto t_start = Clock::now();
  Impl& I = *impl_;
  sim::BatchedEnv& env = I.env;
  DdpgStats out;
  ppo::UpdateStats& st = out.base;
  st.pred_loss = st.entropy = st.approx_kl = st.clip_fraction = st.explained_variance = st.rollout_mu_gap =
      kNaN;
  const trainer::ModelConfig& mc = def_.model;
  const int T = def_.ppo.rollout_steps > 0 ? def_.ppo.rollout_steps : def_.sim.max_decision_steps();
  const int E = env.total_drones(), A = mc.act_dim, F = env.feature_dim(), N = def_.map_base.drones;
  const int R = I.row_floats;
  // Exploration noise: linear from noise_start to noise_end over noise_decay of the run.
  const double frac = std::min(
      1.0, static_cast<double>(update_) / (ddpg_.noise_decay * static_cast<double>(def_.total_updates)));
  const double noise = ddpg_.noise_start + (ddpg_.noise_end - ddpg_.noise_start) * frac;
  out.noise = noise;
  st.lr = ddpg_.lr_actor;
  st.imitation_coef = I.teacher ? ddpg_.imitation_coef : 0.0;

  auto t0 = Clock::now();
  env.reset(&I.pool);
  if (I.teacher)
    for (int b = 0; b < env.num_envs(); ++b) I.teacher->reset(b);
  st.seconds_sim += seconds_since(t0);
  if (ddpg_.recurrent) {
    // MARDPG's behaviour policy: the actor as of this update's start, flown through the runtime (which
    // keeps each drone's window), as R2D2's actors fly a periodically synced copy of the learner's
    // network. An update that is all warm-up needs none.
    I.pol.reset();
    if (env_steps_ + static_cast<long>(T) * E > ddpg_.warmup_steps) {
      policy::BundleDef bundle;
      bundle.decision_hz = def_.sim.flight.rates.decision_hz;
      bundle.speed_limit = def_.sim.flight.speed_limit;
      bundle.action_mapping = static_cast<std::uint32_t>(def_.sim.flight.action_mapping);
      bundle.action_clip = 1e30;  // the unclipped mean: the noise is added before the clip
      I.pol = std::make_unique<policy::RuntimePolicy>(policy::export_blob(*actor_, bundle), E,
                                                      static_cast<std::uint32_t>(env.obs_dim()),
                                                      bundle.decision_hz);
      for (int e = 0; e < E; ++e) I.pol->reset(e);
    }
  }
  I.last_serial.assign(static_cast<std::size_t>(env.num_envs()), -1);
  I.ep_step.assign(static_cast<std::size_t>(env.num_envs()), 0);
  std::vector<float> rows(static_cast<std::size_t>(E) * static_cast<std::size_t>(R));
  std::vector<float> goals(static_cast<std::size_t>(E) * 3);
  std::vector<std::uint8_t> active(static_cast<std::size_t>(E));
  std::vector<double> act(static_cast<std::size_t>(E) * 4, 0.0),
      teacher_act(static_cast<std::size_t>(E) * 4, 0.0);
  std::vector<unsigned char> teacher_has(static_cast<std::size_t>(E), 0);
  std::vector<const float*> batch_rows;
  std::vector<int> batch_drones;
  std::vector<double> norm_rows;  // this update's present agents' features, for the normaliser
  double sum_reward = 0, sum_success = 0, sum_trans = 0, sum_col = 0, sum_free = 0, sum_cf = 0, sum_crash = 0;
  double actor_steps = 0, critic_steps = 0, labelled = 0, teacher_speed = 0, flying = 0;
  const int fd = mc.feat_dim(), na = mc.n_agents(), od = mc.obs_dim;

  for (int t = 0; t < T; ++t) {
    // The drones' inputs before the step.
    for (int b = 0; b < env.num_envs(); ++b)
      for (int i = 0; i < env.drones(b); ++i) {
        const int e = env.drone_offset(b) + i;
        pack_row(I.layout, mc, env.features() + static_cast<std::size_t>(e) * F,
                 rows.data() + static_cast<std::size_t>(e) * R);
        active[static_cast<std::size_t>(e)] = env.data(b).drones[static_cast<std::size_t>(i)].active ? 1 : 0;
        const auto& g = env.data(b).goals[static_cast<std::size_t>(i)];
        for (int c = 0; c < 3; ++c) goals[static_cast<std::size_t>(3 * e + c)] = static_cast<float>(g[c]);
        const float* r = rows.data() + static_cast<std::size_t>(e) * R;
        const float* ex = r + na * (fd + A + 1);
        for (int k = 0; k < na; ++k) {
          if (ex[k] == 0.0f) continue;
          for (int j = 0; j < fd; ++j)
            norm_rows.push_back(k == 0 && j >= od ? std::nan("") : static_cast<double>(r[k * fd + j]));
        }
      }
    const bool warm = env_steps_ < ddpg_.warmup_steps;
    if (warm) out.warmup = true;
    // Actions: uniform during warm-up (CleanRL), else the actor's mean plus Gaussian noise, clipped.
    t0 = Clock::now();
    std::vector<float> mu(static_cast<std::size_t>(E) * static_cast<std::size_t>(A), 0.0f);
    if (I.pol) {  // MARDPG: every drone's runtime context steps every step, so its window stays whole
      std::vector<float> mu4(static_cast<std::size_t>(E) * 4, 0.0f);
      auto policy_task = [&](int b) {
        for (int i = 0; i < env.drones(b); ++i) {
          const int e = env.drone_offset(b) + i;
          I.pol->step(e, env.features() + static_cast<std::size_t>(e) * F, mu4.data() + 4 * e);
        }
      };
      I.pool.parallel_for(env.num_envs(), policy_task);
      if (!warm)
        for (int e = 0; e < E; ++e)
          for (int j = 0; j < std::min(A, 4); ++j)
            mu[static_cast<std::size_t>(e * A + j)] = mu4[static_cast<std::size_t>(4 * e + j)];
    } else if (!warm) {
      batch_rows.clear();
      batch_drones.clear();
      for (int e = 0; e < E; ++e)
        if (active[static_cast<std::size_t>(e)]) {
          batch_rows.push_back(rows.data() + static_cast<std::size_t>(e) * R);
          batch_drones.push_back(e);
        }
      if (!batch_rows.empty()) {
        rows_to_batch(mc, batch_rows, I.batch);
        actor_->forward(I.batch, I.ws, I.out);
        for (std::size_t s = 0; s < batch_drones.size(); ++s)
          std::copy_n(I.out.mu.data() + s * static_cast<std::size_t>(A), A,
                      mu.data() + static_cast<std::size_t>(batch_drones[s]) * static_cast<std::size_t>(A));
      }
    }
    for (int e = 0; e < E; ++e)
      for (int j = 0; j < A; ++j) {
        const double z =
            warm ? 2.0 * trainer::next_uniform(rng_state_) - 1.0 : trainer::next_normal(rng_state_);
        const double a = warm ? z : mu[static_cast<std::size_t>(e * A + j)] + noise * z;
        if (j < 4) act[static_cast<std::size_t>(4 * e + j)] = std::clamp(a, -1.0, 1.0);
      }
    st.seconds_policy += seconds_since(t0);
    if (I.teacher) {
      t0 = Clock::now();
      auto label_task = [&](int b) {
        const int o = env.drone_offset(b);
        I.teacher->label(b, env.model(b), env.data(b), teacher_act.data() + 4 * o, teacher_has.data() + o);
      };
      I.pool.parallel_for(env.num_envs(), label_task);
      for (int e = 0; e < E; ++e)
        if (active[static_cast<std::size_t>(e)]) {
          ++flying;
          if (teacher_has[static_cast<std::size_t>(e)]) {
            ++labelled;
            teacher_speed += std::sqrt(teacher_act[4 * e] * teacher_act[4 * e] +
                                       teacher_act[4 * e + 1] * teacher_act[4 * e + 1] +
                                       teacher_act[4 * e + 2] * teacher_act[4 * e + 2]);
          }
        }
      st.seconds_teacher += seconds_since(t0);
    }
    t0 = Clock::now();
    env.step(act.data(), &I.pool);
    st.seconds_sim += seconds_since(t0);
    // Store each env's joint transition.
    for (int b = 0; b < env.num_envs(); ++b) {
      const int o = env.drone_offset(b);
      bool any = false;
      for (int i = 0; i < N; ++i) any = any || active[static_cast<std::size_t>(o + i)];
      const bool ended = env.episode_ended(b);
      if (any) {
        const long k =
            replay_->add(I.last_serial[static_cast<std::size_t>(b)], I.ep_step[static_cast<std::size_t>(b)]);
        I.last_serial[static_cast<std::size_t>(b)] = replay_->serial(k);
        const double* next = ended ? env.final_features() : env.features();
        for (int i = 0; i < N; ++i) {
          const int e = o + i;
          std::copy_n(rows.data() + static_cast<std::size_t>(e) * R, R, replay_->row(k, i));
          pack_row(I.layout, mc, next + static_cast<std::size_t>(e) * F, replay_->next_row(k, i));
          for (int j = 0; j < A; ++j)
            replay_->action(k, i)[j] =
                j < 4 ? static_cast<float>(act[static_cast<std::size_t>(4 * e + j)]) : 0.0f;
          for (int j = 0; j < A; ++j)
            replay_->teacher(k, i)[j] =
                j < 4 ? static_cast<float>(teacher_act[static_cast<std::size_t>(4 * e + j)]) : 0.0f;
          std::copy_n(goals.data() + 3 * e, 3, replay_->goal(k, i));
          replay_->reward(k, i) = static_cast<float>(env.rewards()[e]);
          const bool act_i = active[static_cast<std::size_t>(e)] != 0, term = env.terminated()[e] != 0;
          std::uint8_t f = 0;
          if (act_i) f |= kActive;
          if (act_i && term) f |= kTerminated;
          if (act_i && !term) f |= kNextActive;
          if (I.teacher && teacher_has[static_cast<std::size_t>(e)]) f |= kHasTeacher;
          replay_->flags(k, i) = f;
        }
      }
      if (ended) {
        const auto& m = env.episode_metrics(b);
        ++st.episodes;
        sum_reward += m.mean_reward;
        sum_success += m.success_rate;
        sum_cf += m.collision_free_success_rate;
        sum_crash += m.crash_rate;
        sum_trans += m.mean_r_trans;
        sum_col += m.mean_abs_r_col;
        sum_free += m.mean_r_free;
        if (I.teacher) I.teacher->reset(b);
        if (I.pol)
          for (int i = 0; i < env.drones(b); ++i) I.pol->reset(env.drone_offset(b) + i);
        I.last_serial[static_cast<std::size_t>(b)] = -1;
        I.ep_step[static_cast<std::size_t>(b)] = 0;
      } else {
        ++I.ep_step[static_cast<std::size_t>(b)];
      }
    }
    env_steps_ += E;
    if (env_steps_ >= ddpg_.warmup_steps && replay_->size() > 0) {
      if (ddpg_.recurrent) {
        if ((env_steps_ / E) % ddpg_.grad_every == 0) {
          grad_step_recurrent(out, actor_steps);
          ++critic_steps;
        }
      } else {
        for (int g = 0; g < ddpg_.grad_steps_per_env_step; ++g) {
          grad_step(out, actor_steps);
          ++critic_steps;
        }
      }
    }
  }

  // Observation normaliser: merge this update's present agents (the self agent's relative entries are 0
  // by definition and left out), as the PPO trainer does.
  {
    const std::size_t n_rows = norm_rows.size() / static_cast<std::size_t>(fd);
    const ppo::ColumnMoments bm = ppo::column_moments(norm_rows, fd);
    if (n_rows > 0) {
      norm_stats_.merge(bm.mean, bm.var, bm.count[0]);
      norm_stats_.store_float(actor_->norm_mean, actor_->norm_var);
      actor_target_->norm_mean = actor_->norm_mean;
      actor_target_->norm_var = actor_->norm_var;
    }
  }
  if (!all_finite(actor_->params) || !all_finite(critic_))
    throw ppo::NonFiniteError("parameters became non-finite at update " + std::to_string(update_ + 1));

  ++update_;
  st.update = update_;
  st.env_steps = env_steps_;
  if (st.episodes > 0) {
    st.mean_reward = sum_reward / st.episodes;
    st.success_rate = sum_success / st.episodes;
    st.cf_success_rate = sum_cf / st.episodes;
    st.crash_rate = sum_crash / st.episodes;
    st.r_trans = sum_trans / st.episodes;
    st.abs_r_col = sum_col / st.episodes;
    st.r_free = sum_free / st.episodes;
  }
  if (critic_steps > 0) {
    st.critic_loss /= critic_steps;
    st.grad_norm /= critic_steps;
  } else {
    st.critic_loss = st.grad_norm = kNaN;
  }
  if (actor_steps > 0) {
    st.actor_loss /= actor_steps;
    st.imitation_loss /= actor_steps;
    out.q_mean /= actor_steps;
  } else {
    st.actor_loss = st.imitation_loss = out.q_mean = kNaN;
  }
  st.imitation_labelled = flying > 0 ? labelled / flying : 0;
  st.teacher_speed = labelled > 0 ? teacher_speed / labelled : 0;
  out.replay_size = replay_->size() * N;
  out.grad_steps = grad_steps_;
  st.seconds_total = seconds_since(t_start);
  return out;
}

ActorLossTerms DdpgTrainer::actor_terms() const {
  ActorLossTerms t;
  t.act_dim = def_.model.act_dim;
  t.flown = impl_->joint.flown;
  t.ego_action = impl_->joint.ego_action();
  t.action_reg = ddpg_.action_reg;
  t.imitation_coef = impl_->teacher ? ddpg_.imitation_coef : 0.0;
  return t;
}

// The critic's step once its gradient is in critic_grad_: clip, Adam, statistics. Whether an actor step
// follows (every policy_every-th critic step).
bool DdpgTrainer::critic_step(ppo::UpdateStats& st, double closs) {
  if (!std::isfinite(closs))
    throw ppo::NonFiniteError("critic loss is " + std::to_string(closs) + " at update " +
                              std::to_string(update_ + 1));
  const auto t0 = Clock::now();
  const double cnorm = trainer::clip_grad_norm(critic_grad_.data(), critic_grad_.size(), ddpg_.max_grad_norm);
  trainer::adam_step(critic_.data(), critic_grad_.data(), critic_opt_, adam_config(ddpg_.lr_critic),
                     ddpg_.lr_critic);
  st.seconds_optim += seconds_since(t0);
  st.critic_loss += closs;
  st.grad_norm += cnorm;
  ++grad_steps_;
  return grad_steps_ % ddpg_.policy_every == 0;
}

// The actor's step after its loss (dL/dmu of the n samples of the last actor forward, on impl_->batch):
// the model's backward, clip, Adam, then both Polyak updates and the statistics. t0: when the actor
// loss's work began (backward time).
void DdpgTrainer::actor_step(DdpgStats& out, const ActorLossResult& r, int n, Clock::time_point t0,
                             double& actor_steps) {
  Impl& I = *impl_;
  ppo::UpdateStats& st = out.base;
  const int A = def_.model.act_dim;
  if (!std::isfinite(r.loss))
    throw ppo::NonFiniteError("actor loss is " + std::to_string(r.loss) + " at update " +
                              std::to_string(update_ + 1));
  trainer::OutputGrads<float> d;
  d.dmu.assign(I.dmu.begin(), I.dmu.begin() + static_cast<long>(n) * A);
  actor_->zero_grad();
  actor_->backward(I.batch, I.ws, d);
  st.seconds_backward += seconds_since(t0);
  t0 = Clock::now();
  trainer::clip_grad_norm(actor_->grads.data(), actor_->grads.size(), ddpg_.max_grad_norm);
  trainer::adam_step(actor_->params.data(), actor_->grads.data(), actor_opt_, adam_config(ddpg_.lr_actor),
                     ddpg_.lr_actor);
  polyak_update(actor_target_->params.data(), actor_->params.data(), actor_->params.size(), ddpg_.tau);
  polyak_update(critic_target_.data(), critic_.data(), critic_.size(), ddpg_.tau);
  st.seconds_optim += seconds_since(t0);
  st.actor_loss += r.loss;
  st.imitation_loss += r.imitation_loss;
  out.q_mean += r.q_mean;
  ++actor_steps;
}

void DdpgTrainer::grad_step(DdpgStats& out, double& actor_steps) {
  Impl& I = *impl_;
  ppo::UpdateStats& st = out.base;
  const trainer::ModelConfig& mc = def_.model;
  const JointLayout& L = I.joint;
  const int N = L.drones, A = mc.act_dim, in = L.in();
  const CriticShape& cs = I.cs;
  replay_->sample(rng_state_, ddpg_.batch_envs, I.idx);
  const int B = static_cast<int>(I.idx.size());
  I.egos.clear();
  for (int b = 0; b < B; ++b)
    for (int i = 0; i < N; ++i)
      if (replay_->flags(I.idx[static_cast<std::size_t>(b)], i) & kActive) I.egos.emplace_back(b, i);
  const int S = static_cast<int>(I.egos.size());
  if (S == 0) return;
  auto t0 = Clock::now();

  // Target actions a'_j = clip(mu'(o'_j)) of the drones still flying after the step.
  std::vector<const float*> rows;
  std::vector<int> where;
  for (int b = 0; b < B; ++b)
    for (int j = 0; j < N; ++j)
      if (replay_->flags(I.idx[static_cast<std::size_t>(b)], j) & kNextActive) {
        rows.push_back(replay_->next_row(I.idx[static_cast<std::size_t>(b)], j));
        where.push_back(b * N + j);
      }
  trainer::grow(I.tgt_act, static_cast<std::size_t>(B) * N * A);
  std::fill(I.tgt_act.begin(), I.tgt_act.begin() + static_cast<long>(B) * N * A, 0.0f);
  if (!rows.empty()) {
    rows_to_batch(mc, rows, I.batch);
    actor_target_->forward(I.batch, I.ws, I.out);
    for (std::size_t s = 0; s < where.size(); ++s)
      for (int c = 0; c < A; ++c)
        I.tgt_act[static_cast<std::size_t>(where[s]) * A + c] =
            std::clamp(I.out.mu[s * static_cast<std::size_t>(A) + c], -1.0f, 1.0f);
  }
  // Joint inputs of the egos: after the step (target) and before it (with the stored actions).
  trainer::grow(I.x, static_cast<std::size_t>(S) * in);
  trainer::grow(I.x_next, static_cast<std::size_t>(S) * in);
  trainer::grow(I.y, static_cast<std::size_t>(S));
  std::vector<const float*> obs(static_cast<std::size_t>(N)), nobs(static_cast<std::size_t>(N));
  std::vector<std::uint8_t> ex(static_cast<std::size_t>(N)), nex(static_cast<std::size_t>(N));
  std::vector<float> g(static_cast<std::size_t>(N) * 3), a(static_cast<std::size_t>(N) * A);
  const float* nm = actor_->norm_mean.data();
  const float* nv = actor_->norm_var.data();
  for (int s = 0; s < S; ++s) {
    const int b = I.egos[static_cast<std::size_t>(s)].first, ego = I.egos[static_cast<std::size_t>(s)].second;
    const long k = I.idx[static_cast<std::size_t>(b)];
    for (int j = 0; j < N; ++j) {
      obs[static_cast<std::size_t>(j)] = replay_->row(k, j);  // slot 0 of the row starts with o
      nobs[static_cast<std::size_t>(j)] = replay_->next_row(k, j);
      ex[static_cast<std::size_t>(j)] = (replay_->flags(k, j) & kActive) ? 1 : 0;
      nex[static_cast<std::size_t>(j)] = (replay_->flags(k, j) & kNextActive) ? 1 : 0;
      std::copy_n(replay_->goal(k, j), 3, g.data() + 3 * j);
      std::copy_n(replay_->action(k, j), A, a.data() + static_cast<std::size_t>(j) * A);
    }
    joint_input(L, nm, nv, ego, obs.data(), g.data(), ex.data(), a.data(),
                I.x.data() + static_cast<std::size_t>(s) * in);
    joint_input(L, nm, nv, ego, nobs.data(), g.data(), nex.data(),
                I.tgt_act.data() + static_cast<std::size_t>(b) * N * A,
                I.x_next.data() + static_cast<std::size_t>(s) * in);
  }
  // y = r + gamma (1 - terminated) Q'(x', a'): a time-limit truncation bootstraps (CleanRL's
  // final_observation handling).
  trainer::grow(I.scratch_q, static_cast<std::size_t>(S));
  critic_forward(cs, critic_target_.data(), I.x_next.data(), S, I.cc, I.scratch_q.data());
  for (int s = 0; s < S; ++s) {
    const int b = I.egos[static_cast<std::size_t>(s)].first, ego = I.egos[static_cast<std::size_t>(s)].second;
    const long k = I.idx[static_cast<std::size_t>(b)];
    const bool term = (replay_->flags(k, ego) & kTerminated) != 0;
    I.y[static_cast<std::size_t>(s)] =
        replay_->reward(k, ego) +
        (term ? 0.0f : static_cast<float>(def_.ppo.gamma) * I.scratch_q[static_cast<std::size_t>(s)]);
  }
  st.seconds_forward += seconds_since(t0);

  // Critic step.
  t0 = Clock::now();
  std::fill(critic_grad_.begin(), critic_grad_.end(), 0.0f);
  const double closs =
      critic_td_loss(cs, critic_.data(), I.cc, I.x.data(), I.y.data(), S, I.q, I.dq, critic_grad_.data());
  st.seconds_backward += seconds_since(t0);
  if (!critic_step(st, closs)) return;

  // Actor step: maximise Q of the ego's own action (the others' stay as stored: MADDPG's p_train).
  t0 = Clock::now();
  rows.clear();
  for (const auto& [b, ego] : I.egos) rows.push_back(replay_->row(I.idx[static_cast<std::size_t>(b)], ego));
  rows_to_batch(mc, rows, I.batch);
  actor_->forward(I.batch, I.ws, I.out);
  st.seconds_forward += seconds_since(t0);
  t0 = Clock::now();
  trainer::grow(I.dmu, static_cast<std::size_t>(S) * A);
  trainer::grow(I.teacher_s, static_cast<std::size_t>(S) * A);
  I.has_teacher_s.assign(static_cast<std::size_t>(S), 0);
  for (int s = 0; s < S; ++s) {
    const int b = I.egos[static_cast<std::size_t>(s)].first, ego = I.egos[static_cast<std::size_t>(s)].second;
    const long k = I.idx[static_cast<std::size_t>(b)];
    std::copy_n(replay_->teacher(k, ego), A, I.teacher_s.data() + static_cast<std::size_t>(s) * A);
    I.has_teacher_s[static_cast<std::size_t>(s)] = (replay_->flags(k, ego) & kHasTeacher) ? 1 : 0;
  }
  const ActorLossTerms terms = actor_terms();
  const ActorLossResult r = actor_loss(cs, critic_.data(), I.cc, terms, I.out.mu.data(), I.x.data(), S,
                                       I.teacher ? I.teacher_s.data() : nullptr,
                                       I.teacher ? I.has_teacher_s.data() : nullptr, I.q, I.dx, I.dmu.data());
  actor_step(out, r, S, t0, actor_steps);
}

// ---- MARDPG: episode chunks, the recurrent critic, truncated BPTT
// ------------------------------------------

namespace {

// Appends one segment of replay rows (the model's per-step layout) with their episode step indices.
void append_segment(const trainer::ModelConfig& m, const std::vector<const float*>& rows,
                    const std::vector<int>& ep_steps, trainer::Batch<float>& b) {
  const int na = m.n_agents(), fd = m.feat_dim(), A = m.act_dim;
  const std::size_t n0 = static_cast<std::size_t>(b.n_steps);
  const std::size_t n = rows.size();
  b.feat.resize((n0 + n) * static_cast<std::size_t>(na * fd));
  b.act_prev.resize((n0 + n) * static_cast<std::size_t>(na * A));
  b.rew_prev.resize((n0 + n) * static_cast<std::size_t>(na));
  b.exists.resize((n0 + n) * static_cast<std::size_t>(na));
  for (std::size_t i = 0; i < n; ++i) {
    const std::size_t r0 = n0 + i;
    const float* r = rows[i];
    std::copy_n(r, na * fd, b.feat.data() + r0 * static_cast<std::size_t>(na * fd));
    r += na * fd;
    std::copy_n(r, na * A, b.act_prev.data() + r0 * static_cast<std::size_t>(na * A));
    r += na * A;
    std::copy_n(r, na, b.rew_prev.data() + r0 * static_cast<std::size_t>(na));
    r += na;
    std::copy_n(r, na, b.exists.data() + r0 * static_cast<std::size_t>(na));
    b.exists[r0 * static_cast<std::size_t>(na)] = 1.0f;  // the deciding drone itself
    b.ep_step.push_back(ep_steps[i]);
  }
  b.n_steps += static_cast<int>(n);
  b.seg_offsets.push_back(b.n_steps);
}

}  // namespace

// One MARDPG gradient step (docs/BASELINES.md, "MARDPG"):
//  1. batch_chunks transitions are drawn uniformly; each is the LAST step of its chunk: the up to chunk_len
//     steps of its env's episode ending there, and before them up to max(burn_in, L-1) steps of context
//     (fewer at the episode's start; a chunk never crosses an episode boundary).
//  2. Actor and target actor run on one segment per chunk and drone: the chunk's rows, the L-1 rows before
//     it and the chunk end's next row, so every window is the one the runtime flies with.
//  3. Every drone flying in the chunk is an ego sequence of the recurrent critic: a burn-in run from the
//     zero state over the burn_in steps before the chunk (no gradient), then the chunk (TBPTT over it).
//     Q'_{t+1} is the target critic one step on from its own state after step t, with the target actor's
//     actions at t+1; y_t = r_t + gamma (1 - terminated_t) Q'_{t+1}; the TD loss is over the chunk steps
//     where the ego flies.
//  4. Every policy_every-th step the actor: Q of the critic one step on from its state before step t with
//     the ego's action replaced by the actor's (the others' as stored), through the model's backward; then
//     the Polyak updates.
void DdpgTrainer::grad_step_recurrent(DdpgStats& out, double& actor_steps) {
  Impl& I = *impl_;
  ppo::UpdateStats& st = out.base;
  const trainer::ModelConfig& mc = def_.model;
  const JointLayout& JL = I.joint;
  const RCriticShape& cs = I.rcs;
  const int N = JL.drones, A = mc.act_dim, in = JL.in(), H = cs.hidden;
  const int C = ddpg_.chunk_len, Bn = ddpg_.burn_in, Lw = mc.window;
  const int ctx = std::max(Bn, Lw - 1);
  const std::size_t Hs = static_cast<std::size_t>(H), ins = static_cast<std::size_t>(in);
  auto t0 = Clock::now();
  replay_->sample(rng_state_, ddpg_.batch_chunks, I.idx);
  const int M = static_cast<int>(I.idx.size());
  // 1. The chunks: chain[m] = slots oldest first, the last c[m] of them the chunk.
  std::vector<std::vector<long>> chain(static_cast<std::size_t>(M));
  std::vector<int> clen(static_cast<std::size_t>(M));
  for (int m = 0; m < M; ++m) {
    auto& ch = chain[static_cast<std::size_t>(m)];
    ch.clear();
    for (long k = I.idx[static_cast<std::size_t>(m)]; k >= 0 && static_cast<int>(ch.size()) < C + ctx;
         k = replay_->prev(k))
      ch.push_back(k);
    std::reverse(ch.begin(), ch.end());
    clen[static_cast<std::size_t>(m)] = std::min(C, static_cast<int>(ch.size()));
  }
  // Egos: (chunk, drone) flying at some chunk step.
  struct Ego {
    int m, i;
  };
  std::vector<Ego> egos;
  for (int m = 0; m < M; ++m) {
    const auto& ch = chain[static_cast<std::size_t>(m)];
    const int c0 = static_cast<int>(ch.size()) - clen[static_cast<std::size_t>(m)];
    for (int i = 0; i < N; ++i) {
      bool fly = false;
      for (int q = c0; q < static_cast<int>(ch.size()); ++q)
        fly = fly || (replay_->flags(ch[static_cast<std::size_t>(q)], i) & kActive);
      if (fly) egos.push_back({m, i});
    }
  }
  const int S = static_cast<int>(egos.size());
  if (S == 0) return;

  // 2. Actor segments: per chunk and drone, rows [c0 - (L-1), end) of the chain, then the next row.
  trainer::Batch<float>& bt = I.batch;
  ppo::clear_batch(bt);
  bt.seg_offsets.assign(1, 0);
  // row_of[(m * N + j) * (C + 1) + q]: the batch row of chunk position q (0..c-1) and of the next row (c).
  std::vector<int> row_of(static_cast<std::size_t>(M) * N * (C + 1), -1);
  std::vector<const float*> seg_rows;
  std::vector<int> seg_ep;
  for (int m = 0; m < M; ++m) {
    const auto& ch = chain[static_cast<std::size_t>(m)];
    const int cm = clen[static_cast<std::size_t>(m)], c0 = static_cast<int>(ch.size()) - cm;
    const int a0 = std::max(0, c0 - (Lw - 1));
    for (int j = 0; j < N; ++j) {
      seg_rows.clear();
      seg_ep.clear();
      for (int q = a0; q < static_cast<int>(ch.size()); ++q) {
        if (q >= c0)
          row_of[static_cast<std::size_t>((m * N + j) * (C + 1) + (q - c0))] =
              bt.n_steps + static_cast<int>(seg_rows.size());
        seg_rows.push_back(replay_->row(ch[static_cast<std::size_t>(q)], j));
        seg_ep.push_back(replay_->ep_step(ch[static_cast<std::size_t>(q)]));
      }
      row_of[static_cast<std::size_t>((m * N + j) * (C + 1) + cm)] =
          bt.n_steps + static_cast<int>(seg_rows.size());
      seg_rows.push_back(replay_->next_row(ch.back(), j));
      seg_ep.push_back(replay_->ep_step(ch.back()) + 1);
      append_segment(mc, seg_rows, seg_ep, bt);
    }
  }
  // Target actions a'_j at t+1 of the drones still flying after chunk step t.
  std::vector<int> tgt_sample(static_cast<std::size_t>(M) * N * C, -1);
  for (int m = 0; m < M; ++m) {
    const auto& ch = chain[static_cast<std::size_t>(m)];
    const int cm = clen[static_cast<std::size_t>(m)], c0 = static_cast<int>(ch.size()) - cm;
    for (int j = 0; j < N; ++j)
      for (int q = 0; q < cm; ++q)
        if (replay_->flags(ch[static_cast<std::size_t>(c0 + q)], j) & kNextActive) {
          tgt_sample[static_cast<std::size_t>((m * N + j) * C + q)] = static_cast<int>(bt.samples.size());
          bt.samples.push_back(row_of[static_cast<std::size_t>((m * N + j) * (C + 1) + q + 1)]);
        }
  }
  // The model wants strictly increasing sample rows: they are (segments in order, rows in order).
  trainer::AVec<float> tgt_mu;
  if (!bt.samples.empty()) {
    actor_target_->forward(bt, I.ws, I.out);
    tgt_mu.assign(I.out.mu.begin(), I.out.mu.begin() + static_cast<long>(bt.samples.size()) * A);
  }

  // 3. Joint inputs. Sequences s = egos; the burn-in run has Bn positions, the chunk run C, both aligned to
  // the chunk's end (left padding invalid).
  const float* nm = actor_->norm_mean.data();
  const float* nv = actor_->norm_var.data();
  std::vector<const float*> obs(static_cast<std::size_t>(N));
  std::vector<std::uint8_t> ex(static_cast<std::size_t>(N));
  std::vector<float> g(static_cast<std::size_t>(N) * 3), a(static_cast<std::size_t>(N) * A);
  // x of ego i at slot k (stored actions; next: the step's after-state with the target actions at t+1).
  auto stored_x = [&](long k, int ego, float* x) {
    for (int j = 0; j < N; ++j) {
      obs[static_cast<std::size_t>(j)] = replay_->row(k, j);
      ex[static_cast<std::size_t>(j)] = (replay_->flags(k, j) & kActive) ? 1 : 0;
      std::copy_n(replay_->goal(k, j), 3, g.data() + 3 * j);
      std::copy_n(replay_->action(k, j), A, a.data() + static_cast<std::size_t>(j) * A);
    }
    joint_input(JL, nm, nv, ego, obs.data(), g.data(), ex.data(), a.data(), x);
  };
  const std::size_t nb = static_cast<std::size_t>(Bn) * S, nc = static_cast<std::size_t>(C) * S;
  trainer::grow(I.xb, std::max<std::size_t>(nb, 1) * ins);
  trainer::grow(I.xs, nc * ins);
  trainer::grow(I.xn, nc * ins);
  I.vb.assign(nb, 0);
  I.vs.assign(nc, 0);
  I.vmask.assign(nc, 0);
  trainer::grow(I.vy, nc);
  std::fill(I.xb.begin(), I.xb.begin() + static_cast<long>(nb * ins), 0.0f);
  std::fill(I.xs.begin(), I.xs.begin() + static_cast<long>(nc * ins), 0.0f);
  std::fill(I.xn.begin(), I.xn.begin() + static_cast<long>(nc * ins), 0.0f);
  std::fill(I.vy.begin(), I.vy.begin() + static_cast<long>(nc), 0.0f);
  for (int s = 0; s < S; ++s) {
    const int m = egos[static_cast<std::size_t>(s)].m, ego = egos[static_cast<std::size_t>(s)].i;
    const auto& ch = chain[static_cast<std::size_t>(m)];
    const int cm = clen[static_cast<std::size_t>(m)], c0 = static_cast<int>(ch.size()) - cm;
    for (int p = 0; p < Bn; ++p) {
      const int q = c0 - Bn + p;
      if (q < 0) continue;
      I.vb[static_cast<std::size_t>(p) * S + s] = 1;
      stored_x(ch[static_cast<std::size_t>(q)], ego,
               I.xb.data() + (static_cast<std::size_t>(p) * S + s) * ins);
    }
    for (int p = C - cm; p < C; ++p) {
      const int q = p - (C - cm);  // chunk step
      const long k = ch[static_cast<std::size_t>(c0 + q)];
      const std::size_t r = static_cast<std::size_t>(p) * S + static_cast<std::size_t>(s);
      I.vs[r] = 1;
      stored_x(k, ego, I.xs.data() + r * ins);
      for (int j = 0; j < N; ++j) {
        obs[static_cast<std::size_t>(j)] = replay_->next_row(k, j);
        ex[static_cast<std::size_t>(j)] = (replay_->flags(k, j) & kNextActive) ? 1 : 0;
        std::copy_n(replay_->goal(k, j), 3, g.data() + 3 * j);
        const int ts = tgt_sample[static_cast<std::size_t>((m * N + j) * C + q)];
        for (int c = 0; c < A; ++c)
          a[static_cast<std::size_t>(j * A + c)] =
              ts >= 0 ? std::clamp(tgt_mu[static_cast<std::size_t>(ts) * A + c], -1.0f, 1.0f) : 0.0f;
      }
      joint_input(JL, nm, nv, ego, obs.data(), g.data(), ex.data(), a.data(), I.xn.data() + r * ins);
      const std::uint8_t f = replay_->flags(k, ego);
      I.vmask[r] = (f & kActive) ? 1 : 0;
      I.vy[r] = replay_->reward(k, ego);  // + the bootstrap below
    }
  }
  // Target critic: burn-in and chunk over the stored inputs, then one step on with the target actions.
  trainer::grow(I.vq, nc);
  rcritic_forward(cs, critic_target_.data(), I.xb.data(), I.vb.data(), Bn, S,
                  static_cast<const float*>(nullptr), I.rc_tburn, I.vq.data());
  const float* g_tb = I.rc_tburn.g.data() + nb * Hs;  // the state after the burn-in (row Bn * S)
  rcritic_forward(cs, critic_target_.data(), I.xs.data(), I.vs.data(), C, S, Bn > 0 ? g_tb : nullptr,
                  I.rc_tseq, I.vq.data());
  // One step on from the state after each chunk step (rows S..(C+1)S of rc_tseq.g), all as one run of one
  // step.
  trainer::grow(I.gt, nc * Hs);
  std::copy(I.rc_tseq.g.data() + static_cast<std::size_t>(S) * Hs,
            I.rc_tseq.g.data() + (nc + static_cast<std::size_t>(S)) * Hs, I.gt.data());
  trainer::AVec<float> qn(nc);
  rcritic_forward(cs, critic_target_.data(), I.xn.data(), static_cast<const std::uint8_t*>(nullptr), 1,
                  static_cast<int>(nc), I.gt.data(), I.rc_branch, qn.data());
  for (int s = 0; s < S; ++s) {
    const int m = egos[static_cast<std::size_t>(s)].m, ego = egos[static_cast<std::size_t>(s)].i;
    const auto& ch = chain[static_cast<std::size_t>(m)];
    const int cm = clen[static_cast<std::size_t>(m)], c0 = static_cast<int>(ch.size()) - cm;
    for (int p = C - cm; p < C; ++p) {
      const std::size_t r = static_cast<std::size_t>(p) * S + static_cast<std::size_t>(s);
      const long k = ch[static_cast<std::size_t>(c0 + p - (C - cm))];
      const bool term = (replay_->flags(k, ego) & kTerminated) != 0;
      if (!term) I.vy[r] += static_cast<float>(def_.ppo.gamma) * qn[r];
    }
  }
  st.seconds_forward += seconds_since(t0);

  // Critic step: burn-in from zero (no gradient), then the chunk with TBPTT.
  t0 = Clock::now();
  auto online_runs = [&] {
    rcritic_forward(cs, critic_.data(), I.xb.data(), I.vb.data(), Bn, S, static_cast<const float*>(nullptr),
                    I.rc_burn, I.vq.data());
    trainer::grow(I.gb, static_cast<std::size_t>(S) * Hs);
    std::copy(I.rc_burn.g.data() + nb * Hs, I.rc_burn.g.data() + (nb + static_cast<std::size_t>(S)) * Hs,
              I.gb.data());
  };
  online_runs();
  std::fill(critic_grad_.begin(), critic_grad_.end(), 0.0f);
  const double closs = rcritic_td_loss(cs, critic_.data(), I.rc_seq, I.xs.data(), I.vs.data(), C, S,
                                       Bn > 0 ? I.gb.data() : nullptr, I.vy.data(), I.vmask.data(), I.vq,
                                       I.vdq, critic_grad_.data());
  st.seconds_backward += seconds_since(t0);
  if (!critic_step(st, closs)) return;

  // 4. Actor step. The online actor's samples: every chunk step where the drone flies (an ego).
  t0 = Clock::now();
  std::vector<int> ego_of(static_cast<std::size_t>(M) * N, -1);
  for (int s = 0; s < S; ++s)
    ego_of[static_cast<std::size_t>(egos[static_cast<std::size_t>(s)].m * N +
                                    egos[static_cast<std::size_t>(s)].i)] = s;
  bt.samples.clear();
  std::vector<std::size_t> sample_row;  // the sample's critic row p * S + s
  for (int m = 0; m < M; ++m) {
    const auto& ch = chain[static_cast<std::size_t>(m)];
    const int cm = clen[static_cast<std::size_t>(m)], c0 = static_cast<int>(ch.size()) - cm;
    for (int j = 0; j < N; ++j) {
      const int s = ego_of[static_cast<std::size_t>(m * N + j)];
      if (s < 0) continue;
      for (int q = 0; q < cm; ++q)
        if (replay_->flags(ch[static_cast<std::size_t>(c0 + q)], j) & kActive) {
          bt.samples.push_back(row_of[static_cast<std::size_t>((m * N + j) * (C + 1) + q)]);
          sample_row.push_back(static_cast<std::size_t>(C - cm + q) * S + static_cast<std::size_t>(s));
        }
    }
  }
  const int n = static_cast<int>(bt.samples.size());
  if (n == 0) return;
  actor_->forward(bt, I.ws, I.out);
  // The updated critic's states before each sampled step: its burn-in and chunk runs again.
  online_runs();
  rcritic_forward(cs, critic_.data(), I.xs.data(), I.vs.data(), C, S, Bn > 0 ? I.gb.data() : nullptr,
                  I.rc_seq, I.vq.data());
  trainer::AVec<float> xa(static_cast<std::size_t>(n) * ins), ga(static_cast<std::size_t>(n) * Hs);
  trainer::grow(I.teacher_s, static_cast<std::size_t>(n) * A);
  I.has_teacher_s.assign(static_cast<std::size_t>(n), 0);
  {
    std::size_t i = 0;
    for (int m = 0; m < M; ++m) {
      const auto& ch = chain[static_cast<std::size_t>(m)];
      const int cm = clen[static_cast<std::size_t>(m)], c0 = static_cast<int>(ch.size()) - cm;
      for (int j = 0; j < N; ++j) {
        if (ego_of[static_cast<std::size_t>(m * N + j)] < 0) continue;
        for (int q = 0; q < cm; ++q) {
          const long k = ch[static_cast<std::size_t>(c0 + q)];
          if (!(replay_->flags(k, j) & kActive)) continue;
          const std::size_t r = sample_row[i];
          std::copy_n(I.xs.data() + r * ins, ins, xa.data() + i * ins);
          // the state before this step: row r of rc_seq.g (row p * S + s is g after step p - 1)
          std::copy_n(I.rc_seq.g.data() + r * Hs, Hs, ga.data() + i * Hs);
          std::copy_n(replay_->teacher(k, j), A, I.teacher_s.data() + i * static_cast<std::size_t>(A));
          I.has_teacher_s[i] = (replay_->flags(k, j) & kHasTeacher) ? 1 : 0;
          ++i;
        }
      }
    }
  }
  st.seconds_forward += seconds_since(t0);
  t0 = Clock::now();
  trainer::grow(I.dmu, static_cast<std::size_t>(n) * A);
  const ActorLossTerms terms = actor_terms();
  const ActorLossResult r = actor_loss_with(
      terms, ins, I.out.mu.data(), xa.data(), n, I.teacher ? I.teacher_s.data() : nullptr,
      I.teacher ? I.has_teacher_s.data() : nullptr, I.q, I.dx, I.dmu.data(),
      [&](const float* xx, int nn, float* qq) {
        rcritic_forward(cs, critic_.data(), xx, static_cast<const std::uint8_t*>(nullptr), 1, nn, ga.data(),
                        I.rc_branch, qq);
      },
      [&](const float* dq, float* dxx) {
        rcritic_backward(cs, critic_.data(), xa.data(), I.rc_branch, dq, static_cast<float*>(nullptr), dxx,
                         static_cast<float*>(nullptr));
      });
  actor_step(out, r, n, t0, actor_steps);
}

// ---- Checkpoints ----------------------------------------------------------------------------------------

std::string DdpgTrainer::replay_dir(const std::string& checkpoint) {
  return (std::filesystem::path(checkpoint).parent_path() / "replay").string();
}

std::string DdpgTrainer::companion_path(const std::string& checkpoint, int slot) {
  const std::filesystem::path p(checkpoint);
  return (p.parent_path() / ("maddpg_state." + std::to_string(slot) + ".safetensors")).string();
}

namespace {

std::uint64_t params_hash(const trainer::AVec<float>& v) {
  return hash_floats(formats::kFnv1aOffset, v);
}

const formats::StTensor& need(const formats::Safetensors& f, const std::string& name,
                              const std::string& path) {
  const formats::StTensor* t = f.find(name);
  if (!t) throw std::runtime_error(path + ": tensor " + name + " is missing");
  return *t;
}

void restore_f32(const formats::Safetensors& f, const std::string& name, const std::string& path,
                 trainer::AVec<float>& v) {
  const std::vector<float> x = formats::to_f32(need(f, name, path));
  if (x.size() != v.size())
    throw std::runtime_error(path + ": tensor " + name + " has " + std::to_string(x.size()) +
                             " values, the run needs " + std::to_string(v.size()));
  std::copy(x.begin(), x.end(), v.begin());
}

}  // namespace

void DdpgTrainer::save(const std::string& path) {
  const int slot = next_slot_;
  const std::string side = companion_path(path, slot);
  {  // the companion first: the checkpoint that names it is written only once it is complete
    formats::Safetensors f;
    f.metadata["update"] = std::to_string(update_);
    f.metadata["actor_hash"] = std::to_string(params_hash(actor_->params));
    f.metadata["replay_size"] = std::to_string(replay_->size());
    f.metadata["replay_head"] = std::to_string(replay_->head());
    f.metadata["replay_added"] = std::to_string(replay_->added());
    const auto n = [](const trainer::AVec<float>& v) {
      return std::vector<std::int64_t>{static_cast<std::int64_t>(v.size())};
    };
    f.tensors.push_back(formats::tensor_f32("critic", n(critic_), critic_.data()));
    f.tensors.push_back(formats::tensor_f32("critic_target", n(critic_target_), critic_target_.data()));
    f.tensors.push_back(
        formats::tensor_f32("actor_target", n(actor_target_->params), actor_target_->params.data()));
    f.tensors.push_back(formats::tensor_f32("critic_opt.m", n(critic_opt_.m), critic_opt_.m.data()));
    f.tensors.push_back(formats::tensor_f32("critic_opt.v", n(critic_opt_.v), critic_opt_.v.data()));
    const std::int64_t step = critic_opt_.step;
    f.tensors.push_back(formats::tensor_i64("critic_opt.step", {1}, &step));
    // The replay buffer: a new segment of the transitions added since the last save (their serials
    // [first, added)); the segments still holding a transition of the buffer are named here.
    const std::int64_t added = replay_->added(), lo = added - replay_->size();
    std::vector<ReplaySegment> segs;
    std::int64_t first = lo;
    for (const auto& sg : segments_)
      if (sg.end > lo && sg.end <= added) {
        segs.push_back(sg);
        first = std::max(first, sg.end);
      }
    if (first < added) {
      const std::string name =
          "replay/" + std::to_string(first) + "-" + std::to_string(added) + ".safetensors";
      const std::filesystem::path file = std::filesystem::path(path).parent_path() / name;
      std::filesystem::create_directories(file.parent_path());
      formats::Safetensors sf;
      sf.metadata["first"] = std::to_string(first);
      sf.metadata["end"] = std::to_string(added);
      replay_->write_range("", first, added, sf.tensors);
      formats::write_safetensors(file.string(), sf);
      segs.push_back({name, first, added});
    }
    nlohmann::json list = nlohmann::json::array();
    for (const auto& sg : segs) list.push_back({sg.file, sg.first, sg.end});
    f.metadata["replay_segments"] = list.dump();
    formats::write_safetensors(side, f);
    prev_segments_ = segments_;
    segments_ = segs;
  }
  trainer::CheckpointMeta meta = ppo::flight_metadata(def_, impl_->env.model(0));
  nlohmann::json state = {{"update", update_},
                          {"env_steps", env_steps_},
                          {"grad_steps", grad_steps_},
                          {"rng_state", std::to_string(rng_state_)},
                          {"norm_count", norm_stats_.count()},
                          {"norm_mean", norm_stats_.mean()},
                          {"norm_var", norm_stats_.var()},
                          {"env_episodes", impl_->env.episode_counters()},
                          {"companion", std::filesystem::path(side).filename().string()},
                          {"companion_slot", slot}};
  meta.extra["trainer_state"] = state.dump();
  meta.extra["algo"] = algo_name();
  const auto cfg = adam_config(ddpg_.lr_actor);
  trainer::save_checkpoint(path, *actor_, &actor_opt_, &cfg, meta);
  next_slot_ = 1 - slot;
  // Segments neither this checkpoint's companion nor the previous one names: wholly overwritten, or left
  // by a save killed before its checkpoint.
  std::error_code ec;
  const std::filesystem::path dir = std::filesystem::path(path).parent_path();
  for (const auto& e : std::filesystem::directory_iterator(dir / "replay", ec)) {
    const std::string name = "replay/" + e.path().filename().string();
    bool keep = false;
    for (const auto* l : {&segments_, &prev_segments_})
      for (const auto& sg : *l) keep = keep || sg.file == name;
    if (!keep && e.path().extension() == ".safetensors") std::filesystem::remove(e.path(), ec);
  }
}

void DdpgTrainer::load(const std::string& path) {
  trainer::Checkpoint c = trainer::load_checkpoint(path);
  const auto algo = c.meta.extra.find("algo");
  if (algo == c.meta.extra.end() || algo->second != algo_name())
    throw std::runtime_error(path + ": not a" + std::string(ddpg_.recurrent ? " MARDPG" : " MADDPG") +
                             " checkpoint (algo " +
                             (algo == c.meta.extra.end() ? std::string("ppo") : algo->second) + ")");
  const std::string& trainer_state = ppo::resumable_trainer_state(c, def_.model, path);
  long update = 0, env_steps = 0, grad_steps = 0;
  std::uint64_t rng = 0;
  int slot = 0;
  std::vector<std::uint64_t> env_episodes;
  ppo::RunningStats stats(def_.model.feat_dim());
  try {
    const auto s = nlohmann::json::parse(trainer_state);
    update = s.at("update").get<long>();
    env_steps = s.at("env_steps").get<long>();
    grad_steps = s.at("grad_steps").get<long>();
    rng = std::stoull(s.at("rng_state").get<std::string>());
    stats.restore(s.at("norm_mean").get<std::vector<double>>(), s.at("norm_var").get<std::vector<double>>(),
                  s.at("norm_count").get<double>());
    env_episodes = s.at("env_episodes").get<std::vector<std::uint64_t>>();
    slot = s.at("companion_slot").get<int>();
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": bad trainer state: " + e.what());
  }
  if (slot != 0 && slot != 1) throw std::runtime_error(path + ": bad companion slot");
  if (env_episodes.size() != def_.maps.size())
    throw std::runtime_error(path + ": its trainer state has " + std::to_string(env_episodes.size()) +
                             " env episode counters, the run has " + std::to_string(def_.maps.size()) +
                             " envs");
  const std::string side = companion_path(path, slot);
  const formats::Safetensors f = formats::read_safetensors(side);
  auto meta_long = [&](const std::string& key) {
    auto m = f.metadata.find(key);
    if (m == f.metadata.end()) throw std::runtime_error(side + ": metadata " + key + " is missing");
    return std::stol(m->second);
  };
  if (meta_long("update") != update)
    throw std::runtime_error(side + ": holds update " + std::to_string(meta_long("update")) +
                             ", the checkpoint " + std::to_string(update));
  if (f.metadata.at("actor_hash") != std::to_string(params_hash(c.model.params)))
    throw std::runtime_error(side + ": belongs to another checkpoint (actor parameters differ)");
  // Everything read and checked against the run: only now replace the live state.
  trainer::AVec<float> critic(critic_.size()), critic_t(critic_.size()), actor_t(actor_->params.size()),
      cm(critic_.size()), cv(critic_.size());
  restore_f32(f, "critic", side, critic);
  restore_f32(f, "critic_target", side, critic_t);
  restore_f32(f, "actor_target", side, actor_t);
  restore_f32(f, "critic_opt.m", side, cm);
  restore_f32(f, "critic_opt.v", side, cv);
  const auto step = formats::to_i64(need(f, "critic_opt.step", side));
  if (step.size() != 1) throw std::runtime_error(side + ": bad critic_opt.step");
  auto replay = std::make_unique<ReplayBuffer>(replay_->capacity(), replay_->drones(), replay_->row_floats(),
                                               replay_->act_dim());
  std::vector<ReplaySegment> segs;
  try {
    const long size = meta_long("replay_size"), head = meta_long("replay_head");
    const auto list = f.metadata.find("replay_segments");
    if (list == f.metadata.end()) {
      // A companion that holds the buffer itself (written before the segments and the episode links):
      // any count consistent with size and head will do (size, or capacity + head once full).
      const long added = f.metadata.count("replay_added")
                             ? meta_long("replay_added")
                             : (size < replay_->capacity() ? size : replay_->capacity() + head);
      replay->from_tensors("replay.", f.tensors, size, head, added);
    } else {
      const std::int64_t added = meta_long("replay_added");
      std::int64_t next = added - size;  // the segments must cover [added - size, added), in order
      const nlohmann::json j = nlohmann::json::parse(list->second);
      for (const auto& e : j) {
        ReplaySegment sg{e.at(0).get<std::string>(), e.at(1).get<std::int64_t>(),
                         e.at(2).get<std::int64_t>()};
        if (sg.first > next || sg.end <= next)
          throw std::runtime_error("its replay segments do not cover the buffer (" + sg.file + ")");
        const std::string file = (std::filesystem::path(path).parent_path() / sg.file).string();
        const formats::Safetensors sf = formats::read_safetensors(file);
        try {
          replay->read_range("", sf.tensors, sg.first, sg.end, added);
        } catch (const std::runtime_error& e2) {
          throw std::runtime_error(file + ": " + e2.what());
        }
        next = sg.end;
        segs.push_back(sg);
      }
      if (next != added)
        throw std::runtime_error("its replay segments end before the buffer's newest transition");
      replay->set_counts(size, head, added);
    }
  } catch (const std::exception& e) {
    throw std::runtime_error(side + ": " + e.what());
  }
  actor_->params = c.model.params;
  actor_->norm_mean = c.model.norm_mean;
  actor_->norm_var = c.model.norm_var;
  actor_target_->params = actor_t;
  actor_target_->norm_mean = c.model.norm_mean;
  actor_target_->norm_var = c.model.norm_var;
  actor_opt_ = c.opt;
  critic_ = critic;
  critic_target_ = critic_t;
  critic_opt_.m = cm;
  critic_opt_.v = cv;
  critic_opt_.step = step[0];
  replay_ = std::move(replay);
  norm_stats_ = stats;
  update_ = update;
  env_steps_ = env_steps;
  grad_steps_ = grad_steps;
  rng_state_ = rng;
  next_slot_ = 1 - slot;
  segments_ = segs;
  prev_segments_.clear();
  impl_->env.set_episode_counters(env_episodes);
}

std::uint64_t DdpgTrainer::state_hash() const {
  std::uint64_t h = formats::kFnv1aOffset;
  h = hash_floats(h, actor_->params);
  h = hash_floats(h, actor_target_->params);
  h = hash_floats(h, actor_opt_.m);
  h = hash_floats(h, actor_opt_.v);
  h = hash_floats(h, critic_);
  h = hash_floats(h, critic_target_);
  h = hash_floats(h, critic_opt_.m);
  h = hash_floats(h, critic_opt_.v);
  h = hash_floats(h, actor_->norm_mean);
  h = hash_floats(h, actor_->norm_var);
  const std::uint64_t r = replay_->hash();
  h = formats::fnv1a64(h, &r, sizeof r);
  h = formats::fnv1a64(h, &rng_state_, sizeof rng_state_);
  h = formats::fnv1a64(h, &update_, sizeof update_);
  h = formats::fnv1a64(h, &env_steps_, sizeof env_steps_);
  h = formats::fnv1a64(h, &grad_steps_, sizeof grad_steps_);
  const auto& ep = impl_->env.episode_counters();
  h = formats::fnv1a64(h, ep.data(), ep.size() * sizeof(std::uint64_t));
  return h;
}

}  // namespace dtppo::ddpg
