/*
 * wt_inputs.c's 32-bit conversion against wt_x_from_raw() (wt_num.h, the
 * 64-bit division it replaces), over every raw value of every input signal
 * and a margin outside each range (clamped first).  Exit 0 when all agree.
 */
#include <stdio.h>

#include "wt_can_scale.h"
#include "wt_inputs.h"
#include "wt_num.h"
#include "wt_port.h"

/* wt_inputs.c needs no port; the symbol keeps the link of the app objects happy */
wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    (void)port; (void)id; (void)data; (void)len;
    return WT_PORT_OK;
}

#define MARGIN 1000
static long s_checked, s_failed;

static int32_t clamp(int32_t r, int32_t lo, int32_t hi) { return r < lo ? lo : (r > hi ? hi : r); }

static void expect(const char *what, int32_t raw, wt_x_t got, wt_x_t want)
{
    s_checked++;
    if (got != want) {
        if (s_failed++ < 10) { printf("%s raw %ld: %ld, wt_x_from_raw %ld\n", what, (long)raw, (long)got, (long)want); }
    }
}

#define REF(SIG, r) wt_x_from_raw(clamp((r), WT_CAN_##SIG##_RAW_MIN, WT_CAN_##SIG##_RAW_MAX), \
                                  WT_CAN_##SIG##_NUM, WT_CAN_##SIG##_DEN, WT_CAN_##SIG##_OFF)
#define SWEEP(SIG, FIELD, OUT)                                                                  \
    for (r = WT_CAN_##SIG##_RAW_MIN - MARGIN; r <= WT_CAN_##SIG##_RAW_MAX + MARGIN; r++) {     \
        wt_raw_inputs_t raw = { .imu_valid = 1 };                                               \
        wt_model_inputs_t in;                                                                   \
        raw.FIELD = r;                                                                          \
        (void)wt_inputs_to_model(&raw, &in);                                                    \
        expect(#SIG, r, in.OUT, REF(SIG, r));                                                   \
    }

int main(void)
{
    int32_t r;
    SWEEP(NWHEELFL, n_wheel[0], omega_rad_s[0])
    SWEEP(NWHEELRR, n_wheel[3], omega_rad_s[3])
    SWEEP(PBRAKEF, p_brake[0], p_brake_bar[0])
    SWEEP(PBRAKER, p_brake[1], p_brake_bar[1])
    SWEEP(ALONG, a_long, a_long_ms2)
    SWEEP(ALAT, a_lat, a_lat_ms2)
    SWEEP(YAWRATE, yaw_rate, yaw_rate_rad_s)
    SWEEP(RTHROTTLE, throttle, throttle_frac)
    SWEEP(TAIR, t_air, t_air_k)
    SWEEP(TTRACK, t_track, t_track_k)
    SWEEP(BLANKINGFL, blanking[0], blanking_frac[0])
    SWEEP(BLANKINGRR, blanking[3], blanking_frac[3])
    for (r = WT_CAN_PTYREFL_RAW_MIN - MARGIN; r <= WT_CAN_PTYREFL_RAW_MAX + MARGIN; r++) {
        wt_x_t p, t;
        (void)wt_tpms_to_model(r, r, &p, &t);
        expect("PTYREFL", r, p, REF(PTYREFL, r));
        expect("TTYREGASFL", r, t, REF(TTYREGASFL, r));
    }
    printf("%ld conversions checked, %ld differ\n", s_checked, s_failed);
    return (s_failed == 0 && s_checked > 100000) ? 0 : 1;
}
