/* STM32H7B3-class Cortex-M7: 2 MiB flash, 1 MiB contiguous AXI SRAM (the
   whole-frame pipeline, with its frame buffer). */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 2048K
  RAM   : ORIGIN = 0x24000000, LENGTH = 1024K
}
