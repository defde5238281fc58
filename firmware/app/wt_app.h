/*
 * wt_app.h - the 100 Hz application task: CAN inputs in, predictions out.
 *
 * Contract
 *   - All state lives in a wt_app_t the caller owns (like CANopenNode's
 *     CO_CANmodule_t): no file statics, no allocation, any number of
 *     instances.  The port drives it as wt_port.h says, from one context.
 *   - wt_app_on_frame() stores the latest raw values of an input frame of
 *     dbc/wheeltherm.dbc, decoded by the cantools-generated unpack functions.
 *     A frame is used only when its identifier is a standard (11-bit) one of
 *     an input message and its length is that message's DBC length; anything
 *     else (other cars' frames, extended identifiers) is ignored.
 *   - wt_app_tick() integrates the time since the previous tick in model
 *     steps of WT_DT_MS (catching up missed ticks, at most
 *     WT_APP_CATCHUP_TICKS per call: the rest of a longer gap is counted, not
 *     integrated), then sends through wt_port_send() the output frames due
 *     (the send schedule below): PredA<corner> and PredB<corner> of a started
 *     corner, and Status, in identifier order; none when wt_app_t.frames_off
 *     is set (a port that reads the outputs from the struct, the host's batch
 *     runs: then every corner's outputs are converted in every tick, and
 *     nothing is packed, CRC'd or sent).  Values are converted with the
 *     generated scale maps and clamped to each signal's DBC range before
 *     packing, so nothing wraps.
 *
 * Send schedule: each output message goes out at its DBC GenMsgCycleTime
 * (the generated WHEELTHERM_CAN_<MSG>_CYCLE_TIME_MS: PredA and Status
 * 100 ms, PredB 50 ms), a multiple of WT_DT_MS, on a fixed phase of the
 * 10 ms slots counted from the first tick: message k of the order Status,
 * PredB FL..RR, PredA FL..RR is due in the slots s with s = k (mod its
 * period in slots).  So the first tick sends Status (a fault shows from
 * boot), and no on-time tick sends more than WT_APP_FRAMES_PER_SLOT_MAX
 * frames (tests/c/test_app_task.c checks it over a whole cycle).  A call
 * that integrates several slots (a late tick, a gap) sends each message
 * whose slot it passed, once: at most WT_APP_FRAMES_PER_TICK frames.  Only
 * the predictions of the frames sent are converted (wt_model_output, the
 * DBC clamp) in that tick: the model's 100 Hz state is not, the bus sees
 * the state of the tick each frame is sent in.
 *   - now_ms is any monotonic millisecond clock (wrap-around is harmless:
 *     only differences are used).
 *
 * Input status (Status frame, DBC VAL_ tables):
 *   MISSING  never received (a TPMS never with a valid reading);
 *   STALE    no valid value within the timeout: no frame, or frames carrying
 *            the signal's "not available" code (the raw extreme outside the
 *            DBC range, WT_CAN_<SIG>_RAW_NA), or wheel speeds that contradict
 *            each other (Implausible), or a TPMS status other than OK and
 *            LOW_BATTERY;
 *   CLAMPED  the latest value was outside its DBC [min|max] and is used
 *            clamped;
 *   OK       otherwise.
 * A "not available" value is never clamped and used: the input keeps its
 * last valid value until its timeout, then takes its fallback.
 */
#ifndef WT_APP_H
#define WT_APP_H

#include <stdint.h>
#include "wt_inputs.h"
#include "wt_model.h"
#include "wt_params.h"
#include "wt_port.h"

#define WT_APP_TIMEOUT_WHEEL_MS     100u   /* 100 Hz frame: 10 frames lost */
#define WT_APP_TIMEOUT_BRAKE_MS     100u
#define WT_APP_TIMEOUT_IMU_MS       100u
#define WT_APP_TIMEOUT_THROTTLE_MS  100u
#define WT_APP_TIMEOUT_TPMS_MS      3000u  /* ~1 Hz sensor: 3 readings lost */
#define WT_APP_TIMEOUT_ENV_MS       5000u
#define WT_APP_TIMEOUT_BLANKING_MS  5000u

/*
 * Fallbacks, so that the model never runs on garbage and no fallback makes
 * heat that the car did not make:
 *   wheel speeds  within the timeout: the last valid value; one wheel stale
 *                 or missing: the other wheel of its axle, else the mean of
 *                 the other axle (an estimate, marked STALE/MISSING); all
 *                 four: 0 rad/s (no rolling loss, no slip, no brake power:
 *                 only cooling).  When they come back the speed estimator
 *                 restarts (no derivative across the gap: an ECU that boots
 *                 in a moving car sees no step)
 *   brake         stale or missing: 0 bar (a lost frame must not make heat)
 *   IMU           stale or missing: imu_valid = 0, the model derives the
 *                 accelerations from the wheel speeds
 *   throttle      stale or missing: 0 (no exhaust heating)
 *   environment   stale: last good value held; missing: t_cold_k of the
 *                 parameters for air and track
 *   blanking      stale: last good value held; missing: 0 (ducts open)
 *   TPMS          used only to start its corner: on the first valid reading
 *                 (status OK or LOW_BATTERY, no "not available" value),
 *                 wt_model_start_corner() with its gas temperature and gauge
 *                 pressure and the air temperature.  A corner without a
 *                 valid reading WT_APP_TPMS_WAIT_MS after the first input
 *                 frame starts from p_cold_kpa and t_cold_k.
 */
