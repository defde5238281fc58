/*
 * stm32f4_regs.h - the STM32F405/407 registers this port touches, and only
 * those.  Debian packages no STM32 device header (CMSIS device files are not
 * in Debian), so the definitions are our own, each block named after the
 * section of the reference manual that defines it:
 *
 *   RM0090 Rev 19, "STM32F405/415, STM32F407/417, STM32F427/437 and
 *   STM32F429/439 advanced Arm-based 32-bit MCUs" (ST), and for the core
 *   peripherals the Armv7-M Architecture Reference Manual (DDI 0403E, B3).
 *
 * Registers are accessed through volatile structs at their base addresses;
 * every reserved gap is spelled out so that the offsets can be checked
 * against the manual's register maps (and are, by the static asserts at the
 * end of the file).
 */
#ifndef STM32F4_REGS_H
#define STM32F4_REGS_H

#include <stddef.h>
#include <stdint.h>

#define REG32 volatile uint32_t

/* ---- RCC, RM0090 7.3 (register map 7.3.24), base 0x4002 3800 ---- */
typedef struct {
    REG32 CR;          /* 0x00 clock control */
    REG32 PLLCFGR;     /* 0x04 PLL configuration */
    REG32 CFGR;        /* 0x08 clock configuration */
    REG32 CIR;         /* 0x0C clock interrupt */
    REG32 AHB1RSTR;    /* 0x10 */
    REG32 AHB2RSTR;    /* 0x14 */
    REG32 AHB3RSTR;    /* 0x18 */
    REG32 reserved0;   /* 0x1C */
    REG32 APB1RSTR;    /* 0x20 */
    REG32 APB2RSTR;    /* 0x24 */
    REG32 reserved1[2];
    REG32 AHB1ENR;     /* 0x30 */
    REG32 AHB2ENR;     /* 0x34 */
    REG32 AHB3ENR;     /* 0x38 */
    REG32 reserved2;
    REG32 APB1ENR;     /* 0x40 */
    REG32 APB2ENR;     /* 0x44 */
    REG32 reserved3[10];
    REG32 BDCR;        /* 0x70 backup domain control */
    REG32 CSR;         /* 0x74 control/status: reset flags */
} stm32_rcc_t;
#define RCC ((stm32_rcc_t *)0x40023800u)

#define RCC_CR_HSION        (1u << 0)
#define RCC_CR_HSIRDY       (1u << 1)
#define RCC_CR_HSEON        (1u << 16)
#define RCC_CR_HSERDY       (1u << 17)
#define RCC_CR_PLLON        (1u << 24)
#define RCC_CR_PLLRDY       (1u << 25)
/* PLLCFGR, 7.3.2: f_vco = f_in * N / M, f_sys = f_vco / P, f_usb = f_vco / Q */
#define RCC_PLLCFGR_M(m)    ((uint32_t)(m) << 0)            /* 2..63 */
#define RCC_PLLCFGR_N(n)    ((uint32_t)(n) << 6)            /* 50..432 */
#define RCC_PLLCFGR_P(p)    ((uint32_t)(((p) / 2u) - 1u) << 16) /* 2, 4, 6, 8 */
#define RCC_PLLCFGR_SRC_HSE (1u << 22)
#define RCC_PLLCFGR_Q(q)    ((uint32_t)(q) << 24)           /* 2..15 */
/* CFGR, 7.3.3 */
#define RCC_CFGR_SW_MASK    (3u << 0)
#define RCC_CFGR_SW_HSI     (0u << 0)
#define RCC_CFGR_SW_PLL     (2u << 0)
#define RCC_CFGR_SWS_MASK   (3u << 2)
#define RCC_CFGR_SWS_PLL    (2u << 2)
#define RCC_CFGR_HPRE_DIV1  (0u << 4)
#define RCC_CFGR_PPRE1_DIV4 (5u << 10)
#define RCC_CFGR_PPRE2_DIV2 (4u << 13)
#define RCC_AHB1ENR_GPIOAEN (1u << 0)
#define RCC_AHB1ENR_GPIOBEN (1u << 1)
#define RCC_APB1ENR_CAN1EN  (1u << 25)
#define RCC_APB1ENR_PWREN   (1u << 28)
/* CSR, 7.3.21: reset flags, cleared by RMVF */
#define RCC_CSR_LSION       (1u << 0)
#define RCC_CSR_RMVF        (1u << 24)
#define RCC_CSR_BORRSTF     (1u << 25)
#define RCC_CSR_PINRSTF     (1u << 26)
#define RCC_CSR_PORRSTF     (1u << 27)
#define RCC_CSR_SFTRSTF     (1u << 28)
#define RCC_CSR_IWDGRSTF    (1u << 29)
#define RCC_CSR_WWDGRSTF    (1u << 30)
#define RCC_CSR_LPWRRSTF    (1u << 31)

