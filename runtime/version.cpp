#include "dtppo/dtppo_rt_version.h"

extern "C" unsigned dtppo_rt_abi_version(void) {
  return 1u;
}
