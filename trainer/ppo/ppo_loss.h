// The PPO objective on one minibatch and its gradient with respect to what the
// model produces (log-probabilities of the taken actions and values). The
// model's backward pass takes it from there (policy head -> encoder).
//   L = c_actor * L_clip + c_critic * L_value - c_entropy * H (+ c_pred * L_pred, in the model)
// L_clip = -mean(min(rho A, clip(rho, 1-eps, 1+eps) A)), rho = exp(logp - logp_old)
// L_value = 0.5 mean((V - R)^2), or with value clipping
//           0.5 mean(max((V - R)^2, (V_old + clip(V - V_old, -eps, eps) - R)^2))
#pragma once

#include <vector>

namespace dtppo::ppo {

struct PpoLossParams {
  double clip = 0.2;                 // epsilon (paper: 0.2)
  double actor_coef = 1.0;           // paper: 1.0
  double critic_coef = 1.0;          // paper: 1.0
  bool clip_value = false;           // CleanRL's clip_vloss
  bool normalize_advantages = true;  // per minibatch, as CleanRL
};

struct PpoMinibatch {
  int size = 0;
  const double* logp = nullptr;      // new log pi(a|s)
  const double* logp_old = nullptr;  // at rollout time
  const double* advantages = nullptr;
  const double* values = nullptr;  // new V(s)
  const double* values_old = nullptr;
  const double* returns = nullptr;
  // A data-parallel run: these `size` samples are this rank's part of a minibatch of `total_size`, so
  // means divide by total_size and advantages are normalised with the whole minibatch's mean and
  // unbiased std (adv_mean, adv_std); summing the results over ranks gives the whole minibatch's loss and
  // gradient. 0: the minibatch is all here and supplies its own statistics.
  int total_size = 0;
  double adv_mean = 0, adv_std = 0;
};

struct PpoLossResult {
  double actor_loss = 0;   // L_clip
  double critic_loss = 0;  // L_value
  double total = 0;        // actor_coef * L_clip + critic_coef * L_value
  double approx_kl = 0;    // mean((rho - 1) - log rho), the low-variance estimator
  double clip_fraction = 0;
  std::vector<double> d_logp;   // dL/dlogp_i (coefficients included)
  std::vector<double> d_value;  // dL/dV_i
};

PpoLossResult ppo_loss(const PpoMinibatch& mb, const PpoLossParams& p);

// Linear learning-rate annealing to 0 at the end of the run (CleanRL's anneal_lr), starting after the
// first `from` fraction of the updates (0: from the first update, as CleanRL; the LR is lr0 before).
inline double annealed_lr(double lr0, long update, long total_updates, double from = 0.0) {
  if (total_updates <= 0) return lr0;
  const double start = from * static_cast<double>(total_updates);
  if (static_cast<double>(update) <= start) return lr0;
  const double frac =
      1.0 - (static_cast<double>(update) - start) / (static_cast<double>(total_updates) - start);
  return lr0 * (frac > 0 ? frac : 0.0);
}

}  // namespace dtppo::ppo
