// A bare-metal board: its UART, its clock, and the HAL over them.
#pragma once

#include <cstdint>

#include "cortex_m.h"
#include "dtppo/fw/hal.h"

namespace dtppo::fw::cm {

struct Board {
  CycleClock clock;
  uint32_t cpu_hz = 0;  // SysTick (processor) clock as the board runs it
  const char* name = "";
};

// Brings up the UART and SysTick; returns the HAL (ctx = `b`, which must outlive it).
Hal board_init(Board* b);

// Shared by the boards: time from the cycle clock, log through semihosting.
uint64_t board_now_us(void* ctx);
uint32_t board_cycles(void* ctx);
void board_log(void* ctx, const char* line);

}  // namespace dtppo::fw::cm