/* ---- Flash interface, RM0090 3.9 (map 3.9.9), base 0x4002 3C00 ---- */
typedef struct {
    REG32 ACR;         /* 0x00 access control: wait states, caches */
    REG32 KEYR;        /* 0x04 */
    REG32 OPTKEYR;     /* 0x08 */
    REG32 SR;          /* 0x0C */
    REG32 CR;          /* 0x10 */
    REG32 OPTCR;       /* 0x14 */
} stm32_flash_t;
#define FLASH_IF ((stm32_flash_t *)0x40023C00u)
#define FLASH_ACR_LATENCY(ws) ((uint32_t)(ws) << 0)  /* Table 10: 5 WS for 150-168 MHz at 2.7-3.6 V */
#define FLASH_ACR_LATENCY_MASK 7u
#define FLASH_ACR_PRFTEN     (1u << 8)
#define FLASH_ACR_ICEN       (1u << 9)
#define FLASH_ACR_DCEN       (1u << 10)

/* ---- PWR, RM0090 5.4 (map 5.4.4), base 0x4000 7000 ---- */
typedef struct {
    REG32 CR;          /* 0x00 */
    REG32 CSR;         /* 0x04 */
} stm32_pwr_t;
#define PWR ((stm32_pwr_t *)0x40007000u)
#define PWR_CR_VOS           (1u << 14)   /* regulator scale 1: needed above 144 MHz */

/* ---- GPIO, RM0090 8.4 (map 8.4.11), port x at 0x4002 0000 + 0x400 * x ---- */
typedef struct {
    REG32 MODER;       /* 0x00 2 bits per pin: 10 = alternate function */
    REG32 OTYPER;      /* 0x04 */
    REG32 OSPEEDR;     /* 0x08 */
    REG32 PUPDR;       /* 0x0C */
    REG32 IDR;         /* 0x10 */
    REG32 ODR;         /* 0x14 */
    REG32 BSRR;        /* 0x18 */
    REG32 LCKR;        /* 0x1C */
    REG32 AFR[2];      /* 0x20 AFRL pins 0-7, 0x24 AFRH pins 8-15: 4 bits per pin */
} stm32_gpio_t;
#define GPIOA ((stm32_gpio_t *)0x40020000u)
#define GPIOB ((stm32_gpio_t *)0x40020400u)
#define GPIO_MODE_AF        2u
#define GPIO_SPEED_HIGH     2u
#define GPIO_AF9_CAN1       9u            /* Table 9, alternate function mapping */

/* ---- bxCAN, RM0090 32.9 (map 32.9.5), CAN1 base 0x4000 6400 ---- */
typedef struct {
    REG32 TIR;         /* identifier, TXRQ */
    REG32 TDTR;        /* DLC */
    REG32 TDLR;        /* data bytes 0-3 */
    REG32 TDHR;        /* data bytes 4-7 */
} stm32_can_tx_mailbox_t;

typedef struct {
    REG32 RIR;
    REG32 RDTR;
    REG32 RDLR;
    REG32 RDHR;
} stm32_can_rx_fifo_t;

typedef struct {
    REG32 FR1;
    REG32 FR2;
} stm32_can_filter_t;

