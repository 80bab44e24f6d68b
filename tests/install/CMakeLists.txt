# The installed package as a foreign build sees it (docs/RUNTIME.md, Install and consume):
# `cmake --install` into a prefix under the build tree, the examples/ consumers built out of
# tree against it (CMake package, pkg-config, a plain Makefile for a Cortex-M4 image under
# qemu), and the bad inputs: an unwritable prefix, a newer package version, a newer blob.
set(_src ${CMAKE_SOURCE_DIR})
set(_bin ${CMAKE_BINARY_DIR}/bin)
set(_it ${CMAKE_BINARY_DIR}/install-test)
set(_host ${_it}/host)
set(_blobs ${CMAKE_BINARY_DIR}/fw_model)  # tests/firmware_port: fw.make_mcu_blob

add_test(NAME install.runtime_component
  COMMAND bash -c "set -e; rm -rf ${_host}; cmake --install ${CMAKE_BINARY_DIR} --prefix ${_host} --component runtime >/dev/null; cd ${_host}; test -f include/dtppo/dtppo_rt.h; test -f include/dtppo/formats/blob.h; test ! -e include/dtppo/formats/host; test -f lib/libdtppo_runtime.a; test -f lib/cmake/dtppo/dtppoConfig.cmake; test -f lib/pkgconfig/dtppo.pc; test ! -e bin; echo installed: $(find . -type f | wc -l) files")
set_tests_properties(install.runtime_component PROPERTIES FIXTURES_SETUP dtppo_install)

# Host tools are their own component (and the runtime component has no executables).
add_test(NAME install.tools_component
  COMMAND bash -c "set -e; p=${_it}/tools; rm -rf $p; cmake --install ${CMAKE_BINARY_DIR} --prefix $p --component tools >/dev/null; test -x $p/bin/dtppo; test -x $p/bin/fw_host; test ! -e $p/include; $p/bin/dtppo --help | head -1")

# CMake's own error for a prefix that cannot be created (root can write anywhere else: a path under a file).
add_test(NAME install.unwritable_prefix_fails
  COMMAND bash -c "f=${_it}/a-file; mkdir -p ${_it}; : > $f; if cmake --install ${CMAKE_BINARY_DIR} --prefix $f/prefix --component runtime > ${_it}/unwritable.log 2>&1; then echo 'install succeeded'; exit 1; fi; grep -m1 -i 'cannot' ${_it}/unwritable.log")

set(_cm ${_it}/consumer-cmake)
add_test(NAME install.consumer_cmake_builds
  COMMAND bash -c "set -eo pipefail; rm -rf ${_cm}; cmake -S ${_src}/examples/consumer-cmake -B ${_cm} -G Ninja -DCMAKE_PREFIX_PATH=${_host} | grep 'dtppo '; cmake --build ${_cm} | tail -1")
set_tests_properties(install.consumer_cmake_builds PROPERTIES FIXTURES_REQUIRED dtppo_install
                     FIXTURES_SETUP dtppo_consumer_cmake)
foreach(_mode f32 fixed)
  add_test(NAME install.consumer_cmake_runs_${_mode} COMMAND ${_cm}/dtppo_consumer ${_blobs}/mcu_${_mode}.blob 30)
  set_tests_properties(install.consumer_cmake_runs_${_mode} PROPERTIES
                       FIXTURES_REQUIRED "dtppo_consumer_cmake;fw_model" PASS_REGULAR_EXPRESSION "30 decisions ok")
endforeach()

# A blob of a newer format version than the installed runtime reads: the runtime's own error.
add_test(NAME install.consumer_refuses_newer_blob
  COMMAND bash -c "b=${_it}/newer.blob; cp ${_blobs}/mcu_f32.blob $b; printf '\\x63' | dd of=$b bs=1 seek=4 conv=notrunc status=none; if ${_cm}/dtppo_consumer $b 2> ${_it}/newer.log; then echo 'accepted'; exit 1; fi; cat ${_it}/newer.log")
set_tests_properties(install.consumer_refuses_newer_blob PROPERTIES FIXTURES_REQUIRED "dtppo_consumer_cmake;fw_model"
                     PASS_REGULAR_EXPRESSION "blob failed validation.*newer format version")

# Asking for a newer package version than installed: CMake's own error.
add_test(NAME install.consumer_refuses_newer_package
  COMMAND bash -c "d=${_it}/consumer-newer; rm -rf $d; if cmake -S ${_src}/examples/consumer-cmake -B $d -G Ninja -DCMAKE_PREFIX_PATH=${_host} -DDTPPO_REQUIRED_VERSION=0.2 > $d.log 2>&1; then echo 'configured'; exit 1; fi; grep -A6 'Could not find a configuration file for package' $d.log")
set_tests_properties(install.consumer_refuses_newer_package PROPERTIES FIXTURES_REQUIRED dtppo_install
                     PASS_REGULAR_EXPRESSION "requested version \"0.2\"")

