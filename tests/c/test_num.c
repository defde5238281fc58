/*
 * test_num.c - the fixed-point layer (wt_num.h) at its edges: every
 * operation at +-INT32 (and the int64 state at its documented span), its
 * rounding (half up, the named exceptions floor), and saturation in place of
 * wrap.  Expected values are written out as integers in the Q format.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <cmocka.h>

#include "wt_num.h"

#define MAX32 INT32_MAX
#define MIN32 INT32_MIN
#define Q48_LSB_OF_Q16 ((int64_t)1 << 32)  /* one Q16.16 LSB in Q15.48 */

static void test_sat32(void **state)
{
    (void)state;
    assert_int_equal(wt_sat32(0), 0);
    assert_int_equal(wt_sat32(-1), -1);
    assert_int_equal(wt_sat32(MAX32), MAX32);
    assert_int_equal(wt_sat32(MIN32), MIN32);
    assert_int_equal(wt_sat32((int64_t)MAX32 + 1), MAX32);
    assert_int_equal(wt_sat32((int64_t)MIN32 - 1), MIN32);
    assert_int_equal(wt_sat32((int64_t)1 << 32), MAX32);       /* low word 0: not 0 */
    assert_int_equal(wt_sat32(-((int64_t)1 << 32)), MIN32);
    assert_int_equal(wt_sat32(((int64_t)1 << 32) + 5), MAX32);  /* low word 5: not 5 */
    assert_int_equal(wt_sat32(INT64_MAX), MAX32);
    assert_int_equal(wt_sat32(INT64_MIN), MIN32);
}

static void test_rshift_round_half_up(void **state)
{
    (void)state;
    assert_int_equal(wt_rshift_round(3, 1), 2);    /* 1.5 -> 2 */
    assert_int_equal(wt_rshift_round(-3, 1), -1);  /* -1.5 -> -1: half up */
    assert_int_equal(wt_rshift_round(1, 1), 1);    /* 0.5 -> 1 */
    assert_int_equal(wt_rshift_round(-1, 1), 0);   /* -0.5 -> 0 */
    assert_int_equal(wt_rshift_round(0x7FFF, 16), 0);
    assert_int_equal(wt_rshift_round(0x8000, 16), 1);
    assert_int_equal(wt_rshift_round(-0x8001, 16), -1);
}

static void test_constants(void **state)
{
    (void)state;
    assert_int_equal(WT_X_INT(1), 65536);
    assert_int_equal(WT_X_INT(-2), -131072);
    assert_int_equal(WT_X_RATIO(1, 3), 21845);  /* 21845.33 */
    assert_int_equal(WT_X_RATIO(2, 3), 43691);  /* 43690.67 */
    assert_int_equal(WT_X_RATIO(1, 2), 32768);
}

static void test_add_sub(void **state)
{
    (void)state;
    assert_int_equal(wt_add(WT_X_INT(2), WT_X_INT(3)), WT_X_INT(5));
    assert_int_equal(wt_sub(WT_X_INT(2), WT_X_INT(3)), WT_X_INT(-1));
    assert_int_equal(wt_add(MAX32, 1), MAX32);
    assert_int_equal(wt_add(MAX32, MAX32), MAX32);
    assert_int_equal(wt_add(MIN32, -1), MIN32);
    assert_int_equal(wt_add(MIN32, MIN32), MIN32);
    assert_int_equal(wt_add(MAX32, MIN32), -1);
    assert_int_equal(wt_sub(MIN32, 1), MIN32);
    assert_int_equal(wt_sub(0, MIN32), MAX32);
    assert_int_equal(wt_sub(MAX32, -1), MAX32);
    assert_int_equal(wt_sub(-2, MAX32), MIN32);
    assert_int_equal(wt_w_add(MAX32, 256), MAX32);
    assert_int_equal(wt_w_add(MIN32, -256), MIN32);
    assert_int_equal(wt_w_add(256, 512), 768);
}

