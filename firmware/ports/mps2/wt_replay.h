/*
 * wt_replay.h - the record layout of the replay image's input and output
 * files (little-endian, 16 bytes per record, no header).
 *
 * Input: one record per input frame, in bus order.  tick is the last tick
 * that runs before the frame is handed over: the image runs every tick up to
 * and including it (tick k at k * 10 ms), then calls wt_app_on_frame() with
 * now_ms = tick * 10.  This is the tick rule of the Linux stdio back end
 * (docs/ARCHITECTURE.md), so both builds see the same calls in the same
 * order.
 *
 * Output: one record per frame the application hands to wt_port_send(),
 * tick being the tick that sent it.
 */
#ifndef WT_REPLAY_H
#define WT_REPLAY_H

#include <stdint.h>

#define WT_REPLAY_RECORD_BYTES 16u
#define WT_REPLAY_DATA_MAX     8u

typedef struct {
    uint32_t tick;
    uint16_t id;        /* 11-bit identifier */
    uint8_t len;        /* 0..8 */
    uint8_t reserved;   /* 0 */
    uint8_t data[WT_REPLAY_DATA_MAX];
} wt_replay_record_t;

#endif /* WT_REPLAY_H */
