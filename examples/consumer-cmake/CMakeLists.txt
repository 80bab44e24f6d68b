# A program outside the DTPPO tree that uses the installed runtime package:
#   cmake --install build/release --prefix /opt/dtppo --component runtime
#   cmake -S examples/consumer-cmake -B /tmp/consumer -DCMAKE_PREFIX_PATH=/opt/dtppo
#   cmake --build /tmp/consumer && /tmp/consumer/dtppo_consumer policy.blob
cmake_minimum_required(VERSION 3.16)
# C only: the runtime's API is C; its static libraries need no C++ runtime library.
project(dtppo_consumer LANGUAGES C)

# The package version this program was written against (0.x: the same minor release).
set(DTPPO_REQUIRED_VERSION 0.1 CACHE STRING "dtppo package version to ask find_package for")
find_package(dtppo ${DTPPO_REQUIRED_VERSION} REQUIRED)
message(STATUS "dtppo ${dtppo_VERSION} (${dtppo_TARGET}), reads blob versions "
               "${dtppo_BLOB_VERSION_MIN}..${dtppo_BLOB_VERSION_MAX}")

add_executable(dtppo_consumer main.c)
target_link_libraries(dtppo_consumer PRIVATE dtppo::runtime)
set_target_properties(dtppo_consumer PROPERTIES C_STANDARD 11 C_STANDARD_REQUIRED ON C_EXTENSIONS OFF)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(dtppo_consumer PRIVATE -Wall -Wextra -Wpedantic -Werror)
endif()
