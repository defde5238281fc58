/*
 * wt_app.c - the 100 Hz application task (contract: wt_app.h, wt_port.h).
 */
#include <stddef.h>
#include "wt_app.h"
#include "wt_can_scale.h"
#include "wt_crc.h"
#include "wheeltherm_can.h"

/* Status values: the DBC's VAL_ tables, one table shared by every st* signal. */
#define ST_OK       ((uint8_t)WHEELTHERM_CAN_STATUS_ST_WHEEL_FL_OK_CHOICE)
#define ST_STALE    ((uint8_t)WHEELTHERM_CAN_STATUS_ST_WHEEL_FL_STALE_CHOICE)
#define ST_CLAMPED  ((uint8_t)WHEELTHERM_CAN_STATUS_ST_WHEEL_FL_CLAMPED_CHOICE)
#define ST_MISSING  ((uint8_t)WHEELTHERM_CAN_STATUS_ST_WHEEL_FL_MISSING_CHOICE)
#define MS_WAIT_TPMS ((uint8_t)WHEELTHERM_CAN_STATUS_MODEL_STATE_WAIT_TPMS_CHOICE)
#define MS_RUNNING   ((uint8_t)WHEELTHERM_CAN_STATUS_MODEL_STATE_RUNNING_CHOICE)
#define MS_DEGRADED  ((uint8_t)WHEELTHERM_CAN_STATUS_MODEL_STATE_DEGRADED_CHOICE)
#define MS_DEFAULT_PARAMS ((uint8_t)WHEELTHERM_CAN_STATUS_MODEL_STATE_DEFAULT_PARAMS_CHOICE)

#define TPMS_OK          WHEELTHERM_CAN_TPMS_FL_TPMS_STATUS_FL_OK_CHOICE
#define TPMS_LOW_BATTERY WHEELTHERM_CAN_TPMS_FL_TPMS_STATUS_FL_LOW_BATTERY_CHOICE

#define ALIVE_MODULO 16u
#define BRAKING_BAR WT_X_INT(2)   /* as the model's speed estimate */

/* Output messages in their send order (wt_app.h, send schedule): index k
 * is the message's phase in the schedule, its alive counter, its bit in the
 * due mask. */
enum { OUT_STATUS = 0, OUT_PRED_B = 1, OUT_PRED_A = 1 + WT_CORNERS };
#define OUT_BIT(k) ((uint32_t)1u << (k))

/* A message's period in 10 ms slots, from the DBC's GenMsgCycleTime. */
#define PERIOD_SLOTS(MSG) ((uint32_t)WHEELTHERM_CAN_##MSG##_CYCLE_TIME_MS / (uint32_t)WT_DT_MS)
#define CYCLE_OK(MSG) ((WHEELTHERM_CAN_##MSG##_CYCLE_TIME_MS % (uint32_t)WT_DT_MS == 0u) \
                       && (PERIOD_SLOTS(MSG) >= 1u) && (SCHED_CYCLE % PERIOD_SLOTS(MSG) == 0u))
/* The schedule repeats after its longest period, which every other divides:
 * the slot counter runs modulo it, and never wraps out of phase. */
#define SCHED_CYCLE PERIOD_SLOTS(STATUS)
_Static_assert(CYCLE_OK(STATUS) && CYCLE_OK(PRED_AFL) && CYCLE_OK(PRED_AFR) && CYCLE_OK(PRED_ARL)
               && CYCLE_OK(PRED_ARR) && CYCLE_OK(PRED_BFL) && CYCLE_OK(PRED_BFR) && CYCLE_OK(PRED_BRL)
               && CYCLE_OK(PRED_BRR),
               "an output cycle time that is not a whole number of ticks dividing Status's");

_Static_assert(SCHED_CYCLE <= WT_APP_SCHED_SLOTS_MAX && WT_APP_OUTPUTS <= 16u,
               "the schedule's cycle longer than wt_app_t.due_in_slot, or more messages than its bits");

static const uint32_t s_period_slots[WT_APP_OUTPUTS] = {
    PERIOD_SLOTS(STATUS),
    PERIOD_SLOTS(PRED_BFL), PERIOD_SLOTS(PRED_BFR), PERIOD_SLOTS(PRED_BRL), PERIOD_SLOTS(PRED_BRR),
    PERIOD_SLOTS(PRED_AFL), PERIOD_SLOTS(PRED_AFR), PERIOD_SLOTS(PRED_ARL), PERIOD_SLOTS(PRED_ARR),
};

static const uint32_t s_timeout_ms[WT_IN_COUNT] = {
    WT_APP_TIMEOUT_WHEEL_MS, WT_APP_TIMEOUT_WHEEL_MS, WT_APP_TIMEOUT_WHEEL_MS, WT_APP_TIMEOUT_WHEEL_MS,
    WT_APP_TIMEOUT_BRAKE_MS, WT_APP_TIMEOUT_BRAKE_MS,
    WT_APP_TIMEOUT_IMU_MS,
    WT_APP_TIMEOUT_THROTTLE_MS,
    WT_APP_TIMEOUT_TPMS_MS, WT_APP_TIMEOUT_TPMS_MS, WT_APP_TIMEOUT_TPMS_MS, WT_APP_TIMEOUT_TPMS_MS,
    WT_APP_TIMEOUT_ENV_MS,
    WT_APP_TIMEOUT_BLANKING_MS,
};

void wt_app_init(wt_app_t *app, const wt_params_t *params, wt_port_t *port)
{
    /* a compound literal, not a static zero object: that would be a copy of
     * the whole context in flash */
    *app = (wt_app_t){ 0 };
    app->params = params;
    app->port = port;
    app->slot = SCHED_CYCLE - 1u;   /* the first tick integrates slot 0 */
    /* message k (period P) is due in the slots s = k (mod P) of the cycle */
    for (uint32_t s = 0u; s < SCHED_CYCLE; s++) {
        for (uint32_t k = 0u; k < WT_APP_OUTPUTS; k++) {
            if (s % s_period_slots[k] == k % s_period_slots[k]) { app->due_in_slot[s] |= (uint16_t)(1u << k); }
        }
    }
    wt_model_init(&app->model, params);
}

