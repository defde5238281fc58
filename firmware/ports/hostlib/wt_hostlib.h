/*
 * wt_hostlib.h - the host port: run the core over a whole session in one call.
 *
 * Built twice as a shared library for the host (ctypes):
 *   build/lib/libwheeltherm_ref.so   reference, -DWT_REFERENCE_DOUBLE
 *   build/lib/libwheeltherm_fix.so   fixed point, for the fixed-vs-double
 *                                    comparison (tests and bench only)
 *
 * Contract
 *   - Input: n_ticks rows of WT_HL_IN_COLS int32 values, one row per 10 ms
 *     tick, sample-and-hold already applied by the caller, in raw DBC units,
 *     so both builds see bit-identical inputs.  They go through the same
 *     wt_inputs_to_model() clamping and conversion as the firmware.
 *   - Row k holds what arrived at t0 + 10 ms * k; as in the firmware (tick
 *     rule of docs/ARCHITECTURE.md) it is applied at tick k + 1, and tick 0
 *     runs with nothing received.  Output row k is tick k, at t0 + 10 ms * k,
 *     so host and firmware predictions line up sample for sample.
 *   - A corner starts on the first row whose tpms_valid column is nonzero,
 *     from that row's TPMS pressure and gas temperature, or from the cold
 *     fill of the parameters when none came within WT_APP_TPMS_WAIT_MS (as
 *     the app does).
 *   - Output: n_ticks rows of WT_HL_OUT_COLS values (wt_hl_out_t).  Reference
 *     build: doubles in model units (K, kPa gauge, N, W, m/s).  Fixed build:
 *     the integers of the Q format of wt_hl_out_q(col).
 *   - No allocation; the caller owns every buffer.
 */
#ifndef WT_HOSTLIB_H
#define WT_HOSTLIB_H

#include <stddef.h>
#include <stdint.h>
#include "wt_inputs.h"
#include "wt_params.h"

#define WT_HL_INPUTS(X)                                                    \
    X(nWheelFL) X(nWheelFR) X(nWheelRL) X(nWheelRR) X(pBrakeF) X(pBrakeR)   \
    X(aLong) X(aLat) X(yawRate) X(imuValid) X(rThrottle) X(TAir) X(TTrack)  \
    X(blankingFL) X(blankingFR) X(blankingRL) X(blankingRR)                \
    X(pTyreFL) X(pTyreFR) X(pTyreRL) X(pTyreRR)                            \
    X(TTyreGasFL) X(TTyreGasFR) X(TTyreGasRL) X(TTyreGasRR)                \
    X(tpmsValidFL) X(tpmsValidFR) X(tpmsValidRL) X(tpmsValidRR)

/* Per corner outputs: name, Q format of the fixed build. */
#define WT_HL_OUTPUTS(X)                                                   \
    X(t_liner_k, 16) X(p_gauge_kpa, 16) X(t_gas_k, 16) X(t_disc_k, 16)     \
    X(t_rim_k, 16) X(t_bulk_k, 16) X(t_surf_k, 16)                         \
    X(fz_n, 16) X(fx_n, 16) X(fy_n, 16) X(v_slide_long_ms, 16)             \
    X(q_brake_w, 8) X(q_fp_w, 8) X(q_sel_w, 8) X(started, 0)                \
    X(v_x_ms, 16) X(a_y_ms2, 16)  /* the vehicle's, the same in every corner */

enum {
#define WT_HL_X_IN(name) WT_HL_IN_##name,
    WT_HL_INPUTS(WT_HL_X_IN)
#undef WT_HL_X_IN
    WT_HL_IN_COLS
};

enum {
#define WT_HL_X_OUT(name, q) WT_HL_OUT_##name,
    WT_HL_OUTPUTS(WT_HL_X_OUT)
#undef WT_HL_X_OUT
    WT_HL_OUT_PER_CORNER
};
#define WT_HL_OUT_COLS (WT_HL_OUT_PER_CORNER * 4)

#ifdef WT_REFERENCE_DOUBLE
typedef double wt_hl_out_t;
#else
typedef int64_t wt_hl_out_t;
#endif

/* One input row into the raw input struct of firmware/app/wt_inputs.h. */
void wt_hl_raw_row(const int32_t *row, wt_raw_inputs_t *raw);

/* Returns 0, or -1 for bad arguments.  Reentrant: no state outlives a call. */
int wt_hl_run(const wt_params_t *params, const int32_t *in, int32_t n_ticks, wt_hl_out_t *out);

int wt_hl_is_double(void);
int wt_hl_in_cols(void);
const char *wt_hl_in_name(int col);
int wt_hl_out_per_corner(void);
const char *wt_hl_out_name(int col);  /* col < wt_hl_out_per_corner() */
int wt_hl_out_q(int col);
size_t wt_hl_params_size(void);

#endif /* WT_HOSTLIB_H */
