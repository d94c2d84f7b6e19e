/*
 * Vector table, reset entry and exception entry stubs: the parts that must run before
 * (or without trusting) a C++ stack frame.
 */
#include "board_layout.h"

    .syntax unified
    /* No .cpu/.fpu here: the board's -mcpu/-mfpu (cmake/arm-none-eabi.cmake) decide, so
     * the object's build attributes match the board's and the rest of the image. Only
     * ARMv7-M instructions are used, common to the Cortex-M4F and the Cortex-M7. */
    .thumb

/* ---- vector table (at 0x00000000, where the core reads SP and PC at reset) --------- */
    .section .isr_vector, "a", %progbits
    .align 8
    .global virhc_board_vectors
    .type virhc_board_vectors, %object
virhc_board_vectors:
    .word __stack_top
    .word Reset_Handler
    .word NMI_Handler
    .word HardFault_Handler
    .word MemManage_Handler
    .word BusFault_Handler
    .word UsageFault_Handler
    .word 0, 0, 0, 0
    .word Default_Handler               /* SVCall */
    .word Default_Handler               /* DebugMonitor */
    .word 0
    .word Default_Handler               /* PendSV */
    .word Default_Handler               /* SysTick (unused by the HAL) */
    /* External interrupts 0..31 of the MPS2 AN385/AN386/AN500 images (the same lines). */
    .word virhc_board_uart0_rx_irq      /* 0  UART0 RX */
    .rept 8
    .word Default_Handler               /* 1..8: UART0 TX, UART1/2, GPIO, TIMER0 */
    .endr
    .word virhc_board_wake_timer_irq    /* 9  TIMER1 */
    .rept 22
    .word Default_Handler               /* 10..31 */
    .endr
    .size virhc_board_vectors, . - virhc_board_vectors

/* ---- reset ---------------------------------------------------------------------- */
    .section .text.Reset_Handler, "ax", %progbits
    .global Reset_Handler
    .type Reset_Handler, %function
    .thumb_func
Reset_Handler:
    /* The core loaded SP from the vector table; set it again for a debugger's
     * "jump to reset" so that nothing below runs on a stale stack. */
    ldr r0, =__stack_top
    msr msp, r0
    /* FPU on before any floating-point instruction: the C++ code (and memcpy/memset
     * compiled for the board's -mfpu) may use VFP registers anywhere. */
    ldr r0, =VIRHC_BOARD_CPACR
    ldr r1, [r0]
    orr r1, r1, #VIRHC_BOARD_CPACR_FPU_FULL
    str r1, [r0]
    dsb
    isb
    /* Paint the whole stack now, while nothing lives on it, so that
     * hal::stack_high_water_bytes() sees every word the firmware ever touches. */
    ldr r0, =__stack_bottom
    ldr r1, =__stack_top
    ldr r2, =VIRHC_BOARD_STACK_PAINT
1:  cmp r0, r1
    bhs 2f
    str r2, [r0], #4
    b 1b
2:  bl virhc_board_start                /* .data, .bss, board init, constructors */
    bl main
3:  wfi                                 /* main() returned: nothing left to do */
    b 3b
    .size Reset_Handler, . - Reset_Handler
    .ltorg

/* ---- exception entries ------------------------------------------------------------ */
/* Each stub passes (stacked frame, kind) to virhc_board_fault_dispatch(), which never
 * returns. The frame is on MSP or PSP depending on EXC_RETURN bit 2 in LR. */
.macro FAULT_ENTRY name, kind
    .section .text.\name, "ax", %progbits
    .global \name
    .type \name, %function
    .thumb_func
\name:
    movs r1, #\kind
    b virhc_board_fault_entry
    .size \name, . - \name
.endm

    FAULT_ENTRY NMI_Handler, VIRHC_BOARD_FAULT_NMI
    FAULT_ENTRY HardFault_Handler, VIRHC_BOARD_FAULT_HARD
    FAULT_ENTRY MemManage_Handler, VIRHC_BOARD_FAULT_MEMMANAGE
    FAULT_ENTRY BusFault_Handler, VIRHC_BOARD_FAULT_BUS
    FAULT_ENTRY UsageFault_Handler, VIRHC_BOARD_FAULT_USAGE
    FAULT_ENTRY Default_Handler, VIRHC_BOARD_FAULT_UNEXPECTED

    .section .text.virhc_board_fault_entry, "ax", %progbits
    .type virhc_board_fault_entry, %function
    .thumb_func
virhc_board_fault_entry:
    tst lr, #4
    ite eq
    mrseq r0, msp
    mrsne r0, psp
    /* A stack overflow leaves MSP below the stack region, where writes vanish: give the
     * report code a fresh stack (the old contents are not needed any more). */
    mrs r2, msp
    ldr r3, =__stack_bottom
    cmp r2, r3
    bhs 1f
    ldr r3, =__stack_top
    msr msp, r3
1:  b virhc_board_fault_dispatch
    .size virhc_board_fault_entry, . - virhc_board_fault_entry
    .ltorg
