/*
 * Linker script for the MPS2 AN500 (Cortex-M7) as modelled by QEMU 7.2 -M mps2-an500.
 *
 *   0x00000000  4 MiB  ZBT SSRAM1: vector table, code, read-only data, .data's load image
 *   0x20000000  4 MiB  ZBT SSRAM2/3: stack (lowest), .data, .bss
 *   0x60000000 16 MiB  PSRAM: .psram_bss, for large zero-initialised static objects
 *
 * The stack sits at the bottom of RAM so that an overflow runs off the start of RAM
 * instead of silently overwriting .data/.bss. There is no heap: nothing here defines
 * `end`/`__end__`, and a malloc pulled in by accident is caught by the symbol check of
 * virhc_board_firmware() (check_elf.cmake).
 *
 * The stack size can be set per firmware with -Wl,--defsym=__stack_size=<bytes>
 * (virhc_board_firmware(... STACK_SIZE n) does this).
 */
ENTRY(Reset_Handler)
/* The vector table lives in a static library member that nothing else references. */
EXTERN(virhc_board_vectors)

MEMORY
{
  CODE  (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
  PSRAM (rw)  : ORIGIN = 0x60000000, LENGTH = 16M
}

__stack_size = DEFINED(__stack_size) ? __stack_size : 0x10000;

SECTIONS
{
  .isr_vector :
  {
    KEEP(*(.isr_vector))
  } > CODE

  .text :
  {
    *(.text .text.*)
    *(.glue_7) *(.glue_7t) *(.vfp11_veneer) *(.v4_bx)
  } > CODE

  .rodata : ALIGN(8)
  {
    *(.rodata .rodata.*)
  } > CODE

  /* Unwind tables of libgcc/newlib objects; the firmware itself has no exceptions. */
  .ARM.extab : { *(.ARM.extab* .gnu.linkonce.armextab.*) } > CODE
  .ARM.exidx :
  {
    __exidx_start = .;
    *(.ARM.exidx* .gnu.linkonce.armexidx.*)
    __exidx_end = .;
  } > CODE

  /* Static constructors, run by virhc_board_start() (there is no crt0 or _init). */
  .preinit_array : ALIGN(4)
  {
    __preinit_array_start = .;
    KEEP(*(.preinit_array))
    __preinit_array_end = .;
  } > CODE
  .init_array : ALIGN(4)
  {
    __init_array_start = .;
    KEEP(*(SORT(.init_array.*)))
    KEEP(*(.init_array))
    __init_array_end = .;
  } > CODE
  /* The firmware never exits, so destructors are never run. */
  /DISCARD/ : { *(.fini_array*) *(.fini) }

  .stack (NOLOAD) :
  {
    . = ALIGN(8);
    __stack_bottom = .;
    . = . + __stack_size;
    . = ALIGN(8);
    __stack_top = .;
  } > RAM

  .data :
  {
    . = ALIGN(8);
    __data_start = .;
    *(.data .data.*)
    . = ALIGN(8);
    __data_end = .;
  } > RAM AT > CODE
  __data_load = LOADADDR(.data);

  .bss (NOLOAD) :
  {
    . = ALIGN(8);
    __bss_start = .;
    *(.bss .bss.*)
    *(COMMON)
    . = ALIGN(8);
    __bss_end = .;
  } > RAM

  .psram_bss (NOLOAD) :
  {
    . = ALIGN(8);
    __psram_bss_start = .;
    *(.psram_bss .psram_bss.*)
    . = ALIGN(8);
    __psram_bss_end = .;
  } > PSRAM

  .ARM.attributes 0 : { *(.ARM.attributes) }
}

ASSERT(__stack_size % 8 == 0, "__stack_size must be a multiple of 8 (AAPCS stack alignment)")
ASSERT(__stack_size >= 1024, "__stack_size below 1 KiB leaves no room for the fault handler")
