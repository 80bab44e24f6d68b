dtppo_add_test(NAME test_formats_blob SOURCES test_blob.cpp LIBS dtppo_formats_host)
dtppo_add_test(NAME test_formats_convert SOURCES test_convert.cpp
               LIBS dtppo_convert dtppo_reference_model)
add_dependencies(test_formats_convert dtppo)

# libFuzzer on the blob reader (clang, ASan + UBSan) for a short fixed time:
# configure and build the `fuzz` preset into its own build dir from this host
# test (as tests/freestanding drives the cortex-m4 preset), start from the seed
# blobs (first byte odd: the target fixes the CRC so it reaches later checks).
add_test(NAME formats.fuzz_blob_reader
  COMMAND bash -c "set -e; b=build/fuzz-formats; cmake --preset fuzz -B $b >/dev/null && cmake --build $b --target fuzz_blob_reader >/dev/null && d=$(mktemp -d) && cp tests/formats/fuzz_seed/*.bin $d/ && $b/bin/fuzz_blob_reader -max_total_time=20 -max_len=8192 -seed=1 -print_final_stats=1 $d 2>&1 | tail -n 12; rm -rf $d"
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
set_tests_properties(formats.fuzz_blob_reader PROPERTIES LABELS fuzz TIMEOUT 600)
dtppo_add_test(NAME test_formats_fixed SOURCES test_fixed.cpp LIBS dtppo_convert dtppo_reference_model)
