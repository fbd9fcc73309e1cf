/* Linker script: ARM MPS2 AN500 (Cortex-M7) as QEMU models it (qemu-system-arm -machine mps2-an500;
 * `info mtree` in the QEMU monitor shows the map).
 *   0x00000000 ZBT SSRAM1, 4 MiB: plays the role of flash (vector table, code, read-only data, the
 *              initial values of .data). The board loads the ELF there; the core boots from 0x0.
 *   0x20000000 ZBT SSRAM2/3, 4 MiB: RAM (.data, .bss, stack). No heap: there is no .heap section and
 *              no _sbrk, and check_image.cmake fails the build if malloc is linked.
 * Sizes reported by arm-none-eabi-size: text+rodata+data = flash, data+bss+stack = RAM. */
MEMORY
{
  FLASH (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
}

/* Main stack (MSP); the firmware runs on it in thread mode and in the 200 Hz handler. */
__stack_size = 0x20000;  /* 128 KiB; the replay reports the painted peak (the 43-state filter needs ~31 KiB) */

ENTRY(Reset_Handler)

SECTIONS
{
  .vectors ORIGIN(FLASH) :
  {
    KEEP(*(.vectors))
  } > FLASH

  .text :
  {
    *(.text .text.*)
    *(.glue_7 .glue_7t .vfp11_veneer .v4_bx)
    KEEP(*(.init))
    KEEP(*(.fini))
  } > FLASH

  .rodata :
  {
    *(.rodata .rodata.*)
    . = ALIGN(4);
  } > FLASH

  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > FLASH
  .ARM.exidx : { __exidx_start = .; *(.ARM.exidx* .gnu.linkonce.armexidx.*) __exidx_end = .; } > FLASH

  .init_array :
  {
    . = ALIGN(4);
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > FLASH

  .data : ALIGN(8)
  {
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(8);
    __data_end = .;
  } > RAM AT > FLASH
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) : ALIGN(8)
  {
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(8);
    __bss_end = .;
  } > RAM

  .stack (NOLOAD) : ALIGN(8)
  {
    __stack_limit = .;
    . = . + __stack_size;
    . = ALIGN(8);
    __stack_top = .;
  } > RAM

  /DISCARD/ : { *(.ARM.attributes.discard) }
}
