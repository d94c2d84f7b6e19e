/*
 * The sections of every MPS2 board image (included by mps2_an500.ld and mps2_an386.ld,
 * which define the MEMORY regions CODE, RAM and PSRAM of their board).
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

__stack_size = DEFINED(__stack_size) ? __stack_size : 0x10000;
/* RAM bounds of this board, for the fault handler's check of a stacked frame. */
__ram_start = ORIGIN(RAM);
__ram_end = ORIGIN(RAM) + LENGTH(RAM);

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

  /* The board's identity line (startup.cpp), kept in the ELF file but not in the image
   * (INFO: not allocated, no flash): the host reads it to refuse firmware of another board. */
  .virhc_board 0 (INFO) : { KEEP(*(.virhc_board)) }

  .ARM.attributes 0 : { *(.ARM.attributes) }
}

ASSERT(__stack_size % 8 == 0, "__stack_size must be a multiple of 8 (AAPCS stack alignment)")
ASSERT(__stack_size >= 1024, "__stack_size below 1 KiB leaves no room for the fault handler")
