#include "wt_inputs.h"
#include "wt_can_scale.h"

/* The scales are the generated compile-time constants, passed to inline
 * functions: the divisions by den fold into multiplications.  The corners'
 * signals go through one loop with the FL scales (wt_tpms_to_model() too):
 * hold the DBC to that. */
#define WT_SAME_SIG(A, B) (WT_CAN_##A##_NUM == WT_CAN_##B##_NUM && WT_CAN_##A##_DEN == WT_CAN_##B##_DEN \
    && WT_CAN_##A##_OFF == WT_CAN_##B##_OFF && WT_CAN_##A##_RAW_MIN == WT_CAN_##B##_RAW_MIN \
    && WT_CAN_##A##_RAW_MAX == WT_CAN_##B##_RAW_MAX)
_Static_assert(WT_SAME_SIG(PTYREFL, PTYREFR) && WT_SAME_SIG(PTYREFL, PTYRERL) && WT_SAME_SIG(PTYREFL, PTYRERR),
               "TPMS pressure signals differ between corners");
_Static_assert(WT_SAME_SIG(TTYREGASFL, TTYREGASFR) && WT_SAME_SIG(TTYREGASFL, TTYREGASRL)
               && WT_SAME_SIG(TTYREGASFL, TTYREGASRR), "TPMS temperature signals differ between corners");
_Static_assert(WT_SAME_SIG(NWHEELFL, NWHEELFR) && WT_SAME_SIG(NWHEELFL, NWHEELRL) && WT_SAME_SIG(NWHEELFL, NWHEELRR),
               "wheel speed signals differ between corners");
_Static_assert(WT_SAME_SIG(BLANKINGFL, BLANKINGFR) && WT_SAME_SIG(BLANKINGFL, BLANKINGRL)
               && WT_SAME_SIG(BLANKINGFL, BLANKINGRR), "blanking signals differ between corners");

#ifdef WT_REFERENCE_DOUBLE
#define X_FROM_RAW(r, num, den, off) wt_x_from_raw((r), (num), (den), (off))
#else
/*
 * wt_x_from_raw() without its 64-bit division (a libgcc __aeabi_ldivmod call
 * of ~55 instructions on a Cortex-M4): with m = raw num + off and
 * 65536 = q den + r,
 *     (65536 m + den/2) / den = q m + (r m + den/2) / den      (m >= 0)
 * and the same with the sign of m outside (the rounding is symmetric).
 * r |m| + den/2 fits in 32 bits for every DBC value once clamped (asserted
 * below), so the division is a 32-bit one, by a constant: a multiplication
 * by its reciprocal (inlined with the signal's generated scale; q and r fold
 * at compile time).  The result's magnitude, 65536 |m| / den rounded, is
 * below 2^31 for every value of every signal (asserted below: their
 * physical ranges lie inside Q16.16's), so it is taken in 32 bits with no
 * saturation.  Bit-identical to
 * wt_x_from_raw over every raw value of every signal
 * (tests/py/test_arm_inputs.py).
 */