void wt_app_note_outage(wt_app_t *app) { app->count.outages++; }

void wt_app_note_default_params(wt_app_t *app) { app->default_params = 1u; }

static void mark_rx(wt_app_t *app, int id, uint32_t now_ms)
{
    app->last_ms[id] = now_ms;
    app->received |= WT_IN_BIT(id);
    app->fresh |= WT_IN_BIT(id);
}

/* --- reception ---------------------------------------------------------------- */

static void tpms_rx(wt_app_t *app, int corner, int32_t p_raw, int32_t t_raw, uint8_t status, uint32_t now_ms)
{
    wt_app_tpms_t *t = &app->tpms[corner];
    const int na = (p_raw == WT_CAN_PTYREFL_RAW_NA) || (t_raw == WT_CAN_TTYREGASFL_RAW_NA)
                   || (status == WT_CAN_TPMSSTATUSFL_RAW_NA);
    if (na) { app->count.not_available++; }
    if (na || ((status != TPMS_OK) && (status != TPMS_LOW_BATTERY))) {
        app->tpms_fault |= WT_IN_BIT(WT_IN_TPMS_FL + corner);
        return;
    }
    app->tpms_fault &= ~WT_IN_BIT(WT_IN_TPMS_FL + corner);
    t->p_raw = p_raw;
    t->t_raw = t_raw;
    mark_rx(app, WT_IN_TPMS_FL + corner, now_ms);
}

static wt_x_t wheel_speed_ms(const wt_params_t *p, int32_t raw)
{
    static const wt_raw_inputs_t zero;
    wt_raw_inputs_t r = zero;
    wt_model_inputs_t in;
    r.n_wheel[0] = raw;
    (void)wt_inputs_fast_to_model(&r, &in);   /* the wheels' half */
    return wt_mul(in.omega_rad_s[0], p->r_tyre_m[0]);
}

/* The free axle's wheels roll unless braking: their difference is yaw * track. */
static int wheels_plausible(const wt_app_t *app, const int32_t raw[WT_CORNERS], const uint8_t na[WT_CORNERS])
{
    const wt_params_t *p = app->params;
    const int axle = (p->driven_axle[0] == 0u) ? 1 : 0;
    const int l = 2 * axle, r = l + 1;
    wt_model_inputs_t in;
    /* a brake never received reads 0 bar: wt_app_init zeroes app->raw (the
     * brakes and wheels are in the fast half) */
    (void)wt_inputs_fast_to_model(&app->raw, &in);
    if ((in.p_brake_bar[0] > BRAKING_BAR) || (in.p_brake_bar[1] > BRAKING_BAR) || na[l] || na[r]) { return 1; }
    {
        const wt_x_t v_l = wheel_speed_ms(p, raw[l]);
        const wt_x_t v_r = wheel_speed_ms(p, raw[r]);
        const wt_x_t yaw = wt_mul(wt_sub(v_r, v_l), p->inv_track_per_m[0]);
        const wt_x_t a_y = wt_mul(wt_mul(wt_add(v_l, v_r), WT_X_RATIO(1, 2)), yaw);
        return (wt_abs(yaw) <= WT_X_INT(WT_APP_YAW_MAX_RAD_S)) && (wt_abs(a_y) <= WT_X_INT(WT_APP_A_LAT_MAX_MS2));
    }
}

static void wheels_rx(wt_app_t *app, const int32_t raw[WT_CORNERS], uint32_t now_ms)
{
    uint8_t na[WT_CORNERS];
    int c;
    for (c = 0; c < WT_CORNERS; c++) {
        na[c] = (uint8_t)(raw[c] == WT_CAN_NWHEELFL_RAW_NA);
        if (na[c]) { app->count.not_available++; }
    }
    if (!wheels_plausible(app, raw, na)) {
        app->wheels_implausible = 1u;
        app->count.implausible++;
        return;
    }
    app->wheels_implausible = 0u;
    for (c = 0; c < WT_CORNERS; c++) {
        if (!na[c]) {
            app->raw.n_wheel[c] = raw[c];
            mark_rx(app, WT_IN_WHEEL_FL + c, now_ms);
        }
    }
}

/* A value is used only when it is not its signal's "not available" code. */
static int available(wt_app_t *app, int32_t v, int32_t na)
{
    if (v != na) { return 1; }
    app->count.not_available++;
    return 0;
}
#define AVAILABLE(v, SIG) available(app, (int32_t)(v), WT_CAN_##SIG##_RAW_NA)

/* The frame is one of ours only with exactly the DBC length: another car's
 * frame under the same identifier is not decoded as if it were. */
