/*
 * wt_stm32_main.c - the firmware on an STM32F4 ECU.
 *
 * Start-up: clocks, reset cause, parameter table (flash sector or built-in
 * defaults), application, CAN, watchdog, then the 100 Hz tick.  The main
 * loop drains received frames into the application, runs the tick when
 * one is due, reloads the watchdog after it, and sleeps (WFI) until the
 * next interrupt.  A tick that comes while the task still runs is not run
 * twice: the next wt_app_tick() gets the later time and the application
 * integrates the gap (wt_port.h, point 4).
 */
#include "stm32f4_regs.h"
#include "wt_app.h"
#include "wt_params.h"
#include "wt_stm32.h"

volatile wt_stm32_diag_t wt_stm32_diag;
static wt_app_t s_app;

/* The stack is painted at start-up and its deepest use measured once a
 * second, to check tools/arm/budget.py's static bound on a running part. */
#define STACK_PAINT 0x5354414Bu   /* "STAK" */
#define STACK_CHECK_TICKS 100u
extern uint32_t __stack_bottom[], __stack_top[];

static void stack_paint(void)
{
    uint32_t *p;
    uint32_t *sp;
    __asm volatile("mov %0, sp" : "=r"(sp));
    for (p = __stack_bottom; p < sp - 16; p++) { *p = STACK_PAINT; }   /* 64 bytes below the live frame */
}

static void stack_measure(void)
{
    const uint32_t *p = __stack_bottom;
    while (p < __stack_top && *p == STACK_PAINT) { p++; }
    wt_stm32_diag.stack_peak_bytes = (uint32_t)((uintptr_t)__stack_top - (uintptr_t)p);
}

#if defined(WT_STM32_TEST_HANG_AT_TICK)
/* Test build only (tests/py/test_arm_stm32.py): the task hangs at this tick,
 * so that the watchdog is seen to stop being reloaded. */
static void test_hook(uint32_t tick)
{
    if (tick >= (uint32_t)WT_STM32_TEST_HANG_AT_TICK) {
        for (;;) { }
    }
}
#elif defined(WT_STM32_TEST_FAULT_AT_TICK)
/* Test build only: an undefined instruction at this tick, so that the fault
 * handler is seen to record the fault and stop the task. */
static void test_hook(uint32_t tick)
{
    if (tick >= (uint32_t)WT_STM32_TEST_FAULT_AT_TICK) {
        __asm volatile("udf #0");
    }
}
#else
static void test_hook(uint32_t tick) { (void)tick; }
#endif

int main(void)
{
    uint32_t hclk_hz;
    uint32_t params_source = 0u;
    const wt_params_t *params;
    uint32_t done = 0u;       /* SysTick periods handled */

    stack_paint();
    wt_stm32_diag.magic = WT_STM32_DIAG_MAGIC;
    wt_stm32_diag.reset_flags = RCC->CSR;
    RCC->CSR |= RCC_CSR_RMVF;

    hclk_hz = wt_stm32_clock_init();
    wt_stm32_diag.hclk_hz = hclk_hz;

    params = wt_stm32_params_load(&params_source);
    wt_stm32_diag.params_source = params_source;
    wt_stm32_can_init(WT_STM32_APB1_HZ(hclk_hz));
    wt_app_init(&s_app, params, wt_stm32_can_port());
    if (params_source != (uint32_t)WT_PARAMS_FLASH) { wt_app_note_default_params(&s_app); }
    wt_stm32_wdt_start();
    wt_stm32_tick_start(hclk_hz);

    for (;;) {
        const uint32_t due = wt_stm32_tick_count();
        wt_stm32_can_poll(&s_app, done * (uint32_t)WT_DT_MS);
        if (due != done) {
            wt_stm32_diag.late_ticks += due - done - 1u;
            done = due;
            test_hook(wt_stm32_diag.ticks);
            wt_app_tick(&s_app, done * (uint32_t)WT_DT_MS);
            wt_stm32_diag.ticks++;
            wt_stm32_wdt_reload();
            if (wt_stm32_diag.ticks % STACK_CHECK_TICKS == 0u) { stack_measure(); }
        } else {
            /* masked, so that a tick between the check and the WFI still wakes it */
            const uint32_t primask = wt_stm32_irq_save();
            if (wt_stm32_tick_count() == done) { __asm volatile("wfi"); }
            wt_stm32_irq_restore(primask);
        }
    }
}
