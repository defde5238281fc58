/*
 * wt_app: the 100 Hz task seen from the bus.  The test plays the car with the
 * generated pack functions, records what the app sends through wt_port_send()
 * and reads it back with the generated unpack functions.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <string.h>
#include <cmocka.h>

#include "wheeltherm_can.h"
#include "wt_app.h"
#include "wt_can_scale.h"
#include "wt_crc.h"
#include "wt_port.h"
#include "wt_model.h"

enum { ST_OK = 0, ST_STALE = 1, ST_CLAMPED = 2, ST_MISSING = 3 };
enum { MS_WAIT_TPMS = 0, MS_RUNNING = 1, MS_DEGRADED = 2, MS_DEFAULT_PARAMS = 3 };

#define MAX_SENT 32
typedef struct {
    uint32_t id;
    uint8_t len;
    uint8_t data[8];
} sent_t;
static sent_t s_sent[MAX_SENT];
static int s_nsent;
/* the latest frame of each output message since setup (ids 0x200..0x210) */
#define OUT_ID0 WHEELTHERM_CAN_PRED_AFL_FRAME_ID
static sent_t s_last[WHEELTHERM_CAN_STATUS_FRAME_ID - OUT_ID0 + 1u];
static wt_app_t s_app;
static wt_port_rc_t s_port_rc = WT_PORT_OK;   /* what the port answers */

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    assert_null(port);
    assert_true(s_nsent < MAX_SENT);
    assert_true(len <= 8u);
    s_sent[s_nsent].id = id;
    s_sent[s_nsent].len = len;
    memcpy(s_sent[s_nsent].data, data, len);
    assert_in_range(id, OUT_ID0, WHEELTHERM_CAN_STATUS_FRAME_ID);
    s_last[id - OUT_ID0] = s_sent[s_nsent];
    s_nsent++;
    return s_port_rc;
}

static void tick(uint32_t now_ms)
{
    s_nsent = 0;
    wt_app_tick(&s_app, now_ms);
}

static const sent_t *find(uint32_t id)
{
    int i;
    for (i = 0; i < s_nsent; i++) {
        if (s_sent[i].id == id) { return &s_sent[i]; }
    }
    return NULL;
}

/* The Status of the last tick: the frame sent in it, or, in a tick whose
 * slot sends none (Status goes out every tenth), what the next one would
 * say (wt_app_status_now: the states of that tick, the events latched). */
static struct wheeltherm_can_status_t status(void)
{
    struct wheeltherm_can_status_t st;
    uint8_t now[8];
    const sent_t *f = find(WHEELTHERM_CAN_STATUS_FRAME_ID);
    if (f != NULL) {
        assert_int_equal(f->len, WHEELTHERM_CAN_STATUS_LENGTH);
        assert_int_equal(wheeltherm_can_status_unpack(&st, f->data, f->len), 0);
        return st;
    }
    assert_int_equal(wt_app_status_now(&s_app, now), 0);
    assert_int_equal(now[0], wt_crc8_e2e(now, 8, (uint8_t)(WHEELTHERM_CAN_STATUS_FRAME_ID & 0xFFu)));
    assert_int_equal(wheeltherm_can_status_unpack(&st, now, sizeof now), 0);
    return st;
}

/* The latest prediction frame of FL sent (PredA every 100 ms, PredB every 50). */
static const sent_t *last(uint32_t id)
{
    const sent_t *f = &s_last[id - OUT_ID0];
    assert_int_equal(f->id, id);
    return f;
}

static struct wheeltherm_can_pred_afl_t pred_a_fl(void)
{
    struct wheeltherm_can_pred_afl_t m;
    const sent_t *f = last(WHEELTHERM_CAN_PRED_AFL_FRAME_ID);
    assert_int_equal(wheeltherm_can_pred_afl_unpack(&m, f->data, f->len), 0);
    return m;
}

static struct wheeltherm_can_pred_bfl_t pred_b_fl(void)
{
    struct wheeltherm_can_pred_bfl_t m;
    const sent_t *f = last(WHEELTHERM_CAN_PRED_BFL_FRAME_ID);
    assert_int_equal(wheeltherm_can_pred_bfl_unpack(&m, f->data, f->len), 0);
    return m;
}

/* Ticks on every 10 ms from *t_ms until message id is sent (at most one
 * Status cycle, 100 ms): the schedule sends each message in its own slot. */
static void tick_until_sent(uint32_t *t_ms, uint32_t id)
{
    int n;
    for (n = 0; n < 10; n++) {
        *t_ms += 10u;
        tick(*t_ms);
        if (find(id) != NULL) { return; }
    }
    fail_msg("0x%x not sent within 100 ms", (unsigned)id);
}

/* --- the car ------------------------------------------------------------------ */

static void car_wheels(uint16_t raw, uint32_t now_ms)
{
    struct wheeltherm_can_wheel_speeds_t m = { raw, raw, raw, raw };
    uint8_t buf[WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH];
    assert_int_equal(wheeltherm_can_wheel_speeds_pack(buf, &m, sizeof buf), sizeof buf);
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, buf, sizeof buf, now_ms);
}

static void car_brake(uint16_t raw_f, uint16_t raw_r, uint32_t now_ms)
{
    struct wheeltherm_can_brake_pressure_t m = { raw_f, raw_r };
    uint8_t buf[WHEELTHERM_CAN_BRAKE_PRESSURE_LENGTH];
    assert_int_equal(wheeltherm_can_brake_pressure_pack(buf, &m, sizeof buf), sizeof buf);
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_BRAKE_PRESSURE_FRAME_ID, buf, sizeof buf, now_ms);
}

static void car_imu(int16_t a_long, int16_t a_lat, int16_t yaw, uint32_t now_ms)
{
    struct wheeltherm_can_imu_t m = { a_long, a_lat, yaw };
    uint8_t buf[WHEELTHERM_CAN_IMU_LENGTH];
    assert_int_equal(wheeltherm_can_imu_pack(buf, &m, sizeof buf), sizeof buf);
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_IMU_FRAME_ID, buf, sizeof buf, now_ms);
}

static void car_throttle(uint16_t raw, uint32_t now_ms)
{
    struct wheeltherm_can_driver_t m = { raw };
    uint8_t buf[WHEELTHERM_CAN_DRIVER_LENGTH];
    assert_int_equal(wheeltherm_can_driver_pack(buf, &m, sizeof buf), sizeof buf);
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_DRIVER_FRAME_ID, buf, sizeof buf, now_ms);
}

/* The four TPMS frames share one layout: pack FL's and send it under each id. */
static void car_tpms(int corner, uint16_t p_raw, int16_t t_raw, uint8_t sensor_status, uint32_t now_ms)
{
    static const uint32_t ids[4] = {
        WHEELTHERM_CAN_TPMS_FL_FRAME_ID, WHEELTHERM_CAN_TPMS_FR_FRAME_ID,
        WHEELTHERM_CAN_TPMS_RL_FRAME_ID, WHEELTHERM_CAN_TPMS_RR_FRAME_ID,
    };
    struct wheeltherm_can_tpms_fl_t m = { p_raw, t_raw, sensor_status };
    uint8_t buf[WHEELTHERM_CAN_TPMS_FL_LENGTH];
    assert_int_equal(wheeltherm_can_tpms_fl_pack(buf, &m, sizeof buf), sizeof buf);
    wt_app_on_frame(&s_app, ids[corner], buf, sizeof buf, now_ms);
}

static void car_env(int16_t t_air_raw, int16_t t_track_raw, uint32_t now_ms)
{
    struct wheeltherm_can_environment_t m = { t_air_raw, t_track_raw };
    uint8_t buf[WHEELTHERM_CAN_ENVIRONMENT_LENGTH];
    assert_int_equal(wheeltherm_can_environment_pack(buf, &m, sizeof buf), sizeof buf);
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_ENVIRONMENT_FRAME_ID, buf, sizeof buf, now_ms);
}

static void car_blanking(uint8_t raw, uint32_t now_ms)
{
    struct wheeltherm_can_blanking_t m = { raw, raw, raw, raw };
    uint8_t buf[WHEELTHERM_CAN_BLANKING_LENGTH];
    assert_int_equal(wheeltherm_can_blanking_pack(buf, &m, sizeof buf), sizeof buf);
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_BLANKING_FRAME_ID, buf, sizeof buf, now_ms);
}

#define TPMS_P_RAW 1600     /* 1.6 bar gauge */
#define TPMS_T_RAW 250      /* 25.0 degC */
#define AIR_T_RAW 180       /* 18.0 degC */

static void car_all_tpms(uint32_t now_ms)
{
    int c;
    for (c = 0; c < 4; c++) { car_tpms(c, TPMS_P_RAW, TPMS_T_RAW, 0u, now_ms); }
}

/* Every 100 Hz input (wheel speeds at 100 rad/s, brake off). */
static void car_fast(uint32_t now_ms)
{
    car_wheels(10000, now_ms);
    car_brake(0, 0, now_ms);
    car_imu(0, 0, 0, now_ms);
    car_throttle(0, now_ms);
}

static void car_all(uint32_t now_ms)
{
    car_fast(now_ms);
    car_all_tpms(now_ms);
    car_env(AIR_T_RAW, 250, now_ms);
    car_blanking(0, now_ms);
}

static int setup(void **state)
{
    (void)state;
    wt_app_init(&s_app, &wt_params_default, NULL);
    s_nsent = 0;
    memset(s_last, 0, sizeof s_last);
    s_port_rc = WT_PORT_OK;
    return 0;
}

/* --- tests ------------------------------------------------------------------ */

static void test_nothing_received_all_missing(void **state)
{
    struct wheeltherm_can_status_t st;
    (void)state;
    tick(0);
    assert_int_equal(s_nsent, 1);       /* no corner started: the Status frame only */
    st = status();
    assert_int_equal(st.st_wheel_fl, ST_MISSING);
    assert_int_equal(st.st_wheel_rr, ST_MISSING);
    assert_int_equal(st.st_brake_f, ST_MISSING);
    assert_int_equal(st.st_imu, ST_MISSING);
    assert_int_equal(st.st_throttle, ST_MISSING);
    assert_int_equal(st.st_tpms_fl, ST_MISSING);
    assert_int_equal(st.st_env, ST_MISSING);
    assert_int_equal(st.st_blanking, ST_MISSING);
    assert_int_equal(st.model_state, MS_WAIT_TPMS);
    assert_int_equal(st.overrun_count, 0);
    assert_int_equal(st.clamp_count, 0);
}

