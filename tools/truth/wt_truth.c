/*
 * wt_truth.c - the truth behind the sample sessions (contract in wt_truth.h).
 *
 * The truth is the double build of firmware/core, stepped as the firmware
 * steps it, with structure the reduced model lacks added between steps by
 * operator splitting on the model's node temperatures.  Each split step
 * moves heat between nodes (never creates or loses it), so the corner's
 * energy balance stays the model's plus the extra nodes' heat.  Node heat
 * capacities are read back from the compiled gains: C = dt / gain.
 *
 * Why: issue 4's diagnose tests must not face "the model with one flag
 * flipped".  With this structure, even the control session (no hidden
 * effect) leaves residuals that calibration can only reduce, not remove.
 *
 * 1. Disc surface layer read by the thermocouple.  The rubbing faces take the
 *    friction heat first; the lumped disc node becomes the core:
 *        C_s dT_s/dt = Q_brake - G_sc (T_s - T_core)
 *        C_d dT_core/dt = (model's balance without Q_brake) + G_sc (T_s - T_core)
 *    C_s = DISC_SURF_CAP_FRAC * C_d (extra mass), G_sc per axle.  The model
 *    has already put Q_brake dt into the core; the split step takes it back
 *    out and into the surface, then exchanges the two exactly (exponential
 *    relaxation of T_s - T_core, energy conserved).
 *
 * 2. Pad friction varying with the disc surface temperature (pads bite less
 *    cold, peak mid-window, fade hot):
 *        mu / mu_nom = MU_COLD + MU_A s - MU_B s^2,  s = clamp((T_s - 293 K) / 400 K, 0, 1.6)
 *    applied to the axle's brake torque per bar (mean of its two discs)
 *    before each step; the model's friction power (eq 6) then follows it.
 *
 * 3. Distributed carcass: the single bulk-liner conductance G_lb of the
 *    mono-node model is replaced by a chain bulk - c1 - c2 - liner of three
 *    conductances 3 G_lb (same steady-state resistance), with carcass
 *    sub-layers of capacity CARCASS_CAP_FRAC * C_liner each.  The liner
 *    reacts later and smoother to the tread than the model's liner.
 *        C_ci dT_ci/dt = 3 G_lb (T_{i-1} - T_ci) + 3 G_lb (T_{i+1} - T_ci)
 *
 * 4. Three tread ribs (inner, centre, outer) of equal capacity C_surf / 3,
 *    kept as deviations d_i from the model's surface node (sum d_i = 0, so
 *    the model's surface node is the ribs' mean and holds their heat):
 *    - friction power shared camber- and load-weighted:
 *        phi_inner = 1/3 + u,  phi_centre = 1/3,  phi_outer = 1/3 - u,
 *        u = RIB_CAMBER_SHIFT (-camber) +/- RIB_LAT_SHIFT |a_lat| / g
 *      (+ when the inner shoulder is on the outside of the turn);
 *    - each rib exchanges with bulk, air and road through a third of the
 *      surface conductances, so deviations relax at G_tot / C_surf;
 *    - the rib-to-bulk conductance rises with rib temperature (rubber and
 *      belt contact conduct better hot):
 *        G_rb,i = G_bs / 3 * (1 + TREAD_K_PER_K (T_i - 293 K));
 *      the excess over the model's constant G_bs moves heat rib -> bulk.
 *
 * Sensors (lags only; sampling and noise are the host's):
 *    TPMS temperature element: first-order lag TPMS_BODY_TAU_S on what the
 *    model's TPMS output gives (already lagged by tyre.tpms_tau_s when the
 *    tpms_lag effect is on): a real sensor body always lags a little.
 *    Disc thermocouple: first-order lag TC_TAU_S on the surface layer.
 */
#include "wt_truth.h"

#include <math.h>
#include <string.h>

#define DT_S     ((double)WT_DT_MS / 1000.0)
#define G_MS2    9.80665
#define T_REF_K  293.15
#define N_RIBS   3
#define N_CARC   2
#define PI       3.14159265358979323846

