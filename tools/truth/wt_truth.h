/*
 * wt_truth.h - the "truth" that the sample-data generator drives: the
 * reference (double) build of firmware/core plus structure the reduced model
 * lacks, plus the lags of the real sensors.  Host-only (tools/), never part of
 * the firmware.  The equations are documented in wt_truth.c.
 *
 * Contract
 *   - wt_truth_run() simulates n ticks of WT_DT_MS for all four corners from
 *     a physical parameter set (wt_phys_t, as the host's params loader lays
 *     it out) and an input matrix in[n][WT_TIN_COUNT] (model units: rad/s,
 *     bar, m/s^2, rad/s, throttle 0..1, K, blanking 0..1).
 *   - It writes out[n][WT_CORNERS][WT_TOUT_COUNT]: the true quantities the
 *     sensors look at (already lagged where the sensor lags), in K and kPa.
 *     Sampling, quantisation and noise are the caller's (they are not
 *     physics, and the caller owns the random generator).
 *   - start[WT_CORNERS][2]: per corner the soaked tyre temperature (K) and
 *     the gauge pressure at that temperature (kPa) the run starts from.
 *   - Returns 0, or -1 with a message in err (parameters that do not compile).
 *   - Deterministic: no hidden state, no randomness.
 */
#ifndef WT_TRUTH_H
#define WT_TRUTH_H

#include <stddef.h>
#include "wt_model.h"
#include "wt_params.h"

enum wt_truth_in {
    WT_TIN_OMEGA = 0,               /* 4 corners, rad/s */
    WT_TIN_P_BRAKE = 4,             /* front, rear, bar */
    WT_TIN_A_LONG = 6,              /* m/s^2 */
    WT_TIN_A_LAT = 7,               /* m/s^2, > 0 left turn */
    WT_TIN_YAW = 8,                 /* rad/s */
    WT_TIN_THROTTLE = 9,            /* 0..1 */
    WT_TIN_T_AIR_K = 10,
    WT_TIN_T_TRACK_K = 11,
    WT_TIN_BLANKING = 12,           /* 4 corners, 0 open .. 1 closed */
    WT_TIN_COUNT = 16
};

enum wt_truth_out {
    WT_TOUT_T_LINER_K = 0,      /* liner skin the IR sensor looks at */
    WT_TOUT_P_GAUGE_KPA,        /* cavity pressure the TPMS measures */
    WT_TOUT_T_TPMS_K,           /* TPMS temperature element (lagged) */
    WT_TOUT_T_DISC_TC_K,        /* disc thermocouple junction (lagged) */
    WT_TOUT_T_GAS_K,            /* true inflation gas */
    WT_TOUT_T_DISC_K,           /* disc core (the lumped disc) */
    WT_TOUT_T_DISC_SURF_K,      /* disc surface layer */
    WT_TOUT_T_RIM_K,
    WT_TOUT_T_BULK_K,
    WT_TOUT_T_RIB_K,            /* 3 ribs: inner, centre, outer */
    WT_TOUT_MU_SCALE = WT_TOUT_T_RIB_K + 3,  /* pad mu / nominal */
    WT_TOUT_HEAT_J,             /* corner heat: the model's nodes + the truth's extra nodes */
    WT_TOUT_Q_BRAKE_W,          /* friction power into the disc */
    WT_TOUT_Q_TYRE_W,           /* friction power into the tread + strain energy loss */
    WT_TOUT_COUNT
};

/* Bytes of wt_phys_t, so the host can check its buffer's layout. */
size_t wt_truth_phys_size(void);

int wt_truth_run(const wt_phys_t *phys, const double start[WT_CORNERS][2],
                 const double *in, size_t n, double *out, char *err, size_t err_len);

#endif /* WT_TRUTH_H */
