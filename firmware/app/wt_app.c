#include <stddef.h>
#include "wt_app.h"
#include "wt_can_scale.h"
#include "wt_crc.h"
#include "wt_inputs.h"
#include "wt_model.h"
#include "wt_port.h"
#include "wheeltherm_can.h"

/* Status values: the DBC's VAL_ tables, one table shared by every st* signal. */
#define ST_OK       ((uint8_t)WHEELTHERM_CAN_STATUS_ST_WHEEL_FL_OK_CHOICE)
#define ST_STALE    ((uint8_t)WHEELTHERM_CAN_STATUS_ST_WHEEL_FL_STALE_CHOICE)
#define ST_CLAMPED  ((uint8_t)WHEELTHERM_CAN_STATUS_ST_WHEEL_FL_CLAMPED_CHOICE)
#define ST_MISSING  ((uint8_t)WHEELTHERM_CAN_STATUS_ST_WHEEL_FL_MISSING_CHOICE)
#define MS_WAIT_TPMS ((uint8_t)WHEELTHERM_CAN_STATUS_MODEL_STATE_WAIT_TPMS_CHOICE)
#define MS_RUNNING   ((uint8_t)WHEELTHERM_CAN_STATUS_MODEL_STATE_RUNNING_CHOICE)
#define MS_DEGRADED  ((uint8_t)WHEELTHERM_CAN_STATUS_MODEL_STATE_DEGRADED_CHOICE)

#define TPMS_SENSOR_FAULT WHEELTHERM_CAN_TPMS_FL_TPMS_STATUS_FL_SENSOR_FAULT_CHOICE
#define TPMS_NO_SIGNAL    WHEELTHERM_CAN_TPMS_FL_TPMS_STATUS_FL_NO_SIGNAL_CHOICE

#define COUNTER_MAX 255u
#define ALIVE_MODULO 16u

/* output messages, for their alive counters */
enum { OUT_PRED_A = 0, OUT_PRED_B = WT_CORNERS, OUT_STATUS = 2 * WT_CORNERS, OUT_COUNT };

typedef struct {
    uint32_t last_ms;   /* time of the last valid frame */
    uint8_t received;   /* a valid frame has been seen */
    uint8_t fresh;      /* a valid frame arrived since the last tick */
} rx_t;

typedef struct {
    int32_t p_raw, t_raw;   /* last valid reading */
    uint8_t fault;          /* the latest frame reported SENSOR_FAULT or NO_SIGNAL */
    uint8_t clamped;        /* the last valid reading was out of range */
    uint8_t fallback;       /* corner started from the parameters */
} tpms_t;

static const uint32_t s_timeout_ms[WT_IN_COUNT] = {
    WT_APP_TIMEOUT_WHEEL_MS, WT_APP_TIMEOUT_WHEEL_MS, WT_APP_TIMEOUT_WHEEL_MS, WT_APP_TIMEOUT_WHEEL_MS,
    WT_APP_TIMEOUT_BRAKE_MS, WT_APP_TIMEOUT_BRAKE_MS,
    WT_APP_TIMEOUT_IMU_MS,
    WT_APP_TIMEOUT_THROTTLE_MS,
    WT_APP_TIMEOUT_TPMS_MS, WT_APP_TIMEOUT_TPMS_MS, WT_APP_TIMEOUT_TPMS_MS, WT_APP_TIMEOUT_TPMS_MS,
    WT_APP_TIMEOUT_ENV_MS,
    WT_APP_TIMEOUT_BLANKING_MS,
};

static const wt_params_t *s_params;
static wt_model_t s_model;
static wt_raw_inputs_t s_raw;           /* latest raw values received */
static rx_t s_rx[WT_IN_COUNT];
static tpms_t s_tpms[WT_CORNERS];
static uint32_t s_first_frame_ms;
static uint8_t s_have_first_frame;
static uint8_t s_alive[OUT_COUNT];
static uint8_t s_overrun_count;
static uint8_t s_clamp_count;

void wt_app_init(const wt_params_t *params)
{
    static const wt_raw_inputs_t zero_raw;
    static const rx_t zero_rx;
    static const tpms_t zero_tpms;
    int i;

    s_params = params;
    wt_model_init(&s_model, params);
    s_raw = zero_raw;
    for (i = 0; i < WT_IN_COUNT; i++) { s_rx[i] = zero_rx; }
    for (i = 0; i < WT_CORNERS; i++) { s_tpms[i] = zero_tpms; }
    for (i = 0; i < OUT_COUNT; i++) { s_alive[i] = 0u; }
    s_first_frame_ms = 0u;
    s_have_first_frame = 0u;
    s_overrun_count = 0u;
    s_clamp_count = 0u;
}

