#include "ppo/ppo_trainer.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "model/checkpoint.h"
#include "model/layers.h"
#include "model/optimizer.h"
#include "model/param_table.h"
#include "model/random.h"
#include "policy/blob_export.h"
#include "policy/runtime_policy.h"
#include "ppo/checkpoint_meta.h"
#include "ppo/gae.h"
#include "ppo/planner_teacher.h"
#include "ppo/ppo_loss.h"
#include "ppo/rollout_storage.h"
#include "sim/batched_env.h"
#include "sim/map_presets.h"
#include "sim/observation_layout.h"
#include "sim/thread_pool.h"

namespace dtppo::ppo {
namespace {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

// The trainer's one random stream (exploration noise, minibatch order): model/random.h.
using trainer::next_normal;

template <class V>
bool all_finite(const V& v) {
  for (float x : v)
    if (!std::isfinite(x)) return false;
  return true;
}

// Sums each value over every rank, in place, in one collective.
void sum_over_ranks(Collective& peers, std::initializer_list<double*> values) {
  std::vector<double> r;
  for (double* v : values) r.push_back(*v);
  peers.sum(r.data(), r.size());
  std::size_t k = 0;
  for (double* v : values) *v = r[k++];
}

trainer::AdamConfig adam_config(const PpoDef& p) {
  trainer::AdamConfig c;
  c.lr = p.lr;
  c.beta1 = p.adam_beta1;
  c.beta2 = p.adam_beta2;
  c.eps = p.adam_eps;
  return c;
}

}  // namespace

void validate(const TrainDef& d) {
  sim::validate(d.sim);
  if (d.maps.empty()) throw std::invalid_argument("train.maps: at least one training map is needed");
  d.model.validate();
  const auto& p = d.ppo;
  if (p.rollout_steps < 0) throw std::invalid_argument("ppo.rollout_steps must be >= 0 (0: one episode)");
  if (p.epochs <= 0) throw std::invalid_argument("ppo.epochs must be positive");
  if (p.minibatches <= 0) throw std::invalid_argument("ppo.minibatches must be positive");
  if (p.chunk_steps < 0) throw std::invalid_argument("ppo.chunk_steps must be >= 0 (0: whole rollouts)");
  if (!(p.lr > 0)) throw std::invalid_argument("ppo.lr must be positive");
  if (!(p.anneal_from >= 0 && p.anneal_from < 1))
    throw std::invalid_argument("ppo.anneal_from must be in [0, 1)");
  if (!(p.gamma > 0 && p.gamma <= 1)) throw std::invalid_argument("ppo.gamma must be in (0, 1]");
  if (!(p.gae_lambda >= 0 && p.gae_lambda <= 1))
    throw std::invalid_argument("ppo.gae_lambda must be in [0, 1]");
  if (!(p.clip > 0)) throw std::invalid_argument("ppo.clip must be positive");
  if (!(p.max_grad_norm > 0)) throw std::invalid_argument("ppo.max_grad_norm must be positive");
  if (!(std::fabs(p.init_speed_action) <= 1))
    throw std::invalid_argument("ppo.init_speed_action must be in [-1, 1]");
  if (!(p.imitation_coef >= 0 && std::isfinite(p.imitation_coef)))
    throw std::invalid_argument("ppo.imitation_coef must be finite and >= 0");
  if (!(p.imitation_until > 0 && p.imitation_until <= 1))
    throw std::invalid_argument("ppo.imitation_until must be in (0, 1]");
  if (!(p.crash_from >= 0 && p.crash_from <= 1))
    throw std::invalid_argument("ppo.crash_from must be in [0, 1]");
  if (p.teacher_field && !d.sim.shield.enabled)
    throw std::invalid_argument(
        "ppo.teacher_field needs sim.shield.enabled: the goal-field teacher leaves braking to the shield");
  if (!(p.policy_head_gain > 0 && p.policy_head_gain < 100))
    throw std::invalid_argument("ppo.policy_head_gain must be in (0, 100)");
  if (d.total_updates <= 0) throw std::invalid_argument("train.updates must be positive");
  if (d.threads <= 0) throw std::invalid_argument("threads must be positive");
  if (d.checkpoint_every <= 0) throw std::invalid_argument("train.checkpoint_every must be positive");
  if (d.replica_check_every < 0)
    throw std::invalid_argument("train.replica_check_every must be >= 0 (0: never)");
  if (d.model.obs_dim != sim::obs_dim(d.sim.sensing.rays()))
    throw std::invalid_argument("model.obs_dim (" + std::to_string(d.model.obs_dim) +
                                ") does not match the sim's observation (" +
                                std::to_string(sim::obs_dim(d.sim.sensing.rays())) + " with " +
                                std::to_string(d.sim.sensing.rays()) + " rays)");
  if (d.map_base.drones <= 0 || d.map_base.drones > 4096)
    throw std::invalid_argument("sim.drones must be in [1, 4096], got " + std::to_string(d.map_base.drones));
  if (p.minibatch_samples < 0)
    throw std::invalid_argument("ppo.minibatch_samples must be >= 0 (0: ppo.minibatches)");
  {  // minibatches are groups of (drone, chunk) units: more groups than units would silently be fewer
    const long T = p.rollout_steps > 0 ? p.rollout_steps : d.sim.max_decision_steps();
    const long chunk = p.chunk_steps > 0 ? std::min<long>(p.chunk_steps, T) : T;
    const long units = static_cast<long>(d.maps.size()) * d.map_base.drones * ((T + chunk - 1) / chunk);
    if (units > 2'000'000'000L)
      throw std::invalid_argument("ppo: a rollout of " + std::to_string(units) + " units is absurd");
    if (p.minibatch_samples == 0 && p.minibatches > units)
      throw std::invalid_argument("ppo.minibatches (" + std::to_string(p.minibatches) + ") exceeds the " +
                                  std::to_string(units) +
                                  " trajectories of a rollout (sim.map.train maps x sim.drones x chunks)");
    if (p.minibatch_samples > 0 && p.minibatch_samples < chunk)
      throw std::invalid_argument("ppo.minibatch_samples (" + std::to_string(p.minibatch_samples) +
                                  ") is smaller than one unit of " + std::to_string(chunk) +
                                  " steps of one drone: set ppo.chunk_steps to at most " +
                                  std::to_string(p.minibatch_samples));
  }
  if (d.model.n_neighbors != sim::kNeighbours)
    throw std::invalid_argument("model.n_neighbors must be " + std::to_string(sim::kNeighbours));
}

namespace {

sim::SimDef sim_def(sim::SimDef d, bool crash_semantics) {
  if (crash_semantics) d.episode.response = sim::CollisionResponse::Terminate;
  return d;
}

}  // namespace

BatchGeometry batch_geometry(const TrainDef& d) {
  const PpoDef& P = d.ppo;
  BatchGeometry g;
  g.T = P.rollout_steps > 0 ? P.rollout_steps : d.sim.max_decision_steps();
  g.E = static_cast<int>(d.maps.size()) * d.map_base.drones;
  g.chunk = P.chunk_steps > 0 ? std::min(P.chunk_steps, g.T) : g.T;
  g.n_chunks = (g.T + g.chunk - 1) / g.chunk;
  g.units = g.E * g.n_chunks;
  if (P.minibatch_samples > 0) {
    const int per = std::max(1, P.minibatch_samples / g.chunk);
    g.groups = (g.units + per - 1) / per;
  } else {
    g.groups = std::min(P.minibatches, g.units);
  }
  g.groups = std::max(1, g.groups);
  g.units_per_group = (g.units + g.groups - 1) / g.groups;
  return g;
}

MemoryEstimate estimate_memory(const TrainDef& d) {
  const BatchGeometry g = batch_geometry(d);
  const trainer::ModelConfig& m = d.model;
  const double f = sizeof(float);
  MemoryEstimate e;
  // Rollout: one StepRow per drone-step (features, previous actions and rewards, exists flags, four heap
  // blocks), the per-step arrays, and the normaliser's merge copy of every present agent's row (doubles).
  const double steps = static_cast<double>(g.T) * g.E;
  const int na = m.n_agents(), fd = m.feat_dim();
  e.rollout_bytes = steps * (f * (na * (fd + m.act_dim + 2)) + 4 * 32.0 + 16 * 8.0) + steps * na * fd * 8.0;
  // Model: parameters, gradients, two Adam moments, plus the rollout policy's blob and one runtime arena
  // per drone (small).
  const double n_params = static_cast<double>(trainer::ParamTable(m).total());
  e.model_bytes = 4 * n_params * f + 2 * n_params * f + 64.0 * 1024 * 1024;  // + the process itself
  // Learner: the largest batch. Rows of a block: x, ln1, xm, ln2 (width w), qkv (3 inner), ao (inner),
  // attention probabilities (heads x keys), the MLP's pre-activation and activation (hidden), plus the
  // backward scratch of the widest block (hidden + 2 w + 4 inner per row, shared by the layers).
  // A block of `rows` input rows (x, ln1, qkv) computing `out` output rows (probabilities, attention
  // output, xm, ln2, the MLP): the last block of each transformer computes only the rows read after it.
  auto block = [&](double rows, int w, int keys, double out = -1) {
    const double inner = m.inner(), hid = static_cast<double>(m.mlp_ratio) * w;
    const double r = out < 0 ? rows : out;
    return rows * (2.0 * w + 3.0 * inner) + r * (2.0 * w + inner + m.n_heads * keys + 2.0 * hid);
  };
  auto scratch = [&](double rows, int w) {
    return rows * (static_cast<double>(m.mlp_ratio) * w + 2.0 * w + 4.0 * m.inner());
  };
  const int context =
      m.temporal_mode == trainer::TemporalMode::Causal ? m.n_temporal_layers * (m.window - 1) : m.window - 1;
  const double units = g.units_per_group;
  const double step_rows = units * (g.chunk + (g.n_chunks > 1 ? context : 0));  // with the context rows
  const double samples = units * g.chunk;
  e.batch_samples = static_cast<long>(samples);
  double floats = 0, widest = 0;
  if (m.has_spatial()) {
    const double rows = step_rows * m.n_tokens();
    floats += (m.n_spatial_layers - 1) * block(rows, m.d_model, m.n_tokens()) +
              block(rows, m.d_model, m.n_tokens(), step_rows);  // the last: decision rows only
    widest = std::max(widest, scratch(rows, m.d_model));
  }
  if (m.has_temporal_transformer()) {
    // Window mode: the first block reads the shared step rows and forms one window of L rows per sample,
    // the later blocks run those windows (the last one only its output row); causal mode: one row per step.
    const bool window = m.temporal_mode == trainer::TemporalMode::Window;
    for (int l = 0; l < m.n_temporal_layers; ++l) {
      const bool last = l + 1 == m.n_temporal_layers;
      const double in = !window ? step_rows : (l == 0 ? step_rows : samples * m.window);
      const double out = last ? samples : (!window ? step_rows : samples * m.window);
      floats += block(in, m.d_temporal, m.window, out);
      widest = std::max(widest, scratch(std::max(in, out), m.d_temporal));
    }
  } else {
    if (m.encoder == trainer::Encoder::GruTemporal)
      floats += samples * m.window * 9.0 * m.d_temporal;  // gates and states per window slot and sample
    else
      floats += step_rows * 4.0 * m.d_model;  // the MLP encoder's hidden layers
  }
  // Heads (actor, critic, predictor), the token inputs and their gradients: a few rows of width d per step.
  floats += step_rows * (m.n_tokens() * 3.0 * m.d_model + 8.0 * m.head_hidden + 4.0 * m.d_temporal);
  // 1.05: allocator slack and the buffers not counted above (measured on configs/quick.yaml: 1.04 GiB peak
  // at 4,320 samples per batch, 2.04 GiB at 8,640).
  e.learner_bytes = 1.05 * (floats + widest) * f;
  return e;
}

struct PpoTrainer::Impl {
  sim::ThreadPool pool;
  sim::BatchedEnv env;
  FeatureLayout layout;
  RolloutStorage store;
  trainer::Workspace<float> ws;
  trainer::Batch<float> batch;
  trainer::Outputs<float> out;
  std::vector<int> ep_step;                 // per drone
  std::unique_ptr<PlannerTeacher> teacher;  // with ppo.imitation_coef > 0
  bool crash = false;                       // the envs fly with crash semantics (ppo.crash_from)

  // `maps`: this rank's shard, the first of which is map `first_map` of the run.
  Impl(const TrainDef& d, const std::vector<sim::MapDef>& maps, int first_map, bool crash_semantics)
      : pool(d.threads),
        env(sim_def(d.sim, crash_semantics), maps, /*auto_reset=*/true),
        ws(d.threads),
        crash(crash_semantics) {
    // Random starts are seeded by the map's place in the whole run, not in this rank's shard.
    std::vector<std::uint64_t> streams;
    for (int b = 0; b < env.num_envs(); ++b) streams.push_back(static_cast<std::uint64_t>(first_map + b));
    env.set_stream_ids(std::move(streams));
    layout.obs_dim = env.obs_dim();
    layout.n_agents = 1 + sim::kNeighbours;
    if (d.ppo.imitation_coef > 0 && d.ppo.teacher_field)
      teacher = std::make_unique<PlannerTeacher>(PlannerTeacher::goal_field(sim::DefaultPlannerDef(), env));
    else if (d.ppo.imitation_coef > 0)
      teacher = d.ppo.teacher_dodge ? std::make_unique<PlannerTeacher>(teacher_def(), env)
                                    : std::make_unique<PlannerTeacher>(sim::DefaultPlannerDef(), env, 0.5, 12,
                                                                       sim::YieldRule::ArrivedOnly);
  }
};

namespace {

std::vector<sim::MapDef> make_maps(const TrainDef& d, const MapShard& shard) {
  std::vector<sim::MapDef> maps;
  for (int m = shard.begin; m < shard.end; ++m)
    maps.push_back(sim::preset_map(d.maps[static_cast<std::size_t>(m)], d.map_base));
  return maps;
}

}  // namespace

PpoTrainer::PpoTrainer(TrainDef def, Collective* peers)
    : def_(std::move(def)),
      peers_(peers ? peers : &solo_),
      norm_stats_(def_.model.feat_dim()),
      rng_state_(def_.seed * 0x2545F4914F6CDD1Dull + 1) {
  validate(def_);
  shard_ = map_shard(static_cast<int>(def_.maps.size()), peers_->size(), peers_->rank());
  model_ = std::make_unique<trainer::Model<float>>(def_.model);
  model_->init(def_.seed);
  float* log_std = model_->param("actor.log_std");
  for (int j = 0; j < def_.model.act_dim; ++j) log_std[j] = static_cast<float>(def_.ppo.init_log_std);
  model_->param("actor.b2")[3] = static_cast<float>(def_.ppo.init_speed_action);
  // The model initialises the actor's output layer orthogonally with gain 0.01: rescale to the asked gain.
  if (def_.ppo.policy_head_gain != 0.01) {
    float* w2 = model_->param("actor.w2");
    const std::size_t n =
        static_cast<std::size_t>(def_.model.act_dim) * static_cast<std::size_t>(def_.model.head_hidden);
    for (std::size_t k = 0; k < n; ++k)
      w2[k] = static_cast<float>(w2[k] * (def_.ppo.policy_head_gain / 0.01));
  }
  opt_.reset(model_->params.size());
  impl_ = std::make_unique<Impl>(def_, make_maps(def_, shard_), shard_.begin, /*crash_semantics=*/false);
  if (impl_->env.total_drones() != shard_.size() * def_.map_base.drones)
    throw std::logic_error("PpoTrainer: a map of the shard does not have sim.drones drones");
}

PpoTrainer::~PpoTrainer() = default;

int PpoTrainer::drones() const {
  return impl_->env.total_drones();
}

// ---- One update -----------------------------------------------------------------------------------------
// run_update() is a sequence of phases, each a member function below, in the order they run. What one phase
// hands the next lives in an Update (the rollout itself lives in Impl::store).

namespace {

// A state to bootstrap a value from that is not a row of a track: the final state of an episode cut by its
// time limit, or the state the rollout ended in. (t, e): the step and drone it follows.
struct Bootstrap {
  int t, e;
  StepRow row;
};

}  // namespace

struct PpoTrainer::MinibatchLoss {
  PpoLossResult ppo;          // this rank's share of the PPO loss
  double pred = 0, imit = 0;  // predictor and imitation losses
};

struct PpoTrainer::Update {
  UpdateStats st;
  // Sizes: T steps of E drones on this rank, A action components. This rank's drones are rows [e0, e0 + E)
  // of the run's E_all (env-major over sim.map.train).
  int T = 0, E = 0, A = 0, F = 0, E_all = 0, e0 = 0;
  // The action components the drone flies: per_axis ignores a[3], so it is not part of the policy's
  // likelihood or entropy (otherwise its noise enters every PPO ratio and the entropy bonus inflates it).
  int flown = 0;
  // Units of a batch: (drone, chunk) pairs; one chunk per drone (the whole rollout) unless
  // ppo.chunk_steps. The values pass and the epochs use the same units, so rollout_mu_gap also checks
  // that a chunk's context rows reproduce the runtime's full history. U: this rank's units; U_all: the
  // run's (the epochs' minibatches are drawn over all of them).
  int chunk = 0, n_chunks = 0, U = 0, U_all = 0, groups = 0;
  int context = 0;  // history rows the model reads before a chunk or a bootstrap state

  // ---- the rollout, beside what RolloutStorage keeps
  std::unique_ptr<policy::RuntimePolicy> pol;  // the policy as it flies, one runtime context per drone
  std::vector<float> mu;                       // [E][4] the runtime's means at this step
  std::vector<double> act;                     // [E][4] the clipped actions the envs fly
  std::vector<int> env_of;                     // [E] the env of each drone
  std::vector<double> teacher_act;             // [E][4] the teacher's labels at this step (with a teacher)
  std::vector<unsigned char> teacher_has;      // [E]
  std::vector<float> mu_rollout;               // [T][E][4] the means the runtime chose from
  std::vector<Bootstrap> boots;
  // Sums over the episodes that ended (this rank's, then every rank's).
  double sum_reward = 0, sum_success = 0, sum_trans = 0, sum_col = 0, sum_free = 0, sum_cf = 0, sum_crash = 0;
  long active_steps = 0;  // flying steps (the teacher labels a fraction of them)

  // ---- advantages
  std::vector<double> adv, ret;  // [T][E]

  // ---- epochs
  double lr = 0, imit = 0;  // this update's learning rate and imitation weight
  // Per epoch, the order of the run's units: minibatch (epoch, g) is the units order[g], order[g + groups],
  // ... of the run; each rank holds those of its drones.
  std::vector<std::vector<int>> orders;
  // Per minibatch step q = epoch * groups + g, over all ranks: samples, sum of advantages, teacher labels,
  // predictor pairs (mb_stats[4 q ..]), then the advantages' spread; mb_pairs: this rank's pairs.
  std::vector<double> mb_stats, mb_spread;
  std::vector<long> mb_pairs;
  int n_mb = 0;  // minibatch steps taken

  // ---- minibatch scratch: the batch's samples (rollout indices, in batch order), their stored actions and
  // log-probabilities under the last forward's mu, and the loss gradient at the model's outputs.
  std::vector<std::size_t> idx;
  std::vector<float> a, lp;
  trainer::OutputGrads<float> d;

  // Every collective of the update goes through here, so its time is counted.
  template <class Op>
  void timed(Op&& op) {
    const auto tc = Clock::now();
    op();
    st.seconds_comm += seconds_since(tc);
  }
  // This rank's units of minibatch (epoch, g), in increasing order.
  std::vector<int> local_units(int epoch, int g) const {
    const auto& order = orders[static_cast<std::size_t>(epoch)];
    std::vector<int> ds;
    for (int k = g; k < U_all; k += groups) {
      const int ug = order[static_cast<std::size_t>(k)], e = ug / n_chunks - e0;
      if (e >= 0 && e < E) ds.push_back(e * n_chunks + ug % n_chunks);
    }
    std::sort(ds.begin(), ds.end());
    return ds;
  }
  // visit(e, t) for every active step of unit u, in time order.
  template <class Visit>
  void unit_rows(const RolloutStorage& S, int u, Visit&& visit) const {
    const int e = u / n_chunks, c0 = (u % n_chunks) * chunk, c1 = std::min(T, c0 + chunk);
    for (int t = c0; t < c1; ++t)
      if (S.active[S.at(t, e)]) visit(e, t);
  }
};

UpdateStats PpoTrainer::run_update() {
  const auto t_start = Clock::now();
  apply_crash_curriculum();
  Update u = begin_update();
  collect_rollout(u);
  sum_rollout_metrics(u);
  compute_values(u);
  compute_advantages(u);
  run_epochs(u);
  explained_variance(u);
  u.timed([&] { peers_->max(&u.st.rollout_mu_gap, 1); });
  update_normaliser(u);
  ++update_;
  average_episode_metrics(u);
  u.st.seconds_total = seconds_since(t_start);
  check_replicas();
  return u.st;
}

void PpoTrainer::apply_crash_curriculum() {
  // The crash curriculum switches the envs once; every rollout starts from a reset, so nothing else of
  // the envs carries over.
  const bool crash =
      static_cast<double>(update_) >= def_.ppo.crash_from * static_cast<double>(def_.total_updates) &&
      def_.ppo.crash_from < 1;
  if (crash == impl_->crash) return;
  // The episode counters seed the random starts: they carry over, so a run resumed after the switch
  // draws what the uninterrupted run draws.
  const auto counters = impl_->env.episode_counters();
  impl_ = std::make_unique<Impl>(def_, make_maps(def_, shard_), shard_.begin, crash);
  impl_->env.set_episode_counters(counters);
}

PpoTrainer::Update PpoTrainer::begin_update() const {
  const PpoDef& P = def_.ppo;
  Update u;
  u.T = P.rollout_steps > 0 ? P.rollout_steps : def_.sim.max_decision_steps();
  u.E = impl_->env.total_drones();
  u.A = def_.model.act_dim;
  u.F = impl_->env.feature_dim();
  u.E_all = all_drones();
  u.e0 = shard_.begin * def_.map_base.drones;
  u.flown = def_.sim.flight.action_mapping == sim::ActionMapping::PerAxis ? 3 : u.A;
  const BatchGeometry geo = batch_geometry(def_);
  u.chunk = geo.chunk;
  u.n_chunks = geo.n_chunks;
  u.U = u.E * u.n_chunks;
  u.U_all = u.E_all * u.n_chunks;
  u.groups = std::min(geo.groups, u.U_all);
  u.context = def_.model.temporal_mode == trainer::TemporalMode::Causal
                  ? def_.model.n_temporal_layers * (def_.model.window - 1)
                  : def_.model.window - 1;
  return u;
}

// ---- Rollout: every env is reset, then stepped T decision steps through the runtime policy -------------

void PpoTrainer::collect_rollout(Update& u) {
  Impl& I = *impl_;
  sim::BatchedEnv& env = I.env;
  UpdateStats& st = u.st;
  const int T = u.T, E = u.E;
  policy::BundleDef bundle;
  bundle.decision_hz = def_.sim.flight.rates.decision_hz;
  bundle.speed_limit = def_.sim.flight.speed_limit;
  bundle.action_mapping = static_cast<std::uint32_t>(def_.sim.flight.action_mapping);
  bundle.action_clip = 1e30;  // rollouts need the unclipped mean: the env clips the sampled action
  u.pol = std::make_unique<policy::RuntimePolicy>(
      policy::export_blob(*model_, bundle), E, static_cast<std::uint32_t>(env.obs_dim()), bundle.decision_hz);
  RolloutStorage& S = I.store;
  S.resize(T, E);
  for (auto& tr : S.tracks) tr.rows.clear();
  I.ep_step.assign(static_cast<std::size_t>(E), 0);
  auto t0 = Clock::now();
  env.reset(&I.pool);
  if (I.teacher)
    for (int b = 0; b < env.num_envs(); ++b) I.teacher->reset(b);
  u.teacher_act.assign(I.teacher ? static_cast<std::size_t>(E) * 4 : 0, 0.0);
  u.teacher_has.assign(I.teacher ? static_cast<std::size_t>(E) : 0, 0);
  st.seconds_sim += seconds_since(t0);
  for (int e = 0; e < E; ++e) u.pol->reset(e);

  u.mu.assign(static_cast<std::size_t>(E) * 4, 0.0f);
  u.mu_rollout.assign(static_cast<std::size_t>(T) * E * 4, 0.0f);
  u.act.assign(static_cast<std::size_t>(E) * 4, 0.0);
  u.env_of.assign(static_cast<std::size_t>(E), 0);
  for (int b = 0; b < env.num_envs(); ++b)
    for (int i = 0; i < env.drones(b); ++i) u.env_of[static_cast<std::size_t>(env.drone_offset(b) + i)] = b;

  for (int t = 0; t < T; ++t) {
    t0 = Clock::now();
    store_step_inputs(u, t);
    // Policy: every drone's runtime context is its own; envs run in parallel.
    auto policy_task = [&](int b) {
      for (int i = 0; i < env.drones(b); ++i) {
        const int e = env.drone_offset(b) + i;
        u.pol->step(e, env.features() + static_cast<std::size_t>(e) * u.F, u.mu.data() + 4 * e);
      }
    };
    I.pool.parallel_for(env.num_envs(), policy_task);
    st.seconds_policy += seconds_since(t0);
    if (I.teacher) label_with_teacher(u, t);
    draw_actions(u, t);
    t0 = Clock::now();
    env.step(u.act.data(), &I.pool);
    st.seconds_sim += seconds_since(t0);
    store_step_outcome(u, t);
    end_episodes(u, t);
  }
  env_steps_ += static_cast<long>(T) * u.E_all;
}

void PpoTrainer::store_step_inputs(Update& u, int t) {
  Impl& I = *impl_;
  RolloutStorage& S = I.store;
  for (int e = 0; e < u.E; ++e) {
    auto& tr = S.tracks[static_cast<std::size_t>(e)];
    tr.rows.emplace_back();
    features_to_row(I.layout, I.env.features() + static_cast<std::size_t>(e) * u.F,
                    I.ep_step[static_cast<std::size_t>(e)], tr.rows.back());
    const int b = u.env_of[static_cast<std::size_t>(e)];
    S.active[S.at(t, e)] =
        I.env.data(b).drones[static_cast<std::size_t>(e - I.env.drone_offset(b))].active ? 1 : 0;
  }
}

void PpoTrainer::label_with_teacher(Update& u, int t) {
  Impl& I = *impl_;
  sim::BatchedEnv& env = I.env;
  RolloutStorage& S = I.store;
  UpdateStats& st = u.st;
  const auto t0 = Clock::now();
  auto label_task = [&](int b) {
    const int o = env.drone_offset(b);
    I.teacher->label(b, env.model(b), env.data(b), u.teacher_act.data() + 4 * o, u.teacher_has.data() + o);
  };
  I.pool.parallel_for(env.num_envs(), label_task);
  const std::vector<double>& ta = u.teacher_act;
  for (int e = 0; e < u.E; ++e) {
    S.has_teacher[S.at(t, e)] = u.teacher_has[static_cast<std::size_t>(e)];
    for (int j = 0; j < 4; ++j)
      S.teacher[S.at(t, e) * 4 + static_cast<std::size_t>(j)] =
          static_cast<float>(ta[static_cast<std::size_t>(4 * e + j)]);
  }
  for (int e = 0; e < u.E; ++e)
    if (S.active[S.at(t, e)]) {
      st.imitation_labelled += u.teacher_has[static_cast<std::size_t>(e)];
      st.teacher_speed += u.teacher_has[static_cast<std::size_t>(e)]
                              ? std::sqrt(ta[4 * e] * ta[4 * e] + ta[4 * e + 1] * ta[4 * e + 1] +
                                          ta[4 * e + 2] * ta[4 * e + 2])
                              : 0.0;
      ++u.active_steps;
    }
  st.seconds_teacher += seconds_since(t0);
}

void PpoTrainer::draw_actions(Update& u, int t) {
  RolloutStorage& S = impl_->store;
  const float* log_std = model_->log_std();
  // The one stream draws the noise of every drone of the run in order and this rank keeps its own: a
  // drone's noise does not depend on the split, and the stream stays the same on every rank.
  for (int eg = 0; eg < u.E_all; ++eg)
    for (int j = 0; j < u.A; ++j) {
      const double z = next_normal(rng_state_);
      const int e = eg - u.e0;
      if (e < 0 || e >= u.E) continue;
      const double a =
          u.mu[static_cast<std::size_t>(4 * e + j)] + std::exp(static_cast<double>(log_std[j])) * z;
      S.actions[S.at(t, e) * 4 + static_cast<std::size_t>(j)] = static_cast<float>(a);
      u.mu_rollout[S.at(t, e) * 4 + static_cast<std::size_t>(j)] = u.mu[static_cast<std::size_t>(4 * e + j)];
      u.act[static_cast<std::size_t>(4 * e + j)] = std::clamp(a, -1.0, 1.0);
    }
}

void PpoTrainer::store_step_outcome(Update& u, int t) {
  const sim::BatchedEnv& env = impl_->env;
  RolloutStorage& S = impl_->store;
  for (int e = 0; e < u.E; ++e) {
    const std::size_t k = S.at(t, e);
    S.rewards[k] = env.rewards()[e];
    S.terminated[k] = env.terminated()[e];
    S.truncated[k] = env.truncated()[e];
    if (!S.active[k]) S.terminated[k] = 1;  // a landed drone's rows are not samples and chain nothing
  }
}

void PpoTrainer::end_episodes(Update& u, int t) {
  Impl& I = *impl_;
  sim::BatchedEnv& env = I.env;
  RolloutStorage& S = I.store;
  for (int b = 0; b < env.num_envs(); ++b) {
    const bool ended = env.episode_ended(b);
    if (ended) {
      const auto& m = env.episode_metrics(b);
      ++u.st.episodes;
      u.sum_reward += m.mean_reward;
      u.sum_success += m.success_rate;
      u.sum_cf += m.collision_free_success_rate;
      u.sum_crash += m.crash_rate;
      u.sum_trans += m.mean_r_trans;
      u.sum_col += m.mean_abs_r_col;
      u.sum_free += m.mean_r_free;
    }
    for (int i = 0; i < env.drones(b); ++i) {
      const int e = env.drone_offset(b) + i;
      const std::size_t k = S.at(t, e);
      int& es = I.ep_step[static_cast<std::size_t>(e)];
      // Still flying when the episode hit its time limit, or when the rollout ends: bootstrap from the
      // state reached (the final state of the episode, or the current one).
      const bool flying = S.active[k] && !S.terminated[k];
      if (flying && (ended || t == u.T - 1)) {
        Bootstrap bs{t, e, {}};
        const double* f = (ended ? env.final_features() : env.features()) + static_cast<std::size_t>(e) * u.F;
        features_to_row(I.layout, f, es + 1, bs.row);
        u.boots.push_back(std::move(bs));
        if (ended) S.truncated[k] = 1;
      }
      if (ended) {
        es = 0;
        u.pol->reset(e);
        if (I.teacher && i == 0) I.teacher->reset(b);
      } else {
        ++es;
      }
    }
  }
}

void PpoTrainer::sum_rollout_metrics(Update& u) {
  UpdateStats& st = u.st;
  // The rollout's episode metrics and teacher labels, over every rank.
  double episodes = st.episodes, active_steps = static_cast<double>(u.active_steps);
  u.timed([&] {
    sum_over_ranks(
        *peers_, {&episodes, &u.sum_reward, &u.sum_success, &u.sum_cf, &u.sum_crash, &u.sum_trans, &u.sum_col,
                  &u.sum_free, &st.imitation_labelled, &st.teacher_speed, &active_steps});
  });
  st.episodes = static_cast<int>(episodes);
  u.active_steps = static_cast<long>(active_steps);
  if (st.imitation_labelled > 0) st.teacher_speed /= st.imitation_labelled;
  if (u.active_steps > 0) st.imitation_labelled /= static_cast<double>(u.active_steps);
}

// ---- Values, old log-probabilities and advantages ------------------------------------------------------

void PpoTrainer::build_unit_batch(Update& u, const std::vector<int>& units) {
  Impl& I = *impl_;
  const RolloutStorage& S = I.store;
  clear_batch(I.batch);
  u.idx.clear();
  std::vector<int> rows;
  for (int unit : units) {
    const int e = unit / u.n_chunks, c0 = (unit % u.n_chunks) * u.chunk, c1 = std::min(u.T, c0 + u.chunk);
    rows.clear();
    for (int t = c0; t < c1; ++t)
      if (S.active[S.at(t, e)]) {
        rows.push_back(t);
        u.idx.push_back(S.at(t, e));
      }
    if (rows.empty()) continue;
    // Context rows before the chunk (rows of an earlier episode are masked by the model).
    append_segment(S.tracks[static_cast<std::size_t>(e)], std::max(0, c0 - u.context), c1, rows, I.batch);
  }
}

void PpoTrainer::sample_logp(Update& u, const float* log_std_now) const {
  const RolloutStorage& S = impl_->store;
  u.a.resize(u.idx.size() * 4);
  u.lp.resize(u.idx.size());
  for (std::size_t i = 0; i < u.idx.size(); ++i)
    std::copy_n(S.actions.data() + u.idx[i] * 4, 4, u.a.data() + 4 * i);
  trainer::layers::gaussian_log_prob(u.lp.data(), impl_->out.mu.data(), log_std_now, u.a.data(),
                                     static_cast<int>(u.idx.size()), u.A, u.flown);
}

void PpoTrainer::compute_values(Update& u) {
  Impl& I = *impl_;
  RolloutStorage& S = I.store;
  const auto t0 = Clock::now();
  // One forward over the rollout, in the units the epochs use.
  for (int g = 0; g < u.groups; ++g) {
    std::vector<int> ds;
    for (int unit = g; unit < u.U; unit += u.groups) ds.push_back(unit);
    build_unit_batch(u, ds);
    if (u.idx.empty()) continue;
    I.batch.validate(def_.model);
    model_->forward(I.batch, I.ws, I.out);
    sample_logp(u, model_->log_std());
    for (std::size_t i = 0; i < u.idx.size(); ++i) {
      S.values[u.idx[i]] = I.out.value[i];
      S.logp[u.idx[i]] = u.lp[i];
      for (int j = 0; j < u.A; ++j)
        u.st.rollout_mu_gap =
            std::max(u.st.rollout_mu_gap,
                     static_cast<double>(
                         std::fabs(I.out.mu[i * static_cast<std::size_t>(u.A) + static_cast<std::size_t>(j)] -
                                   u.mu_rollout[u.idx[i] * 4 + static_cast<std::size_t>(j)])));
    }
  }
  const std::vector<double> boot_value = bootstrap_values(u);
  u.st.seconds_forward += seconds_since(t0);
  for (int t = 0; t < u.T; ++t)
    for (int e = 0; e < u.E; ++e)
      if (t + 1 < u.T) S.next_values[S.at(t, e)] = S.values[S.at(t + 1, e)];
  for (std::size_t i = 0; i < u.boots.size(); ++i)
    S.next_values[S.at(u.boots[i].t, u.boots[i].e)] = boot_value[i];
}

std::vector<double> PpoTrainer::bootstrap_values(const Update& u) {
  Impl& I = *impl_;
  std::vector<double> boot_value(u.boots.size(), 0.0);
  if (u.boots.empty()) return boot_value;
  clear_batch(I.batch);
  for (const auto& bs : u.boots)
    append_bootstrap_segment(I.store.tracks[static_cast<std::size_t>(bs.e)], bs.t + 1, u.context, bs.row,
                             I.batch);
  I.batch.validate(def_.model);
  model_->forward(I.batch, I.ws, I.out);
  for (std::size_t i = 0; i < u.boots.size(); ++i) boot_value[i] = I.out.value[i];
  return boot_value;
}

void PpoTrainer::compute_advantages(Update& u) const {
  const RolloutStorage& S = impl_->store;
  GaeInput gi{u.T,
              u.E,
              S.rewards.data(),
              S.values.data(),
              S.next_values.data(),
              S.terminated.data(),
              S.truncated.data()};
  compute_gae(gi, GaeParams{def_.ppo.gamma, def_.ppo.gae_lambda}, u.adv, u.ret);
}

// ---- PPO epochs: minibatch SGD over groups of (drone, chunk) units -------------------------------------

void PpoTrainer::run_epochs(Update& u) {
  const PpoDef& P = def_.ppo;
  UpdateStats& st = u.st;
  u.lr = P.anneal_lr ? annealed_lr(P.lr, update_, def_.total_updates, P.anneal_from) : P.lr;
  st.lr = u.lr;
  // The imitation weight falls linearly from imitation_coef to 0 at imitation_until of the run.
  u.imit = impl_->teacher
               ? P.imitation_coef *
                     std::max(0.0, 1.0 - static_cast<double>(update_) /
                                             (P.imitation_until * static_cast<double>(def_.total_updates)))
               : 0.0;
  st.imitation_coef = u.imit;
  draw_minibatch_orders(u);
  minibatch_statistics(u);
  for (int epoch = 0; epoch < P.epochs; ++epoch)
    for (int g = 0; g < u.groups; ++g)
      if (u.mb_stats[4 * static_cast<std::size_t>(epoch * u.groups + g)] != 0)  // on every rank alike
        minibatch_step(u, epoch, g);
  u.timed([&] {  // the shares of the minibatch losses, over every rank
    sum_over_ranks(*peers_, {&st.actor_loss, &st.critic_loss, &st.pred_loss, &st.approx_kl, &st.clip_fraction,
                             &st.imitation_loss});
  });
  if (!all_finite(model_->params))
    throw NonFiniteError("parameters became non-finite at update " + std::to_string(update_ + 1));
  if (u.n_mb > 0) {
    st.actor_loss /= u.n_mb;
    st.critic_loss /= u.n_mb;
    st.pred_loss /= u.n_mb;
    st.entropy /= u.n_mb;
    st.approx_kl /= u.n_mb;
    st.clip_fraction /= u.n_mb;
    st.grad_norm /= u.n_mb;
    st.imitation_loss /= u.n_mb;
  }
}

void PpoTrainer::draw_minibatch_orders(Update& u) {
  // Every epoch's order is drawn up front from the one stream (nothing else draws from it until the next
  // rollout), so the ranks can agree on each minibatch's statistics before the first step.
  u.orders.assign(static_cast<std::size_t>(def_.ppo.epochs),
                  std::vector<int>(static_cast<std::size_t>(u.U_all)));
  for (auto& order : u.orders) {
    for (int e = 0; e < u.U_all; ++e) order[static_cast<std::size_t>(e)] = e;
    for (int e = u.U_all - 1; e > 0; --e)  // Fisher-Yates with the trainer's stream
      std::swap(order[static_cast<std::size_t>(e)],
                order[formats::splitmix64(rng_state_) % static_cast<std::uint64_t>(e + 1)]);
  }
}

void PpoTrainer::minibatch_statistics(Update& u) {
  const RolloutStorage& S = impl_->store;
  const int epochs = def_.ppo.epochs, groups = u.groups;
  const int n_steps_total = epochs * groups;
  u.mb_stats.assign(static_cast<std::size_t>(n_steps_total) * 4, 0.0);
  u.mb_spread.assign(static_cast<std::size_t>(n_steps_total), 0.0);
  u.mb_pairs.assign(static_cast<std::size_t>(n_steps_total), 0);
  // The model pairs consecutive samples of a unit that do not start an episode.
  for (int epoch = 0; epoch < epochs; ++epoch)
    for (int g = 0; g < groups; ++g) {
      const std::size_t q = static_cast<std::size_t>(epoch * groups + g);
      double* m = u.mb_stats.data() + 4 * q;
      for (int unit : u.local_units(epoch, g))
        u.unit_rows(S, unit, [&](int e, int t) {
          const std::size_t k = S.at(t, e);
          m[0] += 1;
          m[1] += u.adv[k];
          m[2] += S.has_teacher.empty() ? 0 : S.has_teacher[k];
          const int c0 = (unit % u.n_chunks) * u.chunk;
          if (t > c0 && S.active[S.at(t - 1, e)] &&
              S.tracks[static_cast<std::size_t>(e)].rows[static_cast<std::size_t>(t)].ep_step != 0)
            ++u.mb_pairs[q];
        });
      m[3] = static_cast<double>(u.mb_pairs[q]);
    }
  u.timed([&] { peers_->sum(u.mb_stats.data(), u.mb_stats.size()); });
  for (int epoch = 0; epoch < epochs; ++epoch)
    for (int g = 0; g < groups; ++g) {
      const std::size_t q = static_cast<std::size_t>(epoch * groups + g);
      const double mean = u.mb_stats[4 * q + 1] * (1.0 / u.mb_stats[4 * q]);
      for (int unit : u.local_units(epoch, g))
        u.unit_rows(S, unit, [&](int e, int t) {
          const double dev = u.adv[S.at(t, e)] - mean;
          u.mb_spread[q] += dev * dev;
        });
    }
  u.timed([&] { peers_->sum(u.mb_spread.data(), u.mb_spread.size()); });
}

void PpoTrainer::minibatch_step(Update& u, int epoch, int g) {
  const PpoDef& P = def_.ppo;
  UpdateStats& st = u.st;
  build_unit_batch(u, u.local_units(epoch, g));
  const double ent = trainer::layers::gaussian_entropy(model_->log_std(), u.flown);
  MinibatchLoss loss;
  model_->zero_grad();
  // This rank's part of the minibatch (it may hold none of it).
  if (!u.idx.empty()) loss = minibatch_gradients(u, static_cast<std::size_t>(epoch * u.groups + g), ent);
  // The entropy bonus is a term of the whole minibatch, not of its samples: rank 0 adds it once.
  if (peers_->rank() == 0)
    trainer::layers::gaussian_entropy_backward(model_->grad("actor.log_std"), static_cast<float>(-P.ent_coef),
                                               u.flown);
  // The one allreduce of the step: the flat gradient buffer, summed (each rank's part is already
  // divided by the whole minibatch's counts).
  u.timed([&] { peers_->sum(model_->grads.data(), model_->grads.size()); });

  const auto t0 = Clock::now();
  const double norm = trainer::clip_grad_norm(model_->grads.data(), model_->grads.size(), P.max_grad_norm);
  if (!std::isfinite(norm))
    throw NonFiniteError("gradient norm is not finite at update " + std::to_string(update_ + 1));
  trainer::adam_step(model_->params.data(), model_->grads.data(), opt_, adam_config(P), u.lr);
  st.seconds_optim += seconds_since(t0);

  ++u.n_mb;
  st.actor_loss += loss.ppo.actor_loss;  // this rank's share: the ranks' shares sum to the minibatch's
  st.critic_loss += loss.ppo.critic_loss;
  st.pred_loss += loss.pred;
  st.entropy += ent;
  st.approx_kl += loss.ppo.approx_kl;
  st.clip_fraction += loss.ppo.clip_fraction;
  st.grad_norm += norm;
  st.imitation_loss += loss.imit;
}

namespace {

// The predictor's loss: the mean squared error over the minibatch's pairs (pairs_all, every rank's) and
// d_temporal components; dpred receives coef times its gradient.
double predictor_loss(const trainer::Outputs<float>& out, double pairs_all, double coef, int dt,
                      trainer::AVec<float>& dpred) {
  double loss = 0;
  dpred.assign(static_cast<std::size_t>(out.n_pairs()) * dt, 0.0f);
  for (std::size_t k = 0; k < dpred.size(); ++k) {
    const double diff = out.pred[k] - out.pred_target[k];
    loss += diff * diff;
    dpred[k] = static_cast<float>(coef * 2.0 * diff / (pairs_all * dt));
  }
  if (pairs_all > 0) loss /= pairs_all * dt;
  return loss;
}

// The imitation term: 0.5 mean over the minibatch's labelled samples (`labelled`, every rank's) of
// |mu - a_teacher|^2 on the flown components; dmu [samples, A] accumulates coef times its gradient.
double imitation_loss(const RolloutStorage& S, const std::vector<std::size_t>& idx,
                      const trainer::Outputs<float>& out, int A, int flown, double coef, double labelled,
                      trainer::AVec<float>& dmu) {
  double loss = 0;
  for (std::size_t i = 0; i < idx.size(); ++i) {
    if (!S.has_teacher[idx[i]]) continue;
    for (int j = 0; j < flown; ++j) {
      const std::size_t k = i * static_cast<std::size_t>(A) + static_cast<std::size_t>(j);
      const double diff =
          static_cast<double>(out.mu[k]) - S.teacher[idx[i] * 4 + static_cast<std::size_t>(j)];
      loss += 0.5 * diff * diff / labelled;
      dmu[k] += static_cast<float>(coef * diff / labelled);
    }
  }
  return loss;
}

}  // namespace

PpoTrainer::MinibatchLoss PpoTrainer::minibatch_gradients(Update& u, std::size_t q, double ent) {
  Impl& I = *impl_;
  const RolloutStorage& S = I.store;
  const PpoDef& P = def_.ppo;
  const std::vector<std::size_t>& idx = u.idx;
  const int n = static_cast<int>(idx.size()), A = u.A;
  const double n_all = u.mb_stats[4 * q], labelled = u.mb_stats[4 * q + 2], pairs_all = u.mb_stats[4 * q + 3];
  MinibatchLoss loss;
  auto t0 = Clock::now();
  model_->forward(I.batch, I.ws, I.out);
  u.st.seconds_forward += seconds_since(t0);
  if (I.out.n_pairs() != u.mb_pairs[q])
    throw std::logic_error("PpoTrainer: the model formed " + std::to_string(I.out.n_pairs()) +
                           " predictor pairs, the trainer counted " + std::to_string(u.mb_pairs[q]));

  // PPO loss (clipped ratio, value loss) over the whole minibatch's advantage statistics.
  sample_logp(u, model_->log_std());
  std::vector<double> lpd(idx.size()), lpo(idx.size()), ad(idx.size()), vd(idx.size()), vo(idx.size()),
      rd(idx.size());
  for (std::size_t i = 0; i < idx.size(); ++i) {
    lpd[i] = u.lp[i];
    lpo[i] = S.logp[idx[i]];
    ad[i] = u.adv[idx[i]];
    vd[i] = I.out.value[i];
    vo[i] = S.values[idx[i]];
    rd[i] = u.ret[idx[i]];
  }
  PpoLossParams lp_params{P.clip, P.actor_coef, P.critic_coef, P.clip_value, P.norm_adv};
  PpoMinibatch mb{n, lpd.data(), lpo.data(), ad.data(), vd.data(), vo.data(), rd.data()};
  mb.total_size = static_cast<int>(n_all);
  mb.adv_mean = u.mb_stats[4 * q + 1] * (1.0 / n_all);
  mb.adv_std = n_all > 1 ? std::sqrt(u.mb_spread[q] / (n_all - 1)) : 0.0;  // torch .std(): unbiased
  loss.ppo = ppo_loss(mb, lp_params);

  // Predictor loss: mean squared error over the minibatch's pairs.
  trainer::OutputGrads<float>& d = u.d;
  loss.pred = predictor_loss(I.out, pairs_all, P.pred_coef, def_.model.d_temporal, d.dpred);
  const double total = loss.ppo.total + P.pred_coef * loss.pred - P.ent_coef * ent;
  if (!std::isfinite(total))
    throw NonFiniteError("loss is " + std::to_string(total) + " at update " + std::to_string(update_ + 1) +
                         " (actor " + std::to_string(loss.ppo.actor_loss) + ", critic " +
                         std::to_string(loss.ppo.critic_loss) + ")");

  d.dmu.assign(static_cast<std::size_t>(n) * A, 0.0f);
  d.dvalue.assign(static_cast<std::size_t>(n), 0.0f);
  d.dlog_std.assign(static_cast<std::size_t>(A), 0.0f);
  std::vector<float> dlogp(idx.size());
  for (std::size_t i = 0; i < idx.size(); ++i) {
    dlogp[i] = static_cast<float>(loss.ppo.d_logp[i]);
    d.dvalue[i] = static_cast<float>(loss.ppo.d_value[i]);
  }
  trainer::layers::gaussian_log_prob_backward(d.dmu.data(), d.dlog_std.data(), dlogp.data(), I.out.mu.data(),
                                              model_->log_std(), u.a.data(), n, A, u.flown);
  if (u.imit > 0 && labelled > 0)
    loss.imit = imitation_loss(S, idx, I.out, A, u.flown, u.imit, labelled, d.dmu);
  t0 = Clock::now();
  model_->backward(I.batch, I.ws, d);
  u.st.seconds_backward += seconds_since(t0);
  return loss;
}

// ---- After the epochs: the critic's health, the normaliser, the logged means ---------------------------

void PpoTrainer::explained_variance(Update& u) {
  const RolloutStorage& S = impl_->store;
  const std::vector<double>& ret = u.ret;
  double sums[] = {0, 0};  // returns, samples
  for (std::size_t k = 0; k < ret.size(); ++k)
    if (S.active[k]) {
      sums[0] += ret[k];
      ++sums[1];
    }
  u.timed([&] { peers_->sum(sums, 2); });
  if (sums[1] <= 1) return;
  const double mr = sums[0] / sums[1];
  double var[] = {0, 0};  // of the returns, of the value errors
  for (std::size_t k = 0; k < ret.size(); ++k)
    if (S.active[k]) {
      var[0] += (ret[k] - mr) * (ret[k] - mr);
      var[1] += (ret[k] - S.values[k]) * (ret[k] - S.values[k]);
    }
  u.timed([&] { peers_->sum(var, 2); });
  u.st.explained_variance = var[0] > 0 ? 1.0 - var[1] / var[0] : 0.0;
}

namespace {

// The feature rows of every present agent of the rollout, [rows][fd]; the self agent's relative entries
// (columns [obs_dim, fd)) are NaN placeholders: they are 0 by definition and not normalised, and must
// not pull the neighbour statistics toward zero.
std::vector<double> normaliser_rows(const RolloutStorage& S, int fd, int na, int od) {
  std::vector<double> rows;
  for (const auto& tr : S.tracks)
    for (const auto& r : tr.rows)
      for (int k = 0; k < na; ++k) {
        if (r.exists[static_cast<std::size_t>(k)] == 0.0f) continue;
        const float* f = r.feat.data() + k * fd;
        for (int j = 0; j < fd; ++j) rows.push_back(f[j]);
        if (k == 0) {
          const std::size_t base = rows.size() - static_cast<std::size_t>(fd);
          for (int j = od; j < fd; ++j) rows[base + static_cast<std::size_t>(j)] = std::nan("");
        }
      }
  return rows;
}

}  // namespace

void PpoTrainer::update_normaliser(Update& u) {
  if (!def_.ppo.obs_norm) return;
  // Merge this rollout's present agents, per column, skipping the NaN placeholders.
  const int fd = def_.model.feat_dim();
  const std::vector<double> rows =
      normaliser_rows(impl_->store, fd, def_.model.n_agents(), def_.model.obs_dim);
  const ColumnMoments bm = column_moments(rows, fd, [&](std::vector<double>& v) {
    u.timed([&] { peers_->sum(v.data(), v.size()); });  // sums and counts over every rank's rows
  });
  // Columns see different counts (neighbour entries are rarer); merge with the obs count, which is
  // the larger, so every column's statistics move at the same rate.
  norm_stats_.merge(bm.mean, bm.var, bm.count[0]);
  norm_stats_.store_float(model_->norm_mean, model_->norm_var);
}

void PpoTrainer::average_episode_metrics(Update& u) const {
  UpdateStats& st = u.st;
  st.update = update_;
  st.env_steps = env_steps_;
  if (st.episodes <= 0) return;
  st.mean_reward = u.sum_reward / st.episodes;
  st.success_rate = u.sum_success / st.episodes;
  st.cf_success_rate = u.sum_cf / st.episodes;
  st.crash_rate = u.sum_crash / st.episodes;
  st.r_trans = u.sum_trans / st.episodes;
  st.abs_r_col = u.sum_col / st.episodes;
  st.r_free = u.sum_free / st.episodes;
}

void PpoTrainer::check_replicas() const {
  Collective& peers = *peers_;
  if (peers.size() <= 1 || def_.replica_check_every <= 0 || update_ % def_.replica_check_every != 0) return;
  const std::vector<std::uint64_t> hashes = peers.all_gather(replica_hash());
  std::string differ;
  for (std::size_t r = 1; r < hashes.size(); ++r)
    if (hashes[r] != hashes[0]) differ += (differ.empty() ? "" : ", ") + std::to_string(r);
  if (!differ.empty())
    throw ReplicaMismatchError("after update " + std::to_string(update_) + " the parameters of rank(s) " +
                               differ + " differ from rank 0's (replica hash check): the ranks no longer " +
                               "run the same model; mismatched builds or a fault on those ranks");
}

// ---- Checkpoints ----------------------------------------------------------------------------------------

void PpoTrainer::save(const std::string& path) const {
  // Per env of the run: episodes started. Each rank fills its shard's entries, the sum gathers them.
  std::vector<std::uint64_t> env_episodes(def_.maps.size(), 0);
  std::copy(impl_->env.episode_counters().begin(), impl_->env.episode_counters().end(),
            env_episodes.begin() + shard_.begin);
  peers_->sum(env_episodes.data(), env_episodes.size());
  if (peers_->rank() != 0) return;
  trainer::CheckpointMeta meta = flight_metadata(def_, impl_->env.model(0));
  // The rest of the training state: counters, the random stream, the normaliser's running moments.
  nlohmann::json state = {{"update", update_},
                          {"env_steps", env_steps_},
                          {"rng_state", std::to_string(rng_state_)},
                          {"norm_count", norm_stats_.count()},
                          {"norm_mean", norm_stats_.mean()},
                          {"norm_var", norm_stats_.var()},
                          // Per env: episodes started, the counter in the random-start seeds.
                          {"env_episodes", env_episodes}};
  meta.extra["trainer_state"] = state.dump();
  const auto cfg = adam_config(def_.ppo);
  trainer::save_checkpoint(path, *model_, &opt_, &cfg, meta);
}

void PpoTrainer::load(const std::string& path) {
  trainer::Checkpoint c = trainer::load_checkpoint(path);
  const std::string& trainer_state = resumable_trainer_state(c, def_.model, path);
  long update = 0, env_steps = 0;
  std::uint64_t rng = 0;
  std::vector<std::uint64_t> env_episodes;
  RunningStats stats(def_.model.feat_dim());
  try {
    const auto state = nlohmann::json::parse(trainer_state);
    update = state.at("update").get<long>();
    env_steps = state.at("env_steps").get<long>();
    rng = std::stoull(state.at("rng_state").get<std::string>());
    stats.restore(state.at("norm_mean").get<std::vector<double>>(),
                  state.at("norm_var").get<std::vector<double>>(), state.at("norm_count").get<double>());
    env_episodes = state.at("env_episodes").get<std::vector<std::uint64_t>>();
  } catch (const std::exception& e) {
    throw std::runtime_error(path + ": bad trainer state: " + e.what());
  }
  if (env_episodes.size() != def_.maps.size())
    throw std::runtime_error(path + ": its trainer state has " + std::to_string(env_episodes.size()) +
                             " env episode counters, the run has " + std::to_string(def_.maps.size()) +
                             " envs");
  // Everything read and checked: only now replace the live state.
  model_->params = c.model.params;
  model_->norm_mean = c.model.norm_mean;
  model_->norm_var = c.model.norm_var;
  opt_ = c.opt;
  norm_stats_ = stats;
  update_ = update;
  env_steps_ = env_steps;
  rng_state_ = rng;
  impl_->env.set_episode_counters(
      std::vector<std::uint64_t>(env_episodes.begin() + shard_.begin, env_episodes.begin() + shard_.end));
}

std::uint64_t PpoTrainer::state_hash() const {
  std::uint64_t h = formats::kFnv1aOffset;
  h = formats::fnv1a64(h, model_->params.data(), model_->params.size() * sizeof(float));
  h = formats::fnv1a64(h, opt_.m.data(), opt_.m.size() * sizeof(float));
  h = formats::fnv1a64(h, opt_.v.data(), opt_.v.size() * sizeof(float));
  h = formats::fnv1a64(h, model_->norm_mean.data(), model_->norm_mean.size() * sizeof(float));
  h = formats::fnv1a64(h, model_->norm_var.data(), model_->norm_var.size() * sizeof(float));
  h = formats::fnv1a64(h, &rng_state_, sizeof rng_state_);
  const auto& ep = impl_->env.episode_counters();
  h = formats::fnv1a64(h, ep.data(), ep.size() * sizeof(std::uint64_t));
  return h;
}

std::uint64_t PpoTrainer::replica_hash() const {
  std::uint64_t h = formats::kFnv1aOffset;
  h = formats::fnv1a64(h, model_->params.data(), model_->params.size() * sizeof(float));
  h = formats::fnv1a64(h, opt_.m.data(), opt_.m.size() * sizeof(float));
  h = formats::fnv1a64(h, opt_.v.data(), opt_.v.size() * sizeof(float));
  h = formats::fnv1a64(h, &opt_.step, sizeof opt_.step);
  h = formats::fnv1a64(h, model_->norm_mean.data(), model_->norm_mean.size() * sizeof(float));
  h = formats::fnv1a64(h, model_->norm_var.data(), model_->norm_var.size() * sizeof(float));
  h = formats::fnv1a64(h, norm_stats_.mean().data(), norm_stats_.mean().size() * sizeof(double));
  h = formats::fnv1a64(h, norm_stats_.var().data(), norm_stats_.var().size() * sizeof(double));
  const double count = norm_stats_.count();
  h = formats::fnv1a64(h, &count, sizeof count);
  h = formats::fnv1a64(h, &rng_state_, sizeof rng_state_);
  h = formats::fnv1a64(h, &update_, sizeof update_);
  h = formats::fnv1a64(h, &env_steps_, sizeof env_steps_);
  return h;
}

}  // namespace dtppo::ppo