static void test_mul(void **state)
{
    (void)state;
    assert_int_equal(wt_mul(WT_X_INT(3), WT_X_RATIO(1, 2)), 98304);      /* 1.5 */
    assert_int_equal(wt_mul(WT_X_INT(-3), WT_X_RATIO(1, 2)), -98304);
    assert_int_equal(wt_mul(1, 32768), 1);    /* 0.5 LSB rounds up */
    assert_int_equal(wt_mul(-1, 32768), 0);   /* -0.5 LSB rounds up to 0 */
    assert_int_equal(wt_mul(1, 32767), 0);
    assert_int_equal(wt_mul(3, 65536), 3);
    assert_int_equal(wt_mul(MAX32, WT_X_INT(1)), MAX32);
    assert_int_equal(wt_mul(MIN32, WT_X_INT(1)), MIN32);
    assert_int_equal(wt_mul(MAX32, MAX32), MAX32);
    assert_int_equal(wt_mul(MIN32, MIN32), MAX32);
    assert_int_equal(wt_mul(MIN32, MAX32), MIN32);
    assert_int_equal(wt_mul(WT_X_INT(200), WT_X_INT(200)), MAX32);    /* 40000 > 32768 */
    assert_int_equal(wt_mul(WT_X_INT(-200), WT_X_INT(200)), MIN32);
    assert_int_equal(wt_mul(WT_X_INT(181), WT_X_INT(181)), WT_X_INT(32761));  /* just in range */
}

static void test_power_and_scale(void **state)
{
    (void)state;
    /* Q16.16 x Q16.16 -> Q23.8: 100 N*m x 50 rad/s = 5000 W */
    assert_int_equal(wt_power(WT_X_INT(100), WT_X_INT(50)), 5000 * 256);
    assert_int_equal(wt_power(WT_X_INT(-100), WT_X_INT(50)), -5000 * 256);
    assert_int_equal(wt_power(128, 65536), 1);      /* 0.5 W LSB rounds up */
    assert_int_equal(wt_power(127, 65536), 0);
    assert_int_equal(wt_power(WT_X_INT(30000), WT_X_INT(30000)), MAX32);  /* 9e8 W > 2^23 */
    assert_int_equal(wt_power(WT_X_INT(-30000), WT_X_INT(30000)), MIN32);
    assert_int_equal(wt_power(MAX32, MAX32), MAX32);
    assert_int_equal(wt_power(MIN32, MAX32), MIN32);
    /* Q23.8 x Q16.16 -> Q23.8 */
    assert_int_equal(wt_w_scale(1000 * 256, WT_X_RATIO(1, 4)), 250 * 256);
    assert_int_equal(wt_w_scale(-1000 * 256, WT_X_RATIO(1, 4)), -250 * 256);
    assert_int_equal(wt_w_scale(1, 32768), 1);
    assert_int_equal(wt_w_scale(-1, 32768), 0);
    assert_int_equal(wt_w_scale(MAX32, WT_X_INT(2)), MAX32);
    assert_int_equal(wt_w_scale(MIN32, WT_X_INT(2)), MIN32);
    assert_int_equal(wt_w_scale(MAX32, MIN32), MIN32);
}

