/*
 * wt_stm32_startup.c - reset handler and vector table (RM0090 Table 61;
 * Armv7-M ARM B1.5.2 for the first 16 entries).
 *
 * Reset: copy .data from flash, clear .bss, enable the configurable fault
 * handlers and divide-by-zero trapping, then main().  Every fault records
 * its status registers and the stacked PC in wt_stm32_last_fault (.noinit,
 * survives the reset) and waits for the watchdog (or, before it is
 * started, resets at once): a fault is a reset, and the next start reports
 * it.  Interrupts this port never enables have no
 * vector (0): taking one is a HardFault, recorded the same way.
 */
#include <stdint.h>
#include "stm32f4_regs.h"
#include "wt_stm32.h"

extern uint32_t __stack_top, __data_start, __data_end, __data_load, __bss_start, __bss_end;
extern int main(void);

void wt_stm32_reset(void);
void wt_stm32_fault(void);
void wt_stm32_systick_irq(void);
void wt_stm32_can_tx_irq(void);
void wt_stm32_can_rx0_irq(void);
void wt_stm32_can_sce_irq(void);

__attribute__((section(".noinit"))) volatile wt_stm32_fault_t wt_stm32_last_fault;

void wt_stm32_reset(void)
{
    const uint32_t *src = &__data_load;
    uint32_t *dst;
    for (dst = &__data_start; dst < &__data_end; dst++) { *dst = *src++; }
    for (dst = &__bss_start; dst < &__bss_end; dst++) { *dst = 0u; }

    SCB->VTOR = 0x08000000u;
    SCB->CCR |= SCB_CCR_DIV_0_TRP;
    SCB->SHCSR |= SCB_SHCSR_FAULTS_ENA;
    (void)main();
    for (;;) { }
}

/* Naked so that the stacked frame is found from the SP the fault used. */
__attribute__((naked)) void wt_stm32_fault(void)
{
    __asm volatile(
        "tst lr, #4          \n"
        "ite eq              \n"
        "mrseq r0, msp       \n"
        "mrsne r0, psp       \n"
        "b wt_stm32_fault_record \n");
}

void wt_stm32_fault_record(const uint32_t *frame);
__attribute__((used, noreturn)) void wt_stm32_fault_record(const uint32_t *frame)
{
    wt_stm32_last_fault.cfsr = SCB->CFSR;
    wt_stm32_last_fault.hfsr = SCB->HFSR;
    wt_stm32_last_fault.lr = frame[5];
    wt_stm32_last_fault.pc = frame[6];
    wt_stm32_last_fault.magic = WT_STM32_DIAG_MAGIC;
    if (!wt_stm32_wdt_running()) {
        SCB->AIRCR = SCB_AIRCR_RESET;   /* before the watchdog runs: reset now */
    }
    for (;;) { }   /* the IWDG resets us */
}

typedef void (*wt_vector_t)(void);

#define V(handler) (handler)
__attribute__((section(".isr_vector"), used))
static const wt_vector_t s_vectors[16 + STM32F405_IRQ_COUNT] = {
    (wt_vector_t)(uintptr_t)&__stack_top,
    V(wt_stm32_reset),
    V(wt_stm32_fault),          /* NMI */
    V(wt_stm32_fault),          /* HardFault */
    V(wt_stm32_fault),          /* MemManage */
    V(wt_stm32_fault),          /* BusFault */
    V(wt_stm32_fault),          /* UsageFault */
    0, 0, 0, 0,
    V(wt_stm32_fault), /* SVCall */
    V(wt_stm32_fault), /* DebugMonitor */
    0,
    V(wt_stm32_fault), /* PendSV */
    V(wt_stm32_systick_irq),    /* SysTick */
    [16 + IRQ_CAN1_TX]  = V(wt_stm32_can_tx_irq),
    [16 + IRQ_CAN1_RX0] = V(wt_stm32_can_rx0_irq),
    [16 + IRQ_CAN1_SCE] = V(wt_stm32_can_sce_irq),
};
