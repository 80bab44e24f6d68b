// ARM MPS2 AN500 (Cortex-M7, qemu -M mps2-an500): CMSDK APB UART0 at
// 0x40004000 (qemu serial0), 25 MHz system clock.
#include "board.h"

namespace dtppo::fw::cm {
namespace {

constexpr uint32_t kUart = 0x40004000u;
constexpr uint32_t kData = kUart + 0x00, kState = kUart + 0x04, kCtrl = kUart + 0x08, kBaudDiv = kUart + 0x10;
constexpr uint32_t kTxFull = 1u << 0, kRxFull = 1u << 1;

int32_t uart_read(void* ctx, uint8_t* buf, uint32_t cap, uint32_t timeout_us) {
  const uint64_t t0 = board_now_us(ctx);
  uint32_t n = 0;
  while (n == 0) {
    while (n < cap && (reg(kState) & kRxFull)) buf[n++] = static_cast<uint8_t>(reg(kData));
    if (n == 0 && board_now_us(ctx) - t0 >= timeout_us) break;
  }
  return static_cast<int32_t>(n);
}

int32_t uart_write(void*, const uint8_t* buf, uint32_t len) {
  for (uint32_t i = 0; i < len; ++i) {
    while (reg(kState) & kTxFull) {
    }
    reg(kData) = buf[i];
  }
  return 0;
}

}  // namespace

Hal board_init(Board* b) {
  b->name = "fw mps2-an500";
  b->cpu_hz = 25000000u;
  b->clock.start();
  reg(kBaudDiv) = 16;  // the smallest divider the CMSDK UART accepts
  reg(kCtrl) = 0x3u;   // TX and RX enable, no interrupts
  Hal h;
  h.ctx = b;
  h.now_us = board_now_us;
  h.link_read = uart_read;
  h.link_write = uart_write;
  h.log = board_log;
  h.cycles = board_cycles;
  h.cycles_hz = b->cpu_hz;
  return h;
}

}  // namespace dtppo::fw::cm