static void test_state_conversions(void **state)
{
    (void)state;
    assert_true(wt_tk_from_x(WT_X_INT(300)) == (int64_t)300 << 48);
    assert_true(wt_tk_from_x(MAX32) == (int64_t)MAX32 << 32);
    assert_true(wt_tk_from_x(MIN32) == INT64_MIN);
    assert_int_equal(wt_tk_to_x(wt_tk_from_x(WT_X_INT(-40))), WT_X_INT(-40));
    assert_int_equal(wt_tk_to_x(wt_tk_from_x(MAX32)), MAX32);
    assert_int_equal(wt_tk_to_x(wt_tk_from_x(MIN32)), MIN32);
    /* rounding: half a Q16.16 LSB up, just below it down */
    assert_int_equal(wt_tk_to_x(Q48_LSB_OF_Q16 / 2), 1);
    assert_int_equal(wt_tk_to_x(Q48_LSB_OF_Q16 / 2 - 1), 0);
    assert_int_equal(wt_tk_to_x(-Q48_LSB_OF_Q16 / 2), 0);
    assert_int_equal(wt_tk_to_x(-Q48_LSB_OF_Q16 / 2 - 1), -1);
    /* top of the state's documented span (32768 K less half an LSB) */
    assert_int_equal(wt_tk_to_x(INT64_MAX - Q48_LSB_OF_Q16 / 2), MAX32);
    assert_int_equal(wt_tk_to_x(INT64_MIN), MIN32);
    /* the floor variant truncates toward -inf and spans the whole state */
    assert_int_equal(wt_tk_to_x_floor(Q48_LSB_OF_Q16 - 1), 0);
    assert_int_equal(wt_tk_to_x_floor(-1), -1);
    assert_int_equal(wt_tk_to_x_floor(INT64_MAX), MAX32);
    assert_int_equal(wt_tk_to_x_floor(INT64_MIN), MIN32);
    assert_int_equal(wt_tk_to_x_floor(wt_tk_from_x(WT_X_INT(300)) + 3), WT_X_INT(300));
}

static void test_integrate(void **state)
{
    (void)state;
    /* 1 W x 2^-10 K/W = 2^-10 K, exact in Q48 */
    wt_tk_t t = wt_tk_from_x(WT_X_INT(300));
    wt_integrate(&t, 256, (wt_gain_t)1 << 30);
    assert_true(t == ((int64_t)300 << 48) + ((int64_t)1 << 38));
    wt_integrate(&t, -256, (wt_gain_t)1 << 30);
    assert_true(t == (int64_t)300 << 48);
    /* no check on the state add (wt_num.h: inside the model's contract it
     * cannot overflow): at the contract's edges, the largest step either way
     * is exact and does not wrap (UBSan would stop the test) */
    const wt_tk_t top = ((int64_t)WT_T_STATE_MAX_K << 48) - 1;
    t = top;
    wt_integrate(&t, MAX32, INT32_MAX);
    assert_true(t == top + (int64_t)MAX32 * MAX32);
    t = -top;
    wt_integrate(&t, MIN32, INT32_MAX);
    assert_true(t == -top + (int64_t)MIN32 * MAX32);
    t = top;
    wt_integrate(&t, -256, 1 << 20);  /* exact */
    assert_true(t == top - ((int64_t)256 << 20));
}

/* A slow node's step: n times the tick's, exact; the n-fold held within
 * 2^62 (it would otherwise wrap the state at the contract's edge). */
static void test_integrate_n(void **state)
{
    (void)state;
    wt_tk_t t = wt_tk_from_x(WT_X_INT(300));
    wt_integrate_n(&t, 256, (wt_gain_t)1 << 30, 10);
    assert_true(t == ((int64_t)300 << 48) + 10 * ((int64_t)1 << 38));
    wt_integrate_n(&t, -256, (wt_gain_t)1 << 30, 10);
    assert_true(t == (int64_t)300 << 48);
    const int64_t lim = ((int64_t)1 << 62) / 10;
    const wt_tk_t top = ((int64_t)WT_T_STATE_MAX_K << 48) - 1;
    t = top;
    wt_integrate_n(&t, MAX32, INT32_MAX, 10);
    assert_true(t == top + 10 * lim);
    t = -top;
    wt_integrate_n(&t, MIN32, INT32_MAX, 10);
    assert_true(t == -top - 10 * lim);
    /* around the upper-word quick test's edge, h 2^32 = 0x0666666600000000
     * (h = floor(lim / 2^32)): beyond it and below lim exact, above lim held */
    const int32_t p_edge = 0x19999998;   /* p 2^30 = h 2^32 */
    for (int32_t k = 0; k < 2; k++) {
        t = 0;
        wt_integrate_n(&t, p_edge + k, (wt_gain_t)1 << 30, 10);
        assert_true(t == 10 * ((int64_t)(p_edge + k) << 30));
        t = 0;
        wt_integrate_n(&t, -(p_edge + k), (wt_gain_t)1 << 30, 10);
        assert_true(t == -10 * ((int64_t)(p_edge + k) << 30));
    }
    t = 0;
    wt_integrate_n(&t, p_edge + 2, (wt_gain_t)1 << 30, 10);   /* 0x0666666680000000 > lim */
    assert_true(t == 10 * lim);
    t = 0;
    wt_integrate_n(&t, p_edge - 1, (wt_gain_t)1 << 30, 10);   /* inside the quick test */
    assert_true(t == 10 * ((int64_t)(p_edge - 1) << 30));
}

