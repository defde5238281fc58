/*
 * wt_hostlib.c - batch runner of the core for the host (see wt_hostlib.h).
 */
#include "wt_hostlib.h"

#include "wt_app.h"
#include "wt_inputs.h"
#include "wt_model.h"

static const char *const in_names[WT_HL_IN_COLS] = {
#define WT_HL_X_IN(name) #name,
    WT_HL_INPUTS(WT_HL_X_IN)
#undef WT_HL_X_IN
};

static const char *const out_names[WT_HL_OUT_PER_CORNER] = {
#define WT_HL_X_OUT(name, q) #name,
    WT_HL_OUTPUTS(WT_HL_X_OUT)
#undef WT_HL_X_OUT
};

static const int out_q[WT_HL_OUT_PER_CORNER] = {
#define WT_HL_X_OUT(name, q) q,
    WT_HL_OUTPUTS(WT_HL_X_OUT)
#undef WT_HL_X_OUT
};

void wt_hl_raw_row(const int32_t *row, wt_raw_inputs_t *raw)
{
    for (int c = 0; c < WT_CORNERS; c++) {
        raw->n_wheel[c] = row[WT_HL_IN_nWheelFL + c];
        raw->blanking[c] = row[WT_HL_IN_blankingFL + c];
    }
    raw->p_brake[0] = row[WT_HL_IN_pBrakeF];
    raw->p_brake[1] = row[WT_HL_IN_pBrakeR];
    raw->a_long = row[WT_HL_IN_aLong];
    raw->a_lat = row[WT_HL_IN_aLat];
    raw->yaw_rate = row[WT_HL_IN_yawRate];
    raw->imu_valid = (uint8_t)(row[WT_HL_IN_imuValid] != 0);
    raw->throttle = row[WT_HL_IN_rThrottle];
    raw->t_air = row[WT_HL_IN_TAir];
    raw->t_track = row[WT_HL_IN_TTrack];
}

/* As the app: a corner starts on its first valid TPMS reading, or, with none
 * WT_APP_TPMS_WAIT_MS after the first input, from the parameters' cold fill. */
static void start_corners(wt_model_t *m, const int32_t *row, int32_t row_index,
                          const wt_model_inputs_t *in)
{
    const int32_t wait_rows = (int32_t)(WT_APP_TPMS_WAIT_MS / WT_DT_MS);
    for (int c = 0; c < WT_CORNERS; c++) {
        if (m->corner[c].started) { continue; }
        if (row[WT_HL_IN_tpmsValidFL + c] != 0) {
            wt_x_t p_gauge_kpa, t_gas_k;
            (void)wt_tpms_to_model(row[WT_HL_IN_pTyreFL + c], row[WT_HL_IN_TTyreGasFL + c],
                                   &p_gauge_kpa, &t_gas_k);
            wt_model_start_corner(m, c, t_gas_k, p_gauge_kpa, in->t_air_k);
        } else if (row_index >= wait_rows) {
            wt_model_start_corner(m, c, m->params->t_cold_k[0], m->params->p_cold_kpa[0], in->t_air_k);
        }
    }
}

static void write_row(const wt_model_t *m, wt_hl_out_t *out)
{
    for (int c = 0; c < WT_CORNERS; c++) {
        wt_corner_out_t o;
        wt_model_output(m, c, &o);
        const wt_corner_loads_t *ld = &m->corner[c].loads;
        wt_hl_out_t *r = &out[c * WT_HL_OUT_PER_CORNER];
        r[WT_HL_OUT_t_liner_k] = o.t_liner_k;
        r[WT_HL_OUT_p_gauge_kpa] = o.p_gauge_kpa;
        r[WT_HL_OUT_t_gas_k] = o.t_gas_k;
        r[WT_HL_OUT_t_disc_k] = o.t_disc_k;
        r[WT_HL_OUT_t_rim_k] = o.t_rim_k;
        r[WT_HL_OUT_t_bulk_k] = o.t_bulk_k;
        r[WT_HL_OUT_t_surf_k] = o.t_surf_k;
        r[WT_HL_OUT_fz_n] = ld->fz_n;
        r[WT_HL_OUT_fx_n] = ld->fx_n;
        r[WT_HL_OUT_fy_n] = ld->fy_n;
        r[WT_HL_OUT_v_slide_long_ms] = ld->v_slide_long_ms;
        r[WT_HL_OUT_q_brake_w] = ld->q_brake_w;
        r[WT_HL_OUT_q_fp_w] = ld->q_fp_w;
        r[WT_HL_OUT_q_sel_w] = ld->q_sel_w;
        r[WT_HL_OUT_started] = m->corner[c].started;
        r[WT_HL_OUT_v_x_ms] = m->v_x_ms;
        r[WT_HL_OUT_a_y_ms2] = m->a_y_ms2;
    }
}

int wt_hl_run(const wt_params_t *params, const int32_t *in, int32_t n_ticks, wt_hl_out_t *out)
{
    wt_model_t model;  /* on the stack (about 1 KB): calls from several threads are safe */
    if (params == NULL || in == NULL || out == NULL || n_ticks < 0) { return -1; }
    static const int32_t nothing_received[WT_HL_IN_COLS];
    wt_model_init(&model, params);
    for (int32_t k = 0; k < n_ticks; k++) {
        /* the firmware's tick rule: what arrived at row k's time is applied at tick k + 1 */
        const int32_t *row = (k == 0) ? nothing_received : &in[(size_t)(k - 1) * WT_HL_IN_COLS];
        wt_raw_inputs_t raw;
        wt_model_inputs_t mi;
        wt_hl_raw_row(row, &raw);
        (void)wt_inputs_to_model(&raw, &mi);
        if (k > 0) { start_corners(&model, row, k - 1, &mi); }
        wt_model_step(&model, &mi);
        write_row(&model, &out[(size_t)k * WT_HL_OUT_COLS]);
    }
    return 0;
}

int wt_hl_is_double(void)
{
#ifdef WT_REFERENCE_DOUBLE
    return 1;
#else
    return 0;
#endif
}

int wt_hl_in_cols(void) { return WT_HL_IN_COLS; }
const char *wt_hl_in_name(int col) { return (col >= 0 && col < WT_HL_IN_COLS) ? in_names[col] : NULL; }
int wt_hl_out_per_corner(void) { return WT_HL_OUT_PER_CORNER; }
const char *wt_hl_out_name(int col)
{
    return (col >= 0 && col < WT_HL_OUT_PER_CORNER) ? out_names[col] : NULL;
}
int wt_hl_out_q(int col) { return (col >= 0 && col < WT_HL_OUT_PER_CORNER) ? out_q[col] : -1; }
size_t wt_hl_params_size(void) { return sizeof(wt_params_t); }