static const double DISC_SURF_CAP_FRAC = 0.12;
static const double G_DISC_SURF_CORE_W_K[WT_AXLES] = { 600.0, 420.0 };
static const double MU_COLD = 0.90, MU_A = 0.25, MU_B = 0.15, MU_SPAN_K = 400.0, MU_S_MAX = 1.6;
static const double CARCASS_CAP_FRAC = 0.35;
static const double RIB_CAMBER_SHIFT_PER_RAD = 3.0;
static const double RIB_LAT_SHIFT_PER_G = 0.08;
static const double RIB_SHIFT_MAX = 0.25;
static const double TREAD_K_PER_K = 0.004;
static const double TPMS_BODY_TAU_S = 3.0;
static const double TC_TAU_S = 0.8;

typedef struct {
    double d_rib_k[N_RIBS];
    double t_carc_k[N_CARC];
    double t_disc_surf_k;
    double t_tpms_k;
    double t_tc_k;
} truth_corner_t;

static double mu_scale(double t_surf_k)
{
    double s = (t_surf_k - T_REF_K) / MU_SPAN_K;
    s = fmin(fmax(s, 0.0), MU_S_MAX);
    return MU_COLD + (MU_A * s) - (MU_B * s * s);
}

/* Exact two-node exchange over one tick: returns the heat moved a -> b, J. */
static double exchange_j(double t_a_k, double c_a, double t_b_k, double c_b, double g_w_k)
{
    const double c_red = (c_a * c_b) / (c_a + c_b);
    return (t_a_k - t_b_k) * c_red * (1.0 - exp(-g_w_k * DT_S / c_red));
}

static void disc_surface_step(wt_corner_state_t *cs, truth_corner_t *tc, double gain_disc,
                              double g_sc, double c_surf)
{
    const double c_core = DT_S / gain_disc;
    const double q_j = cs->loads.q_brake_w * DT_S;
    cs->t_node[WT_NODE_DISC] -= q_j / c_core;
    tc->t_disc_surf_k += q_j / c_surf;
    const double e = exchange_j(tc->t_disc_surf_k, c_surf, cs->t_node[WT_NODE_DISC], c_core, g_sc);
    tc->t_disc_surf_k -= e / c_surf;
    cs->t_node[WT_NODE_DISC] += e / c_core;
}

static void carcass_step(wt_corner_state_t *cs, truth_corner_t *tc, const wt_params_t *p0,
                         const wt_params_t *p)
{
    const double g = 3.0 * p0->g_liner_bulk[0];
    const double c_liner = DT_S / p->gain_liner[0];
    const double c_bulk = DT_S / p->gain_bulk[0];
    const double c_carc = CARCASS_CAP_FRAC * c_liner;   /* as in wt_truth_run */
    double t[N_CARC + 2];
    double c[N_CARC + 2];
    t[0] = cs->t_node[WT_NODE_BULK];
    c[0] = c_bulk;
    for (int i = 0; i < N_CARC; i++) { t[i + 1] = tc->t_carc_k[i]; c[i + 1] = c_carc; }
    t[N_CARC + 1] = cs->t_node[WT_NODE_LINER];
    c[N_CARC + 1] = c_liner;
    double q_j[N_CARC + 1];
    for (int i = 0; i <= N_CARC; i++) { q_j[i] = g * (t[i] - t[i + 1]) * DT_S; }
    for (int i = 0; i <= N_CARC; i++) {
        t[i] -= q_j[i] / c[i];
        t[i + 1] += q_j[i] / c[i + 1];
    }
    cs->t_node[WT_NODE_BULK] = t[0];
    for (int i = 0; i < N_CARC; i++) { tc->t_carc_k[i] = t[i + 1]; }
    cs->t_node[WT_NODE_LINER] = t[N_CARC + 1];
}