static void test_ratio(void **state)
{
    (void)state;
    const wt_ratio_t r09 = (wt_ratio_t)llround(0.9 * 4294967296.0);
    /* 300 K x 0.9 kPa/K = 270 kPa, to the LSB */
    assert_true(llabs(wt_ratio_mul(WT_X_INT(300), r09) - WT_X_INT(270)) <= 1);
    assert_true(llabs(wt_ratio_mul(WT_X_INT(-300), r09) + WT_X_INT(270)) <= 1);
    /* the low partial product counts: 1 x (65535 / 2^32) is one LSB, not 0 */
    assert_int_equal(wt_ratio_mul(WT_X_INT(1), 0xFFFF), 1);
    assert_int_equal(wt_ratio_mul(WT_X_INT(1), (wt_ratio_t)1 << 32), WT_X_INT(1));
    assert_int_equal(wt_ratio_mul(WT_X_INT(30000), (wt_ratio_t)2 << 32), MAX32);
    assert_int_equal(wt_ratio_mul(WT_X_INT(-30000), (wt_ratio_t)2 << 32), MIN32);
    assert_int_equal(wt_ratio_mul(MAX32, (wt_ratio_t)1 << 32), MAX32);
    /* Q23.8 x Q31.32: 1000 W x 0.25 */
    assert_int_equal(wt_w_ratio(1000 * 256, (wt_ratio_t)1 << 30), 250 * 256);
    assert_int_equal(wt_w_ratio(-1000 * 256, (wt_ratio_t)1 << 30), -250 * 256);
    assert_int_equal(wt_w_ratio(2, (wt_ratio_t)1 << 30), 1);   /* 0.5 LSB up */
    assert_int_equal(wt_w_ratio(-2, (wt_ratio_t)1 << 30), 0);
    /* at the documented limit (ratio just below 0.5): no overflow, no saturation */
    assert_int_equal(wt_w_ratio(MAX32, ((wt_ratio_t)1 << 31) - 1), 1073741823);
    assert_int_equal(wt_w_ratio(MIN32, ((wt_ratio_t)1 << 31) - 1), -1073741823);
    /* init-time division */
    assert_true(wt_ratio_div(WT_X_INT(3), WT_X_INT(4)) == (wt_ratio_t)3 << 30);
    assert_true(wt_ratio_div(WT_X_INT(-3), WT_X_INT(4)) == -((wt_ratio_t)3 << 30));
    assert_true(wt_ratio_div(WT_X_INT(3), 0) == 0);
}

