/* STM32H7-class Cortex-M7 running from its 128 KiB DTCM: the streaming
   pipeline's static buffers and the stack must fit here. The frame comes
   from flash (a camera interface on a board), 2 MiB. */
MEMORY
{
  FLASH : ORIGIN = 0x08000000, LENGTH = 2048K
  RAM   : ORIGIN = 0x20000000, LENGTH = 128K
}
