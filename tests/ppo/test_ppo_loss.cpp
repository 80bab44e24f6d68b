#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ppo/ppo_loss.h"

using namespace dtppo::ppo;

namespace {

struct Batch {
  std::vector<double> logp, logp_old, adv, v, v_old, ret;
  PpoMinibatch view() const {
    return {static_cast<int>(logp.size()),
            logp.data(),
            logp_old.data(),
            adv.data(),
            v.data(),
            v_old.data(),
            ret.data()};
  }
};

Batch random_batch(int n, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0, 1);
  Batch b;
  for (int i = 0; i < n; ++i) {
    b.logp_old.push_back(g(rng));
    b.logp.push_back(b.logp_old.back() + 0.3 * g(rng));  // some ratios outside [0.8, 1.2]
    b.adv.push_back(g(rng));
    b.v_old.push_back(g(rng));
    b.v.push_back(b.v_old.back() + 0.3 * g(rng));
    b.ret.push_back(g(rng));
  }
  return b;
}

}  // namespace

// The analytic gradient equals central differences of the loss (away from the clip kinks).
TEST(PpoLoss, GradientMatchesFiniteDifferences) {
  for (bool clip_value : {false, true}) {
    Batch b = random_batch(64, 11);
    PpoLossParams p;
    p.clip_value = clip_value;
    p.critic_coef = 0.7;
    const auto r = ppo_loss(b.view(), p);
    EXPECT_GT(r.clip_fraction, 0.1);
    const double h = 1e-6;
    for (std::size_t i = 0; i < b.logp.size(); ++i) {
      for (auto* vec : {&b.logp, &b.v}) {
        const double x = (*vec)[i];
        (*vec)[i] = x + h;
        const double up = ppo_loss(b.view(), p).total;
        (*vec)[i] = x - h;
        const double down = ppo_loss(b.view(), p).total;
        (*vec)[i] = x;
        const double fd = (up - down) / (2 * h);
        const double g = vec == &b.logp ? r.d_logp[i] : r.d_value[i];
        EXPECT_NEAR(g, fd, 1e-7) << "sample " << i << (vec == &b.logp ? " logp" : " value");
      }
    }
  }
}

TEST(PpoLoss, OnPolicyRatioIsOneAndKlIsZero) {
  Batch b = random_batch(16, 5);
  b.logp = b.logp_old;
  const auto r = ppo_loss(b.view(), PpoLossParams{});
  EXPECT_NEAR(r.approx_kl, 0.0, 1e-15);
  EXPECT_EQ(r.clip_fraction, 0.0);
  // Normalised advantages have zero mean, so the on-policy surrogate is zero.
  EXPECT_NEAR(r.actor_loss, 0.0, 1e-12);
}

TEST(PpoLoss, LearningRateAnnealsLinearlyToZero) {
  EXPECT_DOUBLE_EQ(annealed_lr(5e-4, 0, 10), 5e-4);
  EXPECT_DOUBLE_EQ(annealed_lr(5e-4, 5, 10), 2.5e-4);
  EXPECT_DOUBLE_EQ(annealed_lr(5e-4, 10, 10), 0.0);
  EXPECT_DOUBLE_EQ(annealed_lr(5e-4, 12, 10), 0.0);
}

TEST(PpoLoss, LearningRateHoldsThenAnnealsFromTheGivenFraction) {
  EXPECT_DOUBLE_EQ(annealed_lr(5e-4, 0, 10, 0.6), 5e-4);
  EXPECT_DOUBLE_EQ(annealed_lr(5e-4, 6, 10, 0.6), 5e-4);
  EXPECT_DOUBLE_EQ(annealed_lr(5e-4, 8, 10, 0.6), 2.5e-4);
  EXPECT_DOUBLE_EQ(annealed_lr(5e-4, 10, 10, 0.6), 0.0);
  EXPECT_DOUBLE_EQ(annealed_lr(5e-4, 11, 10, 0.6), 0.0);
}

TEST(PpoLoss, RejectsAnEmptyMinibatch) {
  EXPECT_THROW(ppo_loss(PpoMinibatch{}, PpoLossParams{}), std::invalid_argument);
}

// A minibatch split over two ranks (each part with the whole minibatch's size and advantage statistics)
// sums to the whole minibatch's loss and gradient: how a data-parallel update weights uneven shards.
TEST(PpoLoss, PartsWithTheWholeStatisticsSumToTheWhole) {
  const Batch b = random_batch(37, 11);
  PpoLossParams p;
  p.clip_value = true;
  const auto whole = ppo_loss(b.view(), p);
  double mean = 0, var = 0;
  for (double a : b.adv) mean += a;
  mean /= 37;
  for (double a : b.adv) var += (a - mean) * (a - mean);
  const double std = std::sqrt(var / 36);
  const int cut = 10;  // uneven parts: 10 and 27 samples
  PpoMinibatch first = b.view(), second = b.view();
  first.size = cut;
  second.size = 37 - cut;
  for (PpoMinibatch* part : {&first, &second}) {
    part->total_size = 37;
    part->adv_mean = mean;
    part->adv_std = std;
  }
  second.logp += cut;
  second.logp_old += cut;
  second.advantages += cut;
  second.values += cut;
  second.values_old += cut;
  second.returns += cut;
  const auto r1 = ppo_loss(first, p), r2 = ppo_loss(second, p);
  EXPECT_NEAR(r1.total + r2.total, whole.total, 1e-12);
  EXPECT_NEAR(r1.approx_kl + r2.approx_kl, whole.approx_kl, 1e-12);
  EXPECT_NEAR(r1.clip_fraction + r2.clip_fraction, whole.clip_fraction, 1e-12);
  for (int i = 0; i < 37; ++i) {
    const auto& part = i < cut ? r1 : r2;
    const auto k = static_cast<std::size_t>(i < cut ? i : i - cut);
    EXPECT_NEAR(part.d_logp[k], whole.d_logp[static_cast<std::size_t>(i)], 1e-12) << i;
    EXPECT_NEAR(part.d_value[k], whole.d_value[static_cast<std::size_t>(i)], 1e-12) << i;
  }
  PpoMinibatch bad = first;
  bad.total_size = cut - 1;
  EXPECT_THROW(ppo_loss(bad, p), std::invalid_argument);
}