#define WT_APP_TPMS_WAIT_MS 5000u

/*
 * Plausibility across inputs (before the model): while no brake circuit is
 * above WT_APP_BRAKING_RAW, the wheels of the free (undriven) axle roll, so
 * their speed difference is the yaw rate times the track.  Wheel speeds whose
 * free axle implies |yaw rate| > WT_APP_YAW_MAX_RAD_S or |a_y| = v * yaw >
 * WT_APP_A_LAT_MAX_MS2 are implausible: not used (as a lost frame), Status
 * Implausible = 1 while the latest wheel frame is.  (With four driven wheels
 * the front axle is checked.)
 */
#define WT_APP_YAW_MAX_RAD_S  3     /* the IMU's DBC range */
#define WT_APP_A_LAT_MAX_MS2  60    /* 6 g: no car corners at that */

/*
 * Physical bounds (after the model): every node temperature of a started
 * corner is held inside [WT_APP_T_MIN_CK, its maximum] (centi-degC): the
 * brake's nodes (disc, its surface layer and sensor junction, hub) up to
 * WT_APP_T_DISC_MAX_CK, all others up to WT_APP_T_TYRE_MAX_CK; each prediction is
 * clamped into its DBC range when packed.  Either sets Status Bounded = 1 for
 * that tick (a prediction's DBC clamp is decided when its frame is sent).
 * A model held at a bound is an estimate, not a prediction: ModelState is
 * DEGRADED in that tick.
 *
 * Status is sent every tenth tick; it reports events of the ticks between
 * (latched since the previous Status was sent, cleared when one is): Bounded
 * and Implausible are 1 when they were in any of those ticks, ModelState is
 * DEGRADED when it was (and is RUNNING now).  The st* fields are the states
 * of the tick it is sent in; the counters are totals, nothing to latch.
 */
#define WT_APP_T_MIN_CK        (-5000)    /* -50 degC */
#define WT_APP_T_DISC_MAX_CK   150000     /* 1500 degC: the DBC's disc range */
#define WT_APP_T_TYRE_MAX_CK   35950      /* 359.5 degC: the DBC's rim/tread range */

/* Most model steps one wt_app_tick() integrates (1 s): a longer gap (a
 * stalled port, a time jump in a log) is counted, not integrated. */
#define WT_APP_CATCHUP_TICKS 100u

/* Output messages: PredA, PredB per corner, Status.  A call sends each at
 * most once, so this is also the most frames one wt_app_tick() sends. */
#define WT_APP_OUTPUTS (2u * WT_CORNERS + 1u)
#define WT_APP_FRAMES_PER_TICK WT_APP_OUTPUTS
/* Most frames an on-time tick (one slot) sends: the stagger. */
#define WT_APP_FRAMES_PER_SLOT_MAX 2u
/* Most slots in the schedule's cycle (Status's period, 100 ms: 10), for
 * the table of the messages due in each (wt_app_t.due_in_slot). */
#define WT_APP_SCHED_SLOTS_MAX 32u

/*
 * ModelState: WAIT_TPMS until every corner has started; then DEGRADED while
 * a corner was started by the fallback (for good: its gas-law reference came
 * from the parameters), or any of wheel speeds, brake pressures, TPMS is
 * STALE or MISSING, or Implausible or Bounded is set; RUNNING otherwise.
 *
 * Counters in Status are free-running (a receiver takes differences modulo
 * the field): OverrunCount (8 bits) adds the ticks integrated late plus the
 * ticks not integrated; ClampCount (8 bits) adds, per tick, the inputs that
 * had to be clamped and had a new frame; TxFailCount (4 bits) adds the
 * frames wt_port_send() refused.  The full 32-bit totals are in
 * wt_app_t.count.
 * (At most 14 clamps a tick, 140 between two Status frames; at most 13
 * frames sent between two: the differences of successive counts are exact.)
 * AliveCounter: per output message, 0 in its first frame, +1 per frame handed
 * to wt_port_send (whether or not the port got it onto the bus, so that a
 * receiver sees the loss as a jump), wrapping 15 -> 0.  Crc: wt_crc.h.
 */

typedef struct {
    int32_t p_raw, t_raw;   /* last valid reading */
    uint8_t fallback;       /* corner started from the parameters */
} wt_app_tpms_t;

/* Totals since wt_app_init() (uint32: at 100 Hz none wraps within a year
 * of one event per tick). */