#define UNPACK(msg, MSG, m) ((len == WHEELTHERM_CAN_##MSG##_LENGTH) \
                             && (wheeltherm_can_##msg##_unpack(&(m), data, len) == 0))

/* Returns 1 when the frame is an input frame of the right length. */
static int on_input_frame(wt_app_t *app, uint32_t id, const uint8_t *data, uint8_t len, uint32_t now_ms)
{
    switch (id) {
    case WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID: {
        struct wheeltherm_can_wheel_speeds_t m;
        int32_t raw[WT_CORNERS];
        if (!UNPACK(wheel_speeds, WHEEL_SPEEDS, m)) { return 0; }
        raw[WT_FL] = m.n_wheel_fl;
        raw[WT_FR] = m.n_wheel_fr;
        raw[WT_RL] = m.n_wheel_rl;
        raw[WT_RR] = m.n_wheel_rr;
        wheels_rx(app, raw, now_ms);
        return 1;
    }
    case WHEELTHERM_CAN_BRAKE_PRESSURE_FRAME_ID: {
        struct wheeltherm_can_brake_pressure_t m;
        if (!UNPACK(brake_pressure, BRAKE_PRESSURE, m)) { return 0; }
        if (AVAILABLE(m.p_brake_f, PBRAKEF)) { app->raw.p_brake[0] = m.p_brake_f; mark_rx(app, WT_IN_BRAKE_F, now_ms); }
        if (AVAILABLE(m.p_brake_r, PBRAKER)) { app->raw.p_brake[1] = m.p_brake_r; mark_rx(app, WT_IN_BRAKE_R, now_ms); }
        return 1;
    }
    case WHEELTHERM_CAN_IMU_FRAME_ID: {
        struct wheeltherm_can_imu_t m;
        if (!UNPACK(imu, IMU, m)) { return 0; }
        /* one input: all three or none (& not &&: every code is counted) */
        if (AVAILABLE(m.a_long, ALONG) & AVAILABLE(m.a_lat, ALAT) & AVAILABLE(m.yaw_rate, YAWRATE)) {
            app->raw.a_long = m.a_long;
            app->raw.a_lat = m.a_lat;
            app->raw.yaw_rate = m.yaw_rate;
            mark_rx(app, WT_IN_IMU, now_ms);
        }
        return 1;
    }
    case WHEELTHERM_CAN_DRIVER_FRAME_ID: {
        struct wheeltherm_can_driver_t m;
        if (!UNPACK(driver, DRIVER, m)) { return 0; }
        if (AVAILABLE(m.r_throttle, RTHROTTLE)) { app->raw.throttle = m.r_throttle; mark_rx(app, WT_IN_THROTTLE, now_ms); }
        return 1;
    }
    case WHEELTHERM_CAN_TPMS_FL_FRAME_ID: {
        struct wheeltherm_can_tpms_fl_t m;
        if (!UNPACK(tpms_fl, TPMS_FL, m)) { return 0; }
        tpms_rx(app, WT_FL, m.p_tyre_fl, m.t_tyre_gas_fl, m.tpms_status_fl, now_ms);
        return 1;
    }
    case WHEELTHERM_CAN_TPMS_FR_FRAME_ID: {
        struct wheeltherm_can_tpms_fr_t m;
        if (!UNPACK(tpms_fr, TPMS_FR, m)) { return 0; }
        tpms_rx(app, WT_FR, m.p_tyre_fr, m.t_tyre_gas_fr, m.tpms_status_fr, now_ms);
        return 1;
    }
    case WHEELTHERM_CAN_TPMS_RL_FRAME_ID: {
        struct wheeltherm_can_tpms_rl_t m;
        if (!UNPACK(tpms_rl, TPMS_RL, m)) { return 0; }
        tpms_rx(app, WT_RL, m.p_tyre_rl, m.t_tyre_gas_rl, m.tpms_status_rl, now_ms);
        return 1;
    }
    case WHEELTHERM_CAN_TPMS_RR_FRAME_ID: {
        struct wheeltherm_can_tpms_rr_t m;
        if (!UNPACK(tpms_rr, TPMS_RR, m)) { return 0; }
        tpms_rx(app, WT_RR, m.p_tyre_rr, m.t_tyre_gas_rr, m.tpms_status_rr, now_ms);
        return 1;
    }
    case WHEELTHERM_CAN_ENVIRONMENT_FRAME_ID: {
        struct wheeltherm_can_environment_t m;
        if (!UNPACK(environment, ENVIRONMENT, m)) { return 0; }
        if (AVAILABLE(m.t_air, TAIR) & AVAILABLE(m.t_track, TTRACK)) {
            app->raw.t_air = m.t_air;
            app->raw.t_track = m.t_track;
            mark_rx(app, WT_IN_ENV, now_ms);
        }
        return 1;
    }
    case WHEELTHERM_CAN_BLANKING_FRAME_ID: {
        struct wheeltherm_can_blanking_t m;
        if (!UNPACK(blanking, BLANKING, m)) { return 0; }
        if (AVAILABLE(m.blanking_fl, BLANKINGFL) & AVAILABLE(m.blanking_fr, BLANKINGFR)
            & AVAILABLE(m.blanking_rl, BLANKINGRL) & AVAILABLE(m.blanking_rr, BLANKINGRR)) {
            app->raw.blanking[WT_FL] = m.blanking_fl;
            app->raw.blanking[WT_FR] = m.blanking_fr;
            app->raw.blanking[WT_RL] = m.blanking_rl;
            app->raw.blanking[WT_RR] = m.blanking_rr;
            mark_rx(app, WT_IN_BLANKING, now_ms);
        }
        return 1;
    }
    default:
        return 0;
    }
}

void wt_app_on_frame(wt_app_t *app, uint32_t id, const uint8_t *data, uint8_t len, uint32_t now_ms)
{
    app->count.rx_frames++;
    if ((data == NULL) || ((id & ~(uint32_t)0x7FFu) != 0u)) { return; }
    if (!on_input_frame(app, id, data, len, now_ms)) { return; }
    app->count.rx_used++;
    if (!app->have_first_frame) {
        app->have_first_frame = 1u;
        app->first_frame_ms = now_ms;
    }
}

/* --- the tick ------------------------------------------------------------------- */

#define ALL_INPUTS (WT_IN_BIT(WT_IN_COUNT) - 1u)
#define WHEEL_INPUTS (WT_IN_BIT(WT_IN_WHEEL_FL) | WT_IN_BIT(WT_IN_WHEEL_FR) | WT_IN_BIT(WT_IN_WHEEL_RL) \
                      | WT_IN_BIT(WT_IN_WHEEL_RR))

/* The inputs received whose last valid value is older than their timeout
 * (STALE unless MISSING: the caller masks those), a bit each: unrolled, each
 * timeout a constant in its compare, the tick's statuses kept as these bits
 * (rx_unusable) and written out as codes once (write_statuses). */
_Static_assert(WT_APP_TIMEOUT_TPMS_MS < UINT32_MAX && WT_APP_TIMEOUT_ENV_MS < UINT32_MAX
               && WT_APP_TIMEOUT_BLANKING_MS < UINT32_MAX && WT_APP_TIMEOUT_WHEEL_MS < UINT32_MAX,
               "a timeout + 1 that wraps");

static uint32_t rx_timed_out(const wt_app_t *app, uint32_t now_ms)
{
    uint32_t out = 0u;
    int i;
    /* from the last input down, so that input i's bit ends in bit i */
#pragma GCC unroll 14
    for (i = WT_IN_COUNT - 1; i >= 0; i--) { out = wt_shift_in_above(out, now_ms - app->last_ms[i], s_timeout_ms[i]); }
    return out;
}