static void test_raw_conversions(void **state)
{
    (void)state;
    assert_int_equal(wt_x_from_raw(100, 1, 10, 0), WT_X_INT(10));
    assert_int_equal(wt_x_from_raw(0, 1, 10, -400), WT_X_INT(-40));
    assert_int_equal(wt_x_from_raw(1, 1, 3, 0), 21845);    /* 21845.33 */
    assert_int_equal(wt_x_from_raw(2, 1, 3, 0), 43691);    /* 43690.67 */
    assert_int_equal(wt_x_from_raw(-2, 1, 3, 0), -43691);  /* to nearest, both signs */
    assert_int_equal(wt_x_from_raw(-1, 1, 3, 0), -21845);
    assert_int_equal(wt_x_from_raw(-1, 1, 6, 0), -10923);  /* -10922.67: half of an even den */
    assert_int_equal(wt_x_from_raw(1, 1, 6, 0), 10923);
    assert_int_equal(wt_x_from_raw(3, 7, 2, 1), WT_X_INT(11));
    assert_int_equal(wt_x_from_raw(40000, 1, 1, 0), MAX32);
    assert_int_equal(wt_x_from_raw(-40000, 1, 1, 0), MIN32);
    assert_int_equal(wt_x_from_raw(32767, 1, 1, 0), WT_X_INT(32767));
    assert_int_equal(wt_x_from_raw(-32768, 1, 1, 0), MIN32);
    assert_int_equal(wt_x_to_raw(WT_X_INT(10), 1, 10, 0), 100);
    assert_int_equal(wt_x_to_raw(WT_X_INT(-40), 1, 10, -400), 0);
    assert_int_equal(wt_x_to_raw(WT_X_INT(11), 7, 2, 1), 3);
    assert_int_equal(wt_x_to_raw(WT_X_RATIO(1, 20), 1, 10, 0), 1);    /* 0.5 away from 0 */
    assert_int_equal(wt_x_to_raw(-WT_X_RATIO(1, 20), 1, 10, 0), -1);
    assert_int_equal(wt_x_to_raw(WT_X_RATIO(1, 25), 1, 10, 0), 0);    /* 0.4 */
    assert_int_equal(wt_x_to_raw(0, 1, 1, -100000), 100000);  /* the offset is in raw units x den */
    assert_int_equal(wt_x_to_raw(WT_X_INT(2), 1, 4, 100000), -99992);
    assert_int_equal(wt_x_to_raw(MAX32, 1, 1000000, 0), MAX32);
    assert_int_equal(wt_x_to_raw(MIN32, 1, 1000000, 0), MIN32);
    assert_int_equal(wt_x_to_raw(MAX32, 1, 1, 0), 32768);
    assert_int_equal(wt_x_to_raw(MIN32, 1, 1, 0), -32768);
}

/* wt_x_to_raw's quick form (a product rounded half up, where the scale
 * allows it) against the division, on scales with ties on both sides of 0
 * (the DBC's own output signals: tests/c/test_outputs_convert.c): every
 * value of a window around raw 0, where half up and half away part. */
#define QUICK_VS_EXACT(NUM, DEN, OFF)                                                                       \
    do {                                                                                                   \
        for (int32_t x = -(5 << 16); x <= (5 << 16); x++) {                                                \
            const int32_t off_x = (int32_t)(((int64_t)(OFF) << 16) / (DEN));                               \
            const int32_t v = x + off_x;                                                                   \
            if (wt_x_to_raw(v, NUM, DEN, OFF) != wt_x_to_raw_exact(v, NUM, DEN, OFF)) {                    \
                fail_msg("wt_x_to_raw(%ld, %d, %d, %d): %ld, the division %ld", (long)v, NUM, DEN, OFF,    \
                         (long)wt_x_to_raw(v, NUM, DEN, OFF), (long)wt_x_to_raw_exact(v, NUM, DEN, OFF));  \
            }                                                                                              \
        }                                                                                                  \
    } while (0)

static void test_raw_out_quick_form(void **state)
{
    (void)state;
    assert_int_equal(wt_x_to_raw(-WT_X_RATIO(1, 2), 1, 1, 0), -1);   /* a tie below 0: away from it */
    assert_int_equal(wt_x_to_raw(WT_X_RATIO(1, 2), 1, 1, 0), 1);
    assert_int_equal(wt_x_to_raw(WT_X_RATIO(1, 2), 2, 1, 3), -1);    /* (0.5 - 3) / 2 = -1.25 */
    QUICK_VS_EXACT(1, 1, 0);
    QUICK_VS_EXACT(2, 1, 3);
    QUICK_VS_EXACT(4, 5, 7);
    QUICK_VS_EXACT(1, 4, 2);
    QUICK_VS_EXACT(8, 3, 1000);
}