/* Each input frame is decoded and routed: its status goes MISSING -> OK. */
static void test_each_input_decoded(void **state)
{
    struct wheeltherm_can_status_t st;
    (void)state;
    tick(0);
    car_wheels(10000, 0);
    tick(10);
    st = status();
    assert_int_equal(st.st_wheel_fl, ST_OK);
    assert_int_equal(st.st_wheel_fr, ST_OK);
    assert_int_equal(st.st_wheel_rl, ST_OK);
    assert_int_equal(st.st_wheel_rr, ST_OK);
    assert_int_equal(st.st_brake_f, ST_MISSING);
    car_brake(100, 100, 10);
    tick(20);
    st = status();
    assert_int_equal(st.st_brake_f, ST_OK);
    assert_int_equal(st.st_brake_r, ST_OK);
    assert_int_equal(st.st_imu, ST_MISSING);
    car_imu(100, -100, 10, 20);
    car_throttle(1000, 20);
    car_env(AIR_T_RAW, 300, 20);
    car_blanking(50, 20);
    tick(30);
    st = status();
    assert_int_equal(st.st_imu, ST_OK);
    assert_int_equal(st.st_throttle, ST_OK);
    assert_int_equal(st.st_env, ST_OK);
    assert_int_equal(st.st_blanking, ST_OK);
    assert_int_equal(st.st_tpms_fr, ST_MISSING);
    car_tpms(1, TPMS_P_RAW, TPMS_T_RAW, 0u, 30);
    tick(40);
    st = status();
    assert_int_equal(st.st_tpms_fl, ST_MISSING);
    assert_int_equal(st.st_tpms_fr, ST_OK);
    assert_int_equal(st.model_state, MS_WAIT_TPMS);
    /* FR started: its two prediction frames come in their slots, no other
     * corner's (one Status cycle: slots 5..14) */
    {
        uint32_t t, seen = 0u;
        int i;
        for (t = 50; t < 150; t += 10) {
            tick(t);
            for (i = 0; i < s_nsent; i++) { seen |= 1u << (s_sent[i].id - OUT_ID0); }
        }
        assert_int_equal(seen, (1u << (WHEELTHERM_CAN_PRED_AFR_FRAME_ID - OUT_ID0))
                                   | (1u << (WHEELTHERM_CAN_PRED_BFR_FRAME_ID - OUT_ID0))
                                   | (1u << (WHEELTHERM_CAN_STATUS_FRAME_ID - OUT_ID0)));
    }
}

/* A frame of the wrong length or with an extended id is not ours. */
static void test_foreign_frames_ignored(void **state)
{
    const uint8_t three[3] = { 0xFF, 0x00, 0x15 };  /* a Civic's 0x112 */
    const uint8_t eight[8] = { 0 };
    (void)state;
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_TPMS_RL_FRAME_ID, three, sizeof three, 0);
    wt_app_on_frame(&s_app, 0x80000000u | WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, eight, sizeof eight, 0);
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, eight, 7, 0);
    tick(10);
    assert_int_equal(status().st_tpms_rl, ST_MISSING);
    assert_int_equal(status().st_wheel_fl, ST_MISSING);
    /* nor do they start the TPMS wait: no fallback start 5 s later */
    tick(6000);
    assert_int_equal(s_nsent, 1);
}

static void test_all_ok_running(void **state)
{
    struct wheeltherm_can_status_t st;
    struct wheeltherm_can_pred_afl_t a;
    struct wheeltherm_can_pred_bfl_t b;
    int i;
    uint32_t t;
    (void)state;
    tick(0);
    car_all(0);
    /* slots 1..10: every message of every started corner, Status last (slot 10) */
    for (t = 10, i = 0; t <= 100; t += 10) {
        tick(t);
        i += s_nsent;
    }
    assert_int_equal(i, 13);   /* PredA x4, PredB x4 twice (50 ms), Status */
    assert_non_null(find(WHEELTHERM_CAN_STATUS_FRAME_ID));
    st = status();
    assert_int_equal(st.model_state, MS_RUNNING);
    assert_int_equal(st.st_tpms_rr, ST_OK);
    /* the corner starts soaked at the TPMS reading, the disc at the air */
    a = pred_a_fl();
    b = pred_b_fl();
    assert_in_range(a.t_gas_pred_fl, TPMS_T_RAW * 10 - 2, TPMS_T_RAW * 10 + 2);      /* 0.01 degC */
    assert_in_range(a.p_tyre_pred_fl, TPMS_P_RAW * 10 - 5, TPMS_P_RAW * 10 + 5);     /* 0.0001 bar */
    assert_in_range(b.t_disc_pred_fl, AIR_T_RAW - 1, AIR_T_RAW + 1);                /* 0.1 degC */
    assert_in_range(b.t_rim_pred_fl, TPMS_T_RAW + 500 - 1, TPMS_T_RAW + 500 + 1);   /* 0.1 degC - 50 */
}

static void test_timeouts_make_inputs_stale(void **state)
{
    struct wheeltherm_can_status_t st;
    (void)state;
    tick(0);
    car_all(0);
    tick(100);          /* exactly the timeout: still OK */
    st = status();
    assert_int_equal(st.st_wheel_fl, ST_OK);
    assert_int_equal(st.st_brake_r, ST_OK);
    assert_int_equal(st.st_imu, ST_OK);
    assert_int_equal(st.st_throttle, ST_OK);
    assert_int_equal(st.model_state, MS_RUNNING);
    tick(110);
    st = status();
    assert_int_equal(st.st_wheel_fl, ST_STALE);
    assert_int_equal(st.st_wheel_rr, ST_STALE);
    assert_int_equal(st.st_brake_f, ST_STALE);
    assert_int_equal(st.st_brake_r, ST_STALE);
    assert_int_equal(st.st_imu, ST_STALE);
    assert_int_equal(st.st_throttle, ST_STALE);
    assert_int_equal(st.st_tpms_fl, ST_OK);
    assert_int_equal(st.st_env, ST_OK);
    assert_int_equal(st.model_state, MS_DEGRADED);
    tick(3000);
    assert_int_equal(status().st_tpms_fl, ST_OK);
    tick(3010);
    st = status();
    assert_int_equal(st.st_tpms_fl, ST_STALE);
    assert_int_equal(st.st_tpms_rr, ST_STALE);
    assert_int_equal(st.st_env, ST_OK);
    assert_int_equal(st.st_blanking, ST_OK);
    tick(5010);
    st = status();
    assert_int_equal(st.st_env, ST_STALE);
    assert_int_equal(st.st_blanking, ST_STALE);
    /* a fresh frame makes its input OK again */
    car_fast(5010);
    car_all_tpms(5010);
    tick(5020);
    st = status();
    assert_int_equal(st.st_wheel_fl, ST_OK);
    assert_int_equal(st.st_tpms_fl, ST_OK);
    assert_int_equal(st.st_env, ST_STALE);
    assert_int_equal(st.model_state, MS_RUNNING);
}

/* Disc temperature (0.1 degC) of FL after a tick. */
static int32_t disc_fl(void) { return pred_b_fl().t_disc_pred_fl; }

/* Stale brake pressure is taken as 0 bar: the disc stops heating. */
static void test_stale_brake_makes_no_heat(void **state)
{
    uint32_t t;
    int32_t d0, d1, d2;
    (void)state;
    tick(0);
    car_all(0);
    for (t = 10; t <= 2000; t += 10) {
        car_wheels(10000, t - 10);
        car_brake(10000, 10000, t - 10);      /* 100 bar */
        tick(t);
    }
    d0 = disc_fl();
    for (; t <= 4000; t += 10) {
        car_wheels(10000, t - 10);
        car_brake(10000, 10000, t - 10);
        tick(t);
    }
    d1 = disc_fl();
    assert_true(d1 > d0 + 10);                /* heating: more than 1 degC in 2 s */
    for (; t <= 6000; t += 10) {
        car_wheels(10000, t - 10);            /* brake frames stop */
        tick(t);
    }
    d2 = disc_fl();
    assert_int_equal(status().st_brake_f, ST_STALE);
    assert_true(d2 <= d1);                    /* no heat without fresh pressure */
}

/* Stale wheel speeds are not held beyond their timeout: with all four lost
 * the model gets 0 rad/s, so braking makes no heat and the tread gets no
 * rolling loss (a held speed would invent energy). */
static void test_stale_wheels_make_no_heat(void **state)
{
    uint32_t t;
    int32_t d0, d1;
    (void)state;
    tick(0);
    car_all(0);
    for (t = 10; t <= 1000; t += 10) {
        car_wheels(10000, t - 10);
        car_brake(10000, 10000, t - 10);
        tick(t);
    }
    assert_true(s_app.model_in.omega_rad_s[WT_FL] == WT_X_INT(100));
    for (; t <= 2000; t += 10) {
        car_brake(10000, 10000, t - 10);      /* wheel frames stop */
        tick(t);
    }
    d0 = disc_fl();
    assert_int_equal(status().st_wheel_fl, ST_STALE);
    assert_int_equal(status().model_state, MS_DEGRADED);
    assert_true(s_app.model_in.omega_rad_s[WT_FL] == WT_X_INT(0));
    assert_true(s_app.model_in.omega_rad_s[WT_RR] == WT_X_INT(0));
    for (; t <= 4000; t += 10) {
        car_brake(10000, 10000, t - 10);
        tick(t);
    }
    d1 = disc_fl();
    assert_true(d1 <= d0);
}

/* Missing environment: the corners start with air at t_cold_k of the parameters. */
static void test_missing_environment_uses_t_cold(void **state)
{
    struct wheeltherm_can_pred_bfl_t b;
    int32_t expect;
    (void)state;
    tick(0);
    car_fast(0);
    car_all_tpms(0);
    car_blanking(0, 0);
    tick(10);
    assert_int_equal(status().st_env, ST_MISSING);
    b = pred_b_fl();
    expect = wt_x_to_raw(wt_params_default.t_cold_k[0], WT_CAN_TDISCPREDFL_NUM, WT_CAN_TDISCPREDFL_DEN,
                         WT_CAN_TDISCPREDFL_OFF);
    assert_in_range(b.t_disc_pred_fl, expect - 1, expect + 1);
    assert_true(expect != AIR_T_RAW);
}