/* Every input's status from reception alone (CLAMPED is decided later):
 * MISSING, STALE or OK from the two masks; with none of them set, as in a
 * running car, all OK at once (ST_OK is 0: four stores). */
_Static_assert(ST_OK == 0u, "write_statuses clears the codes for OK");
static void write_statuses(uint8_t st[WT_IN_COUNT], uint32_t missing, uint32_t stale)
{
    int i;
    if ((missing | stale) == 0u) {
        for (i = 0; i < WT_IN_COUNT; i++) { st[i] = ST_OK; }
        return;
    }
    for (i = 0; i < WT_IN_COUNT; i++) {
        st[i] = (uint8_t)(((missing & WT_IN_BIT(i)) != 0u) ? ST_MISSING : (((stale & WT_IN_BIT(i)) != 0u) ? ST_STALE : ST_OK));
    }
}

/* A wheel without a valid speed takes its axle partner's, else the other
 * axle's mean, else 0: an estimate that makes no slip and no heat of its own.
 * bad: the inputs not usable (STALE or MISSING), a bit each. */
#define USABLE(bad, id) (((bad) & WT_IN_BIT(id)) == 0u)
static void wheel_fallbacks(uint32_t bad, wt_model_inputs_t *in)
{
    wt_x_t axle_mean[WT_AXLES];
    uint8_t axle_ok[WT_AXLES];
    int a, c;
    if ((bad & WHEEL_INPUTS) == 0u) { return; }   /* every wheel usable: nothing replaced */
#pragma GCC unroll 4
    for (a = 0; a < WT_AXLES; a++) {
        /* the axle's left and right wheel usable, from the wheels' bits (FL FR RL RR) */
        const uint32_t wheels_bad = (bad & WHEEL_INPUTS) >> (uint32_t)WT_IN_WHEEL_FL;
        const int l_ok = ((wheels_bad & (a == 0 ? 1u : 4u)) == 0u), r_ok = ((wheels_bad & (a == 0 ? 2u : 8u)) == 0u);
        axle_ok[a] = (uint8_t)(l_ok || r_ok);
        if (l_ok && r_ok) {
            axle_mean[a] = wt_mul(wt_add(in->omega_rad_s[2 * a], in->omega_rad_s[2 * a + 1]), WT_X_RATIO(1, 2));
        } else {
            axle_mean[a] = l_ok ? in->omega_rad_s[2 * a] : in->omega_rad_s[2 * a + 1];
        }
    }
#pragma GCC unroll 4
    for (c = 0; c < WT_CORNERS; c++) {
        if (USABLE(bad, WT_IN_WHEEL_FL + c)) { continue; }
        a = c >> 1;
        if (axle_ok[a]) {
            in->omega_rad_s[c] = axle_mean[a];
        } else if (axle_ok[1 - a]) {
            in->omega_rad_s[c] = axle_mean[1 - a];
        } else {
            in->omega_rad_s[c] = WT_X_INT(0);
        }
    }
}

/* The inputs a status replaces by 0 (a brake or throttle not OK, blanking
 * never received) take it after the conversion, as the model value 0 and no
 * clamp bit: what converting a raw 0 gives, for signals without an offset
 * (a copy of the raw inputs to zero them first cost some fifty Cortex-M4
 * instructions a tick). */
_Static_assert(WT_CAN_PBRAKEF_OFF == 0 && WT_CAN_PBRAKER_OFF == 0 && WT_CAN_RTHROTTLE_OFF == 0
               && WT_CAN_BLANKINGFL_OFF == 0 && WT_CAN_BLANKINGFR_OFF == 0 && WT_CAN_BLANKINGRL_OFF == 0
               && WT_CAN_BLANKINGRR_OFF == 0, "an input replaced by 0 whose raw 0 is not the model's 0");
_Static_assert(WT_CAN_PBRAKEF_RAW_MIN <= 0 && WT_CAN_PBRAKER_RAW_MIN <= 0 && WT_CAN_RTHROTTLE_RAW_MIN <= 0
               && WT_CAN_BLANKINGFL_RAW_MIN <= 0 && WT_CAN_BLANKINGFR_RAW_MIN <= 0
               && WT_CAN_BLANKINGRL_RAW_MIN <= 0 && WT_CAN_BLANKINGRR_RAW_MIN <= 0,
               "an input replaced by 0 whose raw 0 would be clamped");

/* Build what the model receives from the latest values, statuses (as the
 * masks of the inputs not usable and of those never received) and
 * fallbacks.  Returns the clamp bits.  The environment and blanking values
 * change only when their frame comes (on_input_frame marks it fresh), about
 * once a second: converted then, and kept (a hundred Cortex-M4 instructions
 * a tick less). */
static uint32_t model_inputs(wt_app_t *app, uint32_t bad, uint32_t missing, uint32_t fresh, wt_model_inputs_t *in)
{
    uint32_t clamped;
    int i;
    app->raw.imu_valid = (uint8_t)USABLE(bad, WT_IN_IMU);   /* OK: no CLAMPED is set yet */
    if (!app->have_slow_in || ((fresh & (WT_IN_BIT(WT_IN_ENV) | WT_IN_BIT(WT_IN_BLANKING))) != 0u)) {
        app->slow_clamped = wt_inputs_slow_to_model(&app->raw, &app->slow_in);
        app->have_slow_in = 1u;
    }
    clamped = wt_inputs_fast_to_model(&app->raw, in) | app->slow_clamped;
    in->t_air_k = app->slow_in.t_air_k;
    in->t_track_k = app->slow_in.t_track_k;
#pragma GCC unroll 4
    for (i = 0; i < WT_CORNERS; i++) { in->blanking_frac[i] = app->slow_in.blanking_frac[i]; }
#pragma GCC unroll 4
    for (i = 0; i < WT_AXLES; i++) {
        if (!USABLE(bad, WT_IN_BRAKE_F + i)) {
            in->p_brake_bar[i] = WT_X_INT(0);
            clamped &= ~WT_IN_BIT(WT_IN_BRAKE_F + i);
        }
    }
    if (!USABLE(bad, WT_IN_THROTTLE)) {
        in->throttle_frac = WT_X_INT(0);
        clamped &= ~WT_IN_BIT(WT_IN_THROTTLE);
    }
    if ((missing & WT_IN_BIT(WT_IN_BLANKING)) != 0u) {
#pragma GCC unroll 4
        for (i = 0; i < WT_CORNERS; i++) { in->blanking_frac[i] = WT_X_INT(0); }
        clamped &= ~WT_IN_BIT(WT_IN_BLANKING);
    }
    wheel_fallbacks(bad, in);
    if ((missing & WT_IN_BIT(WT_IN_ENV)) != 0u) {
        in->t_air_k = app->params->t_cold_k[0];
        in->t_track_k = app->params->t_cold_k[0];
    }
    return clamped;
}

