#include "wt_inputs.h"
#include "wt_can_scale.h"

/* A signal's generated map and range, so one clamp-and-convert serves all. */
typedef struct {
    int32_t num, den, off, raw_min, raw_max;
} wt_sig_scale_t;

#define WT_SIG(NAME) { WT_CAN_##NAME##_NUM, WT_CAN_##NAME##_DEN, WT_CAN_##NAME##_OFF, \
                       WT_CAN_##NAME##_RAW_MIN, WT_CAN_##NAME##_RAW_MAX }

static const wt_sig_scale_t s_wheel[WT_CORNERS] = {
    WT_SIG(NWHEELFL), WT_SIG(NWHEELFR), WT_SIG(NWHEELRL), WT_SIG(NWHEELRR)
};
static const wt_sig_scale_t s_brake[WT_AXLES] = { WT_SIG(PBRAKEF), WT_SIG(PBRAKER) };
static const wt_sig_scale_t s_a_long = WT_SIG(ALONG);
static const wt_sig_scale_t s_a_lat = WT_SIG(ALAT);
static const wt_sig_scale_t s_yaw = WT_SIG(YAWRATE);
static const wt_sig_scale_t s_throttle = WT_SIG(RTHROTTLE);
static const wt_sig_scale_t s_t_air = WT_SIG(TAIR);
static const wt_sig_scale_t s_t_track = WT_SIG(TTRACK);
static const wt_sig_scale_t s_blanking[WT_CORNERS] = {
    WT_SIG(BLANKINGFL), WT_SIG(BLANKINGFR), WT_SIG(BLANKINGRL), WT_SIG(BLANKINGRR)
};
static const wt_sig_scale_t s_tpms_p = WT_SIG(PTYREFL);
static const wt_sig_scale_t s_tpms_t = WT_SIG(TTYREGASFL);

/* wt_tpms_to_model() serves every corner with the FL scales: hold the DBC to that. */
#define WT_SAME_SIG(A, B) (WT_CAN_##A##_NUM == WT_CAN_##B##_NUM && WT_CAN_##A##_DEN == WT_CAN_##B##_DEN \
    && WT_CAN_##A##_OFF == WT_CAN_##B##_OFF && WT_CAN_##A##_RAW_MIN == WT_CAN_##B##_RAW_MIN \
    && WT_CAN_##A##_RAW_MAX == WT_CAN_##B##_RAW_MAX)
_Static_assert(WT_SAME_SIG(PTYREFL, PTYREFR) && WT_SAME_SIG(PTYREFL, PTYRERL) && WT_SAME_SIG(PTYREFL, PTYRERR),
               "TPMS pressure signals differ between corners");
_Static_assert(WT_SAME_SIG(TTYREGASFL, TTYREGASFR) && WT_SAME_SIG(TTYREGASFL, TTYREGASRL)
               && WT_SAME_SIG(TTYREGASFL, TTYREGASRR), "TPMS temperature signals differ between corners");

#ifdef WT_REFERENCE_DOUBLE
#define X_FROM_RAW(r, s) wt_x_from_raw((r), (s)->num, (s)->den, (s)->off)
#else
/*
 * wt_x_from_raw() without its 64-bit division (a libgcc __aeabi_ldivmod call
 * of ~55 instructions on a Cortex-M4): with m = raw num + off and
 * 65536 = q den + r,
 *     (65536 m + den/2) / den = q m + (r m + den/2) / den      (m >= 0)
 * and the same with the sign of m outside (the rounding is symmetric).
 * r |m| + den/2 fits in 32 bits for every DBC value once clamped (asserted
 * below), so the division is one 32-bit UDIV.  Bit-identical to
 * wt_x_from_raw over every raw value of every signal
 * (tests/py/test_arm_inputs.py).
 */