typedef struct {
    uint32_t ticks;             /* wt_app_tick() calls */
    uint32_t steps;             /* model steps integrated */
    uint32_t overrun_ticks;     /* steps integrated late (catch-up) */
    uint32_t lost_ticks;        /* steps of a gap beyond WT_APP_CATCHUP_TICKS */
    uint32_t clamps;            /* see ClampCount */
    uint32_t not_available;     /* input values received as "not available" */
    uint32_t implausible;       /* wheel frames rejected as implausible */
    uint32_t bounded;           /* ticks with Bounded set */
    uint32_t tx_fail;           /* frames wt_port_send() refused */
    uint32_t outages;           /* wt_app_note_outage() calls */
    uint32_t rx_frames;         /* frames handed to wt_app_on_frame() */
    uint32_t rx_used;           /* of which input frames used */
} wt_app_counters_t;

typedef struct {
    const wt_params_t *params;
    wt_port_t *port;
    wt_model_t model;
    wt_raw_inputs_t raw;                /* latest valid raw values */
    uint32_t last_ms[WT_IN_COUNT];      /* time of each input's last valid value */
    uint32_t received;                  /* WT_IN_BIT(id): a valid value has been seen */
    uint32_t fresh;                     /* WT_IN_BIT(id): a valid value arrived since the last tick */
    wt_model_inputs_t slow_in;          /* environment and blanking, converted when their frame last came */
    uint32_t slow_clamped;              /* their clamp bits */
    uint8_t have_slow_in;
    wt_app_tpms_t tpms[WT_CORNERS];
    /* Per TPMS input, a bit each (WT_IN_BIT(WT_IN_TPMS_FL + corner)), so the
     * tick tests the four at once: */
    uint32_t tpms_fault;                /* the latest frame was not a valid reading */
    uint32_t tpms_clamped;              /* the last valid reading was out of range */
    uint32_t tpms_fallback;             /* corner started from the parameters (as tpms[].fallback) */
    uint32_t first_frame_ms;
    uint32_t tick_ms;                   /* time the model has been integrated to */
    uint8_t have_first_frame;
    uint8_t have_tick;
    uint8_t wheels_implausible;         /* the latest wheel frame was */
    uint8_t wheels_were_valid;          /* at the previous step */
    uint8_t default_params;             /* wt_app_note_default_params() was called */
    uint8_t frames_off;                 /* set by the port after wt_app_init(): send no frame */
    uint8_t alive[WT_APP_OUTPUTS];
    uint32_t slot;                      /* the last 10 ms slot integrated, modulo the schedule's cycle */
    uint16_t due_in_slot[WT_APP_SCHED_SLOTS_MAX];  /* per slot of the cycle, the messages due in it (send order) */
    uint32_t sent_due;                  /* the output messages due in the last tick (bit per message, send order) */
    uint8_t latch_bounded;              /* Bounded, Implausible, DEGRADED in a tick */
    uint8_t latch_implausible;          /* since the last Status was sent */
    uint8_t latch_degraded;
    wt_app_counters_t count;
    /* What the last tick did (tests, the host reference): */
    wt_model_inputs_t model_in;         /* what the model received */
    wt_corner_out_t out[WT_CORNERS];    /* predictions before DBC clamping */
    uint8_t st[WT_IN_COUNT];            /* input status sent */
    uint8_t model_state;
    uint8_t bounded;
} wt_app_t;

#ifdef WT_APP_HOST_API
/* Hold every node of every started corner inside the physical bounds
 * above (WT_APP_T_MIN_CK .. its maximum); nonzero when one had to be held:
 * what wt_app_tick() does after every model step, for the host's run on
 * recorded inputs (wt_hl_run_recorded), which drives the model without the
 * app.  Only in the host's builds (firmware/ports/hostlib): the ECU's
 * wt_app_tick() keeps it inline. */
int wt_app_hold_bounds(wt_model_t *m);
#endif

/* Reset all state and the model; params and port must stay valid while the
 * app runs (port is handed back to wt_port_send, and may be NULL for a port
 * that needs no handle). */
void wt_app_init(wt_app_t *app, const wt_params_t *params, wt_port_t *port);

void wt_app_on_frame(wt_app_t *app, uint32_t id, const uint8_t *data, uint8_t len, uint32_t now_ms);

void wt_app_tick(wt_app_t *app, uint32_t now_ms);

/* The Status frame (8 bytes, CRC included) as the next one sent would be,
 * were it due at the end of the last tick: the states of that tick, the
 * events latched since the last Status sent, the next alive counter.  Sends
 * nothing and changes nothing: a diagnostic read between two Status frames
 * (and the tests' view of a tick whose slot sends no Status).  0, or -1 if
 * the frame could not be packed. */
int wt_app_status_now(const wt_app_t *app, uint8_t buf[8]);

/* The bus went away (link down, bus-off, controller restart). */
void wt_app_note_outage(wt_app_t *app);

/* The port's stored parameter table failed its check and the app was
 * initialised with the built-in defaults: from now on (until wt_app_init)
 * Status says ModelState DEFAULT_PARAMS, from the first tick (a configuration
 * fault to see at boot, before any input arrives); the inputs' own states
 * still show in their fields. */
void wt_app_note_default_params(wt_app_t *app);

#endif /* WT_APP_H */