static void test_clamped_inputs_flagged_and_counted(void **state)
{
    struct wheeltherm_can_status_t st;
    (void)state;
    tick(0);
    car_all(0);
    car_wheels(50000, 0);                     /* 500 rad/s > 400 */
    car_imu(-31000, 0, 0, 0);                 /* -31 m/s^2 < -30 */
    tick(10);
    st = status();
    assert_int_equal(st.st_wheel_fl, ST_CLAMPED);
    assert_int_equal(st.st_wheel_rr, ST_CLAMPED);
    assert_int_equal(st.st_imu, ST_CLAMPED);
    assert_int_equal(st.st_brake_f, ST_OK);
    assert_int_equal(st.clamp_count, 5);      /* four wheel values and the IMU */
    tick(20);                                 /* the same values, no new frame */
    st = status();
    assert_int_equal(st.st_wheel_fl, ST_CLAMPED);
    assert_int_equal(st.clamp_count, 5);
    car_wheels(10000, 20);
    car_imu(0, 0, 0, 20);
    tick(30);
    st = status();
    assert_int_equal(st.st_wheel_fl, ST_OK);
    assert_int_equal(st.st_imu, ST_OK);
    assert_int_equal(st.clamp_count, 5);
    /* stale wins over clamped */
    car_wheels(50000, 30);
    tick(200);
    assert_int_equal(status().st_wheel_fl, ST_STALE);
}

static void test_clamped_tpms_used_clamped(void **state)
{
    struct wheeltherm_can_status_t st;
    struct wheeltherm_can_pred_afl_t a;
    uint32_t t;
    (void)state;
    tick(0);
    car_all(0);
    car_tpms(0, 6500, TPMS_T_RAW, 0u, 0);     /* 6.5 bar > 6 */
    tick(10);
    st = status();
    assert_int_equal(st.st_tpms_fl, ST_CLAMPED);
    assert_int_equal(st.st_tpms_fr, ST_OK);
    assert_int_equal(st.clamp_count, 1);
    t = 10;
    tick_until_sent(&t, WHEELTHERM_CAN_PRED_AFL_FRAME_ID);
    a = pred_a_fl();
    assert_in_range(a.p_tyre_pred_fl, 60000 - 5, 60000 + 5);   /* 6 bar, in 0.0001 bar */
}

/* ClampCount is free-running modulo 256; the total is kept in full. */
static void test_clamp_count_wraps_not_saturates(void **state)
{
    uint32_t t;
    (void)state;
    tick(0);
    car_all(0);
    for (t = 10; t <= 1000; t += 10) {
        car_wheels(50000, t - 10);            /* 4 clamped values per frame */
        tick(t);
    }
    assert_int_equal(s_app.count.clamps, 400u);
    assert_int_equal(status().clamp_count, 400 % 256);
}

static void test_tpms_fault_is_not_valid(void **state)
{
    struct wheeltherm_can_status_t st;
    (void)state;
    tick(0);
    car_fast(0);
    car_env(AIR_T_RAW, 250, 0);
    car_blanking(0, 0);
    car_tpms(3, TPMS_P_RAW, TPMS_T_RAW, 0u, 0);
    car_tpms(0, TPMS_P_RAW, TPMS_T_RAW, WHEELTHERM_CAN_TPMS_FL_TPMS_STATUS_FL_SENSOR_FAULT_CHOICE, 0);
    car_tpms(1, TPMS_P_RAW, TPMS_T_RAW, WHEELTHERM_CAN_TPMS_FL_TPMS_STATUS_FL_LOW_BATTERY_CHOICE, 0);
    car_tpms(2, TPMS_P_RAW, TPMS_T_RAW, WHEELTHERM_CAN_TPMS_FL_TPMS_STATUS_FL_NO_SIGNAL_CHOICE, 0);
    tick(10);
    st = status();
    /* FL and RL never had a valid reading; FR's low battery still reads fine */
    assert_int_equal(st.st_tpms_fl, ST_MISSING);
    assert_int_equal(st.st_tpms_fr, ST_OK);
    assert_int_equal(st.st_tpms_rl, ST_MISSING);
    assert_int_equal(st.st_tpms_rr, ST_OK);
    assert_int_equal(st.model_state, MS_WAIT_TPMS);
    assert_false(s_app.model.corner[WT_FL].started);
    assert_true(s_app.model.corner[WT_FR].started);
    assert_false(s_app.model.corner[WT_RL].started);
    car_tpms(0, TPMS_P_RAW, TPMS_T_RAW, 0u, 10);
    car_tpms(2, TPMS_P_RAW, TPMS_T_RAW, 0u, 10);
    tick(20);
    st = status();
    assert_int_equal(st.st_tpms_fl, ST_OK);
    assert_int_equal(st.model_state, MS_RUNNING);
    /* a fault after valid readings: STALE at once, the model degraded */
    car_fast(20);
    car_tpms(3, TPMS_P_RAW, TPMS_T_RAW, WHEELTHERM_CAN_TPMS_FL_TPMS_STATUS_FL_SENSOR_FAULT_CHOICE, 20);
    tick(30);
    st = status();
    assert_int_equal(st.st_tpms_rr, ST_STALE);
    assert_int_equal(st.model_state, MS_DEGRADED);
    car_fast(30);
    car_tpms(3, TPMS_P_RAW, TPMS_T_RAW, 0u, 30);
    tick(40);
    assert_int_equal(status().st_tpms_rr, ST_OK);
    assert_int_equal(status().model_state, MS_DEGRADED);   /* latched: no Status since the fault */
    assert_int_equal(s_app.model_state, MS_RUNNING);       /* this tick's */
}

/* No valid TPMS 5 s after the first input frame: start from the parameters, DEGRADED. */
static void test_corner_fallback_start_degraded(void **state)
{
    struct wheeltherm_can_pred_afl_t a;
    uint32_t t;
    int32_t expect_p, expect_t;
    int c;
    (void)state;
    tick(0);
    car_fast(1000);                           /* the first input frame: t = 1000 ms */
    car_env(AIR_T_RAW, 250, 1000);
    for (c = 1; c < 4; c++) { car_tpms(c, TPMS_P_RAW, TPMS_T_RAW, 0u, 1000); }
    for (t = 1010; t < 6000; t += 10) {
        car_fast(t - 10);
        tick(t);
        assert_null(find(WHEELTHERM_CAN_PRED_AFL_FRAME_ID));
        assert_int_equal(status().model_state, MS_WAIT_TPMS);
    }
    car_fast(5990);
    tick(6000);
    assert_non_null(find(WHEELTHERM_CAN_STATUS_FRAME_ID));   /* slot 600 */
    assert_int_equal(status().model_state, MS_DEGRADED);
    assert_int_equal(status().st_tpms_fl, ST_MISSING);
    t = 6000;
    car_fast(t);
    tick_until_sent(&t, WHEELTHERM_CAN_PRED_AFL_FRAME_ID);
    a = pred_a_fl();
    expect_p = wt_x_to_raw(wt_params_default.p_cold_kpa[0], WT_CAN_PTYREPREDFL_NUM, WT_CAN_PTYREPREDFL_DEN,
                           WT_CAN_PTYREPREDFL_OFF);
    expect_t = wt_x_to_raw(wt_params_default.t_cold_k[0], WT_CAN_TGASPREDFL_NUM, WT_CAN_TGASPREDFL_DEN,
                           WT_CAN_TGASPREDFL_OFF);
    assert_in_range(a.p_tyre_pred_fl, expect_p - 5, expect_p + 5);
    assert_in_range(a.t_gas_pred_fl, expect_t - 2, expect_t + 2);
    /* a late valid reading does not undo the fallback */
    car_fast(t);
    car_all_tpms(t);
    tick(t + 10u);
    assert_int_equal(status().st_tpms_fl, ST_OK);
    assert_int_equal(s_app.model_state, MS_DEGRADED);
}

/* Gas pressure below atmospheric must pack as 0 bar gauge, not wrap to 6.5 bar. */
static void test_outputs_clamped_before_packing(void **state)
{
    struct wheeltherm_can_pred_afl_t a;
    uint32_t t;
    int c;
    (void)state;
    tick(0);
    car_all(0);
    car_env(-400, -400, 0);                   /* -40 degC air and track */
    for (c = 0; c < 4; c++) { car_tpms(c, 0, 2000, 0u, 0); }   /* 0 bar gauge at 200 degC */
    t = 0;
    tick_until_sent(&t, WHEELTHERM_CAN_PRED_AFL_FRAME_ID);
    a = pred_a_fl();
    assert_in_range(a.t_gas_pred_fl, 20000 - 2, 20000 + 2);
    for (t += 10u; t <= 10000; t += 10) {
        car_fast(t - 10);
        tick(t);
    }
    a = pred_a_fl();
    /* the gas has cooled by more than 0.05 K, so p_gauge < -0.01 kPa: raw < -1 before clamping */
    assert_true(a.t_gas_pred_fl < 20000 - 5);
    assert_int_equal(a.p_tyre_pred_fl, 0);
    /* held at the DBC's lower edge: Bounded, an estimate (the last PredA FL
     * went out at 9950 ms, the Status of 10000 ms reports it) */
    assert_non_null(find(WHEELTHERM_CAN_STATUS_FRAME_ID));
    assert_int_equal(status().bounded, 1);
    assert_int_equal(status().model_state, MS_DEGRADED);
    /* the DBC clamp is decided when a PredA frame is packed (slots 5..8):
     * Bounded in those ticks only; the Status of slot 0, a tick without
     * one, reports it latched */
    for (t = 10010; t <= 10100; t += 10) {
        const uint32_t slot = (t / 10u) % 10u;
        car_fast(t - 10);
        tick(t);
        assert_int_equal(s_app.bounded, (slot >= 5u && slot <= 8u) ? 1 : 0);
    }
    assert_non_null(find(WHEELTHERM_CAN_STATUS_FRAME_ID));
    assert_int_equal(s_app.bounded, 0);
    assert_int_equal(status().bounded, 1);
    assert_int_equal(status().model_state, MS_DEGRADED);
}