static void test_abs_min_max_clamp_floor(void **state)
{
    (void)state;
    assert_int_equal(wt_abs(WT_X_INT(-5)), WT_X_INT(5));
    assert_int_equal(wt_abs(WT_X_INT(5)), WT_X_INT(5));
    assert_int_equal(wt_abs(MIN32), MAX32);  /* saturates, does not stay negative */
    assert_int_equal(wt_min(3, -4), -4);
    assert_int_equal(wt_max(3, -4), 3);
    assert_int_equal(wt_clamp(WT_X_INT(5), 0, WT_X_INT(2)), WT_X_INT(2));
    assert_int_equal(wt_clamp(WT_X_INT(-5), 0, WT_X_INT(2)), 0);
    assert_int_equal(wt_clamp(WT_X_INT(1), 0, WT_X_INT(2)), WT_X_INT(1));
    assert_int_equal(wt_x_floor(WT_X_INT(3) + 65535), 3);
    assert_int_equal(wt_x_floor(WT_X_INT(7)), 7);
    assert_int_equal(wt_x_floor(MAX32), 32767);
}

/* wt_flux(g, t_a, t_b) for g in Q16.16, its bits as wt_num.h defines them:
 * 2 round_half_up(g 2^19 (t_a - t_b) 2^20 / 2^32) in Q23.8. */
static int32_t flux_ref(wt_x_t g, wt_x_t ta, wt_x_t tb)
{
    const int64_t prod = (int64_t)g * 8 * (((int64_t)ta - tb) * 16);
    return (int32_t)(((prod + ((int64_t)1 << 31)) >> 32) * 2);
}

static void test_flux(void **state)
{
    (void)state;
    assert_int_equal(wt_flux(wt_cond(WT_X_INT(2)), WT_X_INT(300), WT_X_INT(290)), 20 * 256);
    assert_int_equal(wt_flux(wt_cond(WT_X_INT(2)), WT_X_INT(290), WT_X_INT(300)), -20 * 256);
    /* the flux rounds in Q7, half up: 1/256 W is half its LSB (2 in Q8), 1/512 W rounds to 0 */
    assert_int_equal(wt_flux(wt_cond(256), WT_X_INT(1), 0), 2);
    assert_int_equal(wt_flux(wt_cond(128), WT_X_INT(1), 0), 0);
    assert_int_equal(wt_flux(wt_cond(256), 0, WT_X_INT(1)), 0);   /* -1/256 W: half up, to 0 */
    /* no saturation: at the contract's corners, the largest conductance
     * below WT_G_MAX_W_K and temperatures in [0, WT_T_STATE_MAX_K), within
     * one Q8 LSB of the exact product */
    const wt_x_t g_top = WT_X_INT(WT_G_MAX_W_K) - 1, t_top = WT_X_INT(WT_T_STATE_MAX_K) - 1;
    const int64_t exact = ((int64_t)g_top * t_top + ((int64_t)1 << 23)) >> 24;
    assert_true(exact < MAX32 && exact > 2147480000);  /* the corner is within 0.2 % of the top */
    assert_int_equal(wt_flux(wt_cond(g_top), t_top, 0), flux_ref(g_top, t_top, 0));
    assert_true(llabs(wt_flux(wt_cond(g_top), t_top, 0) - exact) <= 1);
    assert_int_equal(wt_flux(wt_cond(g_top), 0, t_top), flux_ref(g_top, 0, t_top));
    assert_true(llabs(wt_flux(wt_cond(g_top), 0, t_top) + exact) <= 1);
    assert_int_equal(wt_flux(wt_cond(-g_top), t_top, 0), flux_ref(-g_top, t_top, 0));
    /* 4096 W/K x 2000 K = 8.2e6 W, just below the Q23.8 top */
    assert_int_equal(wt_flux(wt_cond(WT_X_INT(4095)), WT_X_INT(2000), 0), 4095 * 2000 * 256);
}

