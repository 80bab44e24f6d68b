// Reset and fault handlers and the vector table (ARMv7-M): copy .data from
// flash, zero .bss, enable the FPU (CP10/CP11), run static constructors, call
// fw_main (main.cpp), and leave qemu through semihosting with its status.
#include <cstdint>

#include "cortex_m.h"

extern "C" {
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int fw_main();  // main.cpp (C++ may not call ::main)
[[noreturn]] void Reset_Handler();
[[noreturn]] void Fault_Handler();
}

namespace {

using Handler = void (*)();

struct VectorTable {
  uint32_t* initial_sp;
  Handler handlers[15];
};

}  // namespace

extern "C" __attribute__((section(".isr_vector"), used))
const VectorTable dtppo_vectors = {&_estack,
                                   {
                                       Reset_Handler,  // Reset
                                       Fault_Handler,  // NMI
                                       Fault_Handler,  // HardFault
                                       Fault_Handler,  // MemManage
                                       Fault_Handler,  // BusFault
                                       Fault_Handler,  // UsageFault
                                       nullptr, nullptr, nullptr, nullptr,
                                       Fault_Handler,  // SVCall
                                       Fault_Handler,  // DebugMon
                                       nullptr,
                                       Fault_Handler,  // PendSV
                                       Fault_Handler,  // SysTick (never enabled as an interrupt)
                                   }};

extern "C" [[noreturn]] void Fault_Handler() {
  dtppo::fw::cm::semihost_write0("fw: fault\n");
  dtppo::fw::cm::semihost_exit(3);
}

extern "C" [[noreturn]] __attribute__((optimize("no-tree-loop-distribute-patterns"))) void Reset_Handler() {
  // FPU first: hard-float code may touch s-registers anywhere after this.
  dtppo::fw::cm::reg(0xE000ED88u) |= (0xFu << 20);  // CPACR: CP10, CP11 full access
  asm volatile("dsb\n isb" ::: "memory");
  for (uint32_t *src = &_sidata, *dst = &_sdata; dst < &_edata;) *dst++ = *src++;
  for (uint32_t* dst = &_sbss; dst < &_ebss;) *dst++ = 0;
  for (Handler* f = __init_array_start; f < __init_array_end; ++f) (*f)();
  const int status = fw_main();
  dtppo::fw::cm::semihost_exit(static_cast<uint32_t>(status));
}
