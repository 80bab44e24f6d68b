// STM32F405 (Cortex-M4F, qemu -M netduinoplus2, the Crazyflie 2.x MCU): USART1
// at 0x40011000 (qemu serial0), 168 MHz system clock as qemu models it.
#include "board.h"

namespace dtppo::fw::cm {
namespace {

constexpr uint32_t kUsart = 0x40011000u;
constexpr uint32_t kSr = kUsart + 0x00, kDr = kUsart + 0x04, kBrr = kUsart + 0x08, kCr1 = kUsart + 0x0C;
constexpr uint32_t kRxne = 1u << 5, kTxe = 1u << 7;
constexpr uint32_t kRccApb2Enr = 0x40023844u;  // bit 4: USART1 clock

int32_t usart_read(void* ctx, uint8_t* buf, uint32_t cap, uint32_t timeout_us) {
  const uint64_t t0 = board_now_us(ctx);
  uint32_t n = 0;
  while (n == 0) {
    while (n < cap && (reg(kSr) & kRxne)) buf[n++] = static_cast<uint8_t>(reg(kDr));
    if (n == 0 && board_now_us(ctx) - t0 >= timeout_us) break;
  }
  return static_cast<int32_t>(n);
}

int32_t usart_write(void*, const uint8_t* buf, uint32_t len) {
  for (uint32_t i = 0; i < len; ++i) {
    while (!(reg(kSr) & kTxe)) {
    }
    reg(kDr) = buf[i];
  }
  return 0;
}

}  // namespace

Hal board_init(Board* b) {
  b->name = "fw stm32f405";
  b->cpu_hz = 168000000u;
  b->clock.start();
  reg(kRccApb2Enr) |= 1u << 4;
  reg(kBrr) = 0x2D9u;                              // 115200 baud at an 84 MHz APB2 (ignored by qemu)
  reg(kCr1) = (1u << 13) | (1u << 3) | (1u << 2);  // UE | TE | RE
  Hal h;
  h.ctx = b;
  h.now_us = board_now_us;
  h.link_read = usart_read;
  h.link_write = usart_write;
  h.log = board_log;
  h.cycles = board_cycles;
  h.cycles_hz = b->cpu_hz;
  return h;
}

}  // namespace dtppo::fw::cm
