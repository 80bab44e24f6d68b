#include <gtest/gtest.h>

#include <cmath>

#include "ppo/gae.h"

using namespace dtppo::ppo;

TEST(Gae, OneEpisodeMatchesTheHandComputedSum) {
  // 3 steps, no termination, bootstrap at the end: A_t = sum_k (g l)^k delta_{t+k}.
  const double r[3] = {1, 0, 2}, v[3] = {0.5, 0.25, 1}, nv[3] = {0.25, 1, 3};
  const std::uint8_t term[3] = {0, 0, 0}, trunc[3] = {0, 0, 0};
  GaeInput in{3, 1, r, v, nv, term, trunc};
  GaeParams p{0.9, 0.8};
  std::vector<double> adv, ret;
  compute_gae(in, p, adv, ret);
  double d[3];
  for (int t = 0; t < 3; ++t) d[t] = r[t] + 0.9 * nv[t] - v[t];
  const double gl = 0.9 * 0.8;
  EXPECT_NEAR(adv[2], d[2], 1e-15);
  EXPECT_NEAR(adv[1], d[1] + gl * d[2], 1e-15);
  EXPECT_NEAR(adv[0], d[0] + gl * d[1] + gl * gl * d[2], 1e-15);
  for (int t = 0; t < 3; ++t)
    EXPECT_DOUBLE_EQ(ret[static_cast<std::size_t>(t)], adv[static_cast<std::size_t>(t)] + v[t]);
}

TEST(Gae, TerminationDropsTheBootstrapTruncationKeepsIt) {
  // Two envs side by side; step 0 ends an episode: env 0 terminated, env 1 truncated.
  const double r[4] = {1, 1, 5, 5}, v[4] = {0, 0, 0, 0}, nv[4] = {10, 10, 0, 0};
  const std::uint8_t term[4] = {1, 0, 0, 0}, trunc[4] = {0, 1, 0, 0};
  GaeInput in{2, 2, r, v, nv, term, trunc};
  std::vector<double> adv, ret;
  compute_gae(in, GaeParams{0.99, 0.95}, adv, ret);
  EXPECT_DOUBLE_EQ(adv[0], 1.0);              // terminated: no value after the end
  EXPECT_DOUBLE_EQ(adv[1], 1.0 + 0.99 * 10);  // truncated: bootstrap from the state reached
  // Neither chain leaks the next episode's reward (5) into step 0.
  EXPECT_DOUBLE_EQ(adv[2], 5.0);
  EXPECT_DOUBLE_EQ(adv[3], 5.0);
}

TEST(Gae, RejectsAnEmptyRollout) {
  GaeInput in;
  std::vector<double> adv, ret;
  EXPECT_THROW(compute_gae(in, GaeParams{}, adv, ret), std::invalid_argument);
}
