# firmware_port/: HAL contract, link protocol, flight app, targets (docs/FIRMWARE.md).

# The port library: link protocol + flight app. Freestanding (no heap, no
# exceptions, no RTTI, no iostream); the same flags on the host and on targets.
add_library(dtppo_fw STATIC
  src/crc32c.cpp src/cobs.cpp src/protocol.cpp src/link.cpp src/ned.cpp
  src/flight_app.cpp src/test_policy.cpp)
target_include_directories(dtppo_fw PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(dtppo_fw PUBLIC dtppo_formats)  # the policy-input contract (header only)
dtppo_freestanding(dtppo_fw)
# No fused multiply-add contraction: the test policy (and anything else here)
# gives the same float32 bits on x86-64, aarch64, Cortex-M4F and Cortex-M7.
target_compile_options(dtppo_fw PRIVATE -ffp-contract=off)

# The runtime behind the flight app's Policy (runtime/, formats/ reader).
add_library(dtppo_fw_runtime STATIC src/runtime_policy.cpp)
target_link_libraries(dtppo_fw_runtime PUBLIC dtppo_fw dtppo_runtime)
dtppo_freestanding(dtppo_fw_runtime)

# The weights of a firmware image: the .c file of `dtppo convert --emit c`
# (symbol dtppo_policy_blob, the default --name), with its .h next to it.
# Empty: the image links without a model and flies the built-in test policy.
set(DTPPO_FW_MODEL_C "" CACHE FILEPATH "C array from `dtppo convert --emit c` linked into the firmware images")
set(DTPPO_FW_ARENA_BYTES 0)
if(DTPPO_FW_MODEL_C)
  get_filename_component(_model_dir ${DTPPO_FW_MODEL_C} DIRECTORY)
  get_filename_component(_model_stem ${DTPPO_FW_MODEL_C} NAME_WE)
  file(STRINGS ${_model_dir}/${_model_stem}.h _arena_line REGEX "_ARENA_BYTES [0-9]+u")
  string(REGEX MATCH "[0-9]+u" _arena "${_arena_line}")
  string(REPLACE "u" "" DTPPO_FW_ARENA_BYTES "${_arena}")
  message(STATUS "firmware_port: model ${DTPPO_FW_MODEL_C}, arena ${DTPPO_FW_ARENA_BYTES} bytes")
endif()
# Adds the model (if any) and its arena size to a firmware executable.
function(dtppo_fw_add_model target)
  target_link_libraries(${target} PRIVATE dtppo_fw_runtime)
  target_compile_definitions(${target} PRIVATE DTPPO_FW_ARENA_BYTES=${DTPPO_FW_ARENA_BYTES})
  if(DTPPO_FW_MODEL_C)
    target_sources(${target} PRIVATE ${DTPPO_FW_MODEL_C})
  endif()
endfunction()

# On bare-metal targets: a link probe that proves the runtime is freestanding.
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  add_executable(runtime_link_probe probe/link_probe.cpp)
  dtppo_freestanding(runtime_link_probe)
  target_link_libraries(runtime_link_probe PRIVATE dtppo_runtime)
  # No crt0 and no syscall stubs: if the runtime needed malloc, the link would
  # fail on _sbrk; if it needed new or exceptions, the nm check names them.
  target_link_options(runtime_link_probe PRIVATE -nostartfiles -Wl,--entry=dtppo_probe_entry)
  target_link_libraries(runtime_link_probe PRIVATE m c gcc)

  add_subdirectory(targets/cortex_m)
else()
  # POSIX targets: the firmware as a process on a byte stream (host, aarch64
  # Linux), and the host-side peer that speaks the protocol to any firmware.
  add_executable(fw_host targets/host/main.cpp targets/host/posix_hal.cpp)
  dtppo_warnings(fw_host)
  target_link_libraries(fw_host PRIVATE dtppo_fw)
  dtppo_fw_add_model(fw_host)

  # The host side of the link as a library for tools (dtppo hil).
  add_library(dtppo_fw_peer STATIC peer/firmware_process.cpp)
  target_include_directories(dtppo_fw_peer PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/peer)
  target_link_libraries(dtppo_fw_peer PUBLIC dtppo_fw)
  dtppo_warnings(dtppo_fw_peer)

  add_executable(fw_peer peer/fw_peer.cpp targets/host/posix_hal.cpp)
  dtppo_warnings(fw_peer)
  target_link_libraries(fw_peer PRIVATE dtppo_fw dtppo_fw_runtime)
  target_include_directories(fw_peer PRIVATE targets/host)
endif()

# libFuzzer target for the frame decoder (fuzz preset, clang).
if(DTPPO_FUZZ)
  add_executable(fuzz_frame_decoder fuzz/fuzz_frame_decoder.cpp)
  dtppo_warnings(fuzz_frame_decoder)
  target_link_libraries(fuzz_frame_decoder PRIVATE dtppo_fw)
  target_compile_options(fuzz_frame_decoder PRIVATE -fsanitize=fuzzer,address,undefined)
  target_link_options(fuzz_frame_decoder PRIVATE -fsanitize=fuzzer,address,undefined)
  target_compile_options(dtppo_fw PRIVATE -fsanitize=fuzzer-no-link,address,undefined)
endif()
