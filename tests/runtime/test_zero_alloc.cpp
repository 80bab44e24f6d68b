// The runtime never allocates: this test binary replaces malloc/new with
// versions that abort while armed, then runs thousands of steps of every
// variant (init, reset and step are all inside the armed region).
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <new>

#include "convert.h"
#include "convert_test_util.h"
#include "rt_test_util.h"

namespace {
bool g_armed = false;  // test-only global: the allocation trap
[[noreturn]] void trap(const char* what) {
  std::fprintf(stderr, "zero-alloc: %s called while armed\n", what);
  std::abort();
}
}  // namespace

extern "C" void* __libc_malloc(std::size_t);
extern "C" void __libc_free(void*);
extern "C" void* __libc_calloc(std::size_t, std::size_t);
extern "C" void* __libc_realloc(void*, std::size_t);
extern "C" void* malloc(std::size_t n) {
  if (g_armed) trap("malloc");
  return __libc_malloc(n);
}
extern "C" void* calloc(std::size_t a, std::size_t b) {
  if (g_armed) trap("calloc");
  return __libc_calloc(a, b);
}
extern "C" void* realloc(void* p, std::size_t n) {
  if (g_armed) trap("realloc");
  return __libc_realloc(p, n);
}
extern "C" void free(void* p) {
  if (g_armed && p != nullptr) trap("free");
  __libc_free(p);
}
void* operator new(std::size_t n) {
  if (g_armed) trap("operator new");
  void* p = __libc_malloc(n == 0 ? 1 : n);
  if (p == nullptr) throw std::bad_alloc();
  return p;
}
void* operator new[](std::size_t n) {
  return operator new(n);
}
void operator delete(void* p) noexcept {
  if (g_armed && p != nullptr) trap("operator delete");
  __libc_free(p);
}
void operator delete[](void* p) noexcept {
  operator delete(p);
}
void operator delete(void* p, std::size_t) noexcept {
  operator delete(p);
}
void operator delete[](void* p, std::size_t) noexcept {
  operator delete(p);
}

namespace dtppo::test {
namespace {

// 3000 decisions of the blob over the episode (a reset every 700) in an arena of `need` bytes, with the
// allocation trap armed from dtppo_rt_init on; adds each action's first component to *sum. The last
// dtppo_rt return code.
int guarded_steps(const formats::ModelConfig& cfg, const formats::AlignedBlob& blob, std::uint8_t* arena,
                  std::size_t need, const std::vector<reference::StepInput>& ep, float* sum) {
  std::vector<RtStep> steps;
  for (const auto& s : ep) steps.push_back(to_rt(s));
  const dtppo_rt_feed feed = default_feed(cfg);
  dtppo_rt_ctx ctx;
  g_armed = true;
  int rc = dtppo_rt_init(&ctx, blob.data(), blob.size, arena, need, &feed);
  for (int i = 0; i < 3000 && rc == DTPPO_RT_OK; ++i) {
    if (i % 700 == 0) rc = dtppo_rt_reset(&ctx);
    RtStep& s = steps[static_cast<std::size_t>(i) % steps.size()];
    float a[4];
    rc = dtppo_rt_step(&ctx, &s.agents[0], &s.agents[1], s.n_neighbors, a);
    *sum += a[0];
  }
  g_armed = false;
  return rc;
}

TEST(ZeroAlloc, TheTrapFires) {
  EXPECT_DEATH(
      {
        g_armed = true;
        volatile void* p = std::malloc(16);
        (void)p;
      },
      "malloc called while armed");
}

TEST(ZeroAlloc, ThousandsOfStepsOfEveryVariant) {
  const std::uint32_t encs[][2] = {{DTPPO_ENCODER_DUAL_T, DTPPO_TEMPORAL_WINDOW},
                                   {DTPPO_ENCODER_DUAL_T, DTPPO_TEMPORAL_CAUSAL},
                                   {DTPPO_ENCODER_MLP, DTPPO_TEMPORAL_WINDOW},
                                   {DTPPO_ENCODER_NO_SPATIAL, DTPPO_TEMPORAL_CAUSAL},
                                   {DTPPO_ENCODER_GRU_TEMPORAL, DTPPO_TEMPORAL_WINDOW}};
  for (const auto& e : encs) {
    formats::ModelConfig cfg{};
    formats::config_preset("mcu", &cfg);
    cfg.encoder = e[0];
    cfg.temporal_mode = e[1];
    const auto w = reference::random_weights(cfg, 4);
    const auto blob = make_blob(cfg, w);
    const std::size_t need = dtppo_rt_arena_bytes_for_config(&cfg);
    std::vector<std::uint8_t> storage(need + 16);
    std::uint8_t* arena =
        storage.data() + ((16u - (reinterpret_cast<std::uintptr_t>(storage.data()) & 15u)) & 15u);
    const auto ep = reference::random_episode(cfg, 50, 3, 5);
    float sum = 0;
    const int rc = guarded_steps(cfg, blob, arena, need, ep, &sum);
    EXPECT_EQ(rc, DTPPO_RT_OK) << dtppo_rt_strerror(rc);
    EXPECT_TRUE(sum == sum);
  }
}

TEST(ZeroAlloc, FixedPointStepsToo) {
  formats::ModelConfig cfg{};
  formats::config_preset("mcu", &cfg);
  cfg.temporal_mode = DTPPO_TEMPORAL_CAUSAL;
  const auto w = reference::random_weights(cfg, 4);
  const formats::Safetensors ck = reference_checkpoint(cfg, w);
  const auto ep = reference::random_episode(cfg, 40, 3, 5);
  const formats::CalibData cd = test::calib_from(cfg, {ep});
  formats::ConvertOptions o;
  o.dtype = "fixed";
  o.calib = &cd;
  const auto r = formats::convert_checkpoint(ck, o);
  const auto blob = formats::aligned_copy(r.blob.data(), r.blob.size());
  const std::size_t need = dtppo_rt_arena_bytes_fixed(&cfg);
  std::vector<std::uint8_t> storage(need + 16);
  std::uint8_t* arena =
      storage.data() + ((16u - (reinterpret_cast<std::uintptr_t>(storage.data()) & 15u)) & 15u);
  float sum = 0;
  const int rc = guarded_steps(cfg, blob, arena, need, ep, &sum);
  EXPECT_EQ(rc, DTPPO_RT_OK) << dtppo_rt_strerror(rc);
}

}  // namespace
}  // namespace dtppo::test
