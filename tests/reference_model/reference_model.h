// The plain double-precision reference implementation of docs/MODEL.md,
// written for clarity, not speed: every equation of the page, in its order,
// with full recomputation (no caches, no shortcuts). The runtime's parity tests
// compare against it; the trainer may reuse it for its own parity tests.
#pragma once

#include <cstdint>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "dtppo/formats/model_config.h"

namespace dtppo::reference {

using formats::ModelConfig;
using Vec = std::vector<double>;
using Weights = std::map<std::string, Vec>;  // MODEL.md names, row-major values

// One agent's raw inputs at one step (MODEL.md, section Inputs).
struct AgentInput {
  bool exists = false;
  Vec obs;                        // obs_dim, raw
  double rel_pos[3] = {0, 0, 0};  // p_k - p_i
  double rel_vel[3] = {0, 0, 0};  // v_k - v_i
  Vec prev_action;                // act_dim
  double prev_reward = 0;
};
// Agent 0 is the drone itself (exists = true); 1..n the neighbours, nearest first.
using StepInput = std::vector<AgentInput>;

class Model {
 public:
  Model(const ModelConfig& cfg, Weights w);  // throws std::runtime_error on a missing / mis-sized tensor

  // Normalised feature vectors x_k (n_agents x feat_dim), MODEL.md.
  std::vector<Vec> normalise(const StepInput& in) const;
  // Spatial embedding h_t (dual_t, gru_temporal) or the no_spatial linear layer.
  Vec spatial(const StepInput& in) const;
  // The encoder output y_t for the last step of `episode` (steps 0..t),
  // recomputed from scratch over the whole history it depends on.
  Vec encode(const std::vector<StepInput>& episode) const;
  // mu (act_dim), unclipped, for the last step of the episode.
  Vec mu(const std::vector<StepInput>& episode) const;
  // The action the runtime outputs: clip(mu, -1, 1).
  Vec action(const std::vector<StepInput>& episode) const;

  const ModelConfig& config() const { return cfg_; }

 private:
  const Vec& w(const std::string& name) const;
  Vec linear(const std::string& prefix_w, const std::string& prefix_b, const Vec& x) const;
  std::vector<Vec> block(const std::string& prefix, const std::vector<Vec>& X,
                         const std::vector<std::vector<bool>>& allowed) const;
  Vec temporal_window(const std::vector<Vec>& h_hist) const;
  Vec temporal_causal(const std::vector<Vec>& h_hist) const;
  Vec gru(const std::vector<Vec>& h_hist) const;
  Vec concat(const StepInput& in) const;

  ModelConfig cfg_;
  Weights w_;
};

// Random weights with the shapes of for_each_tensor(cfg) (and the critic,
// log_std and predictor tensors a checkpoint also holds when `checkpoint_extras`).
// Scales like PyTorch's default init (U(-1/sqrt(in), 1/sqrt(in))); LN gains
// around 1; norm.var in [0.5, 2].
Weights random_weights(const ModelConfig& cfg, std::uint32_t seed, bool checkpoint_extras = false);
// Shape of a tensor by name for the extras (critic.*, actor.log_std, pred.*).
std::vector<std::int64_t> extra_shape(const ModelConfig& cfg, const std::string& name);

// A random episode of `steps` steps with `n_present` neighbours (<= n_neighbors);
// raw observations of a realistic spread (a few units).
std::vector<StepInput> random_episode(const ModelConfig& cfg, std::uint32_t steps, std::uint32_t n_present,
                                      std::uint32_t seed);

}  // namespace dtppo::reference