/* Start corners on their first valid reading, or from the parameters once the
 * wait is over.  Returns the clamp bits of the TPMS readings that arrived. */
static uint32_t start_corners(wt_app_t *app, uint32_t now_ms, uint32_t fresh, wt_x_t t_air_k)
{
    uint32_t clamped_fresh = 0u;
    int c;
#pragma GCC unroll 4
    for (c = 0; c < WT_CORNERS; c++) {
        wt_app_tpms_t *t = &app->tpms[c];
        const int id = WT_IN_TPMS_FL + c;
        if ((fresh & WT_IN_BIT(id)) != 0u) {
            wt_x_t p_kpa;
            wt_x_t t_gas_k;
            if (wt_tpms_to_model(t->p_raw, t->t_raw, &p_kpa, &t_gas_k) != 0) {
                app->tpms_clamped |= WT_IN_BIT(id);
                clamped_fresh |= WT_IN_BIT(id);
            } else {
                app->tpms_clamped &= ~WT_IN_BIT(id);
            }
            if (!app->model.corner[c].started) {
                wt_model_start_corner(&app->model, c, t_gas_k, p_kpa, t_air_k);
            }
        }
        if (!app->model.corner[c].started && app->have_first_frame
            && ((uint32_t)(now_ms - app->first_frame_ms) >= WT_APP_TPMS_WAIT_MS)) {
            wt_model_start_corner(&app->model, c, app->params->t_cold_k[0], app->params->p_cold_kpa[0], t_air_k);
            t->fallback = 1u;
            app->tpms_fallback |= WT_IN_BIT(id);
        }
    }
    return clamped_fresh;
}

/* Model steps due at now_ms: the time since the last integrated step, in
 * ticks (rounded), at most WT_APP_CATCHUP_TICKS; the rest is counted.
 * *slots: the 10 ms slots the call passes, those not integrated too (the
 * send schedule runs on time, not on steps). */
static uint32_t steps_due(wt_app_t *app, uint32_t now_ms, uint32_t *slots)
{
    uint32_t gap_ms, due;
    if (!app->have_tick) {
        app->have_tick = 1u;
        app->tick_ms = now_ms;
        *slots = 1u;
        return 1u;
    }
    /* rounded, (gap + DT/2) / DT, in 32 bits without the sum's overflow */
    gap_ms = now_ms - app->tick_ms;
    due = gap_ms / WT_DT_MS + ((gap_ms % WT_DT_MS >= WT_DT_MS - WT_DT_MS / 2u) ? 1u : 0u);
    *slots = due;
    app->tick_ms += due * WT_DT_MS;
    if (due > 1u) { app->count.overrun_ticks += due - 1u; }
    if (due > WT_APP_CATCHUP_TICKS) {
        app->count.lost_ticks += due - WT_APP_CATCHUP_TICKS;
        app->count.overrun_ticks -= due - WT_APP_CATCHUP_TICKS;
        due = WT_APP_CATCHUP_TICKS;
    }
    return due;
}

/* The output messages due in a call that passes the next `slots` slots:
 * message k (period P, phase k mod P) when one of them is = k (mod P).
 * Advances app->slot (modulo SCHED_CYCLE, which every P divides). */
static uint32_t frames_due(wt_app_t *app, uint32_t slots)
{
    const uint32_t first = (app->slot + 1u == SCHED_CYCLE) ? 0u : app->slot + 1u;
    uint32_t due = 0u;
    uint32_t k;
    if (slots == 1u) {
        /* on time, every tick: the slot's entry of the table wt_app_init
         * made (one load, not a modulo per message) */
        app->slot = first;
        return app->due_in_slot[first];
    }
    if (slots == 0u) { return 0u; }
    for (k = 0u; k < WT_APP_OUTPUTS; k++) {
        const uint32_t p = s_period_slots[k];
        /* slots from `first` to the message's next slot: (k - first) mod P */
        const uint32_t wait = (k % p + p - first % p) % p;
        if (wait < slots) { due |= OUT_BIT(k); }
    }
    app->slot = (uint32_t)((app->slot + slots % SCHED_CYCLE) % SCHED_CYCLE);
    return due;
}

#define T_MIN      WT_X_RATIO(WT_APP_T_MIN_CK + 27315, 100)
#define T_DISC_MAX WT_X_RATIO(WT_APP_T_DISC_MAX_CK + 27315, 100)
#define T_TYRE_MAX WT_X_RATIO(WT_APP_T_TYRE_MAX_CK + 27315, 100)

static wt_x_t node_max(int n)
{
    return ((WT_BRAKE_NODES & WT_NODE_BIT(n)) != 0u) ? T_DISC_MAX : T_TYRE_MAX;
}

/* Hold every node of every started corner inside its physical range.
 * Returns nonzero when one had to be held.
 * The brake's nodes (WT_BRAKE_NODES, declared by the core) run to the disc's
 * limit; the rest (rim, tyre, gas, sensors of the tyre) to the tyre's.  Only
 * the nodes the effect set uses (wt_model_t.node) are held: the others keep
 * their start value, inside the bounds (tests/c/test_range_proof.c).
 * The common case first: the nodes the step can have moved, unrolled,
 * against their bounds as constants -- one compare of the state's upper word
 * per node and one branch per corner: the fast nodes every step, the slow
 * ones (WT_SLOW_NODES) only after their corner's slow tick, the one step in
 * WT_SLOW_EVERY that changes them (wt_model.h).  The nodes not used pass
 * (their start value is inside), so only the corner that fails it is
 * walked node by node.  Per class of node (brake, tyre) the offsets from
 * T_MIN are ORed and the OR compared once (wt_tk_span): three instructions
 * a node, not five.  A corner whose nodes are all inside can fail it (an OR
 * above the span, each part below), hot, above some 200 degC in the tyre or
 * 970 degC in the brake: walked node by node too, and nothing held. */
