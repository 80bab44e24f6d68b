# Project-wide helpers. Warnings are errors on our own code (not on the
# Debian headers, which are included as SYSTEM by their imported targets).

include(GNUInstallDirs)  # install layout (cmake/DtppoInstall.cmake) and INSTALL_INTERFACE paths

function(dtppo_warnings target)
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow
                                             -Wnon-virtual-dtor -Werror)
  endif()
endfunction()

# Freestanding code (runtime, formats reader, firmware port): no exceptions,
# no RTTI, no heap. The flags are the same on the host so the host build
# proves the same subset the targets get.
function(dtppo_freestanding target)
  dtppo_warnings(${target})
  target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-fno-exceptions -fno-rtti>)
endfunction()

# A GoogleTest executable registered with ctest.
#   dtppo_add_test(NAME name SOURCES a.cpp b.cpp LIBS lib1 lib2 [LABELS l])
function(dtppo_add_test)
  cmake_parse_arguments(T "" "NAME" "SOURCES;LIBS;LABELS" ${ARGN})
  add_executable(${T_NAME} ${T_SOURCES})
  dtppo_warnings(${T_NAME})
  target_link_libraries(${T_NAME} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${T_NAME} PRIVATE
    DTPPO_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    DTPPO_DATA_DIR="${CMAKE_SOURCE_DIR}/tests/data"
    DTPPO_BIN_DIR="${CMAKE_BINARY_DIR}/bin")
  gtest_discover_tests(${T_NAME} DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "${T_LABELS}")
endfunction()

# A Google Benchmark executable (not run by ctest; `dtppo bench` and the
# closing notes use them).
function(dtppo_add_benchmark)
  cmake_parse_arguments(B "" "NAME" "SOURCES;LIBS" ${ARGN})
  add_executable(${B_NAME} ${B_SOURCES})
  dtppo_warnings(${B_NAME})
  target_link_libraries(${B_NAME} PRIVATE ${B_LIBS} benchmark::benchmark)
endfunction()

# The -march= a host library gets from a DTPPO_*_MARCH option (auto | OFF | "" | an -march value):
# auto/"" -> x86-64-v4 when this x86-64 build machine runs it (AVX-512 F/BW/DQ/VL) and the compiler
# knows it, else "" (the preset's flags); OFF -> ""; anything else as given. Never for a cross build.
function(dtppo_resolve_march out value)
  set(_m "${value}")
  if(_m STREQUAL "auto" OR _m STREQUAL "")
    set(_m "")
    if(NOT CMAKE_CROSSCOMPILING AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64")
      include(CheckCXXCompilerFlag)
      include(CheckCXXSourceRuns)
      check_cxx_compiler_flag(-march=x86-64-v4 DTPPO_CXX_HAS_MARCH_V4)
      check_cxx_source_runs("int main() { __builtin_cpu_init(); return __builtin_cpu_supports(\"x86-64-v4\") ? 0 : 1; }"
                            DTPPO_HOST_RUNS_X86_64_V4)
      if(DTPPO_CXX_HAS_MARCH_V4 AND DTPPO_HOST_RUNS_X86_64_V4)
        set(_m x86-64-v4)
      endif()
    endif()
  elseif(_m STREQUAL "OFF")
    set(_m "")
  endif()
  set(${out} "${_m}" PARENT_SCOPE)
endfunction()
