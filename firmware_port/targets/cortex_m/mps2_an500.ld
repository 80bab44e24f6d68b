/* ARM MPS2 AN500 (Cortex-M7) as qemu models it: ZBT SSRAM1 at 0 holds the
 * image, SSRAM2/3 at 0x20000000 is data. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}
STACK_SIZE = 32K;
INCLUDE sections.ld
