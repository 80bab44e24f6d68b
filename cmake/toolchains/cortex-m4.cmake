# Cortex-M4F, single-precision FPU: STM32F405 as on the Crazyflie 2.x (qemu netduinoplus2).
set(DTPPO_ARM_CPU_FLAGS "-mcpu=cortex-m4 -mfpu=fpv4-sp-d16 -mfloat-abi=hard")
set(DTPPO_ARM_TARGET cortex-m4)
include(${CMAKE_CURRENT_LIST_DIR}/arm-none-eabi.cmake)