static double rad_double(double c_q16, double ta, double tb)
{
    ta = fmin(fmax(ta, 0.0), 2048.0);
    tb = fmin(fmax(tb, 0.0), 2048.0);
    return c_q16 / 65536.0 * (pow(ta, 4) - pow(tb, 4)) / 1099511627776.0;
}

static void test_radiation(void **state)
{
    (void)state;
    const wt_x_t c = 197000;  /* about sigma / k_geom * 2^40 for a road car's brake */
    const double cases[][2] = { { 350, 800 }, { 800, 350 }, { 300, 300 }, { 2048, 0 }, { 0, 2048 }, { 1000, 999 } };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        const double want = rad_double(c, cases[i][0], cases[i][1]);
        const double got = wt_radiation(c, WT_X_INT((int32_t)cases[i][0]), WT_X_INT((int32_t)cases[i][1])) / 256.0;
        if (fabs(got - want) > 1e-4 * fabs(want) + 0.01) {
            fail_msg("radiation %g -> %g K: got %.4f W, want %.4f W", cases[i][0], cases[i][1], got, want);
        }
    }
    /* clamped to [0, 2048] K, the sign kept */
    assert_int_equal(wt_radiation(c, WT_X_INT(3000), WT_X_INT(300)), wt_radiation(c, WT_X_INT(2048), WT_X_INT(300)));
    assert_int_equal(wt_radiation(c, WT_X_INT(-50), WT_X_INT(300)), wt_radiation(c, 0, WT_X_INT(300)));
    assert_int_equal(wt_radiation(c, MAX32, MIN32), wt_radiation(c, WT_X_INT(2048), 0));
    assert_true(wt_radiation(c, MAX32, MIN32) > 0);
    /* the largest coefficient at the clamp: in range, no saturation */
    const double top = rad_double(MAX32, 2048, 0);
    assert_true(top < 8388608.0);
    assert_true(fabs(wt_radiation(MAX32, WT_X_INT(2048), 0) / 256.0 - top) <= 1e-4 * top);
    assert_true(fabs(wt_radiation(MAX32, 0, WT_X_INT(2048)) / 256.0 + top) <= 1e-4 * top);
}

/* A prepared share (wt_share) times a value: the same bits as wt_mul_fit,
 * for |a| below WT_SHARE_A_MAX units and shares in [-1, 1], their ends, LSB
 * steps and pseudo-random ones. */
static void test_mul_share_same_bits(void **state)
{
    (void)state;
    const wt_x_t a_top = WT_X_INT(WT_SHARE_A_MAX) - 1;
    const wt_x_t as[] = { 0, 1, -1, 2, -2, 32767, 32768, -32768, WT_X_INT(1), a_top, -a_top, a_top - 1, -a_top + 1,
                          WT_X_INT(4095), WT_X_INT(-2047) };
    const wt_x_t ks[] = { 0, 1, -1, 2, 32767, 32768, 32769, 65535, WT_X_INT(1), -WT_X_INT(1), -65535, 21845 };
    uint32_t seed = 2463534242u;
    for (size_t i = 0; i < sizeof as / sizeof as[0]; i++) {
        for (size_t j = 0; j < sizeof ks / sizeof ks[0]; j++) {
            assert_int_equal(wt_mul_share_fit(as[i], wt_share(ks[j])), wt_mul_fit(as[i], ks[j]));
        }
    }
    for (int n = 0; n < 100000; n++) {
        seed ^= seed << 13; seed ^= seed >> 17; seed ^= seed << 5;
        const wt_x_t a = (wt_x_t)((int64_t)(seed % (2u * (uint32_t)a_top + 1u)) - a_top);
        seed ^= seed << 13; seed ^= seed >> 17; seed ^= seed << 5;
        const wt_x_t k = (wt_x_t)((int32_t)(seed % (2u * 65536u + 1u)) - 65536);
        if (wt_mul_share_fit(a, wt_share(k)) != wt_mul_fit(a, k)) {
            fail_msg("share %d x %d: %d, want %d", a, k, wt_mul_share_fit(a, wt_share(k)), wt_mul_fit(a, k));
        }
    }
}

