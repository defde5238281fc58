/*
 * wt_app.h - the 100 Hz application task: CAN inputs in, predictions out.
 *
 * Contract
 *   - All state is static inside wt_app.c; no allocation.  Single-threaded:
 *     the port calls every function below from one context (a microcontroller
 *     port queues received frames from its interrupt and hands them over from
 *     the main loop).
 *   - wt_app_on_frame() stores the latest raw values of an input frame of
 *     dbc/wheeltherm.dbc, decoded by the cantools-generated unpack functions.
 *     A frame is used only when its identifier is a standard (11-bit) one of
 *     an input message and its length is that message's DBC length; anything
 *     else (other cars' frames, extended identifiers: id with bit 31 set, as
 *     SocketCAN's CAN_EFF_FLAG) is ignored.
 *   - wt_app_tick() runs one 10 ms step: it builds the model inputs from the
 *     latest values and the fallbacks below, steps the model, and sends
 *     through wt_port_send() PredA<corner> and PredB<corner> for every started
 *     corner (FL FR RL RR, all PredA then all PredB) and then Status, every
 *     tick.  Values are converted with the generated scale maps and clamped to
 *     each signal's DBC range before packing, so nothing wraps.
 *   - now_ms is any monotonic millisecond clock (wrap-around is harmless:
 *     only differences are used).
 *
 * Input status (Status frame, DBC VAL_ tables): MISSING never received (a
 * TPMS never with a valid reading); STALE no frame within the timeout, or the
 * TPMS sensor reports SENSOR_FAULT or NO_SIGNAL; CLAMPED the latest value was
 * outside its DBC [min|max] and is used clamped; OK otherwise.  An input is
 * stale once more than its timeout has passed since its last frame.
 */
#ifndef WT_APP_H
#define WT_APP_H

#include <stdint.h>
#include "wt_params.h"

#define WT_APP_TIMEOUT_WHEEL_MS     100u   /* 100 Hz frame: 10 frames lost */
#define WT_APP_TIMEOUT_BRAKE_MS     100u
#define WT_APP_TIMEOUT_IMU_MS       100u
#define WT_APP_TIMEOUT_THROTTLE_MS  100u
#define WT_APP_TIMEOUT_TPMS_MS      3000u  /* ~1 Hz sensor: 3 readings lost */
#define WT_APP_TIMEOUT_ENV_MS       5000u
#define WT_APP_TIMEOUT_BLANKING_MS  5000u

/*
 * Fallbacks, so that the model never runs on garbage:
 *   wheel speeds  stale: last good value held; missing: 0 rad/s
 *   brake         stale or missing: 0 bar (a lost frame must not make heat)
 *   IMU           stale or missing: imu_valid = 0, the model derives the
 *                 accelerations from the wheel speeds
 *   throttle      stale or missing: 0 (no exhaust heating)
 *   environment   stale: last good value held; missing: t_cold_k of the
 *                 parameters for air and track
 *   blanking      stale: last good value held; missing: 0 (ducts open)
 *   TPMS          used only to start its corner: on the first valid reading
 *                 (status OK or LOW_BATTERY), wt_model_start_corner() with its
 *                 gas temperature and gauge pressure and the air temperature.
 *                 A corner without a valid reading WT_APP_TPMS_WAIT_MS after
 *                 the first input frame starts from p_cold_kpa and t_cold_k.
 */
#define WT_APP_TPMS_WAIT_MS 5000u

/*
 * ModelState: WAIT_TPMS until every corner has started; then DEGRADED while
 * a corner was started by the fallback (for good: its gas-law reference came
 * from the parameters) or any of wheel speeds, brake pressures, TPMS is
 * STALE or MISSING; RUNNING otherwise.
 *
 * OverrunCount: ticks missed (wt_app_note_overrun), saturating at 255.
 * ClampCount: inputs that had to be clamped, counted once per input and tick
 * in which a new frame of it arrived (the latest value of that tick decides,
 * so a held value is not counted again), saturating at 255.
 * AliveCounter: per output message, 0 in its first frame, +1 per frame handed
 * to wt_port_send (whether or not the port got it onto the bus, so that a
 * receiver sees the loss as a jump), wrapping 15 -> 0.  Crc: wt_crc.h.
 */

/* Reset all state and the model; params must stay valid while the app runs. */
void wt_app_init(const wt_params_t *params);

void wt_app_on_frame(uint32_t id, const uint8_t *data, uint8_t len, uint32_t now_ms);

void wt_app_tick(uint32_t now_ms);

/* The port missed this many 10 ms ticks (it does not run them late). */
void wt_app_note_overrun(uint32_t missed_ticks);

#endif /* WT_APP_H */
