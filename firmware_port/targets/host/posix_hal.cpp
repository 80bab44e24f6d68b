#include "posix_hal.h"

#include <errno.h>
#include <poll.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>

namespace dtppo::fw {
namespace {

uint64_t now(void*) {
  return posix_now_us();
}

int32_t link_read(void* ctx, uint8_t* buf, uint32_t cap, uint32_t timeout_us) {
  auto* l = static_cast<PosixLink*>(ctx);
  pollfd p{l->in_fd, POLLIN, 0};
  const int ms = static_cast<int>((timeout_us + 999u) / 1000u);
  for (;;) {
    const int r = ::poll(&p, 1, ms);
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) return -1;
    if (r == 0) return 0;
    break;
  }
  for (;;) {
    const ssize_t n = ::read(l->in_fd, buf, cap);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return -1;  // end of file or error: the link is gone
    return static_cast<int32_t>(n);
  }
}

int32_t link_write(void* ctx, const uint8_t* buf, uint32_t len) {
  auto* l = static_cast<PosixLink*>(ctx);
  uint32_t done = 0;
  while (done < len) {
    const ssize_t n = ::write(l->out_fd, buf + done, len - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return -1;
    done += static_cast<uint32_t>(n);
  }
  return 0;
}

void log(void* ctx, const char* line) {
  auto* l = static_cast<PosixLink*>(ctx);
  char buf[256];
  const int n = std::snprintf(buf, sizeof buf, "%s: %s\n", l->log_prefix, line);
  if (n > 0) {
    const ssize_t w = ::write(l->log_fd, buf, static_cast<size_t>(n) < sizeof buf ? n : sizeof buf - 1);
    (void)w;
  }
}

}  // namespace

uint64_t posix_now_us() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000000u + static_cast<uint64_t>(ts.tv_nsec) / 1000u;
}

Hal make_posix_hal(PosixLink* link) {
  Hal h;
  h.ctx = link;
  h.now_us = now;
  h.link_read = link_read;
  h.link_write = link_write;
  h.log = log;
  return h;
}

}  // namespace dtppo::fw
