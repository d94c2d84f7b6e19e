/*
 * Linker script for the MPS2 AN500 (Cortex-M7) as modelled by QEMU 7.2 -M mps2-an500
 * (VIRHC_BOARD=m7, docs/board.md).
 *
 *   0x00000000  4 MiB  ZBT SSRAM1: vector table, code, read-only data, .data's load image
 *   0x20000000  4 MiB  ZBT SSRAM2/3: stack (lowest), .data, .bss
 *   0x60000000 16 MiB  PSRAM: .psram_bss, for large zero-initialised static objects
 */
MEMORY
{
  CODE  (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
  PSRAM (rw)  : ORIGIN = 0x60000000, LENGTH = 16M
}

/* Found through -L<runtime/hal/board> (virhc_board_firmware). */
INCLUDE mps2_sections.ld