static void test_alive_counters(void **state)
{
    struct wheeltherm_can_status_t st;
    uint32_t t;
    int n;
    unsigned frames[WHEELTHERM_CAN_STATUS_FRAME_ID - OUT_ID0 + 1u] = { 0 };
    int i;
    (void)state;
    /* no corner started: a Status every tenth tick, counting 0, 1, .. 15, 0 */
    for (n = 0; n < 200; n++) {
        tick((uint32_t)n * 10u);
        assert_int_equal(s_nsent, (n % 10 == 0) ? 1 : 0);
        if (n % 10 == 0) {
            st = status();
            assert_int_equal(st.alive_counter, (n / 10) % 16);
        }
    }
    /* each message counts its own frames, from 0, past the wrap (PredB 40
     * frames in 2 s, PredA and Status 20) */
    car_all(1990);
    for (n = 0; n < 200; n++) {
        t = 2000u + (uint32_t)n * 10u;
        tick(t);
        car_fast(t);
        for (i = 0; i < s_nsent; i++) {
            const unsigned k = s_sent[i].id - OUT_ID0;
            const unsigned want = (k == WHEELTHERM_CAN_STATUS_FRAME_ID - OUT_ID0) ? frames[k] + 20u : frames[k];
            assert_int_equal((s_sent[i].data[1] & 0x0Fu), want % 16u);
            frames[k]++;
        }
    }
    assert_int_equal(frames[WHEELTHERM_CAN_PRED_BFL_FRAME_ID - OUT_ID0], 40);
    assert_int_equal(frames[WHEELTHERM_CAN_PRED_ARR_FRAME_ID - OUT_ID0], 20);
    assert_int_equal(frames[WHEELTHERM_CAN_STATUS_FRAME_ID - OUT_ID0], 20);
    assert_int_equal(pred_b_fl().alive_counter, 39 % 16);
    assert_int_equal(pred_a_fl().alive_counter, 19 % 16);
}

static void test_every_frame_carries_its_crc(void **state)
{
    int i;
    uint32_t t;
    int n = 0;
    (void)state;
    tick(0);
    car_all(0);
    for (t = 10; t <= 100; t += 10) {   /* one cycle: every message of every corner */
        tick(t);
        for (i = 0; i < s_nsent; i++, n++) {
            assert_int_equal(s_sent[i].len, 8);
            assert_int_equal(s_sent[i].data[0], wt_crc8_e2e(s_sent[i].data, 8, (uint8_t)(s_sent[i].id & 0xFFu)));
        }
    }
    assert_int_equal(n, 13);
}

/* The send schedule (wt_app.h): each output message at its DBC cycle time,
 * in the slots s = k (mod its period), k its place in the order Status,
 * PredB FL..RR, PredA FL..RR; never more than WT_APP_FRAMES_PER_SLOT_MAX a
 * tick, in identifier order; a late tick sends what fell due in its gap,
 * each message once. */
static void test_send_schedule(void **state)
{
    static const uint32_t ids[WT_APP_OUTPUTS] = {
        WHEELTHERM_CAN_STATUS_FRAME_ID,
        WHEELTHERM_CAN_PRED_BFL_FRAME_ID, WHEELTHERM_CAN_PRED_BFR_FRAME_ID,
        WHEELTHERM_CAN_PRED_BRL_FRAME_ID, WHEELTHERM_CAN_PRED_BRR_FRAME_ID,
        WHEELTHERM_CAN_PRED_AFL_FRAME_ID, WHEELTHERM_CAN_PRED_AFR_FRAME_ID,
        WHEELTHERM_CAN_PRED_ARL_FRAME_ID, WHEELTHERM_CAN_PRED_ARR_FRAME_ID,
    };
    static const uint32_t cycle_ms[WT_APP_OUTPUTS] = {
        WHEELTHERM_CAN_STATUS_CYCLE_TIME_MS,
        WHEELTHERM_CAN_PRED_BFL_CYCLE_TIME_MS, WHEELTHERM_CAN_PRED_BFR_CYCLE_TIME_MS,
        WHEELTHERM_CAN_PRED_BRL_CYCLE_TIME_MS, WHEELTHERM_CAN_PRED_BRR_CYCLE_TIME_MS,
        WHEELTHERM_CAN_PRED_AFL_CYCLE_TIME_MS, WHEELTHERM_CAN_PRED_AFR_CYCLE_TIME_MS,
        WHEELTHERM_CAN_PRED_ARL_CYCLE_TIME_MS, WHEELTHERM_CAN_PRED_ARR_CYCLE_TIME_MS,
    };
    unsigned sent[WT_APP_OUTPUTS] = { 0 };
    uint32_t slot, seen;
    unsigned k;
    int i;
    (void)state;
    /* the cycle times this test was written for: PredB (the disc) 50 ms, the rest 100 */
    assert_int_equal(cycle_ms[0], 100);
    assert_int_equal(cycle_ms[1], 50);
    assert_int_equal(cycle_ms[5], 100);
    car_all(0);
    for (slot = 0; slot < 200; slot++) {   /* 2 s, every corner started in slot 0 */
        const uint32_t t = slot * (uint32_t)WT_DT_MS;
        car_fast(t);
        tick(t);
        assert_true(s_nsent <= (int)WT_APP_FRAMES_PER_SLOT_MAX);
        seen = 0u;
        for (i = 0; i < s_nsent; i++) {
            if (i > 0) { assert_true(s_sent[i].id > s_sent[i - 1].id); }
            for (k = 0; k < WT_APP_OUTPUTS; k++) {
                if (s_sent[i].id == ids[k]) { seen |= 1u << k; sent[k]++; }
            }
        }
        for (k = 0; k < WT_APP_OUTPUTS; k++) {
            const uint32_t period = cycle_ms[k] / (uint32_t)WT_DT_MS;
            assert_int_equal((seen >> k) & 1u, (slot % period == k % period) ? 1u : 0u);
        }
    }
    for (k = 0; k < WT_APP_OUTPUTS; k++) { assert_int_equal(sent[k], 2000u / cycle_ms[k]); }
    /* the ticks of 2000..2020 ms missed, the next at 2025 (rounded: slots
     * 200..203 in one call): Status (200), PredB FL (201), FR (202), RL
     * (203), once each; slot 204 then sends PredB RR */
    tick(2025);
    assert_int_equal(s_nsent, 4);
    assert_int_equal(s_sent[0].id, WHEELTHERM_CAN_PRED_BFL_FRAME_ID);
    assert_int_equal(s_sent[3].id, WHEELTHERM_CAN_STATUS_FRAME_ID);
    tick(2040);
    assert_int_equal(s_nsent, 1);
    assert_int_equal(s_sent[0].id, WHEELTHERM_CAN_PRED_BRR_FRAME_ID);
    /* a gap longer than every period: each message once */
    tick(2040 + 5000);
    assert_int_equal(s_nsent, (int)WT_APP_OUTPUTS);
    /* and the phase holds after it: slot 705 is PredA FL's, 706 PredA FR's
     * and PredB FL's */
    tick(7050);
    assert_int_equal(s_nsent, 1);
    assert_int_equal(s_sent[0].id, WHEELTHERM_CAN_PRED_AFL_FRAME_ID);
    tick(7060);
    assert_int_equal(s_nsent, 2);
    assert_int_equal(s_sent[0].id, WHEELTHERM_CAN_PRED_AFR_FRAME_ID);
    assert_int_equal(s_sent[1].id, WHEELTHERM_CAN_PRED_BFL_FRAME_ID);
}

/* A late tick integrates the time that passed (missed ticks lose no heat),
 * counts the ticks it caught up, and never more than WT_APP_CATCHUP_TICKS. */
static void test_late_ticks_caught_up_and_counted(void **state)
{
    (void)state;
    tick(0);
    assert_int_equal(s_app.count.steps, 1u);
    tick(40);                                 /* three ticks missed */
    assert_int_equal(s_app.count.steps, 5u);
    assert_int_equal(status().overrun_count, 3);
    tick(44);                                 /* early: nothing to integrate */
    assert_int_equal(s_app.count.steps, 5u);
    tick(50);
    assert_int_equal(s_app.count.steps, 6u);
    assert_int_equal(status().overrun_count, 3);
    tick(50u + 10u * 1000u);                  /* a 10 s stall: 1 s integrated, the rest counted */
    assert_int_equal(s_app.count.steps, 6u + WT_APP_CATCHUP_TICKS);
    assert_int_equal(s_app.count.lost_ticks, 1000u - WT_APP_CATCHUP_TICKS);
    assert_int_equal(s_app.count.overrun_ticks + s_app.count.lost_ticks, 3u + 999u);
    assert_int_equal(status().overrun_count, (3 + 999) % 256);
}

/* Timeouts compare clock differences: a wrap of the millisecond clock is harmless. */
static void test_clock_wrap(void **state)
{
    const uint32_t t0 = UINT32_MAX - 25u;
    (void)state;
    tick(t0);
    car_all(t0);
    tick(t0 + 50u);                           /* wraps to 24 */
    assert_int_equal(status().st_wheel_fl, ST_OK);
    tick(t0 + 110u);
    assert_int_equal(status().st_wheel_fl, ST_STALE);
}


/* --- one test per input and fault state: Status, ModelState and what the
 * model receives (s_app.model_in) ------------------------------------------ */

#define NA16 0xFFFFu
#define NA_S16 0x7FFF
#define NA8 0xFFu

/* Everything valid at 100 Hz (TPMS, environment, blanking every 100 ms)
 * from t_from to t_to, with the tick after each frame set. */
static void drive(uint32_t t_from, uint32_t t_to)
{
    uint32_t t;
    for (t = t_from; t < t_to; t += 10) {
        car_fast(t);
        if (t % 100u == 0u) {
            car_all_tpms(t);
            car_env(AIR_T_RAW, 250, t);
            car_blanking(0, t);
        }
        tick(t + 10u);
    }
}

static void test_wheel_not_available_takes_axle_partner(void **state)
{
    struct wheeltherm_can_wheel_speeds_t m = { NA16, 20000, 10000, 10000 };
    uint8_t buf[WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH];
    uint32_t t;
    (void)state;
    tick(0);
    drive(0, 500);
    assert_int_equal(status().model_state, MS_RUNNING);
    assert_int_equal(wheeltherm_can_wheel_speeds_pack(buf, &m, sizeof buf), sizeof buf);
    for (t = 500; t < 700; t += 10) {
        car_brake(0, 0, t);
        car_imu(0, 0, 0, t);
        wt_app_on_frame(&s_app, WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, buf, sizeof buf, t);
        tick(t + 10u);
    }
    /* FL's code is never used: held within its timeout, then FR's speed */
    assert_int_equal(status().st_wheel_fl, ST_STALE);
    assert_int_equal(status().st_wheel_fr, ST_OK);
    assert_int_equal(status().model_state, MS_DEGRADED);
    assert_true(s_app.model_in.omega_rad_s[WT_FL] == WT_X_INT(200));
    assert_true(s_app.model_in.omega_rad_s[WT_FR] == WT_X_INT(200));
    assert_true(s_app.count.not_available >= 20u);
    drive(700, 800);
    assert_int_equal(status().st_wheel_fl, ST_OK);
    assert_int_equal(status().model_state, MS_RUNNING);
}

