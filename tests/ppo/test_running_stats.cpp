#include <gtest/gtest.h>

#include <random>

#include "ppo/running_stats.h"

using dtppo::ppo::RunningStats;

TEST(RunningStats, BatchesMergeToTheMomentsOfAllData) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(2.0, 3.0);
  std::vector<double> data(2 * 1000);
  for (auto& x : data) x = n(rng);
  RunningStats s(2, 1e-12);
  s.update(data.data(), 300);
  s.update(data.data() + 600, 700);
  double mean[2] = {0, 0}, var[2] = {0, 0};
  for (int r = 0; r < 1000; ++r)
    for (int j = 0; j < 2; ++j) mean[j] += data[static_cast<std::size_t>(2 * r + j)] / 1000;
  for (int r = 0; r < 1000; ++r)
    for (int j = 0; j < 2; ++j) {
      const double d = data[static_cast<std::size_t>(2 * r + j)] - mean[j];
      var[j] += d * d / 1000;
    }
  for (int j = 0; j < 2; ++j) {
    EXPECT_NEAR(s.mean()[static_cast<std::size_t>(j)], mean[j], 1e-9);
    EXPECT_NEAR(s.var()[static_cast<std::size_t>(j)], var[j], 1e-9);
  }
  EXPECT_NEAR(s.count(), 1000, 1e-9);
}

TEST(RunningStats, RestoreChecksShapes) {
  RunningStats s(3);
  EXPECT_THROW(s.restore({0, 0}, {1, 1}, 5), std::invalid_argument);
  EXPECT_THROW(s.restore({0, 0, 0}, {1, 1, 1}, 0), std::invalid_argument);
  s.restore({1, 2, 3}, {4, 5, 6}, 7);
  EXPECT_EQ(s.mean()[2], 3);
  EXPECT_THROW(RunningStats(0), std::invalid_argument);
}
