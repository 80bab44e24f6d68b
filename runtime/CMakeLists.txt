# runtime/: freestanding inference. Links only the formats reader (docs/ARCHITECTURE.md, Stages and arrows).
add_library(dtppo_runtime STATIC src/c_api.cpp src/core.cpp src/kernels.cpp src/kernels_opt.cpp
                          src/fixed.cpp src/fixed_kernels.cpp src/fixed_kernels_opt.cpp)
target_include_directories(dtppo_runtime PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
                                                $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                         PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
target_link_libraries(dtppo_runtime PUBLIC dtppo_formats)
# Installed and exported as dtppo::runtime (cmake/DtppoInstall.cmake); the same name works in this tree.
set_target_properties(dtppo_runtime PROPERTIES EXPORT_NAME runtime)
add_library(dtppo::runtime ALIAS dtppo_runtime)
# The header's version macros must be the project's (the package version a consumer asks for).
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/include/dtppo/dtppo_rt.h _rt_version_lines
     REGEX "^#define DTPPO_RT_VERSION_(MAJOR|MINOR|PATCH) ")
string(REGEX REPLACE "[^;]*_(MAJOR|MINOR|PATCH) ([0-9]+)u" "\\2" _rt_version "${_rt_version_lines}")
string(REPLACE ";" "." _rt_version "${_rt_version}")
file(STRINGS ${CMAKE_CURRENT_SOURCE_DIR}/include/dtppo/dtppo_rt.h _rt_version_string
     REGEX "^#define DTPPO_RT_VERSION_STRING ")
if(NOT _rt_version STREQUAL PROJECT_VERSION OR NOT _rt_version_string MATCHES "\"${PROJECT_VERSION}\"")
  message(FATAL_ERROR "dtppo_rt.h says version ${_rt_version}, the project ${PROJECT_VERSION}: update DTPPO_RT_VERSION_*")
endif()
# The host build's vector width: the f32 kernels use 16-lane tiles when the runtime is compiled
# with AVX-512 (docs/RUNTIME.md, Kernel paths). DTPPO_RUNTIME_MARCH=auto (the default): x86-64-v4
# when this machine runs it, else the preset's -march (x86-64-v3: AVX2 + FMA, 8 lanes); OFF: the
# preset's (a portable build for AVX2-only machines and valgrind); another value: passed as -march=.
# Cross builds ignore it (NEON on aarch64; Cortex-M runs the reference kernels).
set(DTPPO_RUNTIME_MARCH "auto" CACHE STRING "-march= for the runtime's host build (auto | OFF | an -march value)")
dtppo_resolve_march(_rt_march "${DTPPO_RUNTIME_MARCH}")
if(_rt_march)
  message(STATUS "dtppo_runtime: -march=${_rt_march} for the float32 path")
  # Only the float32 path: the fixed-point sources keep the preset's flags, so the fixed-point path is
  # the same code as in the portable build (built for x86-64-v4 it measured 7 % slower in one run; later
  # side-by-side runs put such differences within the run-to-run spread).
  set_source_files_properties(src/kernels_opt.cpp src/kernels.cpp src/core.cpp TARGET_DIRECTORY dtppo_runtime
                              PROPERTIES COMPILE_OPTIONS -march=${_rt_march})
else()
  message(STATUS "dtppo_runtime: the preset's -march")
endif()
# (tests/runtime builds bench_runtime's Eigen roofline with the same flag, and a portable twin)
set_property(TARGET dtppo_runtime PROPERTY DTPPO_MARCH "${_rt_march}")

# sqrtf becomes one instruction (no errno); nothing else changes IEEE semantics.
target_compile_options(dtppo_runtime PRIVATE -fno-math-errno)
dtppo_freestanding(dtppo_runtime)

# Replays recorded Q16.16 inputs through a fixed-point blob (host and aarch64
# Linux; tests/runtime compares the two for bit identity under qemu-aarch64).
if(NOT CMAKE_SYSTEM_NAME STREQUAL "Generic")
  add_executable(fixed_replay tools/fixed_replay.cpp)
  target_link_libraries(fixed_replay PRIVATE dtppo_runtime)
  dtppo_warnings(fixed_replay)
  # opt == ref for the f32 kernels without GoogleTest (the aarch64 build runs it under qemu).
  add_executable(kernel_check tools/kernel_check.cpp)
  target_link_libraries(kernel_check PRIVATE dtppo_runtime)
  dtppo_warnings(kernel_check)
endif()

# libFuzzer over blob validation and init/step (fuzz preset, clang): coverage and sanitizers in the
# runtime too (formats/ instruments the reader).
if(DTPPO_FUZZ)
  target_compile_options(dtppo_runtime PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
  add_executable(fuzz_blob_reader fuzz/fuzz_blob_reader.cpp)
  target_link_libraries(fuzz_blob_reader PRIVATE dtppo_formats dtppo_runtime)
  target_compile_options(fuzz_blob_reader PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_blob_reader PRIVATE -fsanitize=fuzzer,address,undefined)
  dtppo_warnings(fuzz_blob_reader)
endif()

# The fixed-point step is the flight hot path: its optimized kernels and the
# step are built with -O2 even in the size-optimised (MinSizeRel) firmware
# builds (about 3 KB more flash, a third fewer instructions per decision).
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  set_source_files_properties(src/fixed_kernels_opt.cpp src/fixed.cpp PROPERTIES COMPILE_OPTIONS -O2)
endif()
