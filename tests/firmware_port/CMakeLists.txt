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

# Per numeric mode: host bit for bit against the in-process runtime; the
# Cortex-M images (the blob's C array linked in) and aarch64: fixed point bit
# for bit, f32 within 1e-5 (the float kernels may round differently per ISA).
# fixed16 is the fixed-point blob with every weight matrix int16 (what trained
# checkpoints get), which runs the int16-weight kernels (SMLALD on Cortex-M).
foreach(_mode f32 fixed fixed16)
  set(_blob ${_model_dir}/mcu_${_mode}.blob)
  if(_mode STREQUAL "f32")
    set(_tol 1e-5)
  else()
    set(_tol 0)
  endif()
  add_test(NAME fw.host_peer_mcu_${_mode}
    COMMAND ${_peer} --blob ${_blob} --ticks 30 -- ${_bin}/fw_host --blob ${_blob})
  set_tests_properties(fw.host_peer_mcu_${_mode} PROPERTIES FIXTURES_REQUIRED fw_model TIMEOUT 60)
  foreach(_t cortex-m7 cortex-m4)
    if(_t STREQUAL "cortex-m7")
      set(_elf fw_mps2_an500.elf)
      set(_machine -M mps2-an500 -cpu cortex-m7)
    else()
      set(_elf fw_stm32f405.elf)
      set(_machine -M netduinoplus2)
    endif()
    set(_dir build/fw-${_t}-mcu-${_mode})
    add_test(NAME fw.build_${_t}_mcu_${_mode}
      COMMAND bash -c "cmake --preset ${_t} -B ${_dir} -DDTPPO_FW_MODEL_C=${_model_dir}/mcu_${_mode}.c >/dev/null && cmake --build ${_dir} -j2 --target ${_elf} | tail -2"
      WORKING_DIRECTORY ${_src})
    set_tests_properties(fw.build_${_t}_mcu_${_mode} PROPERTIES FIXTURES_REQUIRED fw_model
                         FIXTURES_SETUP fw_${_t}_mcu_${_mode} LABELS cross TIMEOUT 600)
    add_test(NAME fw.qemu_${_t}_mcu_${_mode}
      COMMAND ${_peer} --blob ${_blob} --tol ${_tol} --ticks 8 --icount-shift 0 --wait-s 60
              --report ${CMAKE_BINARY_DIR}/fw_report_${_t}_mcu_${_mode}.json
              -- qemu-system-arm ${_machine} ${_qemu_common} -kernel ${_src}/${_dir}/bin/${_elf})
    set_tests_properties(fw.qemu_${_t}_mcu_${_mode} PROPERTIES
                         FIXTURES_REQUIRED "fw_model;fw_${_t}_mcu_${_mode}" LABELS cross TIMEOUT 180)
  endforeach()
  add_test(NAME fw.qemu_user_aarch64_mcu_${_mode}
    COMMAND ${_peer} --blob ${_blob} --tol ${_tol} --ticks 20 --wait-s 60
            -- qemu-aarch64 -L /usr/aarch64-linux-gnu ${_src}/build/fw-aarch64/bin/fw_host --blob ${_blob})
  set_tests_properties(fw.qemu_user_aarch64_mcu_${_mode} PROPERTIES FIXTURES_REQUIRED "fw_model;fw_aarch64"
                       LABELS cross TIMEOUT 120)
endforeach()


# dtppo hil: the sim flies every drone through its own firmware instance.
# (1) no faults: every setpoint equals the in-process runtime step for step
# (fixed point bit for bit; f32 bit for bit on the host); (3) 5% dropped and
# 1% corrupted frames: nothing crashes, every corrupted frame is counted by
# the firmware, no setpoint answers a damaged tick; (2) qemu M7/M4 fly one
# drone with the fixed-point image, bit for bit with the host runtime.
set(_fixed ${_model_dir}/mcu_fixed.blob)
add_test(NAME fw.hil_host_compare_fixed
  COMMAND ${_bin}/dtppo hil --fw host --blob ${_fixed} --drones 3 --max-steps 96 --compare)
add_test(NAME fw.hil_host_compare_f32
  COMMAND ${_bin}/dtppo hil --fw host --blob ${_mcu_blob} --drones 3 --max-steps 96 --compare)
