#!/usr/bin/env bash
# Proves the runtime is freestanding: the bare-metal link probe (runtime only,
# no libc) must neither define nor reference heap, C++ allocation or exception
# symbols. Usage: check_symbols.sh ELF [NM]
set -euo pipefail
elf=$1
nm=${2:-arm-none-eabi-nm}
[ -f "$elf" ] || { echo "check_symbols: no such file: $elf" >&2; exit 1; }
syms=$("$nm" "$elf")
bad=$(printf '%s\n' "$syms" | awk '{print $NF}' | sed 's/@.*//' | grep -E \
  '^(malloc|calloc|realloc|free|_malloc_r|_free_r|_sbrk|_Znwj|_Znaj|_Znwm|_Znam|_ZdlPv.*|_ZdaPv.*|__cxa_allocate_exception|__cxa_throw|__cxa_begin_catch|__gxx_personality_v0|_Unwind_.*|__aeabi_unwind_cpp_pr.*|__cxa_guard_acquire|__cxa_atexit|atexit|_ZTI.*|_ZTS.*)$' || true)
if [ -n "$bad" ]; then
  echo "check_symbols: $elf pulls in forbidden symbols:" >&2
  printf '  %s\n' $bad >&2
  exit 1
fi
echo "check_symbols: $elf: $(printf '%s\n' "$syms" | wc -l) symbols, none of malloc/new/exceptions/RTTI"
