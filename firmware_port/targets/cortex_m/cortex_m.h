// Cortex-M support shared by the bare-metal boards: memory-mapped registers,
// SysTick as the cycle counter, semihosting (log, exit).
#pragma once

#include <cstdint>

namespace dtppo::fw::cm {

inline volatile uint32_t& reg(uint32_t addr) {
  return *reinterpret_cast<volatile uint32_t*>(addr);
}

// SysTick (ARMv7-M B3.3), free-running down-counter on the processor clock.
constexpr uint32_t kSystCsr = 0xE000E010u;
constexpr uint32_t kSystRvr = 0xE000E014u;
constexpr uint32_t kSystCvr = 0xE000E018u;

// A 64-bit cycle count from the 24-bit SysTick: must be read at least once
// per wrap (2^24 cycles: 0.67 s at 25 MHz, 0.1 s at 168 MHz).
struct CycleClock {
  uint64_t total = 0;
  uint32_t last = 0;
  void start() {
    reg(kSystRvr) = 0x00FFFFFFu;
    reg(kSystCvr) = 0;
    reg(kSystCsr) = 0x5u;  // ENABLE | CLKSOURCE = processor clock, no interrupt
    last = reg(kSystCvr);
  }
  uint64_t read() {
    const uint32_t now = reg(kSystCvr);
    total += (last - now) & 0x00FFFFFFu;  // counts down
    last = now;
    return total;
  }
};

// ARM semihosting (bkpt 0xAB on M-profile).
inline int32_t semihost(int32_t op, const void* arg) {
  register int32_t r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}
inline void semihost_write0(const char* s) {
  semihost(0x04, s);
}  // SYS_WRITE0
// SYS_EXIT_EXTENDED with ADP_Stopped_ApplicationExit: qemu exits with `status`.
[[noreturn]] inline void semihost_exit(uint32_t status) {
  const uint32_t block[2] = {0x20026u, status};
  semihost(0x20, block);
  semihost(0x18, reinterpret_cast<const void*>(status == 0 ? 0x20026u : 0x20023u));  // SYS_EXIT fallback
  for (;;) {
  }
}

}  // namespace dtppo::fw::cm
