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
