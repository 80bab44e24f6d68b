#include "ppo_loss.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace dtppo::ppo {

PpoLossResult ppo_loss(const PpoMinibatch& mb, const PpoLossParams& p) {
  if (mb.size <= 0) throw std::invalid_argument("ppo_loss: empty minibatch");
  if (mb.total_size != 0 && mb.total_size < mb.size)
    throw std::invalid_argument("ppo_loss: total_size is smaller than the samples held");
  const auto n = static_cast<std::size_t>(mb.size);
  const double inv_n = 1.0 / static_cast<double>(mb.total_size > 0 ? mb.total_size : mb.size);

  // Advantage normalisation (a constant of the loss: no gradient flows through it).
  std::vector<double> adv(mb.advantages, mb.advantages + n);
  if (mb.total_size > 0) {
    if (p.normalize_advantages && mb.total_size > 1)
      for (double& a : adv) a = (a - mb.adv_mean) / (mb.adv_std + 1e-8);
  } else if (p.normalize_advantages && n > 1) {
    double mean = 0, var = 0;
    for (double a : adv) mean += a;
    mean *= inv_n;
    for (double a : adv) var += (a - mean) * (a - mean);
    const double std = std::sqrt(var / static_cast<double>(n - 1));  // torch .std(): unbiased
    for (double& a : adv) a = (a - mean) / (std + 1e-8);
  }

  PpoLossResult r;
  r.d_logp.assign(n, 0.0);
  r.d_value.assign(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const double log_ratio = mb.logp[i] - mb.logp_old[i];
    const double rho = std::exp(log_ratio);
    const double clipped = std::clamp(rho, 1.0 - p.clip, 1.0 + p.clip);
    const double unclipped_obj = rho * adv[i];
    const double clipped_obj = clipped * adv[i];
    // min(): the gradient flows only through the unclipped term when it is the smaller one.
    if (unclipped_obj <= clipped_obj) {
      r.actor_loss -= unclipped_obj * inv_n;
      r.d_logp[i] = -p.actor_coef * unclipped_obj * inv_n;  // d(rho)/d(logp) = rho
    } else {
      r.actor_loss -= clipped_obj * inv_n;
    }
    r.approx_kl += ((rho - 1.0) - log_ratio) * inv_n;
    if (std::abs(rho - 1.0) > p.clip) r.clip_fraction += inv_n;

    const double err = mb.values[i] - mb.returns[i];
    if (p.clip_value) {
      const double v_clipped =
          mb.values_old[i] + std::clamp(mb.values[i] - mb.values_old[i], -p.clip, p.clip);
      const double err_c = v_clipped - mb.returns[i];
      if (err * err >= err_c * err_c) {
        r.critic_loss += 0.5 * err * err * inv_n;
        r.d_value[i] = p.critic_coef * err * inv_n;
      } else {
        r.critic_loss += 0.5 * err_c * err_c * inv_n;
        const bool inside = std::abs(mb.values[i] - mb.values_old[i]) < p.clip;
        r.d_value[i] = inside ? p.critic_coef * err_c * inv_n : 0.0;
      }
    } else {
      r.critic_loss += 0.5 * err * err * inv_n;
      r.d_value[i] = p.critic_coef * err * inv_n;
    }
  }
  r.total = p.actor_coef * r.actor_loss + p.critic_coef * r.critic_loss;
  return r;
}

}  // namespace dtppo::ppo