add_test(NAME fw.hil_host_faults
  COMMAND ${_bin}/dtppo hil --fw host --blob ${_fixed} --drones 3 --max-steps 240 --drop 0.05 --corrupt 0.01
          --kill-drone 2@150 --delay-steps 1)
set_tests_properties(fw.hil_host_compare_fixed fw.hil_host_compare_f32 fw.hil_host_faults PROPERTIES
                     FIXTURES_REQUIRED fw_model TIMEOUT 120)
# qemu: 2 s of flight (M7) and 1 s (M4) by default, to keep ctest short; the
# issue's 5 s runs with -DDTPPO_FW_SLOW_TESTS=ON (M7 about 75 s, M4 about 120 s).
option(DTPPO_FW_SLOW_TESTS "Also fly 5 s of HIL under qemu on each Cortex-M image" OFF)
set(_hil_runs m7:96 m4:48)
if(DTPPO_FW_SLOW_TESTS)
  list(APPEND _hil_runs m7:240 m4:240)
endif()
foreach(_run ${_hil_runs})
  string(REPLACE ":" ";" _r ${_run})
  list(GET _r 0 _m)
  list(GET _r 1 _steps)
  if(_m STREQUAL "m7")
    set(_t cortex-m7)
    set(_elf fw_mps2_an500.elf)
  else()
    set(_t cortex-m4)
    set(_elf fw_stm32f405.elf)
  endif()
  add_test(NAME fw.hil_qemu_${_m}_fixed_${_steps}_steps
    COMMAND ${_bin}/dtppo hil --fw qemu-${_m} --elf ${_src}/build/fw-${_t}-mcu-fixed/bin/${_elf}
            --blob ${_fixed} --drones 1 --max-steps ${_steps} --compare --tol 0)
  set_tests_properties(fw.hil_qemu_${_m}_fixed_${_steps}_steps PROPERTIES
                       FIXTURES_REQUIRED "fw_model;fw_${_t}_mcu_fixed" LABELS cross TIMEOUT 400)
endforeach()

# The range shield runs in the firmware: a fixed-point blob that asks for it (SPEC.md, "Range shield")
# flies the dense II-50 test map with the sim's own shield off (dtppo hil hands it to the firmware);
# every setpoint, shield included, equals the in-process runtime's, on the host and bit for bit on the
# Cortex-M4 image with that blob linked in.
set(_shield_blob ${_model_dir}/mcu_fixed_shield.blob)
add_test(NAME fw.hil_host_compare_shield
  COMMAND ${_bin}/dtppo hil --fw host --blob ${_shield_blob} --set sim.shield.enabled=true --map II-50-test
          --drones 3 --max-steps 96 --compare)
set_tests_properties(fw.hil_host_compare_shield PROPERTIES FIXTURES_REQUIRED fw_model TIMEOUT 120)
set(_shield_dir build/fw-cortex-m4-mcu-fixed-shield)
add_test(NAME fw.build_cortex-m4_mcu_fixed_shield
  COMMAND bash -c "cmake --preset cortex-m4 -B ${_shield_dir} -DDTPPO_FW_MODEL_C=${_model_dir}/mcu_fixed_shield.c >/dev/null && cmake --build ${_shield_dir} -j2 --target fw_stm32f405.elf | tail -2"
  WORKING_DIRECTORY ${_src})
set_tests_properties(fw.build_cortex-m4_mcu_fixed_shield PROPERTIES FIXTURES_REQUIRED fw_model
                     FIXTURES_SETUP fw_cortex-m4_mcu_fixed_shield LABELS cross TIMEOUT 600)
add_test(NAME fw.hil_qemu_m4_shield
  COMMAND ${_bin}/dtppo hil --fw qemu-m4 --elf ${_src}/${_shield_dir}/bin/fw_stm32f405.elf --blob ${_shield_blob}
          --set sim.shield.enabled=true --map II-50-test --drones 1 --max-steps 48 --compare --tol 0)
set_tests_properties(fw.hil_qemu_m4_shield PROPERTIES
                     FIXTURES_REQUIRED "fw_model;fw_cortex-m4_mcu_fixed_shield" LABELS cross TIMEOUT 400)