/* The nodes corner_outside looks at: with the effect set fixed, the ones it
 * uses (the others keep their start value, inside: leaving them out of the
 * OR only spares walks that hold nothing); otherwise every one, no test. */
#ifdef WT_EFFECTS_FIXED
#define SPAN_NODES WT_NODES_USED(WT_EFFECTS_FIXED)
#else
#define SPAN_NODES (WT_NODE_BIT(WT_NODES) - 1u)
#endif

static int corner_outside(const wt_corner_state_t *s, int slow_tick)
{
    uint32_t brake = 0u, tyre = 0u;   /* the nodes' wt_tk_span, ORed by class */
    int n;
#pragma GCC unroll 16
    for (n = 0; n < WT_NODES; n++) {
        if ((SPAN_NODES & WT_NODE_BIT(n)) == 0u) { continue; }
        if (((WT_SLOW_NODES & WT_NODE_BIT(n)) == 0u) || slow_tick) {
            if ((WT_BRAKE_NODES & WT_NODE_BIT(n)) != 0u) {
                brake |= wt_tk_span(s->t_node[n], T_MIN, T_DISC_MAX);
            } else {
                tyre |= wt_tk_span(s->t_node[n], T_MIN, T_TYRE_MAX);
            }
        }
    }
    return (brake >= wt_tk_span_limit(T_MIN, T_DISC_MAX)) || (tyre >= wt_tk_span_limit(T_MIN, T_TYRE_MAX));
}

static int bound_states(wt_model_t *m)
{
    int held = 0;
    int c, k;
    for (c = 0; c < WT_CORNERS; c++) {
        wt_corner_state_t *s = &m->corner[c];
        if (!s->started || !corner_outside(s, c == (int)m->slow_corner)) { continue; }
        int outside = 0;   /* corner_outside's OR can fail with every node inside */
        for (k = 0; k < (int)m->n_nodes; k++) {
            const int n = m->node[k];
            const wt_x_t hi = node_max(n);
            wt_tk_t *t = &s->t_node[n];
            if (wt_tk_inside(*t, T_MIN, hi)) { continue; }
            outside = 1;
            if (!(*t >= wt_tk_from_x(T_MIN))) { *t = wt_tk_from_x(T_MIN); held = 1; }  /* also NaN, double build */
            if (*t > wt_tk_from_x(hi)) { *t = wt_tk_from_x(hi); held = 1; }
        }
        if (outside) { wt_model_corner_changed(m, c); }
    }
    return held;
}

#ifdef WT_APP_HOST_API
int wt_app_hold_bounds(wt_model_t *m) { return bound_states(m); }
#endif

/* bad: the inputs not usable (STALE or MISSING), a bit each. */
#define REQUIRED_INPUTS (WHEEL_INPUTS | WT_IN_BIT(WT_IN_BRAKE_F) | WT_IN_BIT(WT_IN_BRAKE_R) \
                         | WT_IN_BIT(WT_IN_TPMS_FL) | WT_IN_BIT(WT_IN_TPMS_FR) | WT_IN_BIT(WT_IN_TPMS_RL) \
                         | WT_IN_BIT(WT_IN_TPMS_RR))
static uint8_t model_state(const wt_app_t *app, uint32_t bad)
{
    const uint8_t degraded = (uint8_t)(app->wheels_implausible || app->bounded
                                       || (((bad & REQUIRED_INPUTS) | app->tpms_fallback) != 0u));
    int c;
    if (app->default_params) { return MS_DEFAULT_PARAMS; }   /* a configuration fault: shown from boot */
#pragma GCC unroll 4
    for (c = 0; c < WT_CORNERS; c++) {
        if (!app->model.corner[c].started) { return MS_WAIT_TPMS; }
    }
    return degraded ? MS_DEGRADED : MS_RUNNING;
}

static unsigned popcount(uint32_t v)
{
    unsigned n = 0u;
    while (v != 0u) { v &= v - 1u; n++; }
    return n;
}

/* --- sending ------------------------------------------------------------------ */

/* A prediction's raw value, held within its DBC range (Bounded when it had
 * to be); inline, with the signal's constants the conversion is one product. */
#define TO_RAW(x, SIG) wt_x_to_raw_held((x), WT_CAN_##SIG##_NUM, WT_CAN_##SIG##_DEN, WT_CAN_##SIG##_OFF, \
                                        WT_CAN_##SIG##_RAW_MIN, WT_CAN_##SIG##_RAW_MAX, &app->bounded)

static uint8_t next_alive(wt_app_t *app, int out)
{
    uint8_t a = app->alive[out];
    app->alive[out] = (uint8_t)((a + 1u) % ALIVE_MODULO);
    return a;
}

/* Every output frame is 8 bytes long (the DBC): the CRC's 8-byte form. */
_Static_assert(WHEELTHERM_CAN_PRED_AFL_LENGTH == 8 && WHEELTHERM_CAN_PRED_BFL_LENGTH == 8
               && WHEELTHERM_CAN_PRED_AFR_LENGTH == 8 && WHEELTHERM_CAN_PRED_BFR_LENGTH == 8
               && WHEELTHERM_CAN_PRED_ARL_LENGTH == 8 && WHEELTHERM_CAN_PRED_BRL_LENGTH == 8
               && WHEELTHERM_CAN_PRED_ARR_LENGTH == 8 && WHEELTHERM_CAN_PRED_BRR_LENGTH == 8
               && WHEELTHERM_CAN_STATUS_LENGTH == 8, "an output frame not 8 bytes long");

static void send(wt_app_t *app, uint32_t id, uint8_t buf[8])
{
    buf[0] = wt_crc8_e2e_8(buf, (uint8_t)(id & 0xFFu));
    if (wt_port_send(app->port, id, buf, 8u) != WT_PORT_OK) { app->count.tx_fail++; }
}