static void rib_step(wt_corner_state_t *cs, truth_corner_t *tc, const wt_params_t *p,
                     int corner, double camber_rad, double a_lat_ms2, double v_ms)
{
    const double c_surf = DT_S / p->gain_surf[0];
    const double c_rib = c_surf / N_RIBS;
    const double c_bulk = DT_S / p->gain_bulk[0];

    /* the inner shoulder of a left wheel faces right: outside of a left turn */
    const int left_wheel = (corner % 2) == 0;
    const double lat_sign = ((a_lat_ms2 > 0.0) == (left_wheel != 0)) ? 1.0 : -1.0;
    double u = (RIB_CAMBER_SHIFT_PER_RAD * -camber_rad)
               + (lat_sign * RIB_LAT_SHIFT_PER_G * fabs(a_lat_ms2) / G_MS2);
    u = fmin(fmax(u, -RIB_SHIFT_MAX), RIB_SHIFT_MAX);
    const double excess_share[N_RIBS] = { u, 0.0, -u };
    const double q_fp_j = cs->loads.q_fp_w * DT_S;

    const double g_tot = p->g_bulk_surf[0] + p->g_surf_air0[0] + (p->g_surf_air_per_v[0] * v_ms)
                         + p->g_road[0];
    const double decay = exp(-g_tot * DT_S / c_surf);
    for (int i = 0; i < N_RIBS; i++) {
        tc->d_rib_k[i] = (tc->d_rib_k[i] + (excess_share[i] * q_fp_j / c_rib)) * decay;
    }

    const double t_mean = cs->t_node[WT_NODE_SURF];
    const double t_bulk = cs->t_node[WT_NODE_BULK];
    double dq_j[N_RIBS];
    double dq_sum_j = 0.0;
    for (int i = 0; i < N_RIBS; i++) {
        const double t_rib = t_mean + tc->d_rib_k[i];
        dq_j[i] = (p->g_bulk_surf[0] / N_RIBS) * TREAD_K_PER_K * (t_rib - T_REF_K)
                  * (t_rib - t_bulk) * DT_S;
        dq_sum_j += dq_j[i];
    }
    for (int i = 0; i < N_RIBS; i++) {
        tc->d_rib_k[i] -= (dq_j[i] - (dq_sum_j / N_RIBS)) / c_rib;
    }
    cs->t_node[WT_NODE_SURF] -= dq_sum_j / c_surf;
    cs->t_node[WT_NODE_BULK] += dq_sum_j / c_bulk;
}

static double lag(double y, double x, double tau_s)
{
    return y + ((x - y) * (1.0 - exp(-DT_S / tau_s)));
}

size_t wt_truth_phys_size(void) { return sizeof(wt_phys_t); }

