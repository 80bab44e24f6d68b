// The bare-metal firmware: board bring-up, then the flight app on the UART
// until a shutdown command; fw_main's status becomes qemu's exit status
// (startup.cpp, semihosting). The board, policy and app live in fw_main's
// frame; the runtime arena is the one static buffer (sized by the model).
#include "board.h"
#include "dtppo/fw/flight_app.h"
#include "dtppo/fw/policy.h"
#include "dtppo/fw/runtime_policy.h"

namespace {

#if DTPPO_FW_ARENA_BYTES > 0
alignas(16) uint8_t g_arena[DTPPO_FW_ARENA_BYTES];
#else
alignas(16) uint8_t g_arena[16];
#endif

// "<what> <n>" into buf (no printf on bare metal).
const char* with_number(char* buf, size_t cap, const char* what, uint32_t n) {
  size_t i = 0;
  while (*what && i + 12 < cap) buf[i++] = *what++;
  buf[i++] = ' ';
  char d[10];
  int k = 0;
  do {
    d[k++] = static_cast<char>('0' + n % 10);
    n /= 10;
  } while (n);
  while (k) buf[i++] = d[--k];
  buf[i] = '\0';
  return buf;
}

// Instructions per SysTick cycle under qemu -icount: time a loop of a known
// instruction count (2 per iteration) and log it, so a report can check the
// cycles_hz conversion on the very image it measures.
void log_calibration(const dtppo::fw::Hal& hal) {
  const uint32_t c0 = hal.cycles(hal.ctx);
  uint32_t n = 100000;
  asm volatile("1: subs %0, %0, #1\n bne 1b" : "+r"(n) : : "cc");
  const uint32_t c1 = hal.cycles(hal.ctx);
  char buf[64];
  hal.log(hal.ctx, with_number(buf, sizeof buf, "calibration: 200000 loop instructions, cycles", c1 - c0));
}

}  // namespace

extern "C" int fw_main() {
  dtppo::fw::cm::Board board;
  const dtppo::fw::Hal hal = dtppo::fw::cm::board_init(&board);
  hal.log(hal.ctx, "boot");
  log_calibration(hal);

  dtppo::fw::TestPolicyState test_state;
  dtppo::fw::RuntimePolicy runtime;
  dtppo::fw::Policy policy = dtppo::fw::make_test_policy(&test_state);
  size_t blob_len = 0;
  const uint8_t* blob = dtppo::fw::linked_blob(&blob_len);
  char buf[80];
  if (blob) {
    const int rc = runtime.init(blob, blob_len, g_arena, sizeof g_arena);
    if (rc == 0) {
      policy = runtime.policy();
      hal.log(hal.ctx, with_number(buf, sizeof buf, "policy: dtppo_rt, arena bytes", sizeof g_arena));
    } else {
      policy = dtppo::fw::Policy{};  // no step: every decision is a policy error -> safe action
      hal.log(hal.ctx,
              with_number(buf, sizeof buf, "policy: dtppo_rt_init failed, error", static_cast<uint32_t>(rc)));
      hal.log(hal.ctx, dtppo_rt_strerror(rc));
    }
  } else {
    hal.log(hal.ctx, "policy: built-in test policy (no model linked)");
  }

  dtppo::fw::AppConfig cfg;
  cfg.link_timeout_us = 1000000;  // qemu time runs with the host's pace: be lenient
  cfg.heartbeat_period_us = 200000;
  dtppo::fw::FlightApp app(hal, policy, cfg);
  const int status = app.run();
  hal.log(hal.ctx, status == 0 ? "exit 0" : "exit nonzero");
  return status;
}
