dtppo_add_test(NAME test_runtime_parity SOURCES test_parity.cpp
               LIBS dtppo_runtime dtppo_formats_host dtppo_reference_model)
dtppo_add_test(NAME test_runtime_api SOURCES test_api.cpp
               LIBS dtppo_runtime dtppo_formats_host dtppo_reference_model)
dtppo_add_test(NAME test_runtime_shield SOURCES test_shield.cpp LIBS dtppo_runtime dtppo_formats_host dtppo_sim)
dtppo_add_test(NAME test_runtime_zero_alloc SOURCES test_zero_alloc.cpp
               LIBS dtppo_runtime dtppo_convert dtppo_reference_model)
dtppo_add_test(NAME test_runtime_kernels SOURCES test_kernels.cpp LIBS dtppo_runtime)
get_target_property(_rt_march dtppo_runtime DTPPO_MARCH)
if(_rt_march MATCHES "x86-64-v4|avx512|native")
  if(NOT _rt_march STREQUAL "native")
    target_compile_definitions(test_runtime_kernels PRIVATE DTPPO_EXPECT_LANES=16)
  endif()
elseif(CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
  target_compile_definitions(test_runtime_kernels PRIVATE DTPPO_EXPECT_LANES=8)
endif()
# Fixed point: optimized kernels == reference kernels, bit for bit.
dtppo_add_test(NAME test_fixed_kernels SOURCES test_fixed_kernels.cpp LIBS dtppo_runtime)
dtppo_add_benchmark(NAME bench_runtime SOURCES bench_runtime.cpp
                    LIBS dtppo_runtime dtppo_convert dtppo_reference_model Eigen3::Eigen)
# GCC 12 flags Eigen's AVX-512 intrinsics wrappers (system headers inlined into this TU).
target_compile_options(bench_runtime PRIVATE -Wno-maybe-uninitialized)
# The Eigen SGEMM roofline of the bench is built like the runtime (DTPPO_RUNTIME_MARCH): the same
# build's vector width on both sides of the ratio.
if(_rt_march)
  target_compile_options(bench_runtime PRIVATE -march=${_rt_march})
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
    target_compile_options(bench_runtime PRIVATE -Wno-uninitialized)
  endif()
  # The portable build (the preset's -march, AVX2 + FMA, 8-lane tiles) stays tested beside it: the
  # runtime's sources once more without the flag, and the kernel and parity tests against them.
  get_target_property(_rt_sources dtppo_runtime SOURCES)
  list(TRANSFORM _rt_sources PREPEND ${CMAKE_SOURCE_DIR}/runtime/)
  add_library(dtppo_runtime_portable STATIC ${_rt_sources})
  target_include_directories(dtppo_runtime_portable PUBLIC ${CMAKE_SOURCE_DIR}/runtime/include
                                                    PRIVATE ${CMAKE_SOURCE_DIR}/runtime/src)
  target_link_libraries(dtppo_runtime_portable PUBLIC dtppo_formats)
  target_compile_options(dtppo_runtime_portable PRIVATE -fno-math-errno)
  dtppo_freestanding(dtppo_runtime_portable)
  # The same bench over the portable runtime, its Eigen at the preset's -march too (AVX2 against
  # AVX-512, each with its own roofline; docs/RUNTIME.md, Speed). Listed first, so its runtime objects
  # are the ones linked (dtppo_convert brings the default build's as well).
  dtppo_add_benchmark(NAME bench_runtime_portable SOURCES bench_runtime.cpp
                      LIBS dtppo_runtime_portable dtppo_convert dtppo_reference_model Eigen3::Eigen)
  target_compile_options(bench_runtime_portable PRIVATE -Wno-maybe-uninitialized)
  # (ctest names: portable.Kernels.*, portable.Parity.*)
  foreach(_t kernels parity)
    add_executable(test_runtime_${_t}_portable test_${_t}.cpp)
    dtppo_warnings(test_runtime_${_t}_portable)
    target_link_libraries(test_runtime_${_t}_portable PRIVATE dtppo_runtime_portable dtppo_formats_host
                          dtppo_reference_model GTest::gtest GTest::gtest_main)
    gtest_discover_tests(test_runtime_${_t}_portable TEST_PREFIX portable. DISCOVERY_TIMEOUT 60)
    target_compile_definitions(test_runtime_${_t}_portable PRIVATE DTPPO_EXPECT_LANES=8)
  endforeach()
endif()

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

# The f32 kernels of the aarch64 build (8-wide vectors on NEON) equal the reference ones within the
# stated bounds, under qemu-aarch64; and the build really is NEON (vector FMAs on 4 x f32).
add_test(NAME runtime.kernels_neon_aarch64
  COMMAND bash -c "set -e; b=build/fw-aarch64; cmake --build $b --target kernel_check >/dev/null; n=$(aarch64-linux-gnu-objdump -d $b/bin/kernel_check | grep -c 'fmla.*v[0-9]*\\.4s'); echo \"NEON fmla .4s instructions: $n\"; test $n -gt 100; qemu-aarch64 -L /usr/aarch64-linux-gnu $b/bin/kernel_check"
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(runtime.kernels_neon_aarch64 PROPERTIES FIXTURES_REQUIRED fw_aarch64 LABELS cross TIMEOUT 600
                     PASS_REGULAR_EXPRESSION "all equal within bounds")