# pkg-config: the same program with cc and the flags dtppo.pc gives (and nothing else: no libm, no libstdc++).
add_test(NAME install.consumer_pkgconfig
  COMMAND bash -c "set -e; export PKG_CONFIG_PATH=${_host}/lib/pkgconfig; echo \"dtppo $(pkg-config --modversion dtppo), blob versions $(pkg-config --variable=blob_version_min dtppo)..$(pkg-config --variable=blob_version_max dtppo)\"; cc -std=c11 -Wall -Wextra -Werror ${_src}/examples/consumer-cmake/main.c $(pkg-config --cflags --libs dtppo) -o ${_it}/consumer-pc; ${_it}/consumer-pc ${_blobs}/mcu_f32.blob 5")
set_tests_properties(install.consumer_pkgconfig PROPERTIES FIXTURES_REQUIRED "dtppo_install;fw_model"
                     PASS_REGULAR_EXPRESSION "5 decisions ok")

# The Cortex-M4 package (the runtime libraries the fw.build_cortex-m4 fixture built), a blob from
# `dtppo convert --emit c`, a plain Makefile with arm-none-eabi-gcc, the image under qemu.
set(_m4 ${_it}/cortex-m4)
add_test(NAME install.consumer_make_cortex_m4
  COMMAND bash -c "set -eo pipefail; rm -rf ${_m4}; cmake --install build/fw-cortex-m4 --prefix ${_m4}/prefix --component runtime >/dev/null; mkdir -p ${_m4}/policy; ${_bin}/dtppo convert ${_blobs}/mcu.safetensors --emit c -o ${_m4}/policy/dtppo_policy.c 2>&1 | tail -1; make -s -C examples/consumer-make DTPPO_PREFIX=${_m4}/prefix POLICY_C=${_m4}/policy/dtppo_policy.c O=${_m4}/out all run"
  WORKING_DIRECTORY ${_src})
set_tests_properties(install.consumer_make_cortex_m4 PROPERTIES FIXTURES_REQUIRED "fw_model;fw_cortex-m4"
                     FIXTURES_SETUP dtppo_m4_consumer LABELS cross TIMEOUT 300 PASS_REGULAR_EXPRESSION "decisions ok: 20")
# ... and the same image with the array's version word set to 99: the runtime's error on the target.
add_test(NAME install.consumer_make_refuses_newer_blob
  COMMAND bash -c "set -o pipefail; d=${_m4}/newer; rm -rf $d; mkdir -p $d; sed '0,/0x44,0x54,0x50,0x42,0x0[0-9a-f]/s//0x44,0x54,0x50,0x42,0x63/' ${_m4}/policy/dtppo_policy.c > $d/dtppo_policy.c; cp ${_m4}/policy/dtppo_policy.h $d/; if make -s -C examples/consumer-make DTPPO_PREFIX=${_m4}/prefix POLICY_C=$d/dtppo_policy.c O=$d/out all run 2>&1; then echo 'accepted'; exit 1; fi"
  WORKING_DIRECTORY ${_src})
set_tests_properties(install.consumer_make_refuses_newer_blob PROPERTIES
                     FIXTURES_REQUIRED "fw_model;fw_cortex-m4;dtppo_m4_consumer" LABELS cross TIMEOUT 300
                     PASS_REGULAR_EXPRESSION "blob failed validation.*\n.*newer format version")

# The aarch64 package with the same CMake consumer (the aarch64 toolchain file, find_package through the
# prefix), run under qemu-aarch64: the same actions as the host consumer within 1e-5 (float32 rounds
# differently per ISA).
set(_a64 ${_it}/aarch64)
add_test(NAME install.consumer_cmake_aarch64
  COMMAND bash -c "set -eo pipefail; rm -rf ${_a64}; cmake --install build/fw-aarch64 --prefix ${_a64}/prefix --component runtime >/dev/null; cmake -S examples/consumer-cmake -B ${_a64}/build -G Ninja -DCMAKE_TOOLCHAIN_FILE=${_src}/cmake/toolchains/aarch64-linux-gnu.cmake -DCMAKE_PREFIX_PATH=${_a64}/prefix | grep 'dtppo '; cmake --build ${_a64}/build >/dev/null; a=$(qemu-aarch64 -L /usr/aarch64-linux-gnu ${_a64}/build/dtppo_consumer ${_blobs}/mcu_f32.blob 10 | grep 'step 9'); h=$(${_cm}/dtppo_consumer ${_blobs}/mcu_f32.blob 10 | grep 'step 9'); echo \"aarch64 $a\"; echo \"host    $h\"; paste <(echo $a | tr ' ' '\\n' | tail -4) <(echo $h | tr ' ' '\\n' | tail -4) | awk '{d = $1 - $2; if (d < 0) d = -d; if (d > 1e-5) bad = 1} END {if (bad) {print \"differ\"; exit 1} print \"same within 1e-5\"}'"
  WORKING_DIRECTORY ${_src})
set_tests_properties(install.consumer_cmake_aarch64 PROPERTIES
                     FIXTURES_REQUIRED "fw_model;fw_aarch64;dtppo_consumer_cmake" LABELS cross TIMEOUT 300
                     PASS_REGULAR_EXPRESSION "same within 1e-5")
