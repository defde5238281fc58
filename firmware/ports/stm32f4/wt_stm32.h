/*
 * wt_stm32.h - the modules of the STM32F4 port and what they share.
 *
 *   clock   HSE 8 MHz -> PLL -> 168 MHz SYSCLK, APB1 42 MHz, APB2 84 MHz;
 *           falls back to the 16 MHz HSI when the crystal or the PLL does
 *           not come up within a bounded wait (and says so in the diag block)
 *   tick    SysTick at 100 Hz from the clock actually running
 *   can     bxCAN1 on PB8 (RX) / PB9 (TX), bit rate WT_CAN_BITRATE
 *   wdt     IWDG, reloaded once per completed tick
 *   params  the parameter table in its own flash sector, CRC-checked
 *
 * Everything the port knows about its own health is in wt_stm32_diag, one
 * struct at a fixed symbol, so that a debugger (or the QEMU monitor in the
 * tests) can read it without any output channel.
 */
#ifndef WT_STM32_H
#define WT_STM32_H

#include <stdint.h>
#include "wt_app.h"
#include "wt_params.h"
#include "wt_port.h"

#define WT_STM32_DIAG_MAGIC 0x57544447u   /* "WTDG" */

enum wt_stm32_clock_source { WT_CLOCK_HSI = 1, WT_CLOCK_PLL_HSE = 2 };
/* WT_PARAMS_DEFAULTS_EFFECTS: a good sector whose effect set is not the one the image was built for
 * (wt_params.h, WT_EFFECTS_FIXED) */
enum wt_stm32_params_source { WT_PARAMS_FLASH = 1, WT_PARAMS_DEFAULTS_BAD_CRC = 2, WT_PARAMS_DEFAULTS_BAD_HEADER = 3,
                              WT_PARAMS_DEFAULTS_EFFECTS = 4 };
enum wt_stm32_can_state { WT_CAN_OFF = 0, WT_CAN_INIT_TIMEOUT = 1, WT_CAN_ON = 2, WT_CAN_BUS_OFF = 3 };

typedef struct {
    uint32_t magic;
    uint32_t ticks;              /* 10 ms tasks run */
    uint32_t late_ticks;         /* ticks that came while the task still ran (the app catches up) */
    uint32_t reset_flags;        /* RCC_CSR at start-up, before RMVF */
    uint32_t clock_source;       /* wt_stm32_clock_source */
    uint32_t hclk_hz;
    uint32_t params_source;      /* wt_stm32_params_source */
    uint32_t can_state;          /* wt_stm32_can_state */
    uint32_t can_init_attempts;
    uint32_t can_rx_frames;
    uint32_t can_rx_overflows;   /* ring or FIFO full: frames lost */
    uint32_t can_tx_frames;      /* handed to a mailbox */
    uint32_t can_tx_dropped;     /* queue full or controller off */
    uint32_t can_bus_off_events;
    uint32_t wdt_reloads;
    uint32_t stack_peak_bytes;   /* deepest stack use seen (painted stack, checked once a second) */
    uint32_t status_lo;          /* the last Status frame the app sent, bytes 0-3 little-endian, */
    uint32_t status_hi;          /* and 4-7: what the ECU says, readable with no bus */
} wt_stm32_diag_t;

extern volatile wt_stm32_diag_t wt_stm32_diag;

/* What the last fault handler saw; survives a reset (.noinit). */
typedef struct {
    uint32_t magic;              /* WT_STM32_DIAG_MAGIC when valid */
    uint32_t cfsr, hfsr, pc, lr;
} wt_stm32_fault_t;
extern volatile wt_stm32_fault_t wt_stm32_last_fault;

/* clock: returns the HCLK frequency actually running */
uint32_t wt_stm32_clock_init(void);
#define WT_STM32_APB1_HZ(hclk) ((hclk) == 168000000u ? 42000000u : (hclk))

/* tick */
void wt_stm32_tick_start(uint32_t hclk_hz);
uint32_t wt_stm32_tick_count(void);    /* SysTick interrupts so far */

/* can: wt_port_send() is the port contract (wt_port.h); the handle is CAN1's */
void wt_stm32_can_init(uint32_t apb1_hz);
wt_port_t *wt_stm32_can_port(void);
/* Hand every frame received since the last call to wt_app_on_frame(), retry
 * a failed initialisation, tell the application of an outage. */
void wt_stm32_can_poll(wt_app_t *app, uint32_t now_ms);

/* wdt */
void wt_stm32_wdt_start(void);
void wt_stm32_wdt_reload(void);
int wt_stm32_wdt_running(void);

/* params: the table to run on, and where it came from */
const wt_params_t *wt_stm32_params_load(uint32_t *source);

/* CRC-32 (IEEE 802.3, reflected, as zlib.crc32) */
uint32_t wt_stm32_crc32(const void *data, uint32_t len);

/* PRIMASK critical sections, for what the main loop shares with an interrupt */
static inline uint32_t wt_stm32_irq_save(void)
{
    uint32_t primask;
    __asm volatile("mrs %0, primask\n cpsid i" : "=r"(primask) : : "memory");
    return primask;
}
static inline void wt_stm32_irq_restore(uint32_t primask)
{
    __asm volatile("msr primask, %0" : : "r"(primask) : "memory");
}

#endif /* WT_STM32_H */