static inline __attribute__((always_inline)) wt_x_t x_from_raw_div32(int32_t raw, int32_t num, int32_t den_s,
                                                                        int32_t off)
{
    const int32_t m = raw * num + off;
    const uint32_t a = (m < 0) ? (uint32_t)0u - (uint32_t)m : (uint32_t)m;
    const uint32_t den = (uint32_t)den_s;
    const uint32_t q = 65536u / den;
    const uint32_t r = 65536u - q * den;
    const uint32_t mag = a * q + (a * r + den / 2u) / den;   /* below 2^31: WT_Q16_OK */
    return (m < 0) ? -(int32_t)mag : (int32_t)mag;
}
#define X_FROM_RAW(r, num, den, off) x_from_raw_div32((r), (num), (den), (off))
/* |m| = |raw num + off| of a signal at a raw value, in 64 bits */
#define WT_ABS_M(RAW, NAME) \
    ((((RAW) * WT_CAN_##NAME##_NUM + WT_CAN_##NAME##_OFF) < 0 ? -((RAW) * WT_CAN_##NAME##_NUM + WT_CAN_##NAME##_OFF) \
      : ((RAW) * WT_CAN_##NAME##_NUM + WT_CAN_##NAME##_OFF)) * 1LL)
/* OK(NAME) for every input signal the app converts */
#define WT_EVERY_INPUT(OK) \
    (OK(NWHEELFL) && OK(NWHEELFR) && OK(NWHEELRL) && OK(NWHEELRR) && OK(PBRAKEF) && OK(PBRAKER) && OK(ALONG) \
     && OK(ALAT) && OK(YAWRATE) && OK(RTHROTTLE) && OK(TAIR) && OK(TTRACK) && OK(BLANKINGFL) && OK(BLANKINGFR) \
     && OK(BLANKINGRL) && OK(BLANKINGRR) && OK(PTYREFL) && OK(TTYREGASFL))
/* r |m| + den/2 < 2^32 at both ends of the signal's range (r < den) */
#define WT_DIV32_END(RAW, NAME) (WT_ABS_M(RAW, NAME) * WT_CAN_##NAME##_DEN < 4294967296LL / 2)
#define WT_DIV32_OK(NAME) (WT_DIV32_END(WT_CAN_##NAME##_RAW_MIN, NAME) && WT_DIV32_END(WT_CAN_##NAME##_RAW_MAX, NAME) \
                           && WT_CAN_##NAME##_DEN > 0 && WT_CAN_##NAME##_DEN <= 65536)
_Static_assert(WT_EVERY_INPUT(WT_DIV32_OK), "a DBC scale too large for the 32-bit division of x_from_raw_div32");
/* 65536 |m| / den + 1 < 2^31 at both ends of the signal's range */
#define WT_Q16_END(RAW, NAME) (WT_ABS_M(RAW, NAME) * 65536LL / WT_CAN_##NAME##_DEN + 1 < 2147483648LL)
#define WT_Q16_OK(NAME) (WT_Q16_END(WT_CAN_##NAME##_RAW_MIN, NAME) && WT_Q16_END(WT_CAN_##NAME##_RAW_MAX, NAME))
_Static_assert(WT_EVERY_INPUT(WT_Q16_OK),
               "a DBC signal whose range does not fit Q16.16 (x_from_raw_div32 takes it in 32 bits)");
#endif

#ifndef WT_REFERENCE_DOUBLE
/* x_from_raw_div32 for a signal whose |m| = |raw num + off| stays below
 * 2^16 over its clamped range (the caller's compile-time test): then
 * 65536 |m| + den/2 < 2^32, and (65536 |m| + den/2) / den is one 32-bit
 * division by a constant (a UMULL and a shift), the same value as
 * x_from_raw_div32's q |m| + (r |m| + den/2) / den (65536 |m| = q |m| den +
 * r |m|), without its two products.  A range whose m is >= 0 at both ends
 * (so throughout) takes no sign (tests/py/test_arm_inputs.py: bit-identical to wt_x_from_raw over
 * every raw value of every signal). */
static inline __attribute__((always_inline)) wt_x_t x_from_raw_small(int32_t raw, int32_t num, int32_t den_s,
                                                                        int32_t off, int non_negative)
{
    const int32_t m = raw * num + off;
    const uint32_t den = (uint32_t)den_s;
    if (non_negative) { return (wt_x_t)((((uint32_t)m << 16) + den / 2u) / den); }
    const uint32_t a = (m < 0) ? (uint32_t)0u - (uint32_t)m : (uint32_t)m;
    const uint32_t mag = ((a << 16) + den / 2u) / den;
    return (m < 0) ? -(int32_t)mag : (int32_t)mag;
}
/* |m| at a raw value, for the compile-time test */
#define M_ABS(r, num, off) ((((r) * (num) + (off)) < 0) ? -((r) * (num) + (off)) : ((r) * (num) + (off)))
#endif

/* Clamp raw into the signal's range, convert; *clamped |= 1 when it was
 * outside.  The common case, inside, one unsigned compare. */
static inline __attribute__((always_inline)) wt_x_t convert(int32_t raw, int32_t num, int32_t den, int32_t off,
                                                              int32_t raw_min, int32_t raw_max, int *clamped)
{
    int32_t r = raw;
    if (__builtin_expect((uint32_t)r - (uint32_t)raw_min > (uint32_t)raw_max - (uint32_t)raw_min, 0)) {
        r = (r < raw_min) ? raw_min : raw_max;
        *clamped = 1;
    }
#ifndef WT_REFERENCE_DOUBLE
    if ((M_ABS(raw_min, num, off) < 65536) && (M_ABS(raw_max, num, off) < 65536) && (den > 0) && (den < 65536)) {
        return x_from_raw_small(r, num, den, off, ((raw_min * num + off) >= 0) && ((raw_max * num + off) >= 0));
    }
#endif
    return X_FROM_RAW(r, num, den, off);
}
#define CONVERT(SIG, raw, clamped) convert((raw), WT_CAN_##SIG##_NUM, WT_CAN_##SIG##_DEN, WT_CAN_##SIG##_OFF, \
                                           WT_CAN_##SIG##_RAW_MIN, WT_CAN_##SIG##_RAW_MAX, (clamped))

uint32_t wt_inputs_fast_to_model(const wt_raw_inputs_t *raw, wt_model_inputs_t *out)
{
    uint32_t mask = 0u;
    int c;
    int clamped;

    for (c = 0; c < WT_CORNERS; c++) {
        clamped = 0;
        out->omega_rad_s[c] = CONVERT(NWHEELFL, raw->n_wheel[c], &clamped);
        if (clamped) { mask |= WT_IN_BIT(WT_IN_WHEEL_FL + c); }
    }
    for (c = 0; c < WT_AXLES; c++) {
        clamped = 0;
        out->p_brake_bar[c] = (c == 0) ? CONVERT(PBRAKEF, raw->p_brake[c], &clamped)
                                   : CONVERT(PBRAKER, raw->p_brake[c], &clamped);
        if (clamped) { mask |= WT_IN_BIT(WT_IN_BRAKE_F + c); }
    }

    clamped = 0;
    out->a_long_ms2 = CONVERT(ALONG, raw->a_long, &clamped);
    out->a_lat_ms2 = CONVERT(ALAT, raw->a_lat, &clamped);
    out->yaw_rate_rad_s = CONVERT(YAWRATE, raw->yaw_rate, &clamped);
    out->imu_valid = raw->imu_valid ? 1u : 0u;
    if (clamped && out->imu_valid) { mask |= WT_IN_BIT(WT_IN_IMU); }

    clamped = 0;
    out->throttle_frac = CONVERT(RTHROTTLE, raw->throttle, &clamped);
    if (clamped) { mask |= WT_IN_BIT(WT_IN_THROTTLE); }
    return mask;
}

uint32_t wt_inputs_slow_to_model(const wt_raw_inputs_t *raw, wt_model_inputs_t *out)
{
    uint32_t mask = 0u;
    int c;
    int clamped;

    clamped = 0;
    out->t_air_k = CONVERT(TAIR, raw->t_air, &clamped);
    out->t_track_k = CONVERT(TTRACK, raw->t_track, &clamped);
    if (clamped) { mask |= WT_IN_BIT(WT_IN_ENV); }

    clamped = 0;
    for (c = 0; c < WT_CORNERS; c++) {
        out->blanking_frac[c] = CONVERT(BLANKINGFL, raw->blanking[c], &clamped);
    }
    if (clamped) { mask |= WT_IN_BIT(WT_IN_BLANKING); }

    return mask;
}

uint32_t wt_inputs_to_model(const wt_raw_inputs_t *raw, wt_model_inputs_t *out)
{
    return wt_inputs_fast_to_model(raw, out) | wt_inputs_slow_to_model(raw, out);
}

int wt_tpms_to_model(int32_t p_raw, int32_t t_raw, wt_x_t *p_gauge_kpa, wt_x_t *t_gas_k)
{
    int clamped = 0;
    *p_gauge_kpa = CONVERT(PTYREFL, p_raw, &clamped);
    *t_gas_k = CONVERT(TTYREGASFL, t_raw, &clamped);
    return clamped;
}
