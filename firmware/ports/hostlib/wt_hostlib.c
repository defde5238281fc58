/*
 * wt_hostlib.c - the host port: the application over a session (see wt_hostlib.h).
 */
#include "wt_hostlib.h"

#include <string.h>

#include "wheeltherm_can.h"
#include "wt_app.h"
#include "wt_model.h"
#include "wt_port.h"

static const char *const in_names[WT_HL_IN_COLS] = {
#define WT_HL_X_IN(name) #name,
    WT_HL_INPUTS(WT_HL_X_IN)
#undef WT_HL_X_IN
};

static const char *const out_names[WT_HL_OUT_PER_CORNER] = {
#define WT_HL_X_OUT(name, q) #name,
    WT_HL_OUTPUTS(WT_HL_X_OUT)
#undef WT_HL_X_OUT
};

static const int out_q[WT_HL_OUT_PER_CORNER] = {
#define WT_HL_X_OUT(name, q) q,
    WT_HL_OUTPUTS(WT_HL_X_OUT)
#undef WT_HL_X_OUT
};

/* Saturations of this thread's run (wt_num.h hook; fixed build only). */
static _Thread_local uint32_t t_saturations;
void wt_hl_on_saturate(void);
void wt_hl_on_saturate(void) { t_saturations++; }

/* The host's port: the application's output frames are not needed (the
 * outputs are read from the app), so a send only counts. */
struct wt_port {
    uint32_t sent;
};

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    (void)id;
    (void)data;
    (void)len;
    port->sent++;
    return WT_PORT_OK;
}

#define COL(row, name) ((row)[WT_HL_IN_##name])

/* Pack one message from its row columns with the generated code and hand it
 * to the app, as the port would a received frame. */
