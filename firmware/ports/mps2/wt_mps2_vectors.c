/*
 * The vector table of the replay image: the initial stack pointer and the
 * reset vector, which hands over to newlib's rdimon start-up (_start clears
 * .bss, sets up argc/argv through semihosting SYS_GET_CMDLINE, calls main and
 * exits through SYS_EXIT with main's status).  Faults end the run with a
 * nonzero exit status instead of hanging QEMU.
 */
#include <stdint.h>
#include <stdlib.h>

extern void _start(void);
extern uint32_t __stack;

void wt_mps2_reset(void);
void wt_mps2_fault(void);

void wt_mps2_reset(void) { _start(); }

/* HardFault, MemManage, BusFault, UsageFault: a bug, report it through the exit status */
void wt_mps2_fault(void) { _Exit(70); }

typedef void (*wt_vector_t)(void);

__attribute__((section(".vectors"), used))
static const wt_vector_t s_vectors[16] = {
    (wt_vector_t)(uintptr_t)&__stack,
    wt_mps2_reset,
    wt_mps2_fault,  /* NMI */
    wt_mps2_fault,  /* HardFault */
    wt_mps2_fault,  /* MemManage */
    wt_mps2_fault,  /* BusFault */
    wt_mps2_fault,  /* UsageFault */
};
