/*
 * wt_hostlib.h - the host port: the application (firmware/app) and the core
 * over a whole session in one call, as the ECU runs them.
 *
 * Built twice as a shared library for the host (ctypes):
 *   build/lib/libwheeltherm_ref.so   reference, -DWT_REFERENCE_DOUBLE
 *   build/lib/libwheeltherm_fix.so   fixed point, for the fixed-vs-double
 *                                    comparison (tests and bench only)
 *
 * Contract
 *   - Input: n_ticks rows of WT_HL_IN_COLS int32 values, one row per 10 ms
 *     tick.  Per input message of dbc/wheeltherm.dbc, an rx<Message> column
 *     (nonzero: a frame of it arrived in this row's 10 ms) and its signals'
 *     raw values as the frame carries them (DBC units, in the field's range;
 *     "not available" codes included).  Each arriving frame is packed by the
 *     cantools-generated code and handed to wt_app_on_frame(): the host runs
 *     the ECU's application itself, with its timeouts, fallbacks, validity,
 *     plausibility and bounds; nothing of that lives in Python.
 *   - Row k holds what arrived in [t0 + 10 ms k, t0 + 10 ms (k + 1)); as in
 *     the firmware (tick rule of docs/ARCHITECTURE.md) it is applied before
 *     tick k + 1, and tick 0 runs with nothing received.  Output row k is
 *     tick k, at t0 + 10 ms * k, so host and firmware predictions line up
 *     sample for sample.
 *   - Output: n_ticks rows of WT_HL_OUT_COLS values (wt_hl_out_t): per
 *     corner the predictions as the app sends them before the DBC clamp
 *     (model units: K, kPa gauge), the estimator's loads, and the Status of
 *     the tick (input statuses of the corner, ModelState, flags, counters:
 *     the app's 32-bit totals, not the frame's wrapping fields).  Reference
 *     build: doubles.  Fixed build: the integers of the Q format of
 *     wt_hl_out_q(col).  sat_count counts the fixed build's saturations
 *     (every narrowing that clamped, every clamped integration) up to the
 *     tick; always 0 in the reference build.
 *   - No allocation; the caller owns every buffer.  Reentrant: the app and
 *     its model live on the stack of the call.
 */
#ifndef WT_HOSTLIB_H
#define WT_HOSTLIB_H

#include <stddef.h>
#include <stdint.h>
#include "wt_app.h"
#include "wt_params.h"

#define WT_HL_INPUTS(X)                                                    \
    X(rxWheelSpeeds) X(nWheelFL) X(nWheelFR) X(nWheelRL) X(nWheelRR)       \
    X(rxBrakePressure) X(pBrakeF) X(pBrakeR)                               \
    X(rxImu) X(aLong) X(aLat) X(yawRate)                                   \
    X(rxDriver) X(rThrottle)                                               \
    X(rxTpmsFL) X(pTyreFL) X(TTyreGasFL) X(TpmsStatusFL)                   \
    X(rxTpmsFR) X(pTyreFR) X(TTyreGasFR) X(TpmsStatusFR)                   \
    X(rxTpmsRL) X(pTyreRL) X(TTyreGasRL) X(TpmsStatusRL)                   \
    X(rxTpmsRR) X(pTyreRR) X(TTyreGasRR) X(TpmsStatusRR)                   \
    X(rxEnvironment) X(TAir) X(TTrack)                                     \
    X(rxBlanking) X(blankingFL) X(blankingFR) X(blankingRL) X(blankingRR)

/* Per corner outputs: name, Q format of the fixed build. */
#define WT_HL_OUTPUTS(X)                                                   \
    X(t_liner_k, 16) X(p_gauge_kpa, 16) X(t_gas_k, 16) X(t_disc_k, 16)     \
    X(t_rim_k, 16) X(t_bulk_k, 16) X(t_surf_k, 16)                         \
    X(fz_n, 16) X(fx_n, 16) X(fy_n, 16) X(v_slide_long_ms, 16)             \
    X(q_brake_w, 8) X(q_fp_w, 8) X(q_sel_w, 8) X(started, 0)               \
    X(v_x_ms, 16) X(a_y_ms2, 16)  /* the vehicle's, the same in every corner */ \
    X(omega_in_rad_s, 16)         /* the wheel speed the model received */ \
    X(p_brake_in_bar, 16)         /* the brake pressure the model received (the corner's axle) */ \
    X(st_wheel, 0) X(st_brake, 0) X(st_tpms, 0)  /* Status of the corner's inputs */ \
    X(st_imu, 0) X(model_state, 0) X(implausible, 0) X(bounded, 0)          \
    X(overrun_ticks, 0) X(lost_ticks, 0) X(clamps, 0) X(not_available, 0)   \
    X(tx_fail, 0) X(sat_count, 0)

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

/* Returns 0, or -1 for bad arguments. */
int wt_hl_run(const wt_params_t *params, const int32_t *in, int32_t n_ticks, wt_hl_out_t *out);

