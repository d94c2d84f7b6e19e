/**
 * @file board_layout.h
 * @brief Constants shared by the startup assembly and the C++ HAL (plain #defines so
 *        that the preprocessed startup.S can include it too).
 */
#ifndef VIRHC_BOARD_LAYOUT_H
#define VIRHC_BOARD_LAYOUT_H

/* Word written over the whole stack at reset; stack_high_water_bytes() looks for the
 * deepest word that no longer holds it. Not a byte-repeated value, so it is unlikely to
 * be written by accident (zeroed buffers, 0xFF fills). */
#define VIRHC_BOARD_STACK_PAINT 0xC0FFEE5A

/* Coprocessor Access Control Register: CP10/CP11 full access enables the FPU. */
#define VIRHC_BOARD_CPACR 0xE000ED88
#define VIRHC_BOARD_CPACR_FPU_FULL (0xF << 20)

/* Kinds of exception entry passed from the assembly stubs to the C++ fault code. */
#define VIRHC_BOARD_FAULT_NMI 0
#define VIRHC_BOARD_FAULT_HARD 1
#define VIRHC_BOARD_FAULT_MEMMANAGE 2
#define VIRHC_BOARD_FAULT_BUS 3
#define VIRHC_BOARD_FAULT_USAGE 4
#define VIRHC_BOARD_FAULT_UNEXPECTED 5

#endif
