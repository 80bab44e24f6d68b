# firmware_port tests: protocol and flight app units on the host, the host
# firmware against the peer, the fuzzer, and the cross targets under qemu.
dtppo_add_test(NAME test_fw_link SOURCES test_link.cpp LIBS dtppo_fw)
dtppo_add_test(NAME test_fw_app SOURCES test_flight_app.cpp LIBS dtppo_fw)

set(_bin ${CMAKE_BINARY_DIR}/bin)

# The host firmware as a process, driven by the peer over pipes: boot, 40
# decisions bit for bit, every rejection kind counted, hold, link timeout, shutdown.
add_test(NAME fw.host_peer
  COMMAND ${_bin}/fw_peer --ticks 40 --check-timeout-ms 300 -- ${_bin}/fw_host --link-timeout-us 150000)
set_tests_properties(fw.host_peer PROPERTIES TIMEOUT 60)

# Cross targets, each built through its preset in its own build dir (a fixture),
# then run: the Cortex-M ELFs under qemu-system-arm with the UART on qemu's
# stdio and semihosting for the log and the exit status; -icount shift=0 makes
# one instruction one virtual nanosecond, so SysTick cycles give instructions
# per decision deterministically. The aarch64 fw_host runs under qemu-user.
set(_src ${CMAKE_SOURCE_DIR})
set(_peer ${_bin}/fw_peer)
foreach(_t cortex-m7 cortex-m4 aarch64)
  if(_t STREQUAL "cortex-m7")
    set(_elf fw_mps2_an500.elf)
  elseif(_t STREQUAL "cortex-m4")
    set(_elf fw_stm32f405.elf)
  else()
    set(_elf fw_host)
  endif()
  add_test(NAME fw.build_${_t}
    COMMAND bash -c "cmake --preset ${_t} -B build/fw-${_t} >/dev/null && cmake --build build/fw-${_t} -j2 --target ${_elf} >/dev/null"
    WORKING_DIRECTORY ${_src})
  set_tests_properties(fw.build_${_t} PROPERTIES FIXTURES_SETUP fw_${_t} LABELS cross TIMEOUT 600)
endforeach()

set(_qemu_common -nographic -monitor none -serial stdio -semihosting-config enable=on,target=native
                 -icount shift=0)
add_test(NAME fw.qemu_m7_mps2_an500
  COMMAND ${_peer} --ticks 20 --icount-shift 0 --wait-s 30 --report ${CMAKE_BINARY_DIR}/fw_report_cortex-m7.json
          -- qemu-system-arm -M mps2-an500 -cpu cortex-m7 ${_qemu_common}
          -kernel ${_src}/build/fw-cortex-m7/bin/fw_mps2_an500.elf)
add_test(NAME fw.qemu_m4_netduinoplus2
  COMMAND ${_peer} --ticks 20 --icount-shift 0 --wait-s 30 --report ${CMAKE_BINARY_DIR}/fw_report_cortex-m4.json
          -- qemu-system-arm -M netduinoplus2 ${_qemu_common}
          -kernel ${_src}/build/fw-cortex-m4/bin/fw_stm32f405.elf)
add_test(NAME fw.qemu_user_aarch64
  COMMAND ${_peer} --ticks 40 --check-timeout-ms 400 --wait-s 30
          -- qemu-aarch64 -L /usr/aarch64-linux-gnu ${_src}/build/fw-aarch64/bin/fw_host --link-timeout-us 200000)
set_tests_properties(fw.qemu_m7_mps2_an500 PROPERTIES FIXTURES_REQUIRED fw_cortex-m7 LABELS cross TIMEOUT 120)
set_tests_properties(fw.qemu_m4_netduinoplus2 PROPERTIES FIXTURES_REQUIRED fw_cortex-m4 LABELS cross TIMEOUT 120)
set_tests_properties(fw.qemu_user_aarch64 PROPERTIES FIXTURES_REQUIRED fw_aarch64 LABELS cross TIMEOUT 120)

# The firmware images are freestanding too: no malloc, new, exceptions or RTTI.
add_test(NAME fw.m7_image_freestanding
  COMMAND ${_src}/tests/freestanding/check_symbols.sh ${_src}/build/fw-cortex-m7/bin/fw_mps2_an500.elf)
add_test(NAME fw.m4_image_freestanding
  COMMAND ${_src}/tests/freestanding/check_symbols.sh ${_src}/build/fw-cortex-m4/bin/fw_stm32f405.elf)