typedef struct {
    REG32 MCR;         /* 0x000 master control */
    REG32 MSR;         /* 0x004 master status */
    REG32 TSR;         /* 0x008 transmit status */
    REG32 RF0R;        /* 0x00C receive FIFO 0 */
    REG32 RF1R;        /* 0x010 receive FIFO 1 */
    REG32 IER;         /* 0x014 interrupt enable */
    REG32 ESR;         /* 0x018 error status */
    REG32 BTR;         /* 0x01C bit timing */
    REG32 reserved0[88];
    stm32_can_tx_mailbox_t TX[3];   /* 0x180 */
    stm32_can_rx_fifo_t RX[2];      /* 0x1B0 */
    REG32 reserved1[12];
    REG32 FMR;         /* 0x200 filter master */
    REG32 FM1R;        /* 0x204 filter mode: 1 = list */
    REG32 reserved2;
    REG32 FS1R;        /* 0x20C filter scale: 0 = dual 16 bit */
    REG32 reserved3;
    REG32 FFA1R;       /* 0x214 FIFO assignment: 0 = FIFO 0 */
    REG32 reserved4;
    REG32 FA1R;        /* 0x21C filter active */
    REG32 reserved5[8];
    stm32_can_filter_t FB[28];      /* 0x240 filter banks */
} stm32_can_t;
#define CAN1 ((stm32_can_t *)0x40006400u)

#define CAN_MCR_INRQ        (1u << 0)
#define CAN_MCR_SLEEP       (1u << 1)
#define CAN_MCR_TXFP        (1u << 2)    /* transmit in request order, not by identifier */
#define CAN_MCR_ABOM        (1u << 6)    /* automatic bus-off management, 32.7.6 */
#define CAN_MCR_DBF         (1u << 16)   /* CAN frozen while the core is halted by a debugger */
#define CAN_MSR_INAK        (1u << 0)
#define CAN_MSR_SLAK        (1u << 1)
#define CAN_TSR_TME_SHIFT   26u          /* TME0..2: mailbox empty */
#define CAN_TSR_TME_ALL     (7u << 26)
#define CAN_RF0R_FMP0_MASK  3u
#define CAN_RF0R_FOVR0      (1u << 4)
#define CAN_RF0R_RFOM0      (1u << 5)
#define CAN_IER_TMEIE       (1u << 0)
#define CAN_IER_FMPIE0      (1u << 1)
#define CAN_IER_FOVIE0      (1u << 3)
#define CAN_IER_BOFIE       (1u << 10)
#define CAN_IER_ERRIE       (1u << 15)
#define CAN_ESR_BOFF        (1u << 2)
#define CAN_MSR_ERRI        (1u << 2)
/* BTR, 32.7.7: t_q = (BRP + 1) t_pclk, t_bit = t_q (1 + TS1 + 1 + TS2 + 1) */
#define CAN_BTR_BRP(v)      ((uint32_t)(v) << 0)
#define CAN_BTR_TS1(v)      ((uint32_t)(v) << 16)
#define CAN_BTR_TS2(v)      ((uint32_t)(v) << 20)
#define CAN_BTR_SJW(v)      ((uint32_t)(v) << 24)
#define CAN_TIR_TXRQ        (1u << 0)
#define CAN_TIR_IDE         (1u << 2)
#define CAN_TIR_STID_SHIFT  21u
#define CAN_RIR_RTR         (1u << 1)
#define CAN_RIR_IDE         (1u << 2)
#define CAN_RIR_STID_SHIFT  21u
#define CAN_FMR_FINIT       (1u << 0)
/* 16-bit filter register layout, Figure 342: STID[10:0] RTR IDE EXID[17:15] */
#define CAN_FILTER16_STID(id) ((uint32_t)((id) & 0x7FFu) << 5)

/* Interrupt numbers, RM0090 Table 61 */
#define IRQ_CAN1_TX         19
#define IRQ_CAN1_RX0        20
#define IRQ_CAN1_SCE        22
#define STM32F405_IRQ_COUNT 82

/* ---- IWDG, RM0090 21.4 (map 21.4.5), base 0x4000 3000 ---- */
typedef struct {
    REG32 KR;          /* 0x00 key */
    REG32 PR;          /* 0x04 prescaler: /4 << PR */
    REG32 RLR;         /* 0x08 reload, 12 bit */
    REG32 SR;          /* 0x0C PVU, RVU: update in progress */
} stm32_iwdg_t;
#define IWDG ((stm32_iwdg_t *)0x40003000u)
#define IWDG_KEY_UNLOCK     0x5555u
#define IWDG_KEY_RELOAD     0xAAAAu
#define IWDG_KEY_START      0xCCCCu
#define IWDG_SR_BUSY        3u

