/* Minimal Cortex-M4F startup: vector table, .data/.bss, FPU on, main, exit via semihosting. */
#include <stdint.h>

#include "semihost.h"

extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
int main(void);
void Reset_Handler(void);
void Fault_Handler(void);

__attribute__((section(".isr_vector"), used)) const void* const vectors[16] = {&_estack,
                                                                               (const void*)Reset_Handler,
                                                                               (const void*)Fault_Handler,
                                                                               (const void*)Fault_Handler,
                                                                               (const void*)Fault_Handler,
                                                                               (const void*)Fault_Handler,
                                                                               (const void*)Fault_Handler};

void Fault_Handler(void) {
  semihost_write0("consumer: fault\n");
  semihost_exit(3);
}

__attribute__((optimize("no-tree-loop-distribute-patterns"))) void Reset_Handler(void) {
  uint32_t *src, *dst;
  *(volatile uint32_t*)0xE000ED88u |= 0xFu << 20; /* CPACR: CP10, CP11 (the FPU) */
  __asm volatile("dsb\n isb" ::: "memory");
  for (src = &_sidata, dst = &_sdata; dst < &_edata;) *dst++ = *src++;
  for (dst = &_sbss; dst < &_ebss;) *dst++ = 0;
  semihost_exit((uint32_t)main());
}
