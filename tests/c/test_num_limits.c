/*
 * wt_num.h at the edges of its types (fixed build, under UBSan): the rounding
 * shift against an exact 128-bit reference, and every narrowing at +-INT64 and
 * +-INT32, where a saturated node temperature used to overflow; the
 * operations without saturation exact over their contract's whole range.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <cmocka.h>

#include "wt_num.h"
#include "wt_port.h"

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    (void)port; (void)id; (void)data; (void)len;
    return WT_PORT_OK;
}

__extension__ typedef __int128 i128_t;

/* floor((v + 2^(s-1)) / 2^s) in 128 bits */
static int64_t rshift_round_exact(int64_t v, unsigned s)
{
    i128_t n = (i128_t)v + ((i128_t)1 << (s - 1u));
    i128_t d = (i128_t)1 << s;
    i128_t q = n / d;
    if ((n % d != 0) && (n < 0)) { q -= 1; }
    return (int64_t)q;
}

static uint64_t s_rng = 0x9E3779B97F4A7C15u;
static int64_t next_random(void)
{
    s_rng ^= s_rng << 13;
    s_rng ^= s_rng >> 7;
    s_rng ^= s_rng << 17;
    return (int64_t)s_rng;
}

static void test_rshift_round_matches_exact(void **state)
{
    static const int64_t edges[] = { INT64_MAX, INT64_MIN, INT64_MAX - 1, INT64_MIN + 1, 0, 1, -1,
                                     ((int64_t)1 << 31), -((int64_t)1 << 31), ((int64_t)1 << 31) - 1 };
    static const unsigned shifts[] = { 1u, 8u, 16u, 24u, 32u, 40u, 48u, 62u };
    size_t i, j;
    int n;
    (void)state;
    for (i = 0; i < sizeof edges / sizeof edges[0]; i++) {
        for (j = 0; j < sizeof shifts / sizeof shifts[0]; j++) {
            assert_true(wt_rshift_round(edges[i], shifts[j]) == rshift_round_exact(edges[i], shifts[j]));
        }
    }
    for (n = 0; n < 100000; n++) {
        const int64_t v = next_random();
        const unsigned s = 1u + (unsigned)((uint64_t)next_random() % 62u);
        assert_true(wt_rshift_round(v, s) == rshift_round_exact(v, s));
    }
}

static void test_narrowings_saturate(void **state)
{
    (void)state;
    assert_int_equal(wt_tk_to_x(INT64_MAX), INT32_MAX);
    assert_int_equal(wt_tk_to_x(INT64_MIN), INT32_MIN);
    assert_int_equal(wt_tk_to_x_floor(INT64_MAX), INT32_MAX);
    assert_int_equal(wt_tk_to_x_floor(INT64_MIN), INT32_MIN);
    assert_int_equal(wt_sat32((int64_t)INT32_MAX + 1), INT32_MAX);
    assert_int_equal(wt_sat32((int64_t)INT32_MIN - 1), INT32_MIN);
    assert_int_equal(wt_sat32(INT64_MAX), INT32_MAX);
    assert_int_equal(wt_sat32(INT64_MIN), INT32_MIN);
    assert_int_equal(wt_add(INT32_MAX, 1), INT32_MAX);
    assert_int_equal(wt_sub(INT32_MIN, 1), INT32_MIN);
    assert_int_equal(wt_mul(INT32_MAX, INT32_MAX), INT32_MAX);
    assert_int_equal(wt_mul(INT32_MIN, INT32_MAX), INT32_MIN);
    assert_int_equal(wt_mul(INT32_MIN, INT32_MIN), INT32_MAX);
    assert_int_equal(wt_power(INT32_MAX, INT32_MAX), INT32_MAX);
    assert_int_equal(wt_w_scale(INT32_MIN, INT32_MAX), INT32_MIN);
    assert_int_equal(wt_x_to_raw(INT32_MAX, 1, 100, 0), 3276800);   /* 32768 K at 0.01 K per raw */
    assert_int_equal(wt_x_from_raw(INT32_MAX, 1, 1, 0), INT32_MAX);
    assert_int_equal(wt_x_from_raw(INT32_MIN, 1, 1, 0), INT32_MIN);
}

/* The operations without saturation (wt_num.h: wt_flux, the *_fit ones,
 * wt_integrate's add) are exact (wt_flux: its Q7 rounding, within one Q8 LSB) over the whole range their contract gives,
 * against a 128-bit reference: random operands inside it, and its corners. */
