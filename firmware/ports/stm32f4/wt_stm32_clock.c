/*
 * Clock set-up, RM0090 6.2 and 7.3: 8 MHz HSE -> PLL (M 4: 2 MHz at the
 * VCO input, the jitter RM0090 7.3.2 recommends; N 168, P 2, Q 7) -> 168 MHz SYSCLK = HCLK, APB1 = HCLK/4 = 42 MHz (bxCAN), APB2 =
 * HCLK/2.  Flash wait states go up before the switch (Table 10: 5 WS at
 * 168 MHz, 2.7-3.6 V).  Every wait is bounded: without a crystal (or under
 * QEMU, whose STM32F405 has no RCC model and reads 0) the part stays on the
 * 16 MHz HSI it reset on, and the tick and CAN bit timing follow the clock
 * actually running.
 */
#include "stm32f4_regs.h"
#include "wt_stm32.h"

#define HSI_HZ        16000000u
#define PLL_HCLK_HZ   168000000u
#define WAIT_LOOPS    100000u     /* HSE start-up is < 2 ms; ~10 ms at 16 MHz */

static int wait_set(REG32 *reg, uint32_t mask, uint32_t value)
{
    uint32_t n;
    for (n = 0u; n < WAIT_LOOPS; n++) {
        if ((*reg & mask) == value) { return 1; }
    }
    return 0;
}

uint32_t wt_stm32_clock_init(void)
{
    RCC->APB1ENR |= RCC_APB1ENR_PWREN;
    PWR->CR |= PWR_CR_VOS;

    RCC->CR |= RCC_CR_HSEON;
    if (!wait_set(&RCC->CR, RCC_CR_HSERDY, RCC_CR_HSERDY)) {
        RCC->CR &= ~RCC_CR_HSEON;
        wt_stm32_diag.clock_source = WT_CLOCK_HSI;
        return HSI_HZ;
    }
    RCC->PLLCFGR = RCC_PLLCFGR_M(4u) | RCC_PLLCFGR_N(168u) | RCC_PLLCFGR_P(2u)
                 | RCC_PLLCFGR_Q(7u) | RCC_PLLCFGR_SRC_HSE;
    RCC->CR |= RCC_CR_PLLON;
    if (!wait_set(&RCC->CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY)) {
        RCC->CR &= ~(RCC_CR_PLLON | RCC_CR_HSEON);
        wt_stm32_diag.clock_source = WT_CLOCK_HSI;
        return HSI_HZ;
    }
    FLASH_IF->ACR = FLASH_ACR_LATENCY(5u) | FLASH_ACR_PRFTEN | FLASH_ACR_ICEN | FLASH_ACR_DCEN;
    if ((FLASH_IF->ACR & FLASH_ACR_LATENCY_MASK) != 5u) {   /* RM0090 3.5.1: check before raising the clock */
        RCC->CR &= ~(RCC_CR_PLLON | RCC_CR_HSEON);
        wt_stm32_diag.clock_source = WT_CLOCK_HSI;
        return HSI_HZ;
    }
    RCC->CFGR = RCC_CFGR_HPRE_DIV1 | RCC_CFGR_PPRE1_DIV4 | RCC_CFGR_PPRE2_DIV2 | RCC_CFGR_SW_PLL;
    if (!wait_set(&RCC->CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL)) {
        RCC->CFGR = RCC_CFGR_SW_HSI;
        wt_stm32_diag.clock_source = WT_CLOCK_HSI;
        return HSI_HZ;
    }
    wt_stm32_diag.clock_source = WT_CLOCK_PLL_HSE;
    return PLL_HCLK_HZ;
}
