/* wt_inputs: raw DBC values to model units, clamping and its report. */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include "wt_inputs.h"

#include "wt_port.h"

/* The app's port hook is not used here, but the app is linked in. */
wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    (void)port; (void)id; (void)data; (void)len;
    return WT_PORT_OK;
}

static wt_raw_inputs_t nominal(void)
{
    wt_raw_inputs_t r = {
        .n_wheel = { 12345, 10000, 0, 40000 },
        .p_brake = { 25000, 1234 },
        .a_long = -1500, .a_lat = 29000, .yaw_rate = -20000,
        .throttle = 5000,
        .t_air = 253, .t_track = -400,
        .blanking = { 0, 100, 150, 200 },
        .imu_valid = 1,
    };
    return r;
}

static void test_each_input_converted_exactly(void **state)
{
    wt_raw_inputs_t r = nominal();
    wt_model_inputs_t in;
    (void)state;
    assert_int_equal(wt_inputs_to_model(&r, &in), 0u);
    /* DBC scales: wheel 0.01 rad/s, brake 0.01 bar, accel 0.001 m/s^2, yaw 0.0001 rad/s,
     * throttle 0.01 %, temperatures 0.1 degC, blanking 0.5 % */
    assert_int_equal(in.omega_rad_s[0], WT_X_RATIO(12345, 100));
    assert_int_equal(in.omega_rad_s[1], WT_X_INT(100));
    assert_int_equal(in.omega_rad_s[2], WT_X_INT(0));
    assert_int_equal(in.omega_rad_s[3], WT_X_INT(400));
    assert_int_equal(in.p_brake_bar[0], WT_X_INT(250));
    assert_int_equal(in.p_brake_bar[1], WT_X_RATIO(1234, 100));
    assert_int_equal(in.a_long_ms2, -WT_X_RATIO(3, 2));
    assert_int_equal(in.a_lat_ms2, WT_X_INT(29));
    assert_int_equal(in.yaw_rate_rad_s, -WT_X_INT(2));
    assert_int_equal(in.imu_valid, 1);
    assert_int_equal(in.throttle_frac, WT_X_RATIO(1, 2));
    assert_int_equal(in.t_air_k, WT_X_RATIO(29845, 100));         /* 25.3 degC */
    assert_int_equal(in.t_track_k, WT_X_RATIO(23315, 100));       /* -40 degC */
    assert_int_equal(in.blanking_frac[0], WT_X_INT(0));
    assert_int_equal(in.blanking_frac[1], WT_X_RATIO(1, 2));
    assert_int_equal(in.blanking_frac[2], WT_X_RATIO(3, 4));
    assert_int_equal(in.blanking_frac[3], WT_X_INT(1));
}

static void test_out_of_range_clamped_and_flagged(void **state)
{
    wt_model_inputs_t in;
    wt_raw_inputs_t r;
    uint32_t m;
    (void)state;

    r = nominal();
    r.n_wheel[2] = 65535;       /* 655.35 rad/s > 400 */
    m = wt_inputs_to_model(&r, &in);
    assert_int_equal(m, WT_IN_BIT(WT_IN_WHEEL_RL));
    assert_int_equal(in.omega_rad_s[2], WT_X_INT(400));

    r = nominal();
    r.p_brake[1] = 30000;       /* 300 bar > 250 */
    m = wt_inputs_to_model(&r, &in);
    assert_int_equal(m, WT_IN_BIT(WT_IN_BRAKE_R));
    assert_int_equal(in.p_brake_bar[1], WT_X_INT(250));

    r = nominal();
    r.a_long = -32768;          /* -32.768 m/s^2 < -30 */
    m = wt_inputs_to_model(&r, &in);
    assert_int_equal(m, WT_IN_BIT(WT_IN_IMU));
    assert_int_equal(in.a_long_ms2, -WT_X_INT(30));

    r = nominal();
    r.yaw_rate = 32767;         /* 3.2767 rad/s > 3 */
    m = wt_inputs_to_model(&r, &in);
    assert_int_equal(m, WT_IN_BIT(WT_IN_IMU));
    assert_int_equal(in.yaw_rate_rad_s, WT_X_INT(3));

    r = nominal();
    r.throttle = 10001;
    m = wt_inputs_to_model(&r, &in);
    assert_int_equal(m, WT_IN_BIT(WT_IN_THROTTLE));
    assert_int_equal(in.throttle_frac, WT_X_INT(1));

    r = nominal();
    r.t_air = 601;              /* 60.1 degC > 60 */
    r.t_track = -401;
    m = wt_inputs_to_model(&r, &in);
    assert_int_equal(m, WT_IN_BIT(WT_IN_ENV));
    assert_int_equal(in.t_air_k, WT_X_RATIO(33315, 100));
    assert_int_equal(in.t_track_k, WT_X_RATIO(23315, 100));

    r = nominal();
    r.blanking[0] = 255;        /* 127.5 % > 100 */
    m = wt_inputs_to_model(&r, &in);
    assert_int_equal(m, WT_IN_BIT(WT_IN_BLANKING));
    assert_int_equal(in.blanking_frac[0], WT_X_INT(1));

    r = nominal();
    r.n_wheel[0] = -1;
    r.p_brake[0] = -5;
    r.throttle = -1;
    m = wt_inputs_to_model(&r, &in);
    assert_int_equal(m, WT_IN_BIT(WT_IN_WHEEL_FL) | WT_IN_BIT(WT_IN_BRAKE_F) | WT_IN_BIT(WT_IN_THROTTLE));
    assert_int_equal(in.omega_rad_s[0], 0);
    assert_int_equal(in.p_brake_bar[0], 0);
    assert_int_equal(in.throttle_frac, 0);
}

static void test_invalid_imu_not_flagged(void **state)
{
    wt_raw_inputs_t r = nominal();
    wt_model_inputs_t in;
    (void)state;
    r.imu_valid = 0;
    r.a_lat = 32767;
    assert_int_equal(wt_inputs_to_model(&r, &in), 0u);
    assert_int_equal(in.imu_valid, 0);
}

static void test_tpms(void **state)
{
    wt_x_t p, t;
    (void)state;
    /* 1.8 bar gauge, 35.5 degC */
    assert_int_equal(wt_tpms_to_model(1800, 355, &p, &t), 0);
    assert_int_equal(p, WT_X_INT(180));
    assert_int_equal(t, WT_X_RATIO(30865, 100));
    /* 6.5 bar > 6 bar; 200 degC is the limit itself */
    assert_int_not_equal(wt_tpms_to_model(6500, 2000, &p, &t), 0);
    assert_int_equal(p, WT_X_INT(600));
    assert_int_equal(t, WT_X_RATIO(47315, 100));
    assert_int_not_equal(wt_tpms_to_model(0, -500, &p, &t), 0);   /* -50 degC < -40 */
    assert_int_equal(p, 0);
    assert_int_equal(t, WT_X_RATIO(23315, 100));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_each_input_converted_exactly),
        cmocka_unit_test(test_out_of_range_clamped_and_flagged),
        cmocka_unit_test(test_invalid_imu_not_flagged),
        cmocka_unit_test(test_tpms),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