static uint8_t sat_add_u8(uint8_t count, uint32_t n)
{
    uint32_t sum = (uint32_t)count + n;
    /* n alone may be huge (a stalled port): compare before narrowing */
    return (n >= COUNTER_MAX || sum >= COUNTER_MAX) ? (uint8_t)COUNTER_MAX : (uint8_t)sum;
}

void wt_app_note_overrun(uint32_t missed_ticks)
{
    s_overrun_count = sat_add_u8(s_overrun_count, missed_ticks);
}

static void mark_rx(int first, int n, uint32_t now_ms)
{
    int i;
    for (i = first; i < first + n; i++) {
        s_rx[i].last_ms = now_ms;
        s_rx[i].received = 1u;
        s_rx[i].fresh = 1u;
    }
}

static void tpms_rx(int corner, int32_t p_raw, int32_t t_raw, uint8_t status, uint32_t now_ms)
{
    tpms_t *t = &s_tpms[corner];
    if ((status == TPMS_SENSOR_FAULT) || (status == TPMS_NO_SIGNAL)) {
        t->fault = 1u;
        return;
    }
    t->fault = 0u;
    t->p_raw = p_raw;
    t->t_raw = t_raw;
    mark_rx(WT_IN_TPMS_FL + corner, 1, now_ms);
}

/* The frame is one of ours only with exactly the DBC length: another car's
 * frame under the same identifier is not decoded as if it were. */
