/*
 * The 100 Hz time base: SysTick on the processor clock (Armv7-M B3.3),
 * lowest priority but above nothing else that runs long; the task itself
 * runs in the main loop, the interrupt only counts.
 */
#include "stm32f4_regs.h"
#include "wt_params.h"
#include "wt_stm32.h"

#define TICK_HZ (1000u / (uint32_t)WT_DT_MS)
#define SYSTICK_PRIORITY 0xC0u   /* below the CAN interrupts (0x80) */

static volatile uint32_t s_ticks;

void wt_stm32_systick_irq(void);
void wt_stm32_systick_irq(void) { s_ticks++; }

uint32_t wt_stm32_tick_count(void) { return s_ticks; }

void wt_stm32_tick_start(uint32_t hclk_hz)
{
    SCB->SHPR[SCB_SHPR_SYSTICK] = SYSTICK_PRIORITY;
    SYSTICK->RVR = (hclk_hz / TICK_HZ) - 1u;   /* 1,679,999 at 168 MHz: fits 24 bits */
    SYSTICK->CVR = 0u;
    SYSTICK->CSR = SYSTICK_CSR_CLKSOURCE | SYSTICK_CSR_TICKINT | SYSTICK_CSR_ENABLE;
}
