/* STM32F405RG (Crazyflie 2.x, qemu netduinoplus2): 1 MiB flash at 0x08000000
 * (aliased at 0 for the boot vector), 128 KiB SRAM1+SRAM2 at 0x20000000
 * (the 64 KiB CCM at 0x10000000 is not used). */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x08000000, LENGTH = 1024K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 128K
}
STACK_SIZE = 16K;
INCLUDE sections.ld
