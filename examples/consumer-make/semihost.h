/* ARM semihosting (bkpt 0xAB): text out, exit status to qemu. */
#ifndef CONSUMER_SEMIHOST_H
#define CONSUMER_SEMIHOST_H
#include <stdint.h>

static inline int32_t semihost(int32_t op, const void* arg) {
  register int32_t r0 __asm("r0") = op;
  register const void* r1 __asm("r1") = arg;
  __asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}
static inline void semihost_write0(const char* s) {
  semihost(0x04, s);
}
/* SYS_EXIT_EXTENDED (ADP_Stopped_ApplicationExit, status): qemu exits with it. */
__attribute__((noreturn)) static inline void semihost_exit(uint32_t status) {
  const uint32_t block[2] = {0x20026u, status};
  semihost(0x20, block);
  for (;;) {
  }
}
#endif
