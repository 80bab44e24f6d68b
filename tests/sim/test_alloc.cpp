// Stepping allocates nothing: operator new and malloc are counted in this executable.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

// The replacements below pair malloc with free on purpose.
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"

#include "sim/batched_env.h"
#include "sim/env_step.h"
#include "sim/map_generator.h"
#include "sim/map_presets.h"

// Under AddressSanitizer the allocator belongs to ASan: count nothing, skip.
#if defined(__SANITIZE_ADDRESS__)
#define DTPPO_COUNT_ALLOCS 0
#else
#define DTPPO_COUNT_ALLOCS 1
#endif

namespace {
std::atomic<long> g_allocs{0};
std::atomic<bool> g_counting{false};
[[maybe_unused]] void note() {
  if (g_counting.load(std::memory_order_relaxed)) g_allocs.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

#if DTPPO_COUNT_ALLOCS
void* operator new(std::size_t n) {
  note();
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void operator delete(void* p) noexcept {
  std::free(p);
}
void operator delete[](void* p) noexcept {
  std::free(p);
}
void operator delete(void* p, std::size_t) noexcept {
  std::free(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  std::free(p);
}

// malloc itself (libccd, Box2D and C code would call it directly).
extern "C" void* __libc_malloc(std::size_t);
extern "C" void* malloc(std::size_t n) {
  note();
  return __libc_malloc(n);
}
#endif

namespace dtppo::sim {
namespace {

TEST(simAlloc, EnvStepAndResetAllocateNothing) {
  if (!DTPPO_COUNT_ALLOCS) GTEST_SKIP() << "allocation counting is off under ASan";
  SimDef def = DefaultSimDef();
  def.shield.enabled = true;  // the shield's work is on the stack too
  const WorldModel m(def, generate_map(preset_map("III-50")));
  EnvData d = make_env_data(m);
  std::vector<double> a(static_cast<size_t>(4 * m.drones()), 0.7);
  g_allocs = 0;
  g_counting = true;
  for (int t = 0; t < 300; ++t) {
    for (size_t k = 0; k < a.size(); ++k) a[k] = std::sin(0.1 * t + static_cast<double>(k));
    env_step(m, d, a.data());
    if (d.done) env_reset(m, d);
  }
  env_reset(m, d);
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
}

TEST(simAlloc, BatchedStepAllocatesNothingWithAPool) {
  if (!DTPPO_COUNT_ALLOCS) GTEST_SKIP() << "allocation counting is off under ASan";
  SimDef def = DefaultSimDef();
  def.episode.max_seconds = 1.0;  // exercise auto-reset
  def.episode.random_starts = true;
  BatchedEnv env(def, {preset_map("I-50"), preset_map("III-25")});
  ThreadPool pool(2);
  std::vector<double> a(static_cast<size_t>(4 * env.total_drones()), -0.3);
  env.step(a.data(), &pool);  // warm up the workers
  g_allocs = 0;
  g_counting = true;
  for (int t = 0; t < 200; ++t) env.step(a.data(), &pool);
  g_counting = false;
  EXPECT_EQ(g_allocs.load(), 0);
}

TEST(simAlloc, TheCounterWorks) {
  if (!DTPPO_COUNT_ALLOCS) GTEST_SKIP() << "allocation counting is off under ASan";
  g_allocs = 0;
  g_counting = true;
  auto* v = new std::vector<int>(100);
  g_counting = false;
  delete v;
  EXPECT_GE(g_allocs.load(), 2);
}

}  // namespace
}  // namespace dtppo::sim