static wt_x_t x_from_raw_div32(int32_t raw, const wt_sig_scale_t *s)
{
    const int32_t m = raw * s->num + s->off;
    const uint32_t a = (m < 0) ? (uint32_t)0u - (uint32_t)m : (uint32_t)m;
    const uint32_t den = (uint32_t)s->den;
    const uint32_t q = 65536u / den;
    const uint32_t r = 65536u - q * den;
    const int64_t mag = (int64_t)a * q + (int64_t)((a * r + den / 2u) / den);
    return wt_sat32((m < 0) ? -mag : mag);
}
#define X_FROM_RAW(r, s) x_from_raw_div32((r), (s))
/* r |m| + den/2 < 2^32 at both ends of the signal's range (r < den) */
#define WT_DIV32_END(RAW, NAME) \
    ((((RAW) * WT_CAN_##NAME##_NUM + WT_CAN_##NAME##_OFF) < 0 ? -((RAW) * WT_CAN_##NAME##_NUM + WT_CAN_##NAME##_OFF) \
      : ((RAW) * WT_CAN_##NAME##_NUM + WT_CAN_##NAME##_OFF)) * (int64_t)WT_CAN_##NAME##_DEN < 4294967296LL / 2)
#define WT_DIV32_OK(NAME) (WT_DIV32_END(WT_CAN_##NAME##_RAW_MIN, NAME) && WT_DIV32_END(WT_CAN_##NAME##_RAW_MAX, NAME) \
                           && WT_CAN_##NAME##_DEN > 0 && WT_CAN_##NAME##_DEN <= 65536)
_Static_assert(WT_DIV32_OK(NWHEELFL) && WT_DIV32_OK(NWHEELFR) && WT_DIV32_OK(NWHEELRL) && WT_DIV32_OK(NWHEELRR)
               && WT_DIV32_OK(PBRAKEF) && WT_DIV32_OK(PBRAKER) && WT_DIV32_OK(ALONG) && WT_DIV32_OK(ALAT)
               && WT_DIV32_OK(YAWRATE) && WT_DIV32_OK(RTHROTTLE) && WT_DIV32_OK(TAIR) && WT_DIV32_OK(TTRACK)
               && WT_DIV32_OK(BLANKINGFL) && WT_DIV32_OK(BLANKINGFR) && WT_DIV32_OK(BLANKINGRL)
               && WT_DIV32_OK(BLANKINGRR) && WT_DIV32_OK(PTYREFL) && WT_DIV32_OK(TTYREGASFL),
               "a DBC scale too large for the 32-bit division of x_from_raw_div32");
#endif

/* Clamp raw into the signal's range, convert; *clamped |= 1 when it was outside. */
static wt_x_t convert(const wt_sig_scale_t *s, int32_t raw, int *clamped)
{
    int32_t r = raw;
    if (r < s->raw_min) { r = s->raw_min; *clamped = 1; }
    if (r > s->raw_max) { r = s->raw_max; *clamped = 1; }
    return X_FROM_RAW(r, s);
}

uint32_t wt_inputs_to_model(const wt_raw_inputs_t *raw, wt_model_inputs_t *out)
{
    uint32_t mask = 0u;
    int c;
    int clamped;

    for (c = 0; c < WT_CORNERS; c++) {
        clamped = 0;
        out->omega_rad_s[c] = convert(&s_wheel[c], raw->n_wheel[c], &clamped);
        if (clamped) { mask |= WT_IN_BIT(WT_IN_WHEEL_FL + c); }
    }
    for (c = 0; c < WT_AXLES; c++) {
        clamped = 0;
        out->p_brake_bar[c] = convert(&s_brake[c], raw->p_brake[c], &clamped);
        if (clamped) { mask |= WT_IN_BIT(WT_IN_BRAKE_F + c); }
    }

    clamped = 0;
    out->a_long_ms2 = convert(&s_a_long, raw->a_long, &clamped);
    out->a_lat_ms2 = convert(&s_a_lat, raw->a_lat, &clamped);
    out->yaw_rate_rad_s = convert(&s_yaw, raw->yaw_rate, &clamped);
    out->imu_valid = raw->imu_valid ? 1u : 0u;
    if (clamped && out->imu_valid) { mask |= WT_IN_BIT(WT_IN_IMU); }

    clamped = 0;
    out->throttle_frac = convert(&s_throttle, raw->throttle, &clamped);
    if (clamped) { mask |= WT_IN_BIT(WT_IN_THROTTLE); }

    clamped = 0;
    out->t_air_k = convert(&s_t_air, raw->t_air, &clamped);
    out->t_track_k = convert(&s_t_track, raw->t_track, &clamped);
    if (clamped) { mask |= WT_IN_BIT(WT_IN_ENV); }

    clamped = 0;
    for (c = 0; c < WT_CORNERS; c++) {
        out->blanking_frac[c] = convert(&s_blanking[c], raw->blanking[c], &clamped);
    }
    if (clamped) { mask |= WT_IN_BIT(WT_IN_BLANKING); }

    return mask;
}

int wt_tpms_to_model(int32_t p_raw, int32_t t_raw, wt_x_t *p_gauge_kpa, wt_x_t *t_gas_k)
{
    int clamped = 0;
    *p_gauge_kpa = convert(&s_tpms_p, p_raw, &clamped);
    *t_gas_k = convert(&s_tpms_t, t_raw, &clamped);
    return clamped;
}
