// Placeholder until the runtime lands (issue #4): the version of the runtime ABI.
#pragma once
#ifdef __cplusplus
extern "C" {
#endif
unsigned dtppo_rt_abi_version(void);
#ifdef __cplusplus
}
#endif
