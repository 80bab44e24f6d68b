// fw_host: the flight app as a POSIX process. The link is stdin (peer ->
// firmware) and stdout (firmware -> peer); logs go to stderr. The same source
// is the aarch64 Linux companion-computer build.
//
//   fw_host [--blob FILE] [--link-timeout-us N] [--deadline-us N] [--heartbeat-us N] [--session N]
//
// The policy: the blob FILE (a `dtppo convert` blob, read at start: the Linux
// way), else the C array linked in (DTPPO_FW_MODEL_C), else the built-in test policy.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <vector>

#include "dtppo/formats/primitives.h"
#include "dtppo/fw/flight_app.h"
#include "dtppo/fw/policy.h"
#include "dtppo/fw/runtime_policy.h"
#include "posix_hal.h"

namespace {

bool parse_u32(const char* s, uint32_t* out) {
  char* end = nullptr;
  const unsigned long v = std::strtoul(s, &end, 10);
  if (end == s || *end != '\0' || v > 0xFFFFFFFFul) return false;
  *out = static_cast<uint32_t>(v);
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  dtppo::fw::AppConfig cfg;
  const char* blob_path = nullptr;
  for (int i = 1; i < argc; ++i) {
    uint32_t v = 0;
    const bool has_value = i + 1 < argc && parse_u32(argv[i + 1], &v);
    if (std::strcmp(argv[i], "--blob") == 0 && i + 1 < argc) {
      blob_path = argv[i + 1];
    } else if (std::strcmp(argv[i], "--link-timeout-us") == 0 && has_value) {
      cfg.link_timeout_us = v;
    } else if (std::strcmp(argv[i], "--deadline-us") == 0 && has_value) {
      cfg.deadline_us = v;
    } else if (std::strcmp(argv[i], "--heartbeat-us") == 0 && has_value && v > 0) {
      cfg.heartbeat_period_us = v;
    } else if (std::strcmp(argv[i], "--session") == 0 && has_value && v <= 0xFFFF) {
      cfg.session = static_cast<uint16_t>(v);
    } else {
      std::fprintf(stderr,
                   "usage: fw_host [--blob FILE] [--link-timeout-us N] [--deadline-us N] [--heartbeat-us N] "
                   "[--session N]\n");
      return 2;
    }
    ++i;
  }
  dtppo::fw::PosixLink link;
  const dtppo::fw::Hal hal = dtppo::fw::make_posix_hal(&link);
  dtppo::fw::TestPolicyState policy_state;
  dtppo::fw::Policy policy = dtppo::fw::make_test_policy(&policy_state);

  // Blob and arena: 16-byte aligned heap buffers (this is the POSIX target's main).
  std::vector<unsigned char> file;
  size_t blob_len = 0;
  const void* blob = dtppo::fw::linked_blob(&blob_len);
  if (blob_path) {
    FILE* f = std::fopen(blob_path, "rb");
    if (!f) {
      std::fprintf(stderr, "fw_host: cannot open %s\n", blob_path);
      return 2;
    }
    unsigned char chunk[4096];
    size_t n = 0;
    while ((n = std::fread(chunk, 1, sizeof chunk, f)) > 0) file.insert(file.end(), chunk, chunk + n);
    std::fclose(f);
    blob_len = file.size();
  }
  std::vector<unsigned char> blob_store(blob_len + 16);
  void* blob_aligned = dtppo::formats::align_ptr(blob_store.data(), 16);
  if (blob_path) {
    std::memcpy(blob_aligned, file.data(), file.size());
    blob = blob_aligned;
  }
  dtppo::fw::RuntimePolicy runtime;
  std::vector<unsigned char> arena_store;
  if (blob) {
    size_t arena = 0;
    int rc = dtppo_rt_arena_size(blob, blob_len, &arena);
    if (rc == 0) {
      arena_store.resize(arena + 16);
      void* a = dtppo::formats::align_ptr(arena_store.data(), 16);
      rc = runtime.init(blob, blob_len, a, arena);
    }
    if (rc != 0) {
      std::fprintf(stderr, "fw_host: model: %s\n", dtppo_rt_strerror(rc));
      return 2;
    }
    policy = runtime.policy();
    std::fprintf(stderr, "fw_host: policy dtppo_rt (%zu blob bytes, %zu arena bytes)\n", blob_len,
                 arena_store.size() - 16);
  }
  dtppo::fw::FlightApp app(hal, policy, cfg);
  return app.run();
}
