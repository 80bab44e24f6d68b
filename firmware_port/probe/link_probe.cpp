// Link probe: a bare-metal program that uses the runtime and nothing else, linked
// without startup files or libc. tests/freestanding/check_symbols.sh inspects
// its symbol table: no malloc, no operator new, no exception machinery.
// It runs init / step / reset of the real C API over a static arena and a blob
// symbol, so the check covers the whole runtime and the blob reader.
#include <stddef.h>
#include <stdint.h>

#include "dtppo/dtppo_rt.h"

// A blob symbol as `dtppo convert --emit c` makes it (here: an empty stand-in;
// the probe only links, it never runs).
extern "C" {
extern const unsigned char dtppo_probe_blob[16];
extern const size_t dtppo_probe_blob_len;
}
alignas(16) const unsigned char dtppo_probe_blob[16] = {0};
const size_t dtppo_probe_blob_len = sizeof dtppo_probe_blob;

namespace {
alignas(16) unsigned char g_arena[64 * 1024];
}

extern "C" [[noreturn]] void dtppo_probe_entry(void) {
  dtppo_rt_ctx ctx;
  const dtppo_rt_feed feed = {1u, 91u, 4u, 48000u};
  volatile int rc =
      dtppo_rt_init(&ctx, dtppo_probe_blob, dtppo_probe_blob_len, g_arena, sizeof g_arena, &feed);
  static const float obs[91] = {0};
  dtppo_rt_agent self = {obs, {0, 0, 0}, {0, 0, 0}, {0, 0, 0, 0}, 0.0f};
  float action[4];
  rc = dtppo_rt_step(&ctx, &self, nullptr, 0u, action);
  float vel[3];
  rc = dtppo_rt_velocity(&ctx, action, vel);
  rc = dtppo_rt_reset(&ctx);
  volatile const char* msg = dtppo_rt_strerror(rc);
  (void)msg;
  volatile float sink = action[0] + vel[0];
  (void)sink;
  for (;;) {
  }
}