/* Driven for 300 ms, then 200 ms of wheel frames carrying these raw speeds
 * (NA16 for a wheel not available) and nothing else. */
static void drive_then_wheels(uint16_t fl, uint16_t fr, uint16_t rl, uint16_t rr)
{
    struct wheeltherm_can_wheel_speeds_t m = { fl, fr, rl, rr };
    uint8_t buf[WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH];
    uint32_t t;
    tick(0);
    drive(0, 300);
    assert_int_equal(wheeltherm_can_wheel_speeds_pack(buf, &m, sizeof buf), sizeof buf);
    for (t = 300; t < 500; t += 10) {
        wt_app_on_frame(&s_app, WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, buf, sizeof buf, t);
        tick(t + 10u);
    }
}

static void test_whole_axle_lost_takes_other_axle(void **state)
{
    (void)state;
    drive_then_wheels(12000, 12000, NA16, NA16);
    assert_int_equal(status().st_wheel_rl, ST_STALE);
    assert_int_equal(status().st_wheel_rr, ST_STALE);
    assert_true(s_app.model_in.omega_rad_s[WT_RL] == WT_X_INT(120));
    assert_true(s_app.model_in.omega_rad_s[WT_RR] == WT_X_INT(120));
}

/* The front axle lost: both front wheels take the rear axle's mean, RL's
 * and RR's (not FR's held value, 100 rad/s here). */
static void test_front_axle_lost_takes_the_rear_mean(void **state)
{
    (void)state;
    drive_then_wheels(NA16, NA16, 9000, 15000);
    assert_int_equal(status().st_wheel_fl, ST_STALE);
    assert_int_equal(status().st_wheel_fr, ST_STALE);
    assert_true(s_app.model_in.omega_rad_s[WT_FL] == WT_X_INT(120));
    assert_true(s_app.model_in.omega_rad_s[WT_FR] == WT_X_INT(120));
    assert_true(s_app.model_in.omega_rad_s[WT_RL] == WT_X_INT(90));
    assert_true(s_app.model_in.omega_rad_s[WT_RR] == WT_X_INT(150));
}

static void test_brake_states(void **state)
{
    (void)state;
    tick(0);
    tick(10);
    assert_int_equal(status().st_brake_f, ST_MISSING);
    assert_true(s_app.model_in.p_brake_bar[0] == WT_X_INT(0));
    drive(10, 300);
    car_brake(NA16, 65534u, 300);                /* front n/a, rear 655.34 bar > 250 */
    tick(310);
    assert_int_equal(status().st_brake_f, ST_OK);       /* the last valid value, within its timeout */
    assert_int_equal(status().st_brake_r, ST_CLAMPED);
    assert_true(s_app.model_in.p_brake_bar[1] == WT_X_INT(250));
    assert_int_equal(status().model_state, MS_RUNNING);  /* clamped is used, flagged */
    tick(420);
    assert_int_equal(status().st_brake_f, ST_STALE);
    assert_true(s_app.model_in.p_brake_bar[0] == WT_X_INT(0));
    assert_true(s_app.model_in.p_brake_bar[1] == WT_X_INT(0));
    assert_int_equal(status().model_state, MS_DEGRADED);
}

static void test_imu_states(void **state)
{
    (void)state;
    tick(0);
    drive(0, 300);
    assert_int_equal(s_app.model_in.imu_valid, 1);
    car_imu(-31000, 0, 0, 300);                  /* -31 m/s^2 < -30 */
    tick(310);
    assert_int_equal(status().st_imu, ST_CLAMPED);
    assert_true(s_app.model_in.a_long_ms2 == WT_X_INT(-30));
    assert_int_equal(s_app.model_in.imu_valid, 1);
    assert_int_equal(status().model_state, MS_RUNNING);
    car_imu(NA_S16, 0, 0, 310);                  /* a_long n/a: the whole IMU is */
    tick(320);
    assert_true(s_app.model_in.a_long_ms2 == WT_X_INT(-30));   /* held */
    tick(420);
    assert_int_equal(status().st_imu, ST_STALE);
    assert_int_equal(s_app.model_in.imu_valid, 0);           /* the model derives a_x, a_y */
    assert_int_equal(status().model_state, MS_DEGRADED);      /* the wheels went stale too */
}

static void test_throttle_states(void **state)
{
    (void)state;
    tick(0);
    drive(0, 300);
    car_throttle(15000, 300);                    /* 150 % */
    tick(310);
    assert_int_equal(status().st_throttle, ST_CLAMPED);
    assert_true(s_app.model_in.throttle_frac == WT_X_INT(1));
    car_throttle(NA16, 310);
    tick(320);
    assert_true(s_app.model_in.throttle_frac == WT_X_INT(1));
    tick(430);
    assert_int_equal(status().st_throttle, ST_STALE);
    assert_true(s_app.model_in.throttle_frac == WT_X_INT(0));
}

static void test_environment_states(void **state)
{
    wt_x_t t70 = WT_X_RATIO(6000 + 27315, 100);   /* 60 degC: the DBC maximum of TAir */
    (void)state;
    tick(0);
    drive(0, 300);
    car_env(700, 250, 300);                      /* 70 degC air */
    tick(310);
    assert_int_equal(status().st_env, ST_CLAMPED);
    assert_true(s_app.model_in.t_air_k == t70);
    car_env(NA_S16, 250, 310);
    tick(320);
    assert_true(s_app.model_in.t_air_k == t70);   /* held */
    tick(6000);
    assert_int_equal(status().st_env, ST_STALE);
    assert_true(s_app.model_in.t_air_k == t70);   /* stale: still held */
}

static void test_blanking_states(void **state)
{
    (void)state;
    tick(0);
    tick(10);
    assert_int_equal(status().st_blanking, ST_MISSING);
    assert_true(s_app.model_in.blanking_frac[WT_FL] == WT_X_INT(0));
    car_blanking(250, 10);                       /* 125 % */
    tick(20);
    assert_int_equal(status().st_blanking, ST_CLAMPED);
    assert_true(s_app.model_in.blanking_frac[WT_RR] == WT_X_INT(1));
    car_blanking(NA8, 20);
    tick(30);
    assert_true(s_app.model_in.blanking_frac[WT_RR] == WT_X_INT(1));
    tick(6000);
    assert_int_equal(status().st_blanking, ST_STALE);
    assert_true(s_app.model_in.blanking_frac[WT_RR] == WT_X_INT(1));
}

static void test_tpms_not_available_is_a_fault(void **state)
{
    (void)state;
    tick(0);
    drive(0, 300);
    car_tpms(2, NA16, TPMS_T_RAW, 0u, 300);
    car_fast(300);
    tick(310);
    assert_int_equal(status().st_tpms_rl, ST_STALE);
    assert_int_equal(status().model_state, MS_DEGRADED);
    car_tpms(2, TPMS_P_RAW, TPMS_T_RAW, 200u, 310);   /* a status outside the VAL_ table */
    car_fast(310);
    tick(320);
    assert_int_equal(status().st_tpms_rl, ST_STALE);
    car_tpms(2, TPMS_P_RAW, TPMS_T_RAW, 0u, 320);
    car_fast(320);
    tick(330);
    assert_int_equal(status().st_tpms_rl, ST_OK);
    /* this tick's state; Status says DEGRADED until one has been sent (latched) */
    assert_int_equal(s_app.model_state, MS_RUNNING);
}

/* FL = RR = 200 rad/s, FR = RL = 0: wheel speeds that contradict each other. */
static void pack_implausible_wheels(uint8_t buf[WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH])
{
    const struct wheeltherm_can_wheel_speeds_t m = { 20000, 0, 0, 20000 };
    assert_int_equal(wheeltherm_can_wheel_speeds_pack(buf, &m, WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH),
                     WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH);
}

/* Status goes out every tenth tick: an implausible wheel frame between two
 * Status frames shows in the next one (Implausible, ModelState DEGRADED),
 * and no longer in the one after. */
static void test_status_latches_implausible_between_sends(void **state)
{
    uint8_t buf[WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH];
    struct wheeltherm_can_status_t st;
    uint32_t t;
    (void)state;
    tick(0);
    drive(0, 300);                            /* the Status of 300 ms: slot 30 */
    assert_int_equal(status().model_state, MS_RUNNING);
    pack_implausible_wheels(buf);
    for (t = 300; t < 400; t += 10) {         /* slots 31..40: one implausible frame, in 33 */
        car_fast(t);
        if (t == 320) {
            car_brake(0, 0, t);
            wt_app_on_frame(&s_app, WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, buf, sizeof buf, t);
        }
        tick(t + 10u);
        assert_int_equal(s_app.wheels_implausible, t == 320 ? 1 : 0);
        assert_int_equal(find(WHEELTHERM_CAN_STATUS_FRAME_ID) != NULL, t + 10u == 400u);
    }
    st = status();                            /* sent at 400 ms */
    assert_int_equal(st.implausible, 1);
    assert_int_equal(st.model_state, MS_DEGRADED);
    assert_int_equal(s_app.model_state, MS_RUNNING);
    assert_int_equal(st.st_wheel_fl, ST_OK);
    drive(400, 500);
    assert_non_null(find(WHEELTHERM_CAN_STATUS_FRAME_ID));
    assert_int_equal(status().implausible, 0);
    assert_int_equal(status().model_state, MS_RUNNING);
}

/* FL = RR = 200 rad/s, FR = RL = 0, no brake: 118 g and GW of friction
 * power if believed.  Not used, flagged, the model degraded. */
static void test_implausible_wheels_rejected(void **state)
{
    uint8_t buf[WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH];
    struct wheeltherm_can_status_t st;
    uint32_t t;
    (void)state;
    tick(0);
    drive(0, 300);
    pack_implausible_wheels(buf);
    for (t = 300; t < 2000; t += 10) {
        car_brake(0, 0, t);
        wt_app_on_frame(&s_app, WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, buf, sizeof buf, t);
        tick(t + 10u);
        st = status();
        assert_int_equal(st.implausible, 1);
        assert_int_equal(st.model_state, MS_DEGRADED);
    }
    assert_int_equal(st.st_wheel_fl, ST_STALE);
    assert_true(s_app.model_in.omega_rad_s[WT_FL] == WT_X_INT(0));
    assert_true(s_app.count.implausible >= 170u);
    assert_int_equal(st.bounded, 0);
    drive(2000, 2100);
    assert_int_equal(status().implausible, 0);
    assert_int_equal(status().model_state, MS_RUNNING);
}