/* ---- DBGMCU, RM0090 38.16, base 0xE004 2000 ---- */
typedef struct {
    REG32 IDCODE;      /* 0x00 */
    REG32 CR;          /* 0x04 */
    REG32 APB1_FZ;     /* 0x08 */
    REG32 APB2_FZ;     /* 0x0C */
} stm32_dbgmcu_t;
#define DBGMCU ((stm32_dbgmcu_t *)0xE0042000u)
#define DBGMCU_APB1_FZ_IWDG_STOP (1u << 12)

/* ---- Cortex-M4 core peripherals, Armv7-M ARM B3.2 (SCB), B3.3 (SysTick), B3.4 (NVIC) ---- */
typedef struct {
    REG32 CSR;         /* 0xE000E010 */
    REG32 RVR;         /* reload, 24 bit */
    REG32 CVR;
    REG32 CALIB;
} armv7m_systick_t;
#define SYSTICK ((armv7m_systick_t *)0xE000E010u)
#define SYSTICK_CSR_ENABLE    (1u << 0)
#define SYSTICK_CSR_TICKINT   (1u << 1)
#define SYSTICK_CSR_CLKSOURCE (1u << 2)   /* processor clock */
#define SYSTICK_RVR_MAX       0x00FFFFFFu

typedef struct {
    REG32 CPUID;       /* 0xE000ED00 */
    REG32 ICSR;
    REG32 VTOR;
    REG32 AIRCR;
    REG32 SCR;
    REG32 CCR;
    volatile uint8_t SHPR[12];
    REG32 SHCSR;       /* 0xE000ED24 */
    REG32 CFSR;        /* 0xE000ED28 */
    REG32 HFSR;
    REG32 DFSR;
    REG32 MMFAR;
    REG32 BFAR;
} armv7m_scb_t;
#define SCB ((armv7m_scb_t *)0xE000ED00u)
#define SCB_AIRCR_RESET       ((0x05FAu << 16) | (1u << 2))   /* VECTKEY, SYSRESETREQ */
#define SCB_CCR_DIV_0_TRP     (1u << 4)
#define SCB_SHCSR_FAULTS_ENA  (7u << 16)   /* MemManage, BusFault, UsageFault as their own handlers */
#define SCB_SHPR_SYSTICK      11u          /* byte index of SysTick's priority */

#define NVIC_ISER ((REG32 *)0xE000E100u)
#define NVIC_IPR  ((volatile uint8_t *)0xE000E400u)

static inline void nvic_enable(int irq, uint8_t priority)
{
    NVIC_IPR[irq] = priority;
    NVIC_ISER[(unsigned)irq >> 5] = 1u << ((unsigned)irq & 31u);
}

/* offsets checked against the register maps of the manual */
_Static_assert(offsetof(stm32_rcc_t, APB1ENR) == 0x40, "RCC_APB1ENR offset, RM0090 7.3.24");
_Static_assert(offsetof(stm32_rcc_t, CSR) == 0x74, "RCC_CSR offset, RM0090 7.3.24");
_Static_assert(offsetof(stm32_gpio_t, AFR) == 0x20, "GPIOx_AFRL offset, RM0090 8.4.11");
_Static_assert(offsetof(stm32_can_t, BTR) == 0x01C, "CAN_BTR offset, RM0090 32.9.5");
_Static_assert(offsetof(stm32_can_t, TX) == 0x180, "CAN_TI0R offset, RM0090 32.9.5");
_Static_assert(offsetof(stm32_can_t, RX) == 0x1B0, "CAN_RI0R offset, RM0090 32.9.5");
_Static_assert(offsetof(stm32_can_t, FMR) == 0x200, "CAN_FMR offset, RM0090 32.9.5");
_Static_assert(offsetof(stm32_can_t, FA1R) == 0x21C, "CAN_FA1R offset, RM0090 32.9.5");
_Static_assert(offsetof(stm32_can_t, FB) == 0x240, "CAN_F0R1 offset, RM0090 32.9.5");
_Static_assert(offsetof(armv7m_scb_t, CFSR) == 0x28, "SCB CFSR offset, Armv7-M B3.2.2");

#endif /* STM32F4_REGS_H */
