// Results do not depend on the thread count: the hash of the whole state after
// 1000 steps with 1 and 2 threads.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/batched_env.h"
#include "sim/map_presets.h"
#include "sim/rng.h"

namespace dtppo::sim {
namespace {

std::uint64_t run(int threads) {
  SimDef def = DefaultSimDef();
  def.episode.max_seconds = 8;  // several auto-resets inside 1000 steps
  def.episode.random_starts = true;
  BatchedEnv env(def,
                 {preset_map("I-25"), preset_map("II-50"), preset_map("III-50"), preset_map("III-10-test")});
  ThreadPool pool(threads);
  Rng rng(99);
  std::vector<double> a(static_cast<size_t>(4 * env.total_drones()));
  for (int t = 0; t < 1000; ++t) {
    for (auto& x : a) x = rng.uniform(-1, 1);
    env.step(a.data(), &pool);
  }
  return env.state_hash();
}

TEST(simDeterminism, OneAndTwoThreadsGiveTheSameState) {
  const std::uint64_t h1 = run(1), h2 = run(2);
  std::printf("hash 1 thread %016llx, 2 threads %016llx\n", static_cast<unsigned long long>(h1),
              static_cast<unsigned long long>(h2));
  EXPECT_EQ(h1, h2);
  EXPECT_EQ(run(1), h1);  // and it is repeatable
}

}  // namespace
}  // namespace dtppo::sim