set_tests_properties(fw.m7_image_freestanding PROPERTIES FIXTURES_REQUIRED fw_cortex-m7 LABELS cross)
set_tests_properties(fw.m4_image_freestanding PROPERTIES FIXTURES_REQUIRED fw_cortex-m4 LABELS cross)

# The frame decoder under libFuzzer (fuzz preset, clang, ASan + UBSan), 15 s.
add_test(NAME fw.fuzz_frame_decoder
  COMMAND bash -c "set -o pipefail; cmake --preset fuzz -B build/fw-fuzz >/dev/null && cmake --build build/fw-fuzz -j2 --target fuzz_frame_decoder >/dev/null && build/fw-fuzz/bin/fuzz_frame_decoder -max_total_time=15 -seed=1 -max_len=4096 2>&1 | tail -3"
  WORKING_DIRECTORY ${_src})
set_tests_properties(fw.fuzz_frame_decoder PROPERTIES LABELS fuzz TIMEOUT 600)

# A real model in the firmware: a random-weight `mcu` blob (f32), as a file for
# fw_host --blob and the peer's in-process reference, and as the C array of
# `dtppo convert --emit c` linked into the Cortex-M images (DTPPO_FW_MODEL_C).
add_executable(fw_make_test_blob make_test_blob.cpp)
dtppo_warnings(fw_make_test_blob)
target_link_libraries(fw_make_test_blob PRIVATE dtppo_convert dtppo_reference_model dtppo_runtime)
set(_model_dir ${CMAKE_BINARY_DIR}/fw_model)
set(_mcu_blob ${_model_dir}/mcu_f32.blob)
add_test(NAME fw.make_mcu_blob
  COMMAND bash -c "mkdir -p ${_model_dir} && ${_bin}/fw_make_test_blob mcu 7 ${_model_dir}")
set_tests_properties(fw.make_mcu_blob PROPERTIES FIXTURES_SETUP fw_model)

add_test(NAME fw.host_peer_mcu_f32
  COMMAND ${_peer} --blob ${_mcu_blob} --ticks 30 -- ${_bin}/fw_host --blob ${_mcu_blob})
set_tests_properties(fw.host_peer_mcu_f32 PROPERTIES FIXTURES_REQUIRED fw_model TIMEOUT 60)

foreach(_t cortex-m7 cortex-m4)
  if(_t STREQUAL "cortex-m7")
    set(_elf fw_mps2_an500.elf)
    set(_machine -M mps2-an500 -cpu cortex-m7)
  else()
    set(_elf fw_stm32f405.elf)
    set(_machine -M netduinoplus2)
  endif()
  add_test(NAME fw.build_${_t}_mcu
    COMMAND bash -c "cmake --preset ${_t} -B build/fw-${_t}-mcu -DDTPPO_FW_MODEL_C=${_model_dir}/mcu_f32.c >/dev/null && cmake --build build/fw-${_t}-mcu -j2 --target ${_elf} | tail -2"
    WORKING_DIRECTORY ${_src})
  set_tests_properties(fw.build_${_t}_mcu PROPERTIES FIXTURES_REQUIRED fw_model FIXTURES_SETUP fw_${_t}_mcu
                       LABELS cross TIMEOUT 600)
  # f32 on another ISA: equal to the host runtime within 1e-5 (not bit for bit:
  # the runtime's kernels may sum in a different order per target).
  add_test(NAME fw.qemu_${_t}_mcu_f32
    COMMAND ${_peer} --blob ${_mcu_blob} --tol 1e-5 --ticks 8 --icount-shift 0 --wait-s 60
            --report ${CMAKE_BINARY_DIR}/fw_report_${_t}_mcu_f32.json
            -- qemu-system-arm ${_machine} ${_qemu_common} -kernel ${_src}/build/fw-${_t}-mcu/bin/${_elf})
  set_tests_properties(fw.qemu_${_t}_mcu_f32 PROPERTIES FIXTURES_REQUIRED "fw_model;fw_${_t}_mcu" LABELS cross
                       TIMEOUT 180)
endforeach()
add_test(NAME fw.qemu_user_aarch64_mcu_f32
  COMMAND ${_peer} --blob ${_mcu_blob} --tol 1e-5 --ticks 20 --wait-s 60
          -- qemu-aarch64 -L /usr/aarch64-linux-gnu ${_src}/build/fw-aarch64/bin/fw_host --blob ${_mcu_blob})
set_tests_properties(fw.qemu_user_aarch64_mcu_f32 PROPERTIES FIXTURES_REQUIRED "fw_model;fw_aarch64" LABELS cross
                     TIMEOUT 120)
