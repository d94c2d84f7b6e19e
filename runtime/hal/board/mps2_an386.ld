/*
 * Linker script for the MPS2 AN386 (Cortex-M4F) as modelled by QEMU 7.2 -M mps2-an386
 * (VIRHC_BOARD=m4f, docs/board.md). The AN500's map except for the PSRAM, which the
 * AN385/AN386 images place right after the RAM's mirror (0x60000000 is a bus fault here).
 *
 *   0x00000000  4 MiB  ZBT SSRAM1: vector table, code, read-only data, .data's load image
 *   0x20000000  4 MiB  ZBT SSRAM2/3: stack (lowest), .data, .bss
 *   0x21000000 16 MiB  PSRAM: .psram_bss, for large zero-initialised static objects
 * (The block RAM at 0x01000000 is not used.)
 */
MEMORY
{
  CODE  (rx)  : ORIGIN = 0x00000000, LENGTH = 4M
  RAM   (rwx) : ORIGIN = 0x20000000, LENGTH = 4M
  PSRAM (rw)  : ORIGIN = 0x21000000, LENGTH = 16M
}

/* Found through -L<runtime/hal/board> (virhc_board_firmware). */
INCLUDE mps2_sections.ld
