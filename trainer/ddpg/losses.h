// The two MADDPG losses over the critic (critic.h) and their gradients, templated on the scalar so the
// tests check them against finite differences in double.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "ddpg/critic.h"
#include "model/aligned.h"

namespace dtppo::ddpg {

// Critic: L = mean_s (Q(x_s) - y_s)^2 (CleanRL's F.mse_loss); dp += dL/dparams. q[n] receives Q.
template <class T>
double critic_td_loss(const CriticShape& cs, const T* p, CriticCache<T>& c, const T* x, const T* y, int n,
                      trainer::AVec<T>& q, trainer::AVec<T>& dq, T* dp) {
  trainer::grow(q, static_cast<std::size_t>(n));
  trainer::grow(dq, static_cast<std::size_t>(n));
  critic_forward(cs, p, x, n, c, q.data());
  double loss = 0;
  for (int i = 0; i < n; ++i) {
    const double d = static_cast<double>(q[i]) - static_cast<double>(y[i]);
    loss += d * d / n;
    dq[i] = T(2.0 * d / n);
  }
  critic_backward(cs, p, x, n, c, dq.data(), dp, static_cast<T*>(nullptr));
  return loss;
}

struct ActorLossTerms {
  int act_dim = 4, flown = 3;
  int ego_action = 0;        // offset of the ego's action in a critic input row
  double action_reg = 1e-3;  // MADDPG's p_reg weight
  double imitation_coef = 0;
};

struct ActorLossResult {
  double loss = 0, q_mean = 0, imitation_loss = 0;
};

// Actor: L = -mean_s Q(x_s with a_ego = clip(mu_s, -1, 1)) + action_reg * mean(mu^2)
//            + imitation_coef * 0.5 * sum_{labelled s, flown j} (mu_sj - teacher_sj)^2 / labelled.
// x [n, in] are the samples' critic inputs; their ego-action entries are overwritten here. The clip's
// derivative is 1 inside (-1, 1) and 0 outside (the executed action is the clipped one). Writes
// dmu [n, act_dim] = dL/dmu (the caller runs the actor's backward with it); critic parameters get no
// gradient. teacher/has_teacher may be null (no imitation).
template <class T>
ActorLossResult actor_loss(const CriticShape& cs, const T* p, CriticCache<T>& c, const ActorLossTerms& t,
                           const T* mu, T* x, int n, const T* teacher, const std::uint8_t* has_teacher,
                           trainer::AVec<T>& q, trainer::AVec<T>& dx, T* dmu) {
  ActorLossResult r;
  const int A = t.act_dim;
  const std::size_t in = static_cast<std::size_t>(cs.in);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < A; ++j)
      x[static_cast<std::size_t>(i) * in + static_cast<std::size_t>(t.ego_action + j)] =
          j < t.flown ? std::clamp(mu[i * A + j], T(-1), T(1)) : T(0);
  trainer::grow(q, static_cast<std::size_t>(n));
  trainer::grow(dx, static_cast<std::size_t>(n) * in);
  critic_forward(cs, p, x, n, c, q.data());
  trainer::AVec<T> dq(static_cast<std::size_t>(n), T(-1.0 / n));
  double labelled = 0;
  if (teacher && has_teacher && t.imitation_coef > 0)
    for (int i = 0; i < n; ++i) labelled += has_teacher[i] ? 1 : 0;
  for (int i = 0; i < n; ++i) r.q_mean += static_cast<double>(q[i]) / n;
  critic_backward(cs, p, x, n, c, dq.data(), static_cast<T*>(nullptr), dx.data());
  double reg = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < A; ++j) {
      const std::size_t k = static_cast<std::size_t>(i * A + j);
      const double m = static_cast<double>(mu[k]);
      double g = 0;
      if (j < t.flown && m > -1 && m < 1)
        g += static_cast<double>(
            dx[static_cast<std::size_t>(i) * in + static_cast<std::size_t>(t.ego_action + j)]);
      reg += m * m / (static_cast<double>(n) * A);
      g += t.action_reg * 2.0 * m / (static_cast<double>(n) * A);
      if (labelled > 0 && has_teacher[i] && j < t.flown) {
        const double d = m - static_cast<double>(teacher[k]);
        r.imitation_loss += 0.5 * d * d / labelled;
        g += t.imitation_coef * d / labelled;
      }
      dmu[k] = T(g);
    }
  r.loss = -r.q_mean + t.action_reg * reg + t.imitation_coef * r.imitation_loss;
  return r;
}

}  // namespace dtppo::ddpg