/* 250 bar at 400 rad/s for 20 s: the disc reaches its physical bound and is
 * held there, flagged; never wraps. */
static void test_disc_held_at_physical_bound(void **state)
{
    uint32_t t;
    int bounded_seen = 0;
    (void)state;
    tick(0);
    drive(0, 100);
    for (t = 100; t < 20000; t += 10) {
        car_wheels(40000, t);
        car_brake(25000, 25000, t);
        car_imu(0, 0, 0, t);
        car_throttle(0, t);
        if (t % 100u == 0u) { car_all_tpms(t); car_env(AIR_T_RAW, 250, t); car_blanking(0, t); }
        tick(t + 10u);
        assert_true(pred_b_fl().t_disc_pred_fl <= 15000);
        if (status().bounded) {
            bounded_seen = 1;
            assert_int_equal(status().model_state, MS_DEGRADED);
        }
    }
    assert_true(bounded_seen);
    assert_int_equal(pred_b_fl().t_disc_pred_fl, 15000);      /* 1500.0 degC */
    /* the rubbing surface takes the friction heat (disc_surface, on by
     * default): it is the node held at the bound; no brake node passes it */
    {
        const wt_tk_t hi = wt_tk_from_x(WT_X_RATIO(WT_APP_T_DISC_MAX_CK + 27315, 100));
        const wt_tk_t *t = s_app.model.corner[WT_FL].t_node;
        assert_true(t[WT_NODE_DISC_SURF] == hi);
        assert_true(t[WT_NODE_DISC] <= hi);
        assert_true(t[WT_NODE_DISC_SENSOR] <= hi);
        assert_true(t[WT_NODE_HUB] <= hi);
    }
}

/* Every node of a started corner forced far past any bound: each is held at
 * its own side's maximum (WT_BRAKE_NODES from the core: disc side up to the
 * disc's, tyre side up to the tyre's), flagged Bounded, DEGRADED. */
static void test_each_node_held_at_its_own_bound(void **state)
{
    const wt_tk_t hi_disc = wt_tk_from_x(WT_X_RATIO(WT_APP_T_DISC_MAX_CK + 27315, 100));
    const wt_tk_t hi_tyre = wt_tk_from_x(WT_X_RATIO(WT_APP_T_TYRE_MAX_CK + 27315, 100));
    int n, k;
    (void)state;
    tick(0);
    drive(0, 200);
    for (n = 0; n < WT_NODES; n++) { s_app.model.corner[WT_RL].t_node[n] = hi_disc + hi_disc / 2; }
    car_fast(200);
    /* the step is RL's slow tick: its slow nodes move (and are checked) only then */
    s_app.model.slow_phase = (uint8_t)WT_SLOW_SLOT(WT_RL);
    tick(210);
    assert_true(s_app.model.n_nodes >= 8u);
    for (k = 0; k < (int)s_app.model.n_nodes; k++) {   /* the nodes the effect set integrates */
        const int node = s_app.model.node[k];
        const int brake = (WT_BRAKE_NODES & WT_NODE_BIT(node)) != 0u;
        assert_true(s_app.model.corner[WT_RL].t_node[node] == (brake ? hi_disc : hi_tyre));
    }
    /* the brake side, by hand: a node moved to the wrong side fails here */
    assert_true(WT_BRAKE_NODES == (WT_NODE_BIT(WT_NODE_DISC) | WT_NODE_BIT(WT_NODE_DISC_SURF) |
                                   WT_NODE_BIT(WT_NODE_HUB) | WT_NODE_BIT(WT_NODE_DISC_SENSOR) |
                                   WT_NODE_BIT(WT_NODE_PAD)));
    assert_int_equal(status().bounded, 1);
    assert_int_equal(status().model_state, MS_DEGRADED);
}

/* Brake nodes all inside their range but whose offsets from the minimum OR
 * to more than the range (the disc 1024.5 K above it, the pads 1000.5 K,
 * 1550 K the span; the disc's layers and sensor with the disc): the quick test of the bound fails, the walk node by node
 * holds nothing, no Bounded, and the corner's pressure is left as it was. */
static void test_hot_nodes_inside_not_held(void **state)
{
    const wt_x_t t_min = WT_X_RATIO(WT_APP_T_MIN_CK + 27315, 100);
    const wt_x_t t_disc_max = WT_X_RATIO(WT_APP_T_DISC_MAX_CK + 27315, 100);
    wt_corner_state_t *rl = &s_app.model.corner[WT_RL];
    wt_x_t p_gauge_kpa;
    (void)state;
    tick(0);
    drive(0, 200);
    rl->t_node[WT_NODE_DISC] = wt_tk_from_x(t_min + WT_X_RATIO(20490, 20));
    rl->t_node[WT_NODE_DISC_SURF] = rl->t_node[WT_NODE_DISC];   /* no gradient in the disc */
    rl->t_node[WT_NODE_DISC_SENSOR] = rl->t_node[WT_NODE_DISC];
    rl->t_node[WT_NODE_PAD] = wt_tk_from_x(t_min + WT_X_RATIO(20010, 20));
    assert_true((wt_tk_span(rl->t_node[WT_NODE_DISC], t_min, t_disc_max)
                 | wt_tk_span(rl->t_node[WT_NODE_PAD], t_min, t_disc_max)) >= wt_tk_span_limit(t_min, t_disc_max));
    p_gauge_kpa = rl->p_gauge_kpa;
    car_fast(200);
    s_app.model.slow_phase = (uint8_t)(WT_SLOW_SLOT(WT_RL) + 1u);   /* not RL's slow tick */
    tick(210);
    assert_int_equal(status().bounded, 0);
    assert_int_equal(s_app.count.bounded, 0);
    assert_true(wt_tk_to_x(rl->t_node[WT_NODE_DISC]) >= t_min + WT_X_INT(1024));   /* the OR still above */
    assert_true(wt_tk_to_x(rl->t_node[WT_NODE_PAD]) > t_min + WT_X_INT(999));
    assert_true(wt_tk_to_x(rl->t_node[WT_NODE_PAD]) < t_min + WT_X_INT(1002));
    assert_int_equal(rl->p_gauge_kpa, p_gauge_kpa);
}

/* A port whose stored parameters failed their check says so: ModelState
 * DEFAULT_PARAMS from the first tick, before any input, and while the model
 * runs; the inputs' states still show; wt_app_init clears it. */
static void test_default_params_shown_from_boot(void **state)
{
    (void)state;
    wt_app_note_default_params(&s_app);
    tick(0);
    assert_int_equal(status().model_state, MS_DEFAULT_PARAMS);
    assert_int_equal(status().st_tpms_fl, ST_MISSING);
    drive(0, 6000);
    assert_true(s_app.model.corner[WT_FL].started && s_app.model.corner[WT_RR].started);
    assert_int_equal(status().model_state, MS_DEFAULT_PARAMS);
    assert_int_equal(status().st_tpms_fl, ST_OK);
    wt_app_init(&s_app, &wt_params_default, NULL);
    tick(0);
    assert_int_equal(status().model_state, MS_WAIT_TPMS);
}

/* Wheels missing for a second, then 400 rad/s at once (an ECU booting in a
 * moving car): the estimator restarts, no acceleration spike. */
static void test_boot_in_a_moving_car(void **state)
{
    uint32_t t;
    (void)state;
    tick(0);
    for (t = 0; t < 1000; t += 10) { tick(t + 10u); }
    for (t = 1000; t < 1100; t += 10) {
        car_wheels(40000, t);
        car_brake(0, 0, t);
        tick(t + 10u);
        assert_true(wt_abs(s_app.model.a_x_ms2) < WT_X_INT(1));
    }
}

static void test_send_failures_counted(void **state)
{
    uint32_t t;
    (void)state;
    tick(0);
    drive(0, 100);
    s_port_rc = WT_PORT_BUSY;
    for (t = 110; t <= 200; t += 10) { tick(t); }   /* slots 11..20: one cycle */
    /* PredB x8, PredA x4, Status: the most frames between two Status frames,
     * below the 4-bit field's 16 */
    assert_int_equal(s_app.count.tx_fail, 13u);
    s_port_rc = WT_PORT_OK;
    for (t = 210; t <= 300; t += 10) { tick(t); }
    assert_non_null(find(WHEELTHERM_CAN_STATUS_FRAME_ID));
    assert_int_equal(status().tx_fail_count, 13);
    wt_app_note_outage(&s_app);
    assert_int_equal(s_app.count.outages, 1u);
}

/* An hour between two ticks: at most WT_APP_CATCHUP_TICKS integrated, the rest
 * counted; the inputs are stale afterwards. */
static void test_time_jump_bounded(void **state)
{
    (void)state;
    tick(0);
    drive(0, 300);
    tick(300u + 3600u * 1000u);
    assert_int_equal(s_app.count.lost_ticks, 360000u - WT_APP_CATCHUP_TICKS);
    assert_int_equal(status().st_wheel_fl, ST_STALE);
    assert_int_equal(status().model_state, MS_DEGRADED);
}

/* --- every input's value, per corner and axle, reaching the model ----------- */

/* x within one LSB of num/den: the app converts raw * scale with its own
 * rounding, the expected value is the DBC scale applied here. */
static void assert_x(wt_x_t x, int32_t num, int32_t den, const char *what)
{
    const int64_t want = (int64_t)WT_X_RATIO(num, den);
    if (((int64_t)x < want - 1) || ((int64_t)x > want + 1)) {
        fail_msg("%s: %ld, expected %ld (%d/%d) +-1 LSB", what, (long)x, (long)want, (int)num, (int)den);
    }
}
#define ASSERT_X(x, num, den) assert_x((x), (num), (den), #x)

static void car_wheels4(uint16_t fl, uint16_t fr, uint16_t rl, uint16_t rr, uint32_t now_ms)
{
    struct wheeltherm_can_wheel_speeds_t m = { fl, fr, rl, rr };
    uint8_t buf[WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH];
    assert_int_equal(wheeltherm_can_wheel_speeds_pack(buf, &m, sizeof buf), sizeof buf);
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, buf, sizeof buf, now_ms);
}

