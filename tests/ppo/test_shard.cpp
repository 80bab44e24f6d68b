// The documented split of the training maps across ranks (ppo/shard.h): contiguous, sizes differ by at
// most one, every map on exactly one rank, and more ranks than maps refused.
#include <gtest/gtest.h>

#include "ppo/shard.h"

using dtppo::ppo::map_shard;

TEST(MapShard, NineMapsOnTwoAndFourRanks) {
  EXPECT_EQ(map_shard(9, 2, 0).begin, 0);
  EXPECT_EQ(map_shard(9, 2, 0).end, 4);
  EXPECT_EQ(map_shard(9, 2, 1).begin, 4);
  EXPECT_EQ(map_shard(9, 2, 1).end, 9);
  const int sizes[] = {2, 2, 2, 3};
  for (int r = 0; r < 4; ++r) EXPECT_EQ(map_shard(9, 4, r).size(), sizes[r]) << r;
}

TEST(MapShard, EveryMapOnExactlyOneRankForAnyRankCount) {
  for (int maps = 1; maps <= 20; ++maps)
    for (int ranks = 1; ranks <= maps; ++ranks) {
      int next = 0, smallest = maps, largest = 0;
      for (int r = 0; r < ranks; ++r) {
        const auto s = map_shard(maps, ranks, r);
        EXPECT_EQ(s.begin, next) << maps << " maps, " << ranks << " ranks";
        next = s.end;
        smallest = std::min(smallest, s.size());
        largest = std::max(largest, s.size());
      }
      EXPECT_EQ(next, maps);
      EXPECT_GE(smallest, 1);
      EXPECT_LE(largest - smallest, 1);
    }
}

TEST(MapShard, MoreRanksThanMapsIsRefused) {
  EXPECT_THROW(map_shard(9, 10, 0), std::invalid_argument);
  EXPECT_THROW(map_shard(9, 2, 2), std::invalid_argument);
}