/* The generated code has one struct and one pack function per message, so the
 * senders of one corner are stamped out per corner from one definition.
 * pack_*: the raw values (they may set Bounded); send_*: alive counter,
 * cantools pack, CRC, port. */
#define DEFINE_PRED_SENDERS(cl, CU, CORNER)                                              \
    static void pack_pred_a_##cl(wt_app_t *app, struct wheeltherm_can_pred_a##cl##_t *m) \
    {                                                                                    \
        const wt_corner_out_t *o = &app->out[CORNER];                                    \
        *m = (struct wheeltherm_can_pred_a##cl##_t){ 0 };   /* what _init() does, inline */ \
        m->t_liner_pred_##cl = (int16_t)TO_RAW(o->t_liner_k, TLINERPRED##CU);            \
        m->p_tyre_pred_##cl = (uint16_t)TO_RAW(o->p_gauge_kpa, PTYREPRED##CU);           \
        m->t_gas_pred_##cl = (int16_t)TO_RAW(o->t_gas_k, TGASPRED##CU);                  \
    }                                                                                    \
    static void send_pred_a_##cl(wt_app_t *app, struct wheeltherm_can_pred_a##cl##_t *m) \
    {                                                                                    \
        uint8_t buf[WHEELTHERM_CAN_PRED_A##CU##_LENGTH];                                 \
        m->alive_counter = next_alive(app, OUT_PRED_A + (CORNER));                       \
        if (wheeltherm_can_pred_a##cl##_pack(buf, m, sizeof buf) < 0) { return; }        \
        send(app, WHEELTHERM_CAN_PRED_A##CU##_FRAME_ID, buf);                            \
    }                                                                                    \
    static void pack_pred_b_##cl(wt_app_t *app, struct wheeltherm_can_pred_b##cl##_t *m) \
    {                                                                                    \
        const wt_corner_out_t *o = &app->out[CORNER];                                    \
        *m = (struct wheeltherm_can_pred_b##cl##_t){ 0 };   /* what _init() does, inline */ \
        m->t_disc_pred_##cl = (int16_t)TO_RAW(o->t_disc_k, TDISCPRED##CU);               \
        m->t_rim_pred_##cl = (uint16_t)TO_RAW(o->t_rim_k, TRIMPRED##CU);                 \
        m->t_bulk_pred_##cl = (uint16_t)TO_RAW(o->t_bulk_k, TBULKPRED##CU);              \
        m->t_surf_pred_##cl = (uint16_t)TO_RAW(o->t_surf_k, TSURFPRED##CU);              \
    }                                                                                    \
    static void send_pred_b_##cl(wt_app_t *app, struct wheeltherm_can_pred_b##cl##_t *m) \
    {                                                                                    \
        uint8_t buf[WHEELTHERM_CAN_PRED_B##CU##_LENGTH];                                 \
        m->alive_counter = next_alive(app, OUT_PRED_B + (CORNER));                       \
        if (wheeltherm_can_pred_b##cl##_pack(buf, m, sizeof buf) < 0) { return; }        \
        send(app, WHEELTHERM_CAN_PRED_B##CU##_FRAME_ID, buf);                            \
    }                                                                                    \
    static void pred_a_##cl(wt_app_t *app, int sending)                                  \
    {                                                                                    \
        struct wheeltherm_can_pred_a##cl##_t m;                                          \
        pack_pred_a_##cl(app, &m);                                                       \
        if (sending) { send_pred_a_##cl(app, &m); }                                      \
    }                                                                                    \
    static void pred_b_##cl(wt_app_t *app, int sending)                                  \
    {                                                                                    \
        struct wheeltherm_can_pred_b##cl##_t m;                                          \
        pack_pred_b_##cl(app, &m);                                                       \
        if (sending) { send_pred_b_##cl(app, &m); }                                      \
    }

DEFINE_PRED_SENDERS(fl, FL, WT_FL)
DEFINE_PRED_SENDERS(fr, FR, WT_FR)
DEFINE_PRED_SENDERS(rl, RL, WT_RL)
DEFINE_PRED_SENDERS(rr, RR, WT_RR)

/* The prediction frames of `due` (bits in send order) of the started
 * corners, in identifier order (PredA FL..RR, PredB FL..RR): each corner's
 * outputs converted once if one of its frames is due, then the frames
 * converted, clamped and, when `sending`, packed and sent.  The host's
 * batch runs (frames_off) pass every bit and do not send. */
static void preds(wt_app_t *app, uint32_t due, int sending)
{
    const wt_corner_state_t *c = app->model.corner;
    int i;
#pragma GCC unroll 4
    for (i = 0; i < WT_CORNERS; i++) {
        if (c[i].started && ((due & (OUT_BIT(OUT_PRED_A + i) | OUT_BIT(OUT_PRED_B + i))) != 0u)) {
            wt_model_output(&app->model, i, &app->out[i]);
        }
    }
    if (c[WT_FL].started && ((due & OUT_BIT(OUT_PRED_A + WT_FL)) != 0u)) { pred_a_fl(app, sending); }
    if (c[WT_FR].started && ((due & OUT_BIT(OUT_PRED_A + WT_FR)) != 0u)) { pred_a_fr(app, sending); }
    if (c[WT_RL].started && ((due & OUT_BIT(OUT_PRED_A + WT_RL)) != 0u)) { pred_a_rl(app, sending); }
    if (c[WT_RR].started && ((due & OUT_BIT(OUT_PRED_A + WT_RR)) != 0u)) { pred_a_rr(app, sending); }
    if (c[WT_FL].started && ((due & OUT_BIT(OUT_PRED_B + WT_FL)) != 0u)) { pred_b_fl(app, sending); }
    if (c[WT_FR].started && ((due & OUT_BIT(OUT_PRED_B + WT_FR)) != 0u)) { pred_b_fr(app, sending); }
    if (c[WT_RL].started && ((due & OUT_BIT(OUT_PRED_B + WT_RL)) != 0u)) { pred_b_rl(app, sending); }
    if (c[WT_RR].started && ((due & OUT_BIT(OUT_PRED_B + WT_RR)) != 0u)) { pred_b_rr(app, sending); }
}

/* Status: the states of this tick, the events latched since the last one
 * was sent (wt_app.h); the alive counter is the caller's. */
static void status_msg(const wt_app_t *app, struct wheeltherm_can_status_t *m)
{
    const uint8_t *st = app->st;
    *m = (struct wheeltherm_can_status_t){ 0 };   /* what _init() does, inline */
    m->st_wheel_fl = st[WT_IN_WHEEL_FL];
    m->st_wheel_fr = st[WT_IN_WHEEL_FR];
    m->st_wheel_rl = st[WT_IN_WHEEL_RL];
    m->st_wheel_rr = st[WT_IN_WHEEL_RR];
    m->st_brake_f = st[WT_IN_BRAKE_F];
    m->st_brake_r = st[WT_IN_BRAKE_R];
    m->st_imu = st[WT_IN_IMU];
    m->st_throttle = st[WT_IN_THROTTLE];
    m->st_tpms_fl = st[WT_IN_TPMS_FL];
    m->st_tpms_fr = st[WT_IN_TPMS_FR];
    m->st_tpms_rl = st[WT_IN_TPMS_RL];
    m->st_tpms_rr = st[WT_IN_TPMS_RR];
    m->st_env = st[WT_IN_ENV];
    m->st_blanking = st[WT_IN_BLANKING];
    /* a bound or an implausible frame since the last Status degrades it even
     * if it came while a corner still waited for its TPMS (WAIT_TPMS then) */
    m->model_state = ((app->model_state == MS_RUNNING)
                      && ((app->latch_degraded | app->latch_bounded | app->latch_implausible) != 0u))
                         ? MS_DEGRADED : app->model_state;
    /* free-running: a receiver takes differences modulo the field */
    m->overrun_count = (uint8_t)((app->count.overrun_ticks + app->count.lost_ticks) & 0xFFu);
    m->clamp_count = (uint8_t)(app->count.clamps & 0xFFu);
    m->tx_fail_count = (uint8_t)(app->count.tx_fail & 0xFu);
    m->implausible = app->latch_implausible;
    m->bounded = app->latch_bounded;
}

/* Sending a Status clears the latches: the next one reports the ticks after it. */
static void send_status(wt_app_t *app)
{
    struct wheeltherm_can_status_t m;
    uint8_t buf[WHEELTHERM_CAN_STATUS_LENGTH];
    status_msg(app, &m);
    m.alive_counter = next_alive(app, OUT_STATUS);
    app->latch_bounded = 0u;
    app->latch_implausible = 0u;
    app->latch_degraded = 0u;
    if (wheeltherm_can_status_pack(buf, &m, sizeof buf) < 0) { return; }
    send(app, WHEELTHERM_CAN_STATUS_FRAME_ID, buf);
}

int wt_app_status_now(const wt_app_t *app, uint8_t buf[8])
{
    struct wheeltherm_can_status_t m;
    status_msg(app, &m);
    m.alive_counter = app->alive[OUT_STATUS];
    if (wheeltherm_can_status_pack(buf, &m, 8u) < 0) { return -1; }
    buf[0] = wt_crc8_e2e_8(buf, (uint8_t)(WHEELTHERM_CAN_STATUS_FRAME_ID & 0xFFu));
    return 0;
}

void wt_app_tick(wt_app_t *app, uint32_t now_ms)
{
    uint8_t *st = app->st;
    wt_model_inputs_t *in = &app->model_in;
    uint32_t clamped;
    uint32_t b;
    const uint32_t fresh = app->fresh;
    uint32_t steps, slots, due;
    uint32_t missing, stale, bad;
    uint8_t wheels_valid;
    int i;

    app->count.ticks++;
    app->fresh = 0u;
    steps = steps_due(app, now_ms, &slots);
    due = frames_due(app, slots);
    app->sent_due = due;
    /* MISSING: never received; STALE: received, and timed out or its TPMS
     * sensor's latest frame a fault */
    missing = ~app->received & ALL_INPUTS;
    stale = rx_timed_out(app, now_ms);
    stale = (stale | app->tpms_fault) & ~missing;
    bad = missing | stale;
    write_statuses(st, missing, stale);
    wheels_valid = (uint8_t)((bad & WHEEL_INPUTS) != WHEEL_INPUTS);
    /* wheel speeds back after a gap (or for the first time: an ECU booting in
     * a moving car): the estimator starts afresh, no derivative across it */
    if (wheels_valid && !app->wheels_were_valid) {
        app->model.have_prev = 0u;
        app->model.a_x_ms2 = WT_X_INT(0);
    }
    app->wheels_were_valid = wheels_valid;

    clamped = model_inputs(app, bad, missing, fresh, in);
    clamped |= start_corners(app, now_ms, fresh, in->t_air_k);
    app->count.clamps += popcount(clamped & fresh);
    clamped |= app->tpms_clamped;

    /* bounded after every step, catch-up steps too: the core's range proof
     * (tests/c/test_range_proof.c) rests on each step starting inside them */
    app->bounded = 0u;
    for (i = 0; i < (int)steps; i++) {
        wt_model_step(&app->model, in);
        if (bound_states(&app->model)) { app->bounded = 1u; }
    }
    app->count.steps += steps;

    /* the clamp bits set, rarely any: a loop over those, not over every input */
    for (b = clamped & ALL_INPUTS; b != 0u; b &= b - 1u) {
        i = __builtin_ctz(b);
        if (st[i] == ST_OK) { st[i] = ST_CLAMPED; }
    }
    /* the predictions due (every one for the host's batch runs), before
     * Bounded is counted: their DBC clamp may set it */
    if (app->frames_off == 0u) {
        preds(app, due, 1);
    } else {
        preds(app, OUT_BIT(WT_APP_OUTPUTS) - 1u, 0);
    }
    if (app->bounded) { app->count.bounded++; }
    app->model_state = model_state(app, bad);
    app->latch_bounded |= app->bounded;
    app->latch_implausible |= app->wheels_implausible;
    app->latch_degraded |= (uint8_t)(app->model_state == MS_DEGRADED);
    if ((app->frames_off == 0u) && ((due & OUT_BIT(OUT_STATUS)) != 0u)) { send_status(app); }
}