/* wt_radiation_fit (wt_radiation_k4_fit's SMMULR forms) against
 * wt_radiation (the 64-bit forms and the clamps, which in [0,
 * WT_RAD_T_MAX_K) change nothing): the same bits, at the range's ends, LSB
 * steps and pseudo-random temperatures, for coefficients up to the largest. */
static void test_radiation_fit_same_bits(void **state)
{
    (void)state;
    const wt_x_t top = WT_X_INT(WT_RAD_T_MAX_K) - 1;
    const wt_x_t ts[] = { 0, 1, 2, 65535, WT_X_INT(1), WT_X_INT(293), WT_X_INT(1000) + 7, top - 1, top };
    const wt_x_t cs[] = { 1, 197000, 65536, 1 << 20, MAX32 };
    for (size_t i = 0; i < sizeof ts / sizeof ts[0]; i++) {
        for (size_t j = 0; j < sizeof ts / sizeof ts[0]; j++) {
            for (size_t k = 0; k < sizeof cs / sizeof cs[0]; k++) {
                assert_int_equal(wt_radiation_fit(cs[k], ts[i], ts[j]), wt_radiation(cs[k], ts[i], ts[j]));
            }
        }
    }
    uint32_t seed = 88172645u;
    for (int n = 0; n < 200000; n++) {
        seed ^= seed << 13; seed ^= seed >> 17; seed ^= seed << 5;
        const wt_x_t ta = (wt_x_t)(seed % ((uint32_t)top + 1u));
        seed ^= seed << 13; seed ^= seed >> 17; seed ^= seed << 5;
        const wt_x_t tb = (wt_x_t)(seed % ((uint32_t)top + 1u));
        const wt_x_t c = (wt_x_t)(seed >> 12);
        if (wt_radiation_fit(c, ta, tb) != wt_radiation(c, ta, tb)) {
            fail_msg("radiation fit %d -> %d (c %d): %d, want %d", ta, tb, c, wt_radiation_fit(c, ta, tb),
                     wt_radiation(c, ta, tb));
        }
        /* and within the bound of test_radiation of the exact power (the
         * squares each rounded to 1/256 K^2, the steps after them) */
        const double want = rad_double(c, ta / 65536.0, tb / 65536.0), got = wt_radiation_fit(c, ta, tb) / 256.0;
        if (fabs(got - want) > 1e-4 * fabs(want) + 0.01) {
            fail_msg("radiation fit %d -> %d (c %d): %.4f W, exact %.4f W", ta, tb, c, got, want);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sat32),
        cmocka_unit_test(test_rshift_round_half_up),
        cmocka_unit_test(test_constants),
        cmocka_unit_test(test_add_sub),
        cmocka_unit_test(test_mul),
        cmocka_unit_test(test_power_and_scale),
        cmocka_unit_test(test_state_conversions),
        cmocka_unit_test(test_integrate),
        cmocka_unit_test(test_integrate_n),
        cmocka_unit_test(test_ratio),
        cmocka_unit_test(test_raw_conversions),
        cmocka_unit_test(test_raw_out_quick_form),
        cmocka_unit_test(test_abs_min_max_clamp_floor),
        cmocka_unit_test(test_flux),
        cmocka_unit_test(test_radiation),
        cmocka_unit_test(test_mul_share_same_bits),
        cmocka_unit_test(test_radiation_fit_same_bits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