#define DELIVER(app, msg, MSG, m, now_ms)                                                   \
    do {                                                                                    \
        uint8_t buf_[WHEELTHERM_CAN_##MSG##_LENGTH];                                        \
        if (wheeltherm_can_##msg##_pack(buf_, &(m), sizeof buf_) == (int)sizeof buf_) {     \
            wt_app_on_frame((app), WHEELTHERM_CAN_##MSG##_FRAME_ID, buf_, (uint8_t)sizeof buf_, (now_ms)); \
        }                                                                                   \
    } while (0)

#define DELIVER_TPMS(app, row, cl, CU, now_ms)                                              \
    do {                                                                                    \
        if (COL(row, rxTpms##CU) != 0) {                                                    \
            struct wheeltherm_can_tpms_##cl##_t m_;                                         \
            m_.p_tyre_##cl = (uint16_t)COL(row, pTyre##CU);                                 \
            m_.t_tyre_gas_##cl = (int16_t)COL(row, TTyreGas##CU);                           \
            m_.tpms_status_##cl = (uint8_t)COL(row, TpmsStatus##CU);                        \
            DELIVER(app, tpms_##cl, TPMS_##CU, m_, now_ms);                                 \
        }                                                                                   \
    } while (0)

static void deliver_row(wt_app_t *app, const int32_t *row, uint32_t now_ms)
{
    if (COL(row, rxWheelSpeeds) != 0) {
        struct wheeltherm_can_wheel_speeds_t m;
        m.n_wheel_fl = (uint16_t)COL(row, nWheelFL);
        m.n_wheel_fr = (uint16_t)COL(row, nWheelFR);
        m.n_wheel_rl = (uint16_t)COL(row, nWheelRL);
        m.n_wheel_rr = (uint16_t)COL(row, nWheelRR);
        DELIVER(app, wheel_speeds, WHEEL_SPEEDS, m, now_ms);
    }
    if (COL(row, rxBrakePressure) != 0) {
        struct wheeltherm_can_brake_pressure_t m;
        m.p_brake_f = (uint16_t)COL(row, pBrakeF);
        m.p_brake_r = (uint16_t)COL(row, pBrakeR);
        DELIVER(app, brake_pressure, BRAKE_PRESSURE, m, now_ms);
    }
    if (COL(row, rxImu) != 0) {
        struct wheeltherm_can_imu_t m;
        m.a_long = (int16_t)COL(row, aLong);
        m.a_lat = (int16_t)COL(row, aLat);
        m.yaw_rate = (int16_t)COL(row, yawRate);
        DELIVER(app, imu, IMU, m, now_ms);
    }
    if (COL(row, rxDriver) != 0) {
        struct wheeltherm_can_driver_t m;
        m.r_throttle = (uint16_t)COL(row, rThrottle);
        DELIVER(app, driver, DRIVER, m, now_ms);
    }
    DELIVER_TPMS(app, row, fl, FL, now_ms);
    DELIVER_TPMS(app, row, fr, FR, now_ms);
    DELIVER_TPMS(app, row, rl, RL, now_ms);
    DELIVER_TPMS(app, row, rr, RR, now_ms);
    if (COL(row, rxEnvironment) != 0) {
        struct wheeltherm_can_environment_t m;
        m.t_air = (int16_t)COL(row, TAir);
        m.t_track = (int16_t)COL(row, TTrack);
        DELIVER(app, environment, ENVIRONMENT, m, now_ms);
    }
    if (COL(row, rxBlanking) != 0) {
        struct wheeltherm_can_blanking_t m;
        m.blanking_fl = (uint8_t)COL(row, blankingFL);
        m.blanking_fr = (uint8_t)COL(row, blankingFR);
        m.blanking_rl = (uint8_t)COL(row, blankingRL);
        m.blanking_rr = (uint8_t)COL(row, blankingRR);
        DELIVER(app, blanking, BLANKING, m, now_ms);
    }
}

static void write_row(const wt_app_t *app, wt_hl_out_t *out)
{
    const wt_model_t *m = &app->model;
    const wt_app_counters_t *n = &app->count;
    for (int c = 0; c < WT_CORNERS; c++) {
        /* the model's outputs of this tick: with frames off the app converted
         * every started corner's in it (wt_app_tick); with frames on only
         * those of the frames it sent (wt_app.h, send schedule), so the row
         * converts its own */
        wt_corner_out_t o_tick = { 0 };
        const wt_corner_out_t *o = app->frames_off ? &app->out[c] : &o_tick;
        const wt_corner_loads_t *ld = &m->corner[c].loads;
        const int started = m->corner[c].started;
        if (started && !app->frames_off) { wt_model_output(m, c, &o_tick); }
        wt_hl_out_t *r = &out[c * WT_HL_OUT_PER_CORNER];
        r[WT_HL_OUT_t_liner_k] = started ? o->t_liner_k : 0;
        r[WT_HL_OUT_p_gauge_kpa] = started ? o->p_gauge_kpa : 0;
        r[WT_HL_OUT_t_gas_k] = started ? o->t_gas_k : 0;
        r[WT_HL_OUT_t_disc_k] = started ? o->t_disc_k : 0;
        r[WT_HL_OUT_t_rim_k] = started ? o->t_rim_k : 0;
        r[WT_HL_OUT_t_bulk_k] = started ? o->t_bulk_k : 0;
        r[WT_HL_OUT_t_surf_k] = started ? o->t_surf_k : 0;
        r[WT_HL_OUT_fz_n] = ld->fz_n;
        r[WT_HL_OUT_fx_n] = ld->fx_n;
        r[WT_HL_OUT_fy_n] = ld->fy_n;
        r[WT_HL_OUT_v_slide_long_ms] = ld->v_slide_long_ms;
        r[WT_HL_OUT_q_brake_w] = ld->q_brake_w;
        r[WT_HL_OUT_q_fp_w] = ld->q_fp_w;
        r[WT_HL_OUT_q_sel_w] = ld->q_sel_w;
        r[WT_HL_OUT_started] = started;
        r[WT_HL_OUT_v_x_ms] = m->v_x_ms;
        r[WT_HL_OUT_a_y_ms2] = m->a_y_ms2;
        r[WT_HL_OUT_omega_in_rad_s] = app->model_in.omega_rad_s[c];
        r[WT_HL_OUT_p_brake_in_bar] = app->model_in.p_brake_bar[c >> 1];
        r[WT_HL_OUT_st_wheel] = app->st[WT_IN_WHEEL_FL + c];
        r[WT_HL_OUT_st_brake] = app->st[WT_IN_BRAKE_F + (c >> 1)];
        r[WT_HL_OUT_st_tpms] = app->st[WT_IN_TPMS_FL + c];
        r[WT_HL_OUT_st_imu] = app->st[WT_IN_IMU];
        r[WT_HL_OUT_model_state] = app->model_state;
        r[WT_HL_OUT_implausible] = app->wheels_implausible;
        r[WT_HL_OUT_bounded] = app->bounded;
        r[WT_HL_OUT_overrun_ticks] = n->overrun_ticks;
        r[WT_HL_OUT_lost_ticks] = n->lost_ticks;
        r[WT_HL_OUT_clamps] = n->clamps;
        r[WT_HL_OUT_not_available] = n->not_available;
        r[WT_HL_OUT_tx_fail] = n->tx_fail;
        r[WT_HL_OUT_sat_count] = t_saturations;
    }
}

/* The port's loop over the rows: frames of row k - 1 before tick k. */
typedef void (*after_tick_t)(const wt_app_t *app, int32_t k, void *ctx);

static int run(const wt_params_t *params, const int32_t *in, int32_t n_ticks, uint8_t frames_off,
               after_tick_t after, void *ctx)
{
    wt_app_t app;   /* on the stack (a few KB): calls from several threads are safe */
    struct wt_port port = { 0u };
    if (params == NULL || in == NULL || n_ticks < 0) { return -1; }
    t_saturations = 0u;
    wt_app_init(&app, params, &port);
    app.frames_off = frames_off;
    for (int32_t k = 0; k < n_ticks; k++) {
        if (k > 0) { deliver_row(&app, &in[(size_t)(k - 1) * WT_HL_IN_COLS], (uint32_t)(k - 1) * WT_DT_MS); }
        wt_app_tick(&app, (uint32_t)k * WT_DT_MS);
        after(&app, k, ctx);
    }
    return 0;
}

static void record_outputs(const wt_app_t *app, int32_t k, void *ctx)
{
    write_row(app, &((wt_hl_out_t *)ctx)[(size_t)k * WT_HL_OUT_COLS]);
}

int wt_hl_run(const wt_params_t *params, const int32_t *in, int32_t n_ticks, wt_hl_out_t *out)
{
    if (out == NULL) { return -1; }
    return run(params, in, n_ticks, 0u, record_outputs, out);
}

typedef struct {
    wt_hl_out_t *out;
    int32_t every;
} every_sink_t;

static void record_every(const wt_app_t *app, int32_t k, void *ctx)
{
    const every_sink_t *s = ctx;
    if (k % s->every == 0) { write_row(app, &s->out[(size_t)(k / s->every) * WT_HL_OUT_COLS]); }
}

int wt_hl_run_every(const wt_params_t *params, const int32_t *in, int32_t n_ticks, int32_t every,
                    wt_hl_out_t *out)
{
    every_sink_t sink = { out, every };
    if (out == NULL || every < 1) { return -1; }
    return run(params, in, n_ticks, 0u, record_every, &sink);
}

int wt_hl_run_quiet(const wt_params_t *params, const int32_t *in, int32_t n_ticks, int32_t every,
                    wt_hl_out_t *out)
{
    every_sink_t sink = { out, every };
    if (out == NULL || every < 1) { return -1; }
    return run(params, in, n_ticks, 1u, record_every, &sink);
}

/* --- runs on recorded inputs (wt_hostlib.h) */

typedef struct {
    wt_hl_recording_t *rec;
    wt_hl_tick_rec_t *ticks;
    uint8_t started;          /* corners started after the previous tick */
    uint8_t wheels_were_valid;
    uint32_t steps;
} record_sink_t;

static uint8_t started_mask(const wt_model_t *m)
{
    uint8_t mask = 0u;
    for (int c = 0; c < WT_CORNERS; c++) {
        if (m->corner[c].started) { mask |= (uint8_t)(1u << c); }
    }
    return mask;
}

/* What the tick did, from the app's state before and after it: the start
 * readings as start_corners() passed them (the TPMS reading that arrived, or
 * the parameters' cold state once the wait was over). */
static void record_tick(const wt_app_t *app, int32_t k, void *ctx)
{
    record_sink_t *s = ctx;
    wt_hl_tick_rec_t *t = &s->ticks[k];
    const uint8_t started = started_mask(&app->model);
    t->in = app->model_in;
    t->steps = (uint8_t)(app->count.steps - s->steps);
    t->restart = (uint8_t)(app->wheels_were_valid && !s->wheels_were_valid);
    t->started = (uint8_t)(started & ~s->started);
    for (int c = 0; c < WT_CORNERS; c++) {
        if ((t->started & (1u << c)) == 0u) { continue; }
        if (app->tpms[c].fallback) {
            s->rec->start_t_gas_k[c] = app->params->t_cold_k[0];
            s->rec->start_p_gauge_kpa[c] = app->params->p_cold_kpa[0];
        } else {
            (void)wt_tpms_to_model(app->tpms[c].p_raw, app->tpms[c].t_raw, &s->rec->start_p_gauge_kpa[c],
                                   &s->rec->start_t_gas_k[c]);
        }
    }
    s->started = started;
    s->wheels_were_valid = app->wheels_were_valid;
    s->steps = app->count.steps;
}

int wt_hl_record(const wt_params_t *params, const int32_t *in, int32_t n_ticks,
                 wt_hl_recording_t *rec, wt_hl_tick_rec_t *ticks)
{
    record_sink_t sink = { rec, ticks, 0u, 0u, 0u };
    if (params == NULL || rec == NULL || ticks == NULL) { return -1; }
    memset(rec, 0, sizeof *rec);
    rec->params = *params;
    return run(params, in, n_ticks, 1u, record_tick, &sink);
}

static int same_app_params(const wt_params_t *a, const wt_params_t *b)
{
    int same = 1;
#define WT_HL_X_SAME(field) same &= memcmp(a->field, b->field, sizeof a->field) == 0;
    WT_HL_APP_PARAMS(WT_HL_X_SAME)
#undef WT_HL_X_SAME
    return same;
}

/* write_row's prediction columns and `started`, from the model alone */
static void write_predictions(const wt_model_t *m, wt_hl_out_t *out)
{
    for (int c = 0; c < WT_CORNERS; c++) {
        wt_hl_out_t *r = &out[c * WT_HL_OUT_PER_CORNER];
        wt_corner_out_t o;
        const int started = m->corner[c].started;
        if (started) { wt_model_output(m, c, &o); }
        r[WT_HL_OUT_t_liner_k] = started ? o.t_liner_k : 0;
        r[WT_HL_OUT_p_gauge_kpa] = started ? o.p_gauge_kpa : 0;
        r[WT_HL_OUT_t_gas_k] = started ? o.t_gas_k : 0;
        r[WT_HL_OUT_t_disc_k] = started ? o.t_disc_k : 0;
        r[WT_HL_OUT_t_rim_k] = started ? o.t_rim_k : 0;
        r[WT_HL_OUT_t_bulk_k] = started ? o.t_bulk_k : 0;
        r[WT_HL_OUT_t_surf_k] = started ? o.t_surf_k : 0;
        r[WT_HL_OUT_started] = started;
    }
}

/* As wt_app_tick() drives the model: restart, starts, then each step and the
 * bounds; only the corners of `corners` (bit c: corner c) are started, the
 * others stay unstarted, so that the model steps and the bounds skip them. */
static int run_recorded(const wt_params_t *params, const wt_hl_recording_t *rec, const wt_hl_tick_rec_t *ticks,
                        int32_t n_ticks, int32_t every, uint32_t corners, wt_hl_out_t *out)
{
    wt_model_t m;
    if (params == NULL || rec == NULL || ticks == NULL || out == NULL || n_ticks < 0 || every < 1) { return -1; }
    if (!same_app_params(params, &rec->params)) { return -2; }
    wt_model_init(&m, params);
    for (int32_t k = 0; k < n_ticks; k++) {
        const wt_hl_tick_rec_t *t = &ticks[k];
        if (t->restart) {
            m.have_prev = 0u;
            m.a_x_ms2 = WT_X_INT(0);
        }
        for (int c = 0; c < WT_CORNERS; c++) {
            if ((t->started & corners & (1u << c)) != 0u) {
                wt_model_start_corner(&m, c, rec->start_t_gas_k[c], rec->start_p_gauge_kpa[c], t->in.t_air_k);
            }
        }
        for (uint8_t i = 0u; i < t->steps; i++) {
            wt_model_step(&m, &t->in);
            (void)wt_app_hold_bounds(&m);
        }
        if (k % every == 0) { write_predictions(&m, &out[(size_t)(k / every) * WT_HL_OUT_COLS]); }
    }
    return 0;
}

int wt_hl_run_recorded(const wt_params_t *params, const wt_hl_recording_t *rec,
                       const wt_hl_tick_rec_t *ticks, int32_t n_ticks, int32_t every, wt_hl_out_t *out)
{
    return run_recorded(params, rec, ticks, n_ticks, every, (1u << WT_CORNERS) - 1u, out);
}

int wt_hl_run_recorded_corners(const wt_params_t *params, const wt_hl_recording_t *rec,
                               const wt_hl_tick_rec_t *ticks, int32_t n_ticks, int32_t every, uint32_t corners,
                               wt_hl_out_t *out)
{
    if ((corners & ~((1u << WT_CORNERS) - 1u)) != 0u) { return -1; }
    return run_recorded(params, rec, ticks, n_ticks, every, corners, out);
}

size_t wt_hl_recording_size(void) { return sizeof(wt_hl_recording_t); }
size_t wt_hl_tick_rec_size(void) { return sizeof(wt_hl_tick_rec_t); }

typedef struct {
    wt_model_inputs_t *model_in;
    uint8_t *started_mask;
} inputs_sink_t;

static void record_inputs(const wt_app_t *app, int32_t k, void *ctx)
{
    inputs_sink_t *s = ctx;
    uint8_t mask = 0u;
    s->model_in[k] = app->model_in;
    for (int c = 0; c < WT_CORNERS; c++) {
        if (app->model.corner[c].started) { mask |= (uint8_t)(1u << c); }
    }
    s->started_mask[k] = mask;
}

int wt_hl_model_inputs(const wt_params_t *params, const int32_t *in, int32_t n_ticks,
                       wt_model_inputs_t *model_in, uint8_t *started_mask)
{
    inputs_sink_t sink = { model_in, started_mask };
    if (model_in == NULL || started_mask == NULL) { return -1; }
    return run(params, in, n_ticks, 0u, record_inputs, &sink);
}

int wt_hl_is_double(void)
{
#ifdef WT_REFERENCE_DOUBLE
    return 1;
#else
    return 0;
#endif
}

int wt_hl_in_cols(void) { return WT_HL_IN_COLS; }
const char *wt_hl_in_name(int col) { return (col >= 0 && col < WT_HL_IN_COLS) ? in_names[col] : NULL; }
int wt_hl_out_per_corner(void) { return WT_HL_OUT_PER_CORNER; }
const char *wt_hl_out_name(int col)
{
    return (col >= 0 && col < WT_HL_OUT_PER_CORNER) ? out_names[col] : NULL;
}
int wt_hl_out_q(int col) { return (col >= 0 && col < WT_HL_OUT_PER_CORNER) ? out_q[col] : -1; }
size_t wt_hl_params_size(void) { return sizeof(wt_params_t); }
