// The HAL contract of the flight app: what a target must provide. A plain C
// struct of function pointers and a context, so a board (bare metal, POSIX,
// a test fake) fills it in main and passes it down; no globals, no virtuals.
#pragma once

#include <cstdint>

namespace dtppo::fw {

struct Hal {
  void* ctx = nullptr;
  // Monotonic time in microseconds since boot. Never goes backwards.
  uint64_t (*now_us)(void* ctx) = nullptr;
  // Reads up to `cap` bytes from the link, waiting at most `timeout_us` for the
  // first one. Returns the bytes read (0 on timeout), or -1 when the link is
  // closed for good (POSIX end of file).
  int32_t (*link_read)(void* ctx, uint8_t* buf, uint32_t cap, uint32_t timeout_us) = nullptr;
  // Writes all `len` bytes (blocking). Returns 0, or -1 on a link error.
  int32_t (*link_write)(void* ctx, const uint8_t* buf, uint32_t len) = nullptr;
  // A log line (no newline needed) on a channel that is not the link
  // (stderr, semihosting). May be null.
  void (*log)(void* ctx, const char* line) = nullptr;
  // Free-running cycle counter for step timing, may be null; `cycles_hz` its rate.
  uint32_t (*cycles)(void* ctx) = nullptr;
  uint32_t cycles_hz = 0;
};

}  // namespace dtppo::fw
