#include "sim/batched_env.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>

#include "sim/env_step.h"
#include "sim/map_generator.h"

namespace dtppo::sim {
namespace {

std::uint64_t fnv(std::uint64_t h, const void* p, size_t n) {
  const auto* b = static_cast<const unsigned char*>(p);
  for (size_t i = 0; i < n; ++i) h = (h ^ b[i]) * 1099511628211ull;
  return h;
}

}  // namespace

std::uint64_t hash_env_data(const EnvData& d, std::uint64_t h) {
  for (const auto& dr : d.drones) {
    const QuadState& s = dr.state;
    h = fnv(h, s.pos.data(), sizeof(double) * 3);
    h = fnv(h, s.quat.data(), sizeof(double) * 4);
    h = fnv(h, s.vel.data(), sizeof(double) * 3);
    h = fnv(h, s.body_rates.data(), sizeof(double) * 3);
    h = fnv(h, dr.ctrl.integral_pos_e.data(), sizeof(double) * 3);
    h = fnv(h, dr.ctrl.integral_rpy_e.data(), sizeof(double) * 3);
    h = fnv(h, dr.ctrl.last_rpy.data(), sizeof(double) * 3);
    h = fnv(h, &dr.stats.sum_reward, sizeof(double));
  }
  h = fnv(h, d.obs.data(), sizeof(double) * d.obs.size());
  h = fnv(h, d.features.data(), sizeof(double) * d.features.size());
  h = fnv(h, d.reward.data(), sizeof(double) * d.reward.size());
  h = fnv(h, &d.step, sizeof d.step);
  return h;
}

BatchedEnv::BatchedEnv(const SimDef& def, const std::vector<MapDef>& maps, bool auto_reset)
    : auto_reset_(auto_reset) {
  if (maps.empty()) throw std::invalid_argument("BatchedEnv needs at least one env");
  for (const auto& md : maps) {
    MapDef m = md;
    m.drone_radius = def.flight.drone.collision_radius;
    models_.push_back(std::make_shared<const WorldModel>(def, generate_map(m)));
    offsets_.push_back(total_drones_);
    total_drones_ += models_.back()->drones();
    datas_.push_back(make_env_data(*models_.back()));
  }
  obs_dim_ = models_[0]->obs_dim();
  feature_dim_ = models_[0]->feature_dim();
  const auto n = static_cast<size_t>(total_drones_);
  obs_.assign(n * static_cast<size_t>(obs_dim_), 0.0);
  features_.assign(n * static_cast<size_t>(feature_dim_), 0.0);
  final_features_.assign(n * static_cast<size_t>(feature_dim_), 0.0);
  rewards_.assign(n, 0.0);
  terminated_.assign(n, 0);
  truncated_.assign(n, 0);
  collided_.assign(n, 0);
  ended_.assign(maps.size(), 0);
  episodes_.assign(maps.size(), 0);
  for (size_t b = 0; b < maps.size(); ++b) streams_.push_back(b);
  metrics_.resize(maps.size());
  if (def.episode.random_starts)
    for (int b = 0; b < num_envs(); ++b)
      env_reset(*models_[static_cast<size_t>(b)], datas_[static_cast<size_t>(b)], episode_seed(b));
  for (int b = 0; b < num_envs(); ++b) gather(b, false);
}

std::uint64_t BatchedEnv::episode_seed(int b) {
  const auto ub = static_cast<size_t>(b);
  const std::uint64_t e = ++episodes_[ub];
  return (models_[ub]->map().def.seed * 1000003ull + streams_[ub]) * 1000033ull + e;
}

void BatchedEnv::set_stream_ids(std::vector<std::uint64_t> ids) {
  if (ids.size() != streams_.size()) throw std::invalid_argument("BatchedEnv: one stream id per env");
  streams_ = std::move(ids);
  std::fill(episodes_.begin(), episodes_.end(), 0);
}

void BatchedEnv::set_episode_counters(const std::vector<std::uint64_t>& counters) {
  if (counters.size() != episodes_.size())
    throw std::invalid_argument("BatchedEnv: " + std::to_string(counters.size()) + " episode counters for " +
                                std::to_string(episodes_.size()) + " envs");
  episodes_ = counters;
}

void BatchedEnv::gather(int b, bool final_only) {
  const EnvData& d = datas_[static_cast<size_t>(b)];
  const size_t off = static_cast<size_t>(offsets_[static_cast<size_t>(b)]);
  const size_t n = d.drones.size();
  const size_t fd = static_cast<size_t>(feature_dim_), od = static_cast<size_t>(obs_dim_);
  if (final_only) {
    std::memcpy(final_features_.data() + off * fd, d.features.data(), sizeof(double) * n * fd);
    return;
  }
  std::memcpy(obs_.data() + off * od, d.obs.data(), sizeof(double) * n * od);
  std::memcpy(features_.data() + off * fd, d.features.data(), sizeof(double) * n * fd);
}

void BatchedEnv::reset(ThreadPool* pool) {
  auto task = [this](int b) {
    env_reset(*models_[static_cast<size_t>(b)], datas_[static_cast<size_t>(b)], episode_seed(b));
    ended_[static_cast<size_t>(b)] = 0;
    gather(b, false);
  };
  if (pool)
    pool->parallel_for(num_envs(), task);
  else
    for (int b = 0; b < num_envs(); ++b) task(b);
}

void BatchedEnv::step_env(int b, const double* actions) {
  const auto ub = static_cast<size_t>(b);
  const WorldModel& m = *models_[ub];
  EnvData& d = datas_[ub];
  const size_t off = static_cast<size_t>(offsets_[ub]);
  if (d.done) env_reset(m, d, episode_seed(b));  // only without auto_reset
  env_step(m, d, actions + 4 * off);
  for (size_t i = 0; i < d.drones.size(); ++i) {
    rewards_[off + i] = d.reward[i];
    terminated_[off + i] = d.terminated[i];
    truncated_[off + i] = d.truncated[i];
    collided_[off + i] = d.collided[i];
  }
  ended_[ub] = d.done;
  if (d.done) {
    metrics_[ub] = d.metrics;
    gather(b, true);
    if (auto_reset_) env_reset(m, d, episode_seed(b));
  }
  gather(b, false);
}

void BatchedEnv::step(const double* actions, ThreadPool* pool) {
  auto task = [this, actions](int b) { step_env(b, actions); };
  if (pool)
    pool->parallel_for(num_envs(), task);
  else
    for (int b = 0; b < num_envs(); ++b) task(b);
}

std::uint64_t BatchedEnv::state_hash() const {
  std::uint64_t h = 1469598103934665603ull;
  for (const auto& d : datas_) h = hash_env_data(d, h);
  h = fnv(h, rewards_.data(), sizeof(double) * rewards_.size());
  return h;
}

}  // namespace dtppo::sim