#define UNPACK(msg, MSG, m) ((len == WHEELTHERM_CAN_##MSG##_LENGTH) \
                             && (wheeltherm_can_##msg##_unpack(&(m), data, len) == 0))

void wt_app_on_frame(uint32_t id, const uint8_t *data, uint8_t len, uint32_t now_ms)
{
    if ((id & ~(uint32_t)0x7FFu) != 0u) {
        return;
    }
    switch (id) {
    case WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID: {
        struct wheeltherm_can_wheel_speeds_t m;
        if (!UNPACK(wheel_speeds, WHEEL_SPEEDS, m)) { return; }
        s_raw.n_wheel[WT_FL] = m.n_wheel_fl;
        s_raw.n_wheel[WT_FR] = m.n_wheel_fr;
        s_raw.n_wheel[WT_RL] = m.n_wheel_rl;
        s_raw.n_wheel[WT_RR] = m.n_wheel_rr;
        mark_rx(WT_IN_WHEEL_FL, WT_CORNERS, now_ms);
        break;
    }
    case WHEELTHERM_CAN_BRAKE_PRESSURE_FRAME_ID: {
        struct wheeltherm_can_brake_pressure_t m;
        if (!UNPACK(brake_pressure, BRAKE_PRESSURE, m)) { return; }
        s_raw.p_brake[0] = m.p_brake_f;
        s_raw.p_brake[1] = m.p_brake_r;
        mark_rx(WT_IN_BRAKE_F, WT_AXLES, now_ms);
        break;
    }
    case WHEELTHERM_CAN_IMU_FRAME_ID: {
        struct wheeltherm_can_imu_t m;
        if (!UNPACK(imu, IMU, m)) { return; }
        s_raw.a_long = m.a_long;
        s_raw.a_lat = m.a_lat;
        s_raw.yaw_rate = m.yaw_rate;
        mark_rx(WT_IN_IMU, 1, now_ms);
        break;
    }
    case WHEELTHERM_CAN_DRIVER_FRAME_ID: {
        struct wheeltherm_can_driver_t m;
        if (!UNPACK(driver, DRIVER, m)) { return; }
        s_raw.throttle = m.r_throttle;
        mark_rx(WT_IN_THROTTLE, 1, now_ms);
        break;
    }
    case WHEELTHERM_CAN_TPMS_FL_FRAME_ID: {
        struct wheeltherm_can_tpms_fl_t m;
        if (!UNPACK(tpms_fl, TPMS_FL, m)) { return; }
        tpms_rx(WT_FL, m.p_tyre_fl, m.t_tyre_gas_fl, m.tpms_status_fl, now_ms);
        break;
    }
    case WHEELTHERM_CAN_TPMS_FR_FRAME_ID: {
        struct wheeltherm_can_tpms_fr_t m;
        if (!UNPACK(tpms_fr, TPMS_FR, m)) { return; }
        tpms_rx(WT_FR, m.p_tyre_fr, m.t_tyre_gas_fr, m.tpms_status_fr, now_ms);
        break;
    }
    case WHEELTHERM_CAN_TPMS_RL_FRAME_ID: {
        struct wheeltherm_can_tpms_rl_t m;
        if (!UNPACK(tpms_rl, TPMS_RL, m)) { return; }
        tpms_rx(WT_RL, m.p_tyre_rl, m.t_tyre_gas_rl, m.tpms_status_rl, now_ms);
        break;
    }
    case WHEELTHERM_CAN_TPMS_RR_FRAME_ID: {
        struct wheeltherm_can_tpms_rr_t m;
        if (!UNPACK(tpms_rr, TPMS_RR, m)) { return; }
        tpms_rx(WT_RR, m.p_tyre_rr, m.t_tyre_gas_rr, m.tpms_status_rr, now_ms);
        break;
    }
    case WHEELTHERM_CAN_ENVIRONMENT_FRAME_ID: {
        struct wheeltherm_can_environment_t m;
        if (!UNPACK(environment, ENVIRONMENT, m)) { return; }
        s_raw.t_air = m.t_air;
        s_raw.t_track = m.t_track;
        mark_rx(WT_IN_ENV, 1, now_ms);
        break;
    }
    case WHEELTHERM_CAN_BLANKING_FRAME_ID: {
        struct wheeltherm_can_blanking_t m;
        if (!UNPACK(blanking, BLANKING, m)) { return; }
        s_raw.blanking[WT_FL] = m.blanking_fl;
        s_raw.blanking[WT_FR] = m.blanking_fr;
        s_raw.blanking[WT_RL] = m.blanking_rl;
        s_raw.blanking[WT_RR] = m.blanking_rr;
        mark_rx(WT_IN_BLANKING, 1, now_ms);
        break;
    }
    default:
        return;
    }
    if (!s_have_first_frame) {
        s_have_first_frame = 1u;
        s_first_frame_ms = now_ms;
    }
}

/* OK, STALE or MISSING from reception alone; CLAMPED is decided later. */
static uint8_t rx_status(int i, uint32_t now_ms)
{
    if (!s_rx[i].received) {
        return ST_MISSING;
    }
    if ((uint32_t)(now_ms - s_rx[i].last_ms) > s_timeout_ms[i]) {
        return ST_STALE;
    }
    return ST_OK;
}

static int32_t to_raw(wt_x_t x, int32_t num, int32_t den, int32_t off, int32_t lo, int32_t hi)
{
    int32_t r = wt_x_to_raw(x, num, den, off);
    if (r < lo) { return lo; }
    if (r > hi) { return hi; }
    return r;
}
#define TO_RAW(x, SIG) to_raw((x), WT_CAN_##SIG##_NUM, WT_CAN_##SIG##_DEN, WT_CAN_##SIG##_OFF, \
                              WT_CAN_##SIG##_RAW_MIN, WT_CAN_##SIG##_RAW_MAX)

static uint8_t next_alive(int out)
{
    uint8_t a = s_alive[out];
    s_alive[out] = (uint8_t)((a + 1u) % ALIVE_MODULO);
    return a;
}

static void send(uint32_t id, uint8_t *buf, uint8_t len)
{
    buf[0] = wt_crc8_e2e(buf, len, (uint8_t)(id & 0xFFu));
    (void)wt_port_send(id, buf, len);
}

/* The generated code has one struct and one pack function per message, so the
 * senders of one corner are stamped out per corner from one definition. */
#define DEFINE_PRED_SENDERS(cl, CU, CORNER)                                              \
    static void send_pred_a_##cl(const wt_corner_out_t *o)                               \
    {                                                                                    \
        struct wheeltherm_can_pred_a##cl##_t m;                                          \
        uint8_t buf[WHEELTHERM_CAN_PRED_A##CU##_LENGTH];                                 \
        (void)wheeltherm_can_pred_a##cl##_init(&m);                                      \
        m.alive_counter = next_alive(OUT_PRED_A + (CORNER));                             \
        m.t_liner_pred_##cl = (int16_t)TO_RAW(o->t_liner_k, TLINERPRED##CU);             \
        m.p_tyre_pred_##cl = (uint16_t)TO_RAW(o->p_gauge_kpa, PTYREPRED##CU);            \
        m.t_gas_pred_##cl = (int16_t)TO_RAW(o->t_gas_k, TGASPRED##CU);                   \
        if (wheeltherm_can_pred_a##cl##_pack(buf, &m, sizeof buf) < 0) { return; }       \
        send(WHEELTHERM_CAN_PRED_A##CU##_FRAME_ID, buf, (uint8_t)sizeof buf);            \
    }                                                                                    \
    static void send_pred_b_##cl(const wt_corner_out_t *o)                               \
    {                                                                                    \
        struct wheeltherm_can_pred_b##cl##_t m;                                          \
        uint8_t buf[WHEELTHERM_CAN_PRED_B##CU##_LENGTH];                                 \
        (void)wheeltherm_can_pred_b##cl##_init(&m);                                      \
        m.alive_counter = next_alive(OUT_PRED_B + (CORNER));                             \
        m.t_disc_pred_##cl = (int16_t)TO_RAW(o->t_disc_k, TDISCPRED##CU);                \
        m.t_rim_pred_##cl = (uint16_t)TO_RAW(o->t_rim_k, TRIMPRED##CU);                  \
        m.t_bulk_pred_##cl = (uint16_t)TO_RAW(o->t_bulk_k, TBULKPRED##CU);               \
        m.t_surf_pred_##cl = (uint16_t)TO_RAW(o->t_surf_k, TSURFPRED##CU);               \
        if (wheeltherm_can_pred_b##cl##_pack(buf, &m, sizeof buf) < 0) { return; }       \
        send(WHEELTHERM_CAN_PRED_B##CU##_FRAME_ID, buf, (uint8_t)sizeof buf);            \
    }

DEFINE_PRED_SENDERS(fl, FL, WT_FL)
DEFINE_PRED_SENDERS(fr, FR, WT_FR)
DEFINE_PRED_SENDERS(rl, RL, WT_RL)
DEFINE_PRED_SENDERS(rr, RR, WT_RR)

typedef void (*pred_sender_t)(const wt_corner_out_t *o);
static const pred_sender_t s_send_pred_a[WT_CORNERS] = {
    send_pred_a_fl, send_pred_a_fr, send_pred_a_rl, send_pred_a_rr
};
static const pred_sender_t s_send_pred_b[WT_CORNERS] = {
    send_pred_b_fl, send_pred_b_fr, send_pred_b_rl, send_pred_b_rr
};

static void send_status(const uint8_t st[WT_IN_COUNT], uint8_t model_state)
{
    struct wheeltherm_can_status_t m;
    uint8_t buf[WHEELTHERM_CAN_STATUS_LENGTH];
    (void)wheeltherm_can_status_init(&m);
    m.alive_counter = next_alive(OUT_STATUS);
    m.st_wheel_fl = st[WT_IN_WHEEL_FL];
    m.st_wheel_fr = st[WT_IN_WHEEL_FR];
    m.st_wheel_rl = st[WT_IN_WHEEL_RL];
    m.st_wheel_rr = st[WT_IN_WHEEL_RR];
    m.st_brake_f = st[WT_IN_BRAKE_F];
    m.st_brake_r = st[WT_IN_BRAKE_R];
    m.st_imu = st[WT_IN_IMU];
    m.st_throttle = st[WT_IN_THROTTLE];
    m.st_tpms_fl = st[WT_IN_TPMS_FL];
    m.st_tpms_fr = st[WT_IN_TPMS_FR];
    m.st_tpms_rl = st[WT_IN_TPMS_RL];
    m.st_tpms_rr = st[WT_IN_TPMS_RR];
    m.st_env = st[WT_IN_ENV];
    m.st_blanking = st[WT_IN_BLANKING];
    m.model_state = model_state;
    m.overrun_count = s_overrun_count;
    m.clamp_count = s_clamp_count;
    if (wheeltherm_can_status_pack(buf, &m, sizeof buf) < 0) { return; }
    send(WHEELTHERM_CAN_STATUS_FRAME_ID, buf, (uint8_t)sizeof buf);
}

static unsigned popcount(uint32_t v)
{
    unsigned n = 0u;
    while (v != 0u) { v &= v - 1u; n++; }
    return n;
}

/* Start corners on their first valid reading, or from the parameters once the
 * wait is over.  Returns the clamp bits of the TPMS readings that arrived. */
static uint32_t start_corners(uint32_t now_ms, wt_x_t t_air_k)
{
    uint32_t clamped_fresh = 0u;
    int c;
    for (c = 0; c < WT_CORNERS; c++) {
        tpms_t *t = &s_tpms[c];
        const int id = WT_IN_TPMS_FL + c;
        if (s_rx[id].fresh) {
            wt_x_t p_kpa;
            wt_x_t t_gas_k;
            t->clamped = (uint8_t)(wt_tpms_to_model(t->p_raw, t->t_raw, &p_kpa, &t_gas_k) != 0);
            if (t->clamped) { clamped_fresh |= WT_IN_BIT(id); }
            if (!s_model.corner[c].started) {
                wt_model_start_corner(&s_model, c, t_gas_k, p_kpa, t_air_k);
            }
        }
        if (!s_model.corner[c].started && s_have_first_frame
            && ((uint32_t)(now_ms - s_first_frame_ms) >= WT_APP_TPMS_WAIT_MS)) {
            wt_model_start_corner(&s_model, c, s_params->t_cold_k[0], s_params->p_cold_kpa[0], t_air_k);
            t->fallback = 1u;
        }
    }
    return clamped_fresh;
}

static uint8_t model_state(const uint8_t st[WT_IN_COUNT])
{
    static const int required[] = {
        WT_IN_WHEEL_FL, WT_IN_WHEEL_FR, WT_IN_WHEEL_RL, WT_IN_WHEEL_RR, WT_IN_BRAKE_F, WT_IN_BRAKE_R,
        WT_IN_TPMS_FL, WT_IN_TPMS_FR, WT_IN_TPMS_RL, WT_IN_TPMS_RR,
    };
    uint8_t degraded = 0u;
    size_t i;
    int c;
    for (c = 0; c < WT_CORNERS; c++) {
        if (!s_model.corner[c].started) { return MS_WAIT_TPMS; }
        if (s_tpms[c].fallback) { degraded = 1u; }
    }
    for (i = 0; i < sizeof required / sizeof required[0]; i++) {
        if ((st[required[i]] == ST_STALE) || (st[required[i]] == ST_MISSING)) { degraded = 1u; }
    }
    return degraded ? MS_DEGRADED : MS_RUNNING;
}

void wt_app_tick(uint32_t now_ms)
{
    wt_raw_inputs_t raw = s_raw;
    wt_model_inputs_t in;
    uint8_t st[WT_IN_COUNT];
    uint32_t clamped;
    uint32_t fresh = 0u;
    int i;

    for (i = 0; i < WT_IN_COUNT; i++) {
        st[i] = rx_status(i, now_ms);
        if (s_rx[i].fresh) { fresh |= WT_IN_BIT(i); }
    }
    for (i = 0; i < WT_CORNERS; i++) {
        if (s_tpms[i].fault && (st[WT_IN_TPMS_FL + i] == ST_OK)) { st[WT_IN_TPMS_FL + i] = ST_STALE; }
    }

    for (i = 0; i < WT_AXLES; i++) {
        if (st[WT_IN_BRAKE_F + i] != ST_OK) { raw.p_brake[i] = 0; }
    }
    raw.imu_valid = (uint8_t)(st[WT_IN_IMU] == ST_OK);
    if (st[WT_IN_THROTTLE] != ST_OK) { raw.throttle = 0; }

    clamped = wt_inputs_to_model(&raw, &in);
    if (st[WT_IN_ENV] == ST_MISSING) {
        in.t_air_k = s_params->t_cold_k[0];
        in.t_track_k = s_params->t_cold_k[0];
    }

    s_clamp_count = sat_add_u8(s_clamp_count, popcount((clamped | start_corners(now_ms, in.t_air_k)) & fresh));
    for (i = 0; i < WT_CORNERS; i++) {
        if (s_tpms[i].clamped) { clamped |= WT_IN_BIT(WT_IN_TPMS_FL + i); }
    }

    wt_model_step(&s_model, &in);

    for (i = 0; i < WT_IN_COUNT; i++) {
        if ((st[i] == ST_OK) && ((clamped & WT_IN_BIT(i)) != 0u)) { st[i] = ST_CLAMPED; }
        s_rx[i].fresh = 0u;
    }

    {
        wt_corner_out_t out[WT_CORNERS];
        int c;
        for (c = 0; c < WT_CORNERS; c++) {
            if (s_model.corner[c].started) { wt_model_output(&s_model, c, &out[c]); }
        }
        for (c = 0; c < WT_CORNERS; c++) {
            if (s_model.corner[c].started) { s_send_pred_a[c](&out[c]); }
        }
        for (c = 0; c < WT_CORNERS; c++) {
            if (s_model.corner[c].started) { s_send_pred_b[c](&out[c]); }
        }
    }
    send_status(st, model_state(st));
}