static void car_blanking4(uint8_t fl, uint8_t fr, uint8_t rl, uint8_t rr, uint32_t now_ms)
{
    struct wheeltherm_can_blanking_t m = { fl, fr, rl, rr };
    uint8_t buf[WHEELTHERM_CAN_BLANKING_LENGTH];
    assert_int_equal(wheeltherm_can_blanking_pack(buf, &m, sizeof buf), sizeof buf);
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_BLANKING_FRAME_ID, buf, sizeof buf, now_ms);
}

/* PredA of one corner, read back with that corner's own unpack function. */
static void pred_a(int corner, int32_t *t_gas_raw, int32_t *p_tyre_raw)
{
    static const uint32_t ids[4] = {
        WHEELTHERM_CAN_PRED_AFL_FRAME_ID, WHEELTHERM_CAN_PRED_AFR_FRAME_ID,
        WHEELTHERM_CAN_PRED_ARL_FRAME_ID, WHEELTHERM_CAN_PRED_ARR_FRAME_ID,
    };
    const sent_t *f = last(ids[corner]);
    switch (corner) {
    case WT_FL: {
        struct wheeltherm_can_pred_afl_t m;
        assert_int_equal(wheeltherm_can_pred_afl_unpack(&m, f->data, f->len), 0);
        *t_gas_raw = m.t_gas_pred_fl;
        *p_tyre_raw = m.p_tyre_pred_fl;
        break;
    }
    case WT_FR: {
        struct wheeltherm_can_pred_afr_t m;
        assert_int_equal(wheeltherm_can_pred_afr_unpack(&m, f->data, f->len), 0);
        *t_gas_raw = m.t_gas_pred_fr;
        *p_tyre_raw = m.p_tyre_pred_fr;
        break;
    }
    case WT_RL: {
        struct wheeltherm_can_pred_arl_t m;
        assert_int_equal(wheeltherm_can_pred_arl_unpack(&m, f->data, f->len), 0);
        *t_gas_raw = m.t_gas_pred_rl;
        *p_tyre_raw = m.p_tyre_pred_rl;
        break;
    }
    default: {
        struct wheeltherm_can_pred_arr_t m;
        assert_int_equal(wheeltherm_can_pred_arr_unpack(&m, f->data, f->len), 0);
        *t_gas_raw = m.t_gas_pred_rr;
        *p_tyre_raw = m.p_tyre_pred_rr;
        break;
    }
    }
}

/* The Status field of one corner's TPMS. */
static uint8_t st_tpms(const struct wheeltherm_can_status_t *st, int corner)
{
    const uint8_t v[4] = { st->st_tpms_fl, st->st_tpms_fr, st->st_tpms_rl, st->st_tpms_rr };
    return v[corner];
}

/* A different in-range value on every signal (front and rear, each corner):
 * each reaches its own slot of the model's inputs, scaled as the DBC says. */
static void test_every_input_value_reaches_the_model(void **state)
{
    static const uint16_t p_raw[4] = { 1600, 1750, 1900, 2050 };   /* 0.001 bar */
    static const int16_t t_raw[4] = { 250, 265, 280, 295 };        /* 0.1 degC */
    const wt_model_inputs_t *in = &s_app.model_in;
    struct wheeltherm_can_status_t st;
    int c;
    (void)state;
    tick(0);
    car_wheels4(10000, 10040, 9900, 9960, 0);         /* 0.01 rad/s */
    car_brake(3000, 1200, 0);                         /* 30 bar front, 12 bar rear */
    car_imu(-1500, 2500, 1234, 0);                    /* -1.5, 2.5 m/s^2; 0.1234 rad/s */
    car_throttle(4250, 0);                            /* 42.5 % */
    for (c = 0; c < 4; c++) { car_tpms(c, p_raw[c], t_raw[c], 0u, 0); }
    car_env(180, 312, 0);                             /* 18.0, 31.2 degC */
    car_blanking4(20, 50, 120, 199, 0);               /* 10, 25, 60, 99.5 % */
    tick(10);
    st = status();
    assert_int_equal(st.model_state, MS_RUNNING);
    ASSERT_X(in->omega_rad_s[WT_FL], 10000, 100);
    ASSERT_X(in->omega_rad_s[WT_FR], 10040, 100);
    ASSERT_X(in->omega_rad_s[WT_RL], 9900, 100);
    ASSERT_X(in->omega_rad_s[WT_RR], 9960, 100);
    ASSERT_X(in->p_brake_bar[0], 3000, 100);
    ASSERT_X(in->p_brake_bar[1], 1200, 100);
    assert_int_equal(in->imu_valid, 1);
    ASSERT_X(in->a_long_ms2, -1500, 1000);
    ASSERT_X(in->a_lat_ms2, 2500, 1000);
    ASSERT_X(in->yaw_rate_rad_s, 1234, 10000);
    ASSERT_X(in->throttle_frac, 4250, 10000);
    ASSERT_X(in->t_air_k, 1800 + 27315, 100);
    ASSERT_X(in->t_track_k, 3120 + 27315, 100);
    ASSERT_X(in->blanking_frac[WT_FL], 20, 200);
    ASSERT_X(in->blanking_frac[WT_FR], 50, 200);
    ASSERT_X(in->blanking_frac[WT_RL], 120, 200);
    ASSERT_X(in->blanking_frac[WT_RR], 199, 200);
    /* each corner started at its own TPMS reading: gas (0.01 degC) and gauge
     * pressure (0.0001 bar) as read, in each corner's first PredA frame
     * (slots 5..8, 70 ms after the start at the latest); on a copy of the
     * app, so that the rest of the test goes on from 10 ms */
    {
        static wt_app_t saved;
        uint32_t t;
        saved = s_app;
        for (t = 20; t <= 80; t += 10) { tick(t); }
        for (c = 0; c < 4; c++) {
            int32_t t_gas, p_tyre;
            pred_a(c, &t_gas, &p_tyre);
            assert_in_range(t_gas, t_raw[c] * 10 - 2, t_raw[c] * 10 + 2);
            assert_in_range(p_tyre, p_raw[c] * 10 - 5, p_raw[c] * 10 + 5);
            assert_int_equal(st_tpms(&st, c), ST_OK);
        }
        s_app = saved;
    }
    /* the rear circuit's pressure alone: the front at 0 must not hide it */
    car_fast(10);
    car_brake(0, 1200, 10);
    tick(20);
    assert_true(in->p_brake_bar[0] == WT_X_INT(0));
    ASSERT_X(in->p_brake_bar[1], 1200, 100);
    assert_true(s_app.model.corner[WT_RL].loads.q_brake_w > s_app.model.corner[WT_FL].loads.q_brake_w);
}

/* The environment and blanking values (their frames come at 1 Hz) are
 * converted when a frame comes and kept between frames (wt_app.c
 * model_inputs): each new frame's values reach the model at the next tick,
 * the other slow frame's stay, and a clamped value stays CLAMPED on every
 * tick until the next frame, counted once. */
static void test_slow_inputs_follow_their_frames(void **state)
{
    const wt_model_inputs_t *in = &s_app.model_in;
    (void)state;
    tick(0);
    car_env(180, 312, 0);
    car_blanking4(20, 50, 120, 199, 0);
    tick(10);
    tick(20);
    tick(30);
    ASSERT_X(in->t_air_k, 1800 + 27315, 100);
    ASSERT_X(in->t_track_k, 3120 + 27315, 100);
    ASSERT_X(in->blanking_frac[WT_RL], 120, 200);
    car_env(-55, 401, 30);                            /* -5.5, 40.1 degC */
    tick(40);
    ASSERT_X(in->t_air_k, -550 + 27315, 100);
    ASSERT_X(in->t_track_k, 4010 + 27315, 100);
    ASSERT_X(in->blanking_frac[WT_RL], 120, 200);
    car_blanking4(0, 200, 100, 7, 40);
    tick(50);
    tick(60);
    ASSERT_X(in->blanking_frac[WT_FL], 0, 200);
    ASSERT_X(in->blanking_frac[WT_FR], 200, 200);
    ASSERT_X(in->blanking_frac[WT_RL], 100, 200);
    ASSERT_X(in->blanking_frac[WT_RR], 7, 200);
    ASSERT_X(in->t_air_k, -550 + 27315, 100);
    const uint8_t clamps = status().clamp_count;
    car_env(700, 250, 60);                            /* 70 degC air: above the DBC's 60 */
    tick(70);
    assert_int_equal(status().st_env, ST_CLAMPED);
    tick(80);
    tick(90);
    assert_int_equal(status().st_env, ST_CLAMPED);
    assert_true(in->t_air_k == WT_X_RATIO(6000 + 27315, 100));
    assert_int_equal((uint8_t)(status().clamp_count - clamps), 1);
    car_env(200, 250, 90);
    tick(100);
    assert_int_equal(status().st_env, ST_OK);
    ASSERT_X(in->t_air_k, 2000 + 27315, 100);
}

/* A TPMS fault flag (a frame with a valid layout and status SENSOR_FAULT) on
 * any one corner after valid readings: that corner's input is STALE at once,
 * the others stay OK, the model is DEGRADED; a good reading again: RUNNING. */
static void test_tpms_fault_flag_each_corner(void **state)
{
    int faulty, c;
    (void)state;
    for (faulty = 0; faulty < 4; faulty++) {
        struct wheeltherm_can_status_t st;
        wt_app_init(&s_app, &wt_params_default, NULL);
        tick(0);
        drive(0, 200);
        assert_int_equal(status().model_state, MS_RUNNING);
        car_fast(200);
        car_tpms(faulty, TPMS_P_RAW, TPMS_T_RAW, WHEELTHERM_CAN_TPMS_FL_TPMS_STATUS_FL_SENSOR_FAULT_CHOICE, 200);
        tick(210);
        st = status();
        for (c = 0; c < 4; c++) {
            assert_int_equal(st_tpms(&st, c), c == faulty ? ST_STALE : ST_OK);
            assert_int_equal(s_app.st[WT_IN_TPMS_FL + c], c == faulty ? ST_STALE : ST_OK);
        }
        assert_int_equal(st.model_state, MS_DEGRADED);
        car_fast(210);
        car_tpms(faulty, TPMS_P_RAW, TPMS_T_RAW, 0u, 210);
        tick(220);
        st = status();
        assert_int_equal(st_tpms(&st, faulty), ST_OK);
        assert_int_equal(st.model_state, MS_DEGRADED);     /* latched since the Status of 200 ms */
        assert_int_equal(s_app.model_state, MS_RUNNING);   /* this tick's */
    }
}

