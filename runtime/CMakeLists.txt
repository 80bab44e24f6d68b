# runtime/: freestanding inference. Links only the formats reader (the dependency rule of DESIGN.md).
add_library(dtppo_runtime STATIC src/c_api.cpp src/core.cpp src/kernels.cpp src/kernels_opt.cpp
                          src/fixed.cpp src/fixed_kernels.cpp src/fixed_kernels_opt.cpp)
target_include_directories(dtppo_runtime PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(dtppo_runtime PUBLIC dtppo_formats)
# sqrtf becomes one instruction (no errno); nothing else changes IEEE semantics.
target_compile_options(dtppo_runtime PRIVATE -fno-math-errno)
dtppo_freestanding(dtppo_runtime)

# Replays recorded Q16.16 inputs through a fixed-point blob (host and aarch64
# Linux; tests/runtime compares the two for bit identity under qemu-aarch64).
if(NOT CMAKE_SYSTEM_NAME STREQUAL "Generic")
  add_executable(fixed_replay tools/fixed_replay.cpp)
  target_link_libraries(fixed_replay PRIVATE dtppo_runtime)
  dtppo_warnings(fixed_replay)
endif()

if(DTPPO_FUZZ)  # formats/fuzz_blob_reader also runs init/step: coverage and sanitizers here too
  target_compile_options(dtppo_runtime PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
endif()

# The fixed-point step is the flight hot path: its optimized kernels and the
# step are built with -O2 even in the size-optimised (MinSizeRel) firmware
# builds (about 3 KB more flash, a third fewer instructions per decision).
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  set_source_files_properties(src/fixed_kernels_opt.cpp src/fixed.cpp PROPERTIES COMPILE_OPTIONS -O2)
endif()
