/*
 * wt_x_to_raw (firmware/core/wt_num.h) for the DBC's output signals: its
 * quick form -- one product, rounded half up, for the signals whose scale
 * allows it -- against wt_x_to_raw_exact, the division it stands for, with
 * the signals' own constants (build/gen/wt_can_scale.h), so that the app's
 * TO_RAW compiles the same code as here.
 *
 * For each signal: every Q16.16 value from three raw units below the
 * signal's range up to 2,000 raw units into it and around the raw value 0
 * (where the two roundings part), every fifth value across the rest, and
 * every exact tie (x den - m 2^16 an odd multiple of num 2^15) across the
 * whole range, where half up and half away from zero differ below 0.
 * The same values through wt_x_to_raw_held, the app's TO_RAW, against the
 * division held within the signal's raw range, and its flag.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#include "wt_can_scale.h"
#include "wt_num.h"
#include "wt_port.h"

/* the app is linked with every app test; this one sends nothing */
wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    (void)port; (void)id; (void)data; (void)len;
    return WT_PORT_OK;
}

typedef struct {
    const char *name;
    int32_t (*quick)(wt_x_t x);
    int32_t (*exact)(wt_x_t x);
    int32_t (*held)(wt_x_t x, uint8_t *was_held);
    int32_t num, den, off, raw_min, raw_max;
} out_signal_t;

#define OUT_SIGNAL(SIG)                                                                                    \
    static int32_t quick_##SIG(wt_x_t x)                                                                    \
    {                                                                                                       \
        return wt_x_to_raw(x, WT_CAN_##SIG##_NUM, WT_CAN_##SIG##_DEN, WT_CAN_##SIG##_OFF);                   \
    }                                                                                                       \
    static int32_t exact_##SIG(wt_x_t x)                                                                    \
    {                                                                                                       \
        return wt_x_to_raw_exact(x, WT_CAN_##SIG##_NUM, WT_CAN_##SIG##_DEN, WT_CAN_##SIG##_OFF);             \
    }                                                                                                       \
    static int32_t held_##SIG(wt_x_t x, uint8_t *was_held)                                                  \
    {                                                                                                       \
        return wt_x_to_raw_held(x, WT_CAN_##SIG##_NUM, WT_CAN_##SIG##_DEN, WT_CAN_##SIG##_OFF,               \
                                WT_CAN_##SIG##_RAW_MIN, WT_CAN_##SIG##_RAW_MAX, was_held);                  \
    }
#define OUT_ROW(SIG) { #SIG, quick_##SIG, exact_##SIG, held_##SIG, WT_CAN_##SIG##_NUM, WT_CAN_##SIG##_DEN, WT_CAN_##SIG##_OFF, \
                       WT_CAN_##SIG##_RAW_MIN, WT_CAN_##SIG##_RAW_MAX }

OUT_SIGNAL(TLINERPREDFL)
OUT_SIGNAL(PTYREPREDFL)
OUT_SIGNAL(TGASPREDFL)
OUT_SIGNAL(TDISCPREDFL)
OUT_SIGNAL(TRIMPREDFL)
OUT_SIGNAL(TBULKPREDFL)
OUT_SIGNAL(TSURFPREDFL)

static const out_signal_t SIGNALS[] = {
    OUT_ROW(TLINERPREDFL), OUT_ROW(PTYREPREDFL), OUT_ROW(TGASPREDFL), OUT_ROW(TDISCPREDFL),
    OUT_ROW(TRIMPREDFL), OUT_ROW(TBULKPREDFL), OUT_ROW(TSURFPREDFL),
};

/* The Q16.16 value whose raw value is r (rounded down), for r within the signal. */
static int64_t x_of_raw(const out_signal_t *sig, int64_t raw)
{
    const int64_t n = (raw * sig->num + sig->off) * 65536;
    return (n >= 0) ? n / sig->den : -((-n + sig->den - 1) / sig->den);
}

static unsigned long s_checked;

static void check(const out_signal_t *sig, int64_t x64)
{
    if ((x64 < INT32_MIN) || (x64 > INT32_MAX)) { return; }
    const wt_x_t x = (wt_x_t)x64;
    const int32_t quick = sig->quick(x), exact = sig->exact(x);
    /* the app's form: the division, then held within the raw range */
    const int32_t want_held = (exact < sig->raw_min) ? sig->raw_min : (exact > sig->raw_max) ? sig->raw_max : exact;
    uint8_t was_held = 0u;
    const int32_t held = sig->held(x, &was_held);
    s_checked++;
    if (quick != exact) {
        fail_msg("%s: x = %ld (%.6f): wt_x_to_raw %ld, the division %ld", sig->name, (long)x, (double)x / 65536.0,
                 (long)quick, (long)exact);
    }
    if ((held != want_held) || (was_held != (uint8_t)(want_held != exact))) {
        fail_msg("%s: x = %ld (%.6f): wt_x_to_raw_held %ld (held %u), the division held %ld (held %u)", sig->name,
                 (long)x, (double)x / 65536.0, (long)held, (unsigned)was_held, (long)want_held,
                 (unsigned)(want_held != exact));
    }
}

static void sweep(const out_signal_t *sig, int64_t lo, int64_t hi, int64_t stride)
{
    for (int64_t x = lo; x <= hi; x += stride) { check(sig, x); }
}

static void test_quick_form_is_the_division(void **state)
{
    (void)state;
    for (size_t i = 0; i < sizeof SIGNALS / sizeof SIGNALS[0]; i++) {
        const out_signal_t *sig = &SIGNALS[i];
        const unsigned long before = s_checked;
        const int64_t lo = x_of_raw(sig, (int64_t)sig->raw_min - 3), hi = x_of_raw(sig, (int64_t)sig->raw_max + 3);
        sweep(sig, lo, x_of_raw(sig, (int64_t)sig->raw_min + 2000), 1);
        sweep(sig, x_of_raw(sig, -3), x_of_raw(sig, 3), 1);
        sweep(sig, lo, hi, 5);
        /* the ties: x den = k num 2^16 + num 2^15 + off 2^16 (mod den) */
        for (int64_t k = (int64_t)sig->raw_min - 3; k <= (int64_t)sig->raw_max + 3; k++) {
            const int64_t n = (k * sig->num + sig->off) * 65536 + (int64_t)sig->num * 32768;
            if (n % sig->den == 0) {
                check(sig, n / sig->den);
                check(sig, n / sig->den - 1);
                check(sig, n / sig->den + 1);
            }
        }
        printf("  %-14s num %ld den %ld off %ld: %lu values agree\n", sig->name, (long)sig->num, (long)sig->den,
               (long)sig->off, s_checked - before);
    }
}

/* Values far outside every signal (the app clamps the raw value, wt_app.c
 * to_raw): the exact form's saturation, taken by the quick form too. */
static void test_quick_form_far_outside(void **state)
{
    (void)state;
    static const wt_x_t far[] = { INT32_MIN, INT32_MIN + 1, -WT_X_INT(20000), -1, 0, 1, WT_X_INT(20000),
                                  INT32_MAX - 1, INT32_MAX };
    for (size_t i = 0; i < sizeof SIGNALS / sizeof SIGNALS[0]; i++) {
        for (size_t j = 0; j < sizeof far / sizeof far[0]; j++) { check(&SIGNALS[i], far[j]); }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_quick_form_is_the_division),
        cmocka_unit_test(test_quick_form_far_outside),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
