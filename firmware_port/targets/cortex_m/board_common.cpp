#include "board.h"

namespace dtppo::fw::cm {

uint64_t board_now_us(void* ctx) {
  auto* b = static_cast<Board*>(ctx);
  return b->clock.read() / (b->cpu_hz / 1000000u);
}

uint32_t board_cycles(void* ctx) {
  return static_cast<uint32_t>(static_cast<Board*>(ctx)->clock.read());
}

void board_log(void* ctx, const char* line) {
  semihost_write0(static_cast<Board*>(ctx)->name);
  semihost_write0(": ");
  semihost_write0(line);
  semihost_write0("\n");
}

}  // namespace dtppo::fw::cm
