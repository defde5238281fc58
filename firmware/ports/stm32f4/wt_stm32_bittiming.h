/*
 * wt_stm32_bittiming.h - bxCAN bit timing from the peripheral clock
 * (RM0090 32.7.7): t_q = (BRP + 1) / f_APB1, a bit is 1 + TS1 + TS2 quanta
 * (SYNC_SEG, then the sample point, then TS2).
 *
 * The largest number of quanta from 16 down to 8 that divides the clock
 * exactly is used, with TS2 = 2 quanta (sample point at 87.5 % for 16
 * quanta, 85.7 % for 14: CiA 301's recommendation of 87.5 %, and within
 * the 75-90 % band automotive buses use), SJW 1.  For 42 MHz (168 MHz
 * HCLK / 4): 14 quanta, BRP 6 at 500 kbit/s, 3 at 1 Mbit/s; for the 16 MHz
 * HSI fallback: 16 quanta, BRP 2 and 1.  Pure, so it is tested on the host
 * (tests/py/test_arm_stm32.py).
 */
#ifndef WT_STM32_BITTIMING_H
#define WT_STM32_BITTIMING_H

#include <stdint.h>

typedef struct {
    uint32_t brp;       /* prescaler, 1..1024 */
    uint32_t ts1_tq;    /* 1..16 */
    uint32_t ts2_tq;    /* 1..8 */
    uint32_t sjw_tq;    /* 1..4 */
} wt_can_timing_t;

/* Returns 0 and fills *t, or -1 when no exact timing exists for the clock. */
int wt_can_timing(uint32_t pclk_hz, uint32_t bitrate, wt_can_timing_t *t);

#endif /* WT_STM32_BITTIMING_H */
