// The POSIX HAL: the link is a pair of file descriptors (stdin/stdout, a pipe,
// a socketpair or a pty), time is CLOCK_MONOTONIC, the log goes to stderr.
#pragma once

#include <cstdint>

#include "dtppo/fw/hal.h"

namespace dtppo::fw {

struct PosixLink {
  int in_fd = 0;
  int out_fd = 1;
  int log_fd = 2;
  const char* log_prefix = "fw_host";
};

// A Hal whose ctx is `link` (which must outlive it).
Hal make_posix_hal(PosixLink* link);
// CLOCK_MONOTONIC in microseconds.
uint64_t posix_now_us();

}  // namespace dtppo::fw
