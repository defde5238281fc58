#include "wt_stm32_bittiming.h"

#define TQ_MAX 16u
#define TQ_MIN 8u
#define TS2_TQ 2u
#define BRP_MAX 1024u

int wt_can_timing(uint32_t pclk_hz, uint32_t bitrate, wt_can_timing_t *t)
{
    uint32_t tq;
    if (bitrate == 0u) { return -1; }
    for (tq = TQ_MAX; tq >= TQ_MIN; tq--) {
        const uint32_t per_bit = bitrate * tq;
        if (pclk_hz % per_bit == 0u && pclk_hz / per_bit >= 1u && pclk_hz / per_bit <= BRP_MAX) {
            t->brp = pclk_hz / per_bit;
            t->ts2_tq = TS2_TQ;
            t->ts1_tq = tq - 1u - TS2_TQ;
            t->sjw_tq = 1u;
            return 0;
        }
    }
    return -1;
}
