// Random batches of the documented layout, for tests and benchmarks (not for training).
#pragma once

#include <cstdint>
#include <random>

#include "model.h"

namespace dtppo::trainer {

struct SyntheticBatchSpec {
  int n_segments = 2;
  int seg_len = 12;        // steps per segment
  int n_context = 3;       // leading steps of each segment that are not samples (burn-in / window history)
  int first_ep_step = 5;   // ep_step of a segment's first step (0 = the segment starts an episode)
  int episode_restart = 8; // a new episode starts at this step of every odd segment (-1 = never)
  double p_absent = 0.3;   // probability that a neighbour is padding
};

template <class T>
Batch<T> synthetic_batch(const ModelConfig& c, const SyntheticBatchSpec& s, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0), u01(0.0, 1.0);
  Batch<T> b;
  const int na = c.n_agents(), F = c.feat_dim(), A = c.act_dim;
  b.n_steps = s.n_segments * s.seg_len;
  b.seg_offsets.resize(s.n_segments + 1);
  for (int g = 0; g <= s.n_segments; ++g) b.seg_offsets[g] = g * s.seg_len;
  b.feat.resize(static_cast<std::size_t>(b.n_steps) * na * F);
  b.act_prev.resize(static_cast<std::size_t>(b.n_steps) * na * A);
  b.rew_prev.resize(static_cast<std::size_t>(b.n_steps) * na);
  b.exists.resize(static_cast<std::size_t>(b.n_steps) * na);
  b.ep_step.resize(b.n_steps);
  for (int g = 0; g < s.n_segments; ++g) {
    for (int j = 0; j < s.seg_len; ++j) {
      const int t = g * s.seg_len + j;
      int e = (g % 2 == 0 ? s.first_ep_step : 0) + j;
      if (g % 2 == 1 && s.episode_restart >= 0 && j >= s.episode_restart) e = j - s.episode_restart;
      b.ep_step[t] = e;
      if (j >= s.n_context) b.samples.push_back(t);
    }
  }
  for (std::size_t i = 0; i < b.feat.size(); ++i) b.feat[i] = T(2.0 * u(rng));
  for (std::size_t i = 0; i < b.act_prev.size(); ++i) b.act_prev[i] = T(u(rng));
  for (std::size_t i = 0; i < b.rew_prev.size(); ++i) b.rew_prev[i] = T(0.5 * u(rng));
  for (int t = 0; t < b.n_steps; ++t)
    for (int k = 0; k < na; ++k) {
      const std::size_t ak = static_cast<std::size_t>(t) * na + k;
      const bool present = k == 0 || u01(rng) >= s.p_absent;
      b.exists[ak] = present ? T(1) : T(0);
      if (!present) {
        for (int j = 0; j < F; ++j) b.feat[ak * F + j] = T(0);
        for (int j = 0; j < A; ++j) b.act_prev[ak * A + j] = T(0);
        b.rew_prev[ak] = T(0);
      }
      if (b.ep_step[t] == 0) {  // a_{t-1} = 0, r_{t-1} = 0 at an episode start
        for (int j = 0; j < A; ++j) b.act_prev[ak * A + j] = T(0);
        b.rew_prev[ak] = T(0);
      }
    }
  return b;
}

}  // namespace dtppo::trainer
