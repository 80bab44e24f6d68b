// libFuzzer target for the blob reader. Half of the inputs get their CRC
// fixed up first so the fuzzer reaches the checks behind the CRC.
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "dtppo/dtppo_rt.h"
#include "dtppo/formats/blob.h"

namespace {
alignas(16) uint8_t g_buf[1 << 20];
alignas(16) uint8_t g_arena[1 << 20];
float g_obs[17 * 64];
}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size < 1 || size - 1 > sizeof g_buf) return 0;
  const bool fix_crc = (data[0] & 1u) != 0;
  const size_t n = size - 1;
  memcpy(g_buf, data + 1, n);
  if (fix_crc && n >= 20) {
    uint32_t total = static_cast<uint32_t>(g_buf[12]) | (static_cast<uint32_t>(g_buf[13]) << 8) |
                     (static_cast<uint32_t>(g_buf[14]) << 16) | (static_cast<uint32_t>(g_buf[15]) << 24);
    if (total > n) total = static_cast<uint32_t>(n);
    if (total >= 20) {
      const uint32_t c = dtppo_crc32(0, g_buf + 20, total - 20);
      for (int i = 0; i < 4; ++i) g_buf[16 + i] = static_cast<uint8_t>(c >> (8 * i));
    }
  }
  dtppo::formats::BlobView v;
  if (v.open(g_buf, n) == DTPPO_FMT_OK) {
    dtppo::formats::BlobTensor t;
    volatile uint32_t sink = 0;
    for (uint32_t i = 0; v.tensor(i, &t); ++i) {
      const uint8_t* p = static_cast<const uint8_t*>(t.data);
      if (t.bytes > 0) sink = sink + p[0] + p[t.bytes - 1];
    }
    // A valid blob must also run: init and two steps (UBSan watches the
    // integer path's shifts and products with fuzzed scales and fracs).
    const dtppo_model_config& c = v.config();
    size_t need = 0;
    if (c.obs_dim <= 64 && dtppo_rt_arena_size(g_buf, n, &need) == DTPPO_RT_OK && need <= sizeof g_arena) {
      const dtppo_rt_feed feed{v.bundle().obs_layout_version, c.obs_dim, c.n_neighbors,
                               v.bundle().decision_mhz};
      dtppo_rt_ctx ctx;
      if (dtppo_rt_init(&ctx, g_buf, n, g_arena, need, &feed) == DTPPO_RT_OK) {
        dtppo_rt_agent ag[17];
        for (uint32_t k = 0; k <= c.n_neighbors && k < 17; ++k) {
          ag[k] = dtppo_rt_agent{g_obs + 64 * k, {1, 2, 3}, {0, 1, 0}, {0.5f, -0.5f, 0, 1}, 0.1f};
          for (uint32_t i = 0; i < c.obs_dim; ++i) g_obs[64 * k + i] = static_cast<float>(i % 7) - 3.0f;
        }
        float a[4];
        dtppo_rt_step(&ctx, &ag[0], c.n_neighbors > 0 ? &ag[1] : nullptr, c.n_neighbors, a);
        dtppo_rt_step(&ctx, &ag[0], nullptr, 0, a);
      }
    }
  }
  return 0;
}