/*
 * The same run, recording only every `every`-th tick (0, every, 2 every ...):
 * out holds (n_ticks + every - 1) / every rows.  A fit that compares the
 * model with sensors on a coarser grid than 10 ms writes 1/every of the
 * output.  Returns 0, or -1 for bad arguments (every < 1).
 */
int wt_hl_run_every(const wt_params_t *params, const int32_t *in, int32_t n_ticks, int32_t every,
                    wt_hl_out_t *out);

/*
 * wt_hl_run_every with the app's output frames off (wt_app_t.frames_off):
 * the outputs are read from the app, as in every run here, so every output
 * column is the same (tx_fail too: the host's port refuses no frame); the
 * app only packs, CRCs and sends no frame, a fifth of a tick's work.  For
 * the calibration's many runs.  Returns 0, or -1 for bad arguments.
 */
int wt_hl_run_quiet(const wt_params_t *params, const int32_t *in, int32_t n_ticks, int32_t every,
                    wt_hl_out_t *out);

/*
 * Runs on recorded inputs, for the calibration's many runs over one session.
 * What the app hands the model depends on the parameters only through the
 * fields of WT_HL_APP_PARAMS (wheel-speed plausibility: tyre radius, track,
 * driven axle; fallbacks: cold temperature and pressure): wt_hl_record() runs
 * the app once and keeps, per tick, the model's inputs, how many steps the
 * tick integrated, whether the speed estimator restarted, and which corners
 * started (with their starting readings).  wt_hl_run_recorded() then runs
 * only the model over them -- init, the same starts and restarts, every step
 * followed by the app's physical bounds (wt_app_hold_bounds) -- and writes
 * every `every`-th tick's predictions (t_liner_k .. t_surf_k) and `started`,
 * the same doubles as wt_hl_run_quiet's; the other columns are not written.
 * It returns -2 when the parameters' WT_HL_APP_PARAMS fields differ from the
 * recording's (the caller runs the app), 0 otherwise, -1 for bad arguments.
 */
#define WT_HL_APP_PARAMS(X) X(r_tyre_m) X(inv_track_per_m) X(driven_axle) X(t_cold_k) X(p_cold_kpa)

typedef struct {
    wt_model_inputs_t in;     /* what the model received */
    uint8_t steps;            /* model steps the tick integrated */
    uint8_t restart;          /* the speed estimator restarted before them */
    uint8_t started;          /* bit c: corner c started in this tick, before the steps */
} wt_hl_tick_rec_t;

typedef struct {
    wt_params_t params;                   /* the parameters recorded with */
    wt_x_t start_t_gas_k[WT_CORNERS];     /* each corner's start (wt_model_start_corner) */
    wt_x_t start_p_gauge_kpa[WT_CORNERS];
} wt_hl_recording_t;

int wt_hl_record(const wt_params_t *params, const int32_t *in, int32_t n_ticks,
                 wt_hl_recording_t *rec, wt_hl_tick_rec_t *ticks);
int wt_hl_run_recorded(const wt_params_t *params, const wt_hl_recording_t *rec,
                       const wt_hl_tick_rec_t *ticks, int32_t n_ticks, int32_t every, wt_hl_out_t *out);
/*
 * wt_hl_run_recorded for the corners of `corners` only (bit c: corner c):
 * the others are never started, so the model does none of their work, and
 * their rows hold what an unstarted corner's do (0, started 0).  The four
 * corners share no state but the vehicle's estimate, which depends on the
 * inputs and the parameters' shared fields alone, so each corner's columns
 * are the same doubles as in the run of all four (tests/py/test_diagnose_fastpath.py).
 * For a Jacobian's column whose parameters differ from an earlier run's
 * only in one axle's elements of the per-axle fields: the caller takes the
 * other axle's corners from that run.  Returns as wt_hl_run_recorded, and
 * -1 for bits above the corners.
 */
int wt_hl_run_recorded_corners(const wt_params_t *params, const wt_hl_recording_t *rec,
                               const wt_hl_tick_rec_t *ticks, int32_t n_ticks, int32_t every, uint32_t corners,
                               wt_hl_out_t *out);
size_t wt_hl_recording_size(void);
size_t wt_hl_tick_rec_size(void);

/*
 * The same run, recording instead what the model received each tick and
 * which corners had started (for the benchmark of wt_model_step alone).
 */
int wt_hl_model_inputs(const wt_params_t *params, const int32_t *in, int32_t n_ticks,
                       wt_model_inputs_t *model_in, uint8_t *started_mask);

int wt_hl_is_double(void);
int wt_hl_in_cols(void);
const char *wt_hl_in_name(int col);
int wt_hl_out_per_corner(void);
const char *wt_hl_out_name(int col);  /* col < wt_hl_out_per_corner() */
int wt_hl_out_q(int col);
size_t wt_hl_params_size(void);

#endif /* WT_HOSTLIB_H */