int wt_truth_run(const wt_phys_t *phys, const double start[WT_CORNERS][2],
                 const double *in, size_t n, double *out, char *err, size_t err_len)
{
    wt_params_t p0;     /* as compiled */
    wt_params_t p;      /* what the model steps with: mu scaled, G_lb removed */
    wt_model_t m;
    if (wt_params_compile(phys, &p0, err, err_len) != 0) { return -1; }
    p = p0;
    p.g_liner_bulk[0] = 0.0;    /* replaced by the carcass chain */

    const double camber_rad[WT_AXLES] = { phys->vehicle_camber_front_deg[0] * PI / 180.0,
                                          phys->vehicle_camber_rear_deg[0] * PI / 180.0 };
    const double c_carc = CARCASS_CAP_FRAC * DT_S / p.gain_liner[0];
    const double c_rib = DT_S / p.gain_surf[0] / N_RIBS;
    double c_disc_surf[WT_AXLES];
    for (int a = 0; a < WT_AXLES; a++) { c_disc_surf[a] = DISC_SURF_CAP_FRAC * DT_S / p.gain_disc[a]; }

    truth_corner_t tc[WT_CORNERS];
    memset(tc, 0, sizeof tc);
    wt_model_init(&m, &p);
    const double t_air0_k = in[WT_TIN_T_AIR_K];
    for (int c = 0; c < WT_CORNERS; c++) {
        wt_model_start_corner(&m, c, start[c][0], start[c][1], t_air0_k);
        for (int i = 0; i < N_CARC; i++) { tc[c].t_carc_k[i] = start[c][0]; }
        tc[c].t_disc_surf_k = t_air0_k;
        tc[c].t_tpms_k = start[c][0];
        tc[c].t_tc_k = t_air0_k;
    }

    for (size_t k = 0; k < n; k++) {
        const double *row = in + (k * WT_TIN_COUNT);
        wt_model_inputs_t mi;
        memset(&mi, 0, sizeof mi);
        for (int c = 0; c < WT_CORNERS; c++) {
            mi.omega_rad_s[c] = row[WT_TIN_OMEGA + c];
            mi.blanking_frac[c] = row[WT_TIN_BLANKING + c];
        }
        for (int a = 0; a < WT_AXLES; a++) { mi.p_brake_bar[a] = row[WT_TIN_P_BRAKE + a]; }
        mi.a_long_ms2 = row[WT_TIN_A_LONG];
        mi.a_lat_ms2 = row[WT_TIN_A_LAT];
        mi.yaw_rate_rad_s = row[WT_TIN_YAW];
        mi.imu_valid = 1u;
        mi.throttle_frac = row[WT_TIN_THROTTLE];
        mi.t_air_k = row[WT_TIN_T_AIR_K];
        mi.t_track_k = row[WT_TIN_T_TRACK_K];

        double mu[WT_AXLES];
        for (int a = 0; a < WT_AXLES; a++) {
            mu[a] = mu_scale(0.5 * (tc[2 * a].t_disc_surf_k + tc[(2 * a) + 1].t_disc_surf_k));
            p.brake_torque_per_bar[a] = p0.brake_torque_per_bar[a] * mu[a];
        }

        wt_model_step(&m, &mi);

        for (int c = 0; c < WT_CORNERS; c++) {
            const int a = c / 2;
            wt_corner_state_t *cs = &m.corner[c];
            disc_surface_step(cs, &tc[c], p.gain_disc[a], G_DISC_SURF_CORE_W_K[a], c_disc_surf[a]);
            carcass_step(cs, &tc[c], &p0, &p);
            rib_step(cs, &tc[c], &p, c, camber_rad[a], mi.a_lat_ms2, m.v_x_ms);

            wt_corner_out_t o;
            wt_model_output(&m, c, &o);
            tc[c].t_tpms_k = lag(tc[c].t_tpms_k, o.t_gas_k, TPMS_BODY_TAU_S);
            tc[c].t_tc_k = lag(tc[c].t_tc_k, tc[c].t_disc_surf_k, TC_TAU_S);

            double *y = out + (((k * WT_CORNERS) + (size_t)c) * WT_TOUT_COUNT);
            y[WT_TOUT_T_LINER_K] = o.t_liner_k;
            y[WT_TOUT_P_GAUGE_KPA] = o.p_gauge_kpa;
            y[WT_TOUT_T_TPMS_K] = tc[c].t_tpms_k;
            y[WT_TOUT_T_DISC_TC_K] = tc[c].t_tc_k;
            y[WT_TOUT_T_GAS_K] = cs->t_node[WT_NODE_GAS];
            y[WT_TOUT_T_DISC_K] = cs->t_node[WT_NODE_DISC];
            y[WT_TOUT_T_DISC_SURF_K] = tc[c].t_disc_surf_k;
            y[WT_TOUT_T_RIM_K] = cs->t_node[WT_NODE_RIM];
            y[WT_TOUT_T_BULK_K] = cs->t_node[WT_NODE_BULK];
            for (int i = 0; i < N_RIBS; i++) {
                y[WT_TOUT_T_RIB_K + i] = cs->t_node[WT_NODE_SURF] + tc[c].d_rib_k[i];
            }
            y[WT_TOUT_MU_SCALE] = mu[a];
            /* the ribs' deviations should sum to zero; counted so that a test sees it if not */
            double heat_j = wt_model_corner_heat_j(&m, c) + (c_disc_surf[a] * tc[c].t_disc_surf_k);
            for (int i = 0; i < N_CARC; i++) { heat_j += c_carc * tc[c].t_carc_k[i]; }
            for (int i = 0; i < N_RIBS; i++) { heat_j += c_rib * tc[c].d_rib_k[i]; }
            y[WT_TOUT_HEAT_J] = heat_j;
            y[WT_TOUT_Q_BRAKE_W] = cs->loads.q_brake_w;
            y[WT_TOUT_Q_TYRE_W] = cs->loads.q_fp_w + cs->loads.q_sel_w;
        }
    }
    return 0;
}
