// Link probe: a bare-metal program that uses the runtime and nothing else, linked
// without startup files or libc. tests/freestanding/check_symbols.sh inspects
// its symbol table: no malloc, no operator new, no exception machinery.
#include "dtppo/dtppo_rt_version.h"

extern "C" [[noreturn]] void dtppo_probe_entry(void) {
  volatile unsigned sink = dtppo_rt_abi_version();
  (void)sink;
  for (;;) {
  }
}
