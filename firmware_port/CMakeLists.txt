# firmware_port/: HAL contract, link protocol, flight app, targets.

# On bare-metal targets: a link probe that proves the runtime is freestanding.
if(CMAKE_SYSTEM_NAME STREQUAL "Generic")
  add_executable(runtime_link_probe probe/link_probe.cpp)
  dtppo_freestanding(runtime_link_probe)
  target_link_libraries(runtime_link_probe PRIVATE dtppo_runtime)
  # No crt0 and no syscall stubs: if the runtime needed malloc, the link would
  # fail on _sbrk; if it needed new or exceptions, the nm check names them.
  target_link_options(runtime_link_probe PRIVATE -nostartfiles -Wl,--entry=dtppo_probe_entry)
  target_link_libraries(runtime_link_probe PRIVATE m c gcc)
endif()
