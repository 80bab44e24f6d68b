// The MADDPG losses over the critic (critic.h), MARDPG's over the recurrent critic (rcritic.h), and their
// gradients, templated on the scalar so the tests check them against finite differences in double.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "ddpg/critic.h"
#include "ddpg/rcritic.h"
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
// gradient. teacher/has_teacher may be null (no imitation). The critic is any Q of the rows of x:
// q_forward(x, n, q) writes q[n]; q_backward(dq, dx) writes dx [n, in] = dQ/dx weighted by dq (of the
// last q_forward). MADDPG's feed-forward critic below, MARDPG's recurrent one (one step from the stored
// history's state) in the trainer.
template <class T, class QForward, class QBackward>
ActorLossResult actor_loss_with(const ActorLossTerms& t, std::size_t in, const T* mu, T* x, int n,
                                const T* teacher, const std::uint8_t* has_teacher, trainer::AVec<T>& q,
                                trainer::AVec<T>& dx, T* dmu, QForward&& q_forward, QBackward&& q_backward) {
  ActorLossResult r;
  const int A = t.act_dim;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < A; ++j)
      x[static_cast<std::size_t>(i) * in + static_cast<std::size_t>(t.ego_action + j)] =
          j < t.flown ? std::clamp(mu[i * A + j], T(-1), T(1)) : T(0);
  trainer::grow(q, static_cast<std::size_t>(n));
  trainer::grow(dx, static_cast<std::size_t>(n) * in);
  q_forward(static_cast<const T*>(x), n, q.data());
  trainer::AVec<T> dq(static_cast<std::size_t>(n), T(-1.0 / n));
  double labelled = 0;
  if (teacher && has_teacher && t.imitation_coef > 0)
    for (int i = 0; i < n; ++i) labelled += has_teacher[i] ? 1 : 0;
  for (int i = 0; i < n; ++i) r.q_mean += static_cast<double>(q[i]) / n;
  q_backward(static_cast<const T*>(dq.data()), dx.data());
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

// The actor loss over MADDPG's feed-forward critic (critic.h).
template <class T>
ActorLossResult actor_loss(const CriticShape& cs, const T* p, CriticCache<T>& c, const ActorLossTerms& t,
                           const T* mu, T* x, int n, const T* teacher, const std::uint8_t* has_teacher,
                           trainer::AVec<T>& q, trainer::AVec<T>& dx, T* dmu) {
  return actor_loss_with(
      t, static_cast<std::size_t>(cs.in), mu, x, n, teacher, has_teacher, q, dx, dmu,
      [&](const T* xx, int nn, T* qq) { critic_forward(cs, p, xx, nn, c, qq); },
      [&](const T* dq, T* dxx) { critic_backward(cs, p, x, n, c, dq, static_cast<T*>(nullptr), dxx); });
}

// MARDPG's critic loss over one truncated-BPTT run (rcritic.h): L = sum_{masked s} (Q_s - y_s)^2 / masked
// over the P*S steps of the run (mask: the steps that are trained, e.g. the chunk's steps where the ego
// flies), from the states g0 (the burn-in's end, detached). dp += dL/dparams; q[P*S] receives Q.
template <class T>
double rcritic_td_loss(const RCriticShape& cs, const T* p, RCriticCache<T>& c, const T* x,
                       const std::uint8_t* valid, int P, int S, const T* g0, const T* y,
                       const std::uint8_t* mask, trainer::AVec<T>& q, trainer::AVec<T>& dq, T* dp) {
  const std::size_t n = static_cast<std::size_t>(P) * static_cast<std::size_t>(S);
  trainer::grow(q, n);
  trainer::grow(dq, n);
  rcritic_forward(cs, p, x, valid, P, S, g0, c, q.data());
  double m = 0;
  for (std::size_t i = 0; i < n; ++i) m += mask[i] ? 1 : 0;
  double loss = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!mask[i] || m == 0) {
      dq[i] = T(0);
      continue;
    }
    const double d = static_cast<double>(q[i]) - static_cast<double>(y[i]);
    loss += d * d / m;
    dq[i] = T(2.0 * d / m);
  }
  rcritic_backward(cs, p, x, c, dq.data(), dp, static_cast<T*>(nullptr), static_cast<T*>(nullptr));
  return loss;
}

}  // namespace dtppo::ddpg
