/* Linker script of the mps2-an386 board (QEMU's ARM MPS2 with the AN386 image, Cortex-M4F).
 *
 * QEMU maps 4 MiB of SSRAM at 0x0 (code, "flash") and 4 MiB at 0x20000000 (data). The regions
 * below are deliberately the budget of a small flight-control MCU, not QEMU's sizes: an image
 * above 256 KiB of flash or 64 KiB of RAM fails to link instead of passing unnoticed. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 256K
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 64K
}

STACK_SIZE = 8K;
ENTRY(reset_handler)

SECTIONS
{
  .text :
  {
    KEEP(*(.isr_vector))
    *(.text*)
    *(.rodata*)
    . = ALIGN(4);
  } > FLASH

  .ARM.exidx : { *(.ARM.exidx*) } > FLASH

  _sidata = LOADADDR(.data);
  .data :
  {
    . = ALIGN(4);
    _sdata = .;
    *(.data*)
    . = ALIGN(4);
    _edata = .;
  } > RAM AT > FLASH

  .bss (NOLOAD) :
  {
    . = ALIGN(4);
    _sbss = .;
    *(.bss*)
    *(COMMON)
    . = ALIGN(4);
    _ebss = .;
  } > RAM

  /* The stack is a fixed block at the top of RAM, counted in the RAM budget and painted at reset
   * so its high-water mark can be measured (board_stack_used_bytes). */
  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    _sstack = .;
    . = . + STACK_SIZE;
    . = ALIGN(8);
    _estack = .;
  } > RAM
}