/* Every input message: a frame of the right length is used (counted, starts
 * the TPMS wait); one byte short is not, and starts nothing. */
static void test_each_message_wrong_length_not_used(void **state)
{
    static const uint32_t ids[] = {
        WHEELTHERM_CAN_WHEEL_SPEEDS_FRAME_ID, WHEELTHERM_CAN_BRAKE_PRESSURE_FRAME_ID, WHEELTHERM_CAN_IMU_FRAME_ID,
        WHEELTHERM_CAN_DRIVER_FRAME_ID, WHEELTHERM_CAN_TPMS_FL_FRAME_ID, WHEELTHERM_CAN_TPMS_FR_FRAME_ID,
        WHEELTHERM_CAN_TPMS_RL_FRAME_ID, WHEELTHERM_CAN_TPMS_RR_FRAME_ID, WHEELTHERM_CAN_ENVIRONMENT_FRAME_ID,
        WHEELTHERM_CAN_BLANKING_FRAME_ID,
    };
    static const uint8_t lengths[] = {
        WHEELTHERM_CAN_WHEEL_SPEEDS_LENGTH, WHEELTHERM_CAN_BRAKE_PRESSURE_LENGTH, WHEELTHERM_CAN_IMU_LENGTH,
        WHEELTHERM_CAN_DRIVER_LENGTH, WHEELTHERM_CAN_TPMS_FL_LENGTH, WHEELTHERM_CAN_TPMS_FR_LENGTH,
        WHEELTHERM_CAN_TPMS_RL_LENGTH, WHEELTHERM_CAN_TPMS_RR_LENGTH, WHEELTHERM_CAN_ENVIRONMENT_LENGTH,
        WHEELTHERM_CAN_BLANKING_LENGTH,
    };
    const uint8_t zero[8] = { 0 };
    size_t i;
    (void)state;
    for (i = 0; i < sizeof ids / sizeof ids[0]; i++) {
        wt_app_init(&s_app, &wt_params_default, NULL);
        wt_app_on_frame(&s_app, ids[i], zero, (uint8_t)(lengths[i] - 1u), 0);
        assert_int_equal(s_app.count.rx_frames, 1);
        assert_int_equal(s_app.count.rx_used, 0);
        assert_int_equal(s_app.have_first_frame, 0);
        wt_app_on_frame(&s_app, ids[i], zero, lengths[i], 10);
        assert_int_equal(s_app.count.rx_used, 1);
        assert_int_equal(s_app.have_first_frame, 1);
        assert_int_equal(s_app.first_frame_ms, 10);
    }
    /* no data at all: counted, never read */
    wt_app_init(&s_app, &wt_params_default, NULL);
    wt_app_on_frame(&s_app, WHEELTHERM_CAN_BRAKE_PRESSURE_FRAME_ID, NULL, WHEELTHERM_CAN_BRAKE_PRESSURE_LENGTH, 0);
    assert_int_equal(s_app.count.rx_frames, 1);
    assert_int_equal(s_app.count.rx_used, 0);
}

/* The rear axle lost: each rear wheel takes the front's mean, not one front wheel. */
static void test_lost_axle_takes_other_axles_mean(void **state)
{
    uint32_t t;
    (void)state;
    tick(0);
    drive(0, 300);
    for (t = 300; t < 500; t += 10) {
        car_wheels4(12000, 12100, NA16, NA16, t);    /* 120 and 121 rad/s; rear n/a */
        car_brake(0, 0, t);
        tick(t + 10u);
    }
    assert_int_equal(status().st_wheel_rl, ST_STALE);
    ASSERT_X(s_app.model_in.omega_rad_s[WT_RL], 24100, 200);
    ASSERT_X(s_app.model_in.omega_rad_s[WT_RR], 24100, 200);
}

/* A clamped TPMS reading keeps its input CLAMPED until a reading in range,
 * not only in the tick it arrived. */
static void test_clamped_tpms_stays_clamped(void **state)
{
    (void)state;
    tick(0);
    drive(0, 200);
    car_fast(200);
    car_tpms(2, 6500, TPMS_T_RAW, 0u, 200);       /* RL: 6.5 bar > 6 */
    tick(210);
    assert_int_equal(status().st_tpms_rl, ST_CLAMPED);
    car_fast(210);
    tick(220);                                     /* no TPMS frame: the last reading still clamped */
    assert_int_equal(status().st_tpms_rl, ST_CLAMPED);
    assert_int_equal(status().st_tpms_fl, ST_OK);
    assert_int_equal(status().clamp_count, 1);     /* counted once, when it arrived */
    car_fast(220);
    car_tpms(2, TPMS_P_RAW, TPMS_T_RAW, 0u, 220);
    tick(230);
    assert_int_equal(status().st_tpms_rl, ST_OK);
}

/* While corners wait for their TPMS, nothing is bounded: unstarted corners
 * have no temperatures to hold. */
static void test_waiting_corners_not_bounded(void **state)
{
    (void)state;
    tick(0);
    car_fast(0);
    car_tpms(1, TPMS_P_RAW, TPMS_T_RAW, 0u, 0);
    tick(10);
    assert_int_equal(status().model_state, MS_WAIT_TPMS);
    assert_int_equal(status().bounded, 0);
    assert_int_equal(s_app.count.bounded, 0);
}

/* Without the IMU the acceleration is the filtered derivative of the speed.
 * Wheels lost and back (here with FL still n/a: any usable wheel counts): the
 * estimator restarts, a_x from 0, no derivative across the gap. */
static void test_wheels_back_restart_the_estimator(void **state)
{
    uint32_t t;
    (void)state;
    tick(0);
    for (t = 0; t < 300; t += 10) {                /* no IMU frame ever */
        car_wheels((uint16_t)(8000 + 10 * t), t);  /* accelerating */
        car_brake(0, 0, t);
        if (t % 100u == 0u) { car_all_tpms(t); car_env(AIR_T_RAW, 250, t); }
        tick(t + 10u);
    }
    assert_int_equal(s_app.model_in.imu_valid, 0);
    assert_true(s_app.model.a_x_ms2 > WT_X_INT(1));
    for (t = 300; t < 500; t += 10) {              /* wheels lost: 0 rad/s, a_x goes negative */
        car_brake(0, 0, t);
        tick(t + 10u);
    }
    assert_int_equal(status().st_wheel_fr, ST_STALE);
    assert_true(s_app.model.a_x_ms2 != WT_X_INT(0));
    car_wheels4(NA16, 11000, 11000, 11000, 500);
    car_brake(0, 0, 500);
    tick(510);
    assert_int_equal(status().st_wheel_fr, ST_OK);
    assert_true(s_app.model.a_x_ms2 == WT_X_INT(0));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test_setup(test_nothing_received_all_missing, setup),
        cmocka_unit_test_setup(test_each_input_decoded, setup),
        cmocka_unit_test_setup(test_foreign_frames_ignored, setup),
        cmocka_unit_test_setup(test_all_ok_running, setup),
        cmocka_unit_test_setup(test_timeouts_make_inputs_stale, setup),
        cmocka_unit_test_setup(test_stale_brake_makes_no_heat, setup),
        cmocka_unit_test_setup(test_stale_wheels_make_no_heat, setup),
        cmocka_unit_test_setup(test_missing_environment_uses_t_cold, setup),
        cmocka_unit_test_setup(test_clamped_inputs_flagged_and_counted, setup),
        cmocka_unit_test_setup(test_clamped_tpms_used_clamped, setup),
        cmocka_unit_test_setup(test_clamp_count_wraps_not_saturates, setup),
        cmocka_unit_test_setup(test_tpms_fault_is_not_valid, setup),
        cmocka_unit_test_setup(test_corner_fallback_start_degraded, setup),
        cmocka_unit_test_setup(test_outputs_clamped_before_packing, setup),
        cmocka_unit_test_setup(test_alive_counters, setup),
        cmocka_unit_test_setup(test_every_frame_carries_its_crc, setup),
        cmocka_unit_test_setup(test_late_ticks_caught_up_and_counted, setup),
        cmocka_unit_test_setup(test_clock_wrap, setup),
        cmocka_unit_test_setup(test_wheel_not_available_takes_axle_partner, setup),
        cmocka_unit_test_setup(test_whole_axle_lost_takes_other_axle, setup),
        cmocka_unit_test_setup(test_front_axle_lost_takes_the_rear_mean, setup),
        cmocka_unit_test_setup(test_brake_states, setup),
        cmocka_unit_test_setup(test_imu_states, setup),
        cmocka_unit_test_setup(test_throttle_states, setup),
        cmocka_unit_test_setup(test_environment_states, setup),
        cmocka_unit_test_setup(test_slow_inputs_follow_their_frames, setup),
        cmocka_unit_test_setup(test_blanking_states, setup),
        cmocka_unit_test_setup(test_tpms_not_available_is_a_fault, setup),
        cmocka_unit_test_setup(test_implausible_wheels_rejected, setup),
        cmocka_unit_test_setup(test_disc_held_at_physical_bound, setup),
        cmocka_unit_test_setup(test_each_node_held_at_its_own_bound, setup),
        cmocka_unit_test_setup(test_hot_nodes_inside_not_held, setup),
        cmocka_unit_test_setup(test_default_params_shown_from_boot, setup),
        cmocka_unit_test_setup(test_boot_in_a_moving_car, setup),
        cmocka_unit_test_setup(test_send_failures_counted, setup),
        cmocka_unit_test_setup(test_time_jump_bounded, setup),
        cmocka_unit_test_setup(test_every_input_value_reaches_the_model, setup),
        cmocka_unit_test_setup(test_tpms_fault_flag_each_corner, setup),
        cmocka_unit_test_setup(test_each_message_wrong_length_not_used, setup),
        cmocka_unit_test_setup(test_lost_axle_takes_other_axles_mean, setup),
        cmocka_unit_test_setup(test_clamped_tpms_stays_clamped, setup),
        cmocka_unit_test_setup(test_waiting_corners_not_bounded, setup),
        cmocka_unit_test_setup(test_wheels_back_restart_the_estimator, setup),
        cmocka_unit_test_setup(test_send_schedule, setup),
        cmocka_unit_test_setup(test_status_latches_implausible_between_sends, setup),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
