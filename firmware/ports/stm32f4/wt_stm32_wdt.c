/*
 * Independent watchdog, RM0090 21: clocked by the ~32 kHz LSI, which the
 * IWDG starts by itself.  Prescaler /8 (4 kHz), reload 399: the part resets
 * 100 ms (10 missed ticks) after the last reload.  The main loop reloads it
 * only after a completed tick, so a hung task, a fault (whose handler spins)
 * or a dead tick all end in a reset; RCC_CSR.IWDGRSTF tells the next start.
 * Stopped while a debugger halts the core (DBGMCU), so that a breakpoint
 * does not reset the board.
 */
#include "stm32f4_regs.h"
#include "wt_stm32.h"

#define IWDG_PR_DIV8    1u
#define IWDG_RELOAD     399u
#define WAIT_LOOPS      100000u

static volatile uint8_t s_running;

int wt_stm32_wdt_running(void) { return s_running; }

void wt_stm32_wdt_start(void)
{
    uint32_t n;
    s_running = 1u;
    DBGMCU->APB1_FZ |= DBGMCU_APB1_FZ_IWDG_STOP;
    IWDG->KR = IWDG_KEY_START;
    IWDG->KR = IWDG_KEY_UNLOCK;
    IWDG->PR = IWDG_PR_DIV8;
    IWDG->RLR = IWDG_RELOAD;
    for (n = 0u; n < WAIT_LOOPS && (IWDG->SR & IWDG_SR_BUSY) != 0u; n++) { }
    IWDG->KR = IWDG_KEY_RELOAD;
}

void wt_stm32_wdt_reload(void)
{
    IWDG->KR = IWDG_KEY_RELOAD;
    wt_stm32_diag.wdt_reloads++;
}