static void test_unsaturated_ops_exact_in_contract(void **state)
{
    const int64_t g_span = (int64_t)WT_G_MAX_W_K << 16, t_span = (int64_t)WT_T_STATE_MAX_K << 16;
    int n;
    (void)state;
    for (n = 0; n < 200000; n++) {
        const wt_x_t g = (wt_x_t)(next_random() % g_span);            /* |g| < G_MAX */
        const wt_x_t ta = (wt_x_t)((uint64_t)next_random() % (uint64_t)t_span);
        const wt_x_t tb = (n < 4) ? (wt_x_t)((n & 1) ? 0 : t_span - 1) : (wt_x_t)((uint64_t)next_random() % (uint64_t)t_span);
        const i128_t prod = (i128_t)g * ((i128_t)ta - tb);
        /* wt_flux rounds in Q7 (wt_num.h): its bits, and within one Q8 LSB of the exact flux */
        const int32_t flux = wt_flux(wt_cond(g), ta, tb);
        assert_true(flux == 2 * rshift_round_exact((int64_t)(prod * 128), 32));
        const i128_t err_q32 = (i128_t)flux * ((i128_t)1 << 24) - prod;   /* in Q32 */
        assert_true(err_q32 <= ((i128_t)1 << 24) && err_q32 >= -((i128_t)1 << 24));
        const wt_x_t k = (wt_x_t)((uint64_t)next_random() % 65537u);    /* a share in [0, 1] */
        const wt_w_t p = (wt_w_t)next_random();
        assert_true(wt_w_scale_fit(p, k) == rshift_round_exact((int64_t)p * k, 16));
        assert_true(wt_mul_fit(g, k) == rshift_round_exact((int64_t)g * k, 16));
        wt_tk_t t = (wt_tk_t)((uint64_t)next_random() % ((uint64_t)WT_T_STATE_MAX_K << 48));
        const wt_tk_t t0 = t;
        const wt_gain_t gain = (wt_gain_t)next_random();
        wt_integrate(&t, p, gain);
        assert_true((i128_t)t == (i128_t)t0 + (i128_t)p * gain);
    }
}

/* At the contract's top, the largest step either way, without a wrap; the
 * power a node sums still saturates, in the add of the estimator's source
 * (wt_w_add, what wt_model.c's load_source uses). */
static void test_integrate_at_the_contract_edge(void **state)
{
    wt_tk_t t = ((int64_t)WT_T_STATE_MAX_K << 48) - 1;
    (void)state;
    wt_integrate(&t, INT32_MAX, INT32_MAX);
    assert_true(t == ((int64_t)WT_T_STATE_MAX_K << 48) - 1 + (int64_t)INT32_MAX * INT32_MAX);
    t = -(((int64_t)WT_T_STATE_MAX_K << 48) - 1);
    wt_integrate(&t, INT32_MIN, INT32_MAX);
    assert_true(t == -(((int64_t)WT_T_STATE_MAX_K << 48) - 1) + (int64_t)INT32_MIN * INT32_MAX);
    assert_int_equal(wt_w_add(INT32_MAX - 5, 100), INT32_MAX);
    assert_int_equal(wt_w_add(INT32_MIN + 5, -100), INT32_MIN);
}

/* wt_x_to_raw: with num a power of two (the DBC's outputs) the division is a
 * shift; both paths round half away from zero, against a 128-bit reference,
 * and the saturating add and subtract against the 64-bit sum. */
static int64_t to_raw_exact(wt_x_t x, int32_t num, int32_t den, int32_t off)
{
    const i128_t n = (i128_t)x * den - (i128_t)off * 65536, d = (i128_t)num * 65536;
    const i128_t q = (n >= 0) ? (n + d / 2) / d : -((-n + d / 2) / d);
    return (q > INT32_MAX) ? INT32_MAX : (q < INT32_MIN) ? INT32_MIN : (int64_t)q;
}

static void test_to_raw_and_add_exact(void **state)
{
    static const int32_t nums[] = { 1, 2, 4, 3, 5 }, dens[] = { 1, 20, 100, 1000 }, offs[] = { 0, 27315, -4463 };
    int n;
    (void)state;
    for (n = 0; n < 300000; n++) {
        const wt_x_t xv = (wt_x_t)next_random();
        const int32_t num = nums[(uint64_t)next_random() % 5u], den = dens[(uint64_t)next_random() % 4u];
        const int32_t off = offs[(uint64_t)next_random() % 3u];
        assert_true(wt_x_to_raw(xv, num, den, off) == to_raw_exact(xv, num, den, off));
        const int32_t a = (int32_t)next_random(), b = (n & 1) ? (int32_t)next_random() : (int32_t)(next_random() % 1000);
        const int64_t sum = (int64_t)a + b, diff = (int64_t)a - b;
        assert_true(wt_add(a, b) == ((sum > INT32_MAX) ? INT32_MAX : (sum < INT32_MIN) ? INT32_MIN : sum));
        assert_true(wt_sub(a, b) == ((diff > INT32_MAX) ? INT32_MAX : (diff < INT32_MIN) ? INT32_MIN : diff));
    }
    assert_int_equal(wt_x_to_raw(WT_X_RATIO(1, 200), 1, 100, 0), 1);     /* 0.005 -> 0.5 raw: away from zero */
    assert_int_equal(wt_x_to_raw(-WT_X_RATIO(1, 200), 1, 100, 0), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_rshift_round_matches_exact),
        cmocka_unit_test(test_narrowings_saturate),
        cmocka_unit_test(test_unsaturated_ops_exact_in_contract),
        cmocka_unit_test(test_integrate_at_the_contract_edge),
        cmocka_unit_test(test_to_raw_and_add_exact),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
