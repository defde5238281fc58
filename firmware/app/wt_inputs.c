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

/* Clamp raw into the signal's range, convert; *clamped |= 1 when it was outside. */
static wt_x_t convert(const wt_sig_scale_t *s, int32_t raw, int *clamped)
{
    int32_t r = raw;
    if (r < s->raw_min) { r = s->raw_min; *clamped = 1; }
    if (r > s->raw_max) { r = s->raw_max; *clamped = 1; }
    return wt_x_from_raw(r, s->num, s->den, s->off);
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
