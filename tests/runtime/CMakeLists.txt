dtppo_add_test(NAME test_runtime_parity SOURCES test_parity.cpp
               LIBS dtppo_runtime dtppo_formats_host dtppo_reference_model)
dtppo_add_test(NAME test_runtime_api SOURCES test_api.cpp
               LIBS dtppo_runtime dtppo_formats_host dtppo_reference_model)
dtppo_add_test(NAME test_runtime_zero_alloc SOURCES test_zero_alloc.cpp
               LIBS dtppo_runtime dtppo_convert dtppo_reference_model)
dtppo_add_test(NAME test_runtime_kernels SOURCES test_kernels.cpp LIBS dtppo_runtime)
# Fixed point: optimized kernels == reference kernels, bit for bit.
dtppo_add_test(NAME test_fixed_kernels SOURCES test_fixed_kernels.cpp LIBS dtppo_runtime)
dtppo_add_benchmark(NAME bench_runtime SOURCES bench_runtime.cpp
                    LIBS dtppo_runtime dtppo_convert dtppo_reference_model Eigen3::Eigen)
# GCC 12 flags Eigen's AVX-512 intrinsics wrappers (system headers inlined into this TU).
target_compile_options(bench_runtime PRIVATE -Wno-maybe-uninitialized)

# The fixed-point step needs no FPU: compile its sources for a Cortex-M4 with
# the soft-float ABI and check that no float/double helper is referenced.
add_test(NAME runtime.fixed_point_uses_no_float
  COMMAND bash -c "set -e; d=$(mktemp -d); for f in fixed fixed_kernels fixed_kernels_opt; do arm-none-eabi-g++ -std=c++17 -O2 -mcpu=cortex-m4 -mthumb -mfloat-abi=soft -fno-exceptions -fno-rtti -Wall -Wextra -Werror -Iruntime/include -Iruntime/src -Iformats/include -c runtime/src/$f.cpp -o $d/$f.o; done; u=$(arm-none-eabi-nm -u $d/fixed.o $d/fixed_kernels.o $d/fixed_kernels_opt.o | awk '{print $NF}' | sort -u); echo \"$u\"; rm -rf $d; if echo \"$u\" | grep -E '^__aeabi_([fd]|[iul]+2[fd])|^__(add|sub|mul|div|neg|cmp|eq|ne|lt|le|gt|ge|unord)[sd]f|^__float|^__fix|^__extend|^__trunc|^(sqrt|exp|exp2|tanh|log|pow|floor|ceil|round|lrint|ldexp)f?$'; then echo 'float helper referenced'; exit 1; fi"
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(runtime.fixed_point_uses_no_float PROPERTIES LABELS cross)

# Host and target results of the fixed-point path are bit-identical: replay the
# same Q16.16 inputs through the host build and the aarch64 build (qemu-aarch64)
# of fixed_replay and compare every action. (Cortex-M under qemu-system-arm is
# the HIL issue's.)
add_test(NAME runtime.fixed_bit_identical_aarch64
  COMMAND bash -c "set -e; b=build/aarch64-rt; cmake --preset aarch64 -B $b >/dev/null && cmake --build $b --target fixed_replay >/dev/null; d=${CMAKE_BINARY_DIR}/fixed_replay; ${CMAKE_BINARY_DIR}/bin/test_formats_fixed --gtest_filter=Fixed.WritesReplayFixture >/dev/null; ${CMAKE_BINARY_DIR}/bin/fixed_replay $d/blob.bin $d/inputs.bin > $d/host.txt; qemu-aarch64 -L /usr/aarch64-linux-gnu $b/bin/fixed_replay $d/blob.bin $d/inputs.bin > $d/aarch64.txt; cmp $d/host.txt $d/aarch64.txt; echo \"bit-identical: $(wc -l < $d/host.txt) decisions\""
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(runtime.fixed_bit_identical_aarch64 PROPERTIES LABELS cross TIMEOUT 900)
