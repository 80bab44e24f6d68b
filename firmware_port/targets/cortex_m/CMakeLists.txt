# Bare-metal Cortex-M firmware images (cross presets cortex-m7, cortex-m4).
# The board follows the preset: cortex-m7 -> qemu mps2-an500, cortex-m4 ->
# qemu netduinoplus2 (STM32F405).
if(DTPPO_ARM_TARGET STREQUAL "cortex-m7")
  set(_board mps2_an500)
elseif(DTPPO_ARM_TARGET STREQUAL "cortex-m4")
  set(_board stm32f405)
else()
  return()
endif()

set(_fw fw_${_board})
add_executable(${_fw} startup.cpp board_common.cpp board_${_board}.cpp main.cpp)
dtppo_freestanding(${_fw})
target_link_libraries(${_fw} PRIVATE dtppo_fw)
dtppo_fw_add_model(${_fw})
target_link_options(${_fw} PRIVATE -nostartfiles -T${CMAKE_CURRENT_SOURCE_DIR}/${_board}.ld
                    -L${CMAKE_CURRENT_SOURCE_DIR} -Wl,-Map=${CMAKE_BINARY_DIR}/bin/${_fw}.map)
# libc for memcpy/memset only: no syscall stubs, so heap or stdio use fails the link.
target_link_libraries(${_fw} PRIVATE m c gcc)
set_target_properties(${_fw} PROPERTIES SUFFIX ".elf" LINK_DEPENDS
                      "${CMAKE_CURRENT_SOURCE_DIR}/${_board}.ld;${CMAKE_CURRENT_SOURCE_DIR}/sections.ld")
add_custom_command(TARGET ${_fw} POST_BUILD COMMAND ${CMAKE_SIZE} $<TARGET_FILE:${_fw}>)
