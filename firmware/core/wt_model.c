/*
 * wt_model.c - four corners of brake and tyre thermal network, one tick.
 *
 * Structure of a tick: the kinematic and load estimator (paper 000, Fig. 3)
 * turns wheel speeds, brake pressure and accelerations into per-corner
 * forces, sliding speeds and heat sources; then each corner sums the heat
 * flows into its nodes (each flow computed once and applied with opposite
 * signs to its two nodes, so a closed corner conserves energy exactly in the
 * reference build) and integrates them with explicit Euler.
 *
 * Equation numbers: [B] paper 001 (brake, eqs 1-9; paper 000 eqs 1-6 are the
 * same with eq 4 the radiation geometry factor), [T] paper 002 (TRT EVO).
 */
#include "wt_model.h"

#include <string.h>
#ifdef WT_REFERENCE_DOUBLE
#include <math.h>   /* wt_model_corner_heat_j */
#endif

/* Brake pressure above which a corner counts as braking, for the speed estimate. */
#define BRAKING_BAR WT_X_INT(2)
#define CORNER_AXLE(c) ((c) >> 1)
#define CORNER_IS_RIGHT(c) (((c) & 1) != 0)

/* Net heat flow into each node this tick, W: first the network's flows
 * (fluxes, radiation: their sum fits Q23.8 unsaturated, tests/c/test_range_proof.c),
 * then the estimator's one source per node (friction, rolling loss), added
 * saturating -- the same as saturating the whole sum once. */
typedef struct {
    wt_w_t q[WT_NODES];
    const wt_tk_t *state;   /* the node temperatures, unchanged until integrated */
} corner_flows_t;

/* Node n's temperature at the start of the tick, K: the state's upper word
 * (Q48 -> Q16.16 by truncation, no copy). */
static wt_x_t temp(const corner_flows_t *f, int n)
{
    return wt_tk_to_x_floor(f->state[n]);
}

/* Heat flow p from node a to node b. */
static void flow(corner_flows_t *f, int a, int b, wt_w_t p)
{
    f->q[a] -= p;
    f->q[b] += p;
}

static void source(corner_flows_t *f, int node, wt_w_t p)
{
    f->q[node] += p;
}

/* A source of the load estimator, last: the node's sum saturates here. */
static void load_source(corner_flows_t *f, int node, wt_w_t p)
{
    f->q[node] = wt_w_add(f->q[node], p);
}

_Static_assert(WT_SLOW_EVERY >= WT_CORNERS, "two corners in one slow slot (wt_model_step finds one)");

/* What is the same for the four corners this tick. */
typedef struct {
    wt_x_t v_air_ms;        /* |v_x|, at most WT_V_AIR_MAX_MS */
    wt_x_t v2_m2s2;         /* v_x^2, for the downforce */
    wt_x_t v_slide_lat_ms;  /* v_x * |alpha|, alpha from a_y (same slip angle front and rear) */
    wt_x_t ay_over_g;       /* Fy = a_y / g * Fz (no aero) */
    wt_x_t g_surf_air;
    wt_cond_t c_surf_air;   /* g_surf_air for wt_flux */
    int32_t conv_iv;        /* k_conv table: air-speed segment and fraction */
    wt_share_t conv_fv;
    /* the slow terms' (slow_common) */
    wt_x_t sel_to_bulk;     /* SEL shares of the tread band's bulk and liner */
    wt_x_t sel_to_liner;
    wt_x_t g_rim_air, g_rim_gas, g_liner_gas, g_side_air;
    wt_x_t g_rim_well;      /* well_air: the rim's outside area in the well air (taken from g_rim_air) */
    wt_x_t g_side_well;     /* sidewall_heating: the inboard wall's outside, in the well air (from g_side_air) */
    wt_x_t g_side_gas;      /* sidewall_heating: the walls' inside, eq 10 */
} tick_common_t;

/* Conductance growing linearly with air speed: g0 + g_per_v * v (below
 * WT_G_MAX_W_K up to WT_V_AIR_MAX_MS: checked by wt_params_compile). */
static wt_x_t g_speed(wt_x_t g0, wt_x_t g_per_v, wt_x_t v_ms)
{
    return wt_add_fit(g0, wt_mul_fit(g_per_v, v_ms));
}

/* Between a and b (frac in [0, 1]): for conductances of the k_conv table and
 * temperatures, both proven in range. */
static wt_x_t lerp(wt_x_t a, wt_x_t b, wt_x_t frac)
{
    return wt_add_fit(a, wt_mul_fit(wt_sub_fit(b, a), frac));
}

/* Split a table coordinate into segment index and fraction, clamped. */
static int32_t table_index(wt_x_t pos, int32_t n, wt_x_t *frac)
{
    pos = wt_clamp(pos, WT_X_INT(0), WT_X_INT(n - 1));
    int32_t i = wt_x_floor(pos);
    if (i >= n - 1) { i = n - 2; }
    *frac = wt_sub_fit(pos, WT_X_INT(i));
    return i;
}

/* The lateral terms below come from a_y within WT_A_LAT_MAX_MS2 and the air
 * speed within WT_V_AIR_MAX_MS, and fit unsaturated (tests/c/test_range_proof.c,
 * test_lateral_chain_fits); v^2 of the car's speed does not. */
static void tick_common(const wt_model_t *m, tick_common_t *tc)
{
    const wt_params_t *p = m->params;
    const wt_x_t v_air_ms = wt_min(wt_abs(m->v_x_ms), WT_X_INT(WT_V_AIR_MAX_MS));
    tc->v_air_ms = v_air_ms;
    tc->v2_m2s2 = wt_mul(m->v_x_ms, m->v_x_ms);
    tc->v_slide_lat_ms = wt_mul_fit(v_air_ms, wt_mul_fit(wt_abs(m->a_y_ms2), p->alpha_per_ay[0]));
    tc->ay_over_g = wt_mul_fit(m->a_y_ms2, p->inv_g_s2_per_m[0]);
    tc->g_surf_air = g_speed(p->g_surf_air0[0], p->g_surf_air_per_v[0], v_air_ms);
    tc->c_surf_air = wt_cond(tc->g_surf_air);
    wt_x_t conv_fv;
    tc->conv_iv = table_index(wt_mul_fit(v_air_ms, WT_X_RATIO(1, WT_KCONV_DV_MS)), WT_KCONV_NV, &conv_fv);
    tc->conv_fv = wt_share(conv_fv);
}

/* What only the slow terms take (at most one corner a tick: wt_model_step). */
static void slow_common(const wt_params_t *p, tick_common_t *tc)
{
    const wt_x_t v_air_ms = tc->v_air_ms;
    tc->sel_to_liner = p->sel_to_liner[0];
    tc->sel_to_bulk = wt_sub(WT_X_INT(1), p->sel_to_liner[0]);
    tc->g_rim_air = g_speed(p->g_rim_air0[0], p->g_rim_air_per_v[0], v_air_ms);
    tc->g_rim_gas = g_speed(p->g_rim_gas0[0], p->g_rim_gas_per_v[0], v_air_ms);
    tc->g_liner_gas = g_speed(p->g_liner_gas0[0], p->g_liner_gas_per_v[0], v_air_ms);
    tc->g_side_air = g_speed(p->g_side_air0[0], p->g_side_air_per_v[0], v_air_ms);
    tc->g_rim_well = WT_X_INT(0);
    if (wt_params_has(p, WT_EFFECT(WELL_AIR))) {                                 /* W1 */
        tc->g_rim_well = wt_mul_fit(tc->g_rim_air, p->rim_well_frac[0]);
        tc->g_rim_air = wt_sub_fit(tc->g_rim_air, tc->g_rim_well);
    }
    if (wt_params_has(p, WT_EFFECT(SIDEWALL_HEATING))) {                         /* S1 */
        /* the sidewalls' share of SEL first, the tread band's rest split as without them */
        const wt_x_t band = wt_sub(WT_X_INT(1), p->sel_to_side[0]);
        tc->sel_to_liner = wt_mul(band, p->sel_to_liner[0]);
        tc->sel_to_bulk = wt_sub(band, tc->sel_to_liner);
        tc->g_side_well = wt_mul_fit(tc->g_side_air, p->side_well_frac[0]);
        tc->g_side_air = wt_sub_fit(tc->g_side_air, tc->g_side_well);
        tc->g_side_gas = g_speed(p->g_side_gas[0], p->g_side_gas_per_v[0], v_air_ms);
    }
}

/* The wheel well's air node (wt_model.h, WT_WELL_AIR_NODE_EFFECTS): its
 * exchange with rim and hub only with well_air. */

/* k_conv(v_air, blanking) * A_disc by bilinear interpolation ([B] eq 7):
 * first along blanking, at the air-speed segment's two ends -- redone only
 * when the blanking share or the segment changes -- then along air speed. */
static wt_x_t g_conv_disc(const wt_params_t *p, int axle, const tick_common_t *tc, wt_x_t blanking,
                          wt_kconv_cache_t *kc)
{
    const int32_t iv = tc->conv_iv;
    if ((kc->iv != iv) || (kc->blanking_frac != blanking)) {   /* iv < 0 from wt_model_start_corner */
        const wt_x_t *tab = &p->g_conv_disc[axle * WT_KCONV_NB * WT_KCONV_NV];
        wt_x_t fb;
        const int32_t ib = table_index(wt_mul_fit(blanking, WT_X_RATIO(100, WT_KCONV_DB_PCT)), WT_KCONV_NB, &fb);
        const wt_x_t *row0 = &tab[ib * WT_KCONV_NV], *row1 = &tab[(ib + 1) * WT_KCONV_NV];
        kc->g_lo = lerp(row0[iv], row1[iv], fb);
        kc->g_hi = lerp(row0[iv + 1], row1[iv + 1], fb);
        kc->iv = iv;
        kc->blanking_frac = blanking;
    }
    return wt_add_fit(kc->g_lo, wt_mul_share_fit(wt_sub_fit(kc->g_hi, kc->g_lo), tc->conv_fv));   /* lerp */
}

static wt_x_t mean2_fit(wt_x_t a, wt_x_t b) { return wt_mul_fit(wt_add_fit(a, b), WT_X_RATIO(1, 2)); }

/* Vehicle speed, yaw rate, longitudinal and lateral acceleration (paper 000, Fig. 3).
 * The speeds -- of the wheels, the yaw rate's side difference, the centre
 * line and the car -- come from DBC-clamped wheel speeds and yaw rate and
 * fit unsaturated (tests/c/test_range_proof.c, test_speed_chain_fits); the
 * accelerations are held within WT_A_LONG_MAX_MS2 and WT_A_LAT_MAX_MS2
 * (wt_model.h), so what is made of them fits too (test_long_chain_fits,
 * test_lateral_chain_fits); the derivative and the filter before the hold
 * keep their saturation. */
static void estimate_vehicle(wt_model_t *m, const wt_model_inputs_t *in, const wt_x_t *v_wheel)
{
    const wt_params_t *p = m->params;
    const uint32_t driven = (uint32_t)p->driven_axle[0];
    const int braking = (in->p_brake_bar[0] > BRAKING_BAR) || (in->p_brake_bar[1] > BRAKING_BAR);
    const int free_axle = (driven == 0u) ? 1 : 0;
    /* yaw rate: the IMU's, or the free axle's right-minus-left speed over the track */
    const wt_x_t yaw = in->imu_valid
        ? in->yaw_rate_rad_s
        : wt_mul_fit(wt_sub_fit(v_wheel[2 * free_axle + 1], v_wheel[2 * free_axle]), p->inv_track_per_m[0]);
    /* in a left turn the right wheels run faster than the centre line by this */
    const wt_x_t dv_side = wt_mul_fit(yaw, p->half_track_m[0]);
    wt_x_t v_centre[WT_CORNERS];
#ifndef __clang__
#pragma GCC unroll 4
#endif
    for (int c = 0; c < WT_CORNERS; c++) {
        v_centre[c] = CORNER_IS_RIGHT(c) ? wt_sub_fit(v_wheel[c], dv_side) : wt_add_fit(v_wheel[c], dv_side);
    }
    /* the undriven axle rolls freely except under braking, when the fastest
     * wheel slips least; with four driven wheels the slowest one is best */
    wt_x_t v_x;
    if (braking) {
        v_x = wt_max(wt_max(v_centre[0], v_centre[1]), wt_max(v_centre[2], v_centre[3]));
    } else if (driven == 2u) {
        v_x = wt_min(wt_min(v_centre[0], v_centre[1]), wt_min(v_centre[2], v_centre[3]));
    } else {
        v_x = mean2_fit(v_wheel[2 * free_axle], v_wheel[2 * free_axle + 1]);
    }

    if (in->imu_valid) {
        m->a_x_ms2 = in->a_long_ms2;
        m->a_y_ms2 = in->a_lat_ms2;
    } else {
        /* a_x = d v_x / dt through a first-order filter; a_y = v_x * yaw rate */
        const wt_x_t dv_dt = m->have_prev ? wt_mul(wt_sub(v_x, m->v_x_prev_ms), p->inv_dt_per_s[0])
                                          : WT_X_INT(0);
        m->a_x_ms2 = wt_add(m->a_x_ms2, wt_mul(wt_sub(dv_dt, m->a_x_ms2), p->ax_filter_alpha[0]));
        m->a_y_ms2 = wt_mul(v_x, yaw);
    }
    m->a_x_ms2 = wt_clamp(m->a_x_ms2, wt_sub(WT_X_INT(0), WT_A_LONG_MAX_MS2), WT_A_LONG_MAX_MS2);
    m->a_y_ms2 = wt_clamp(m->a_y_ms2, wt_sub(WT_X_INT(0), WT_A_LAT_MAX_MS2), WT_A_LAT_MAX_MS2);
    m->v_x_prev_ms = v_x;
    m->have_prev = 1u;
    m->v_x_ms = v_x;
    m->dv_side_ms = dv_side;
}

/* The node the friction heat enters and the faces radiate from: the
 * rubbing layer with disc_surface, else the lumped disc. */
static int disc_face(const wt_params_t *p)
{
    return wt_params_has(p, WT_EFFECT(DISC_SURFACE)) ? WT_NODE_DISC_SURF : WT_NODE_DISC;
}

/* MODEL.md T3 ([T] SEL, "the operating phases with significant values of
 * interaction forces"): the tread's shear deformation under the tangential
 * force adds c_F Fz |v| (F_t / Fz)^2, F_t^2 = Fx^2 + Fy^2, to the rolling
 * loss.  Each force ratio is held within the friction limit 2, and Fz at
 * least 100 N; the model's one per-tick division (32 bits, Fz in whole
 * newtons), taken only with the effect on. */
static wt_w_t sel_force_w(const wt_params_t *p, const wt_corner_loads_t *ld, wt_x_t v_x)
{
    const wt_x_t fz_n = wt_max(ld->fz_n, WT_X_INT(100));
    const wt_x_t mu_x = wt_clamp(wt_div_whole(ld->fx_n, fz_n), WT_X_INT(-2), WT_X_INT(2));
    const wt_x_t mu_y = wt_clamp(wt_div_whole(ld->fy_n, fz_n), WT_X_INT(-2), WT_X_INT(2));
    const wt_x_t mu2 = wt_add(wt_mul(mu_x, mu_x), wt_mul(mu_y, mu_y));
    return wt_w_scale(wt_w_ratio(wt_power(ld->fz_n, wt_abs(v_x)), p->sel_mu2_coeff[0]), mu2);
}

/* MODEL.md T4 ([T] multi-rib patch, "FP gradient ... camber thrust"): the
 * load moved to the inboard rib, u/3 of the whole (the outboard rib loses as
 * much): static camber (compiled) and the lateral force, which loads every
 * tyre's shoulder on the outside of the turn -- the outboard one of the
 * outer (right, a_y > 0) wheels, the inboard one of the inner. */
#define RIB_SHIFT_MAX WT_X_RATIO(8, 30)   /* |u| <= 0.8 (wt_params.c RIB_U_MAX) */
static wt_x_t rib_shift(const wt_params_t *p, int c, const tick_common_t *tc)
{
    const wt_x_t lat = wt_mul(p->rib_shift_per_ay_g[0], tc->ay_over_g);
    const wt_x_t u = CORNER_IS_RIGHT(c) ? wt_sub(p->rib_shift_static[CORNER_AXLE(c)], lat)
                                        : wt_add(p->rib_shift_static[CORNER_AXLE(c)], lat);
    return wt_clamp(u, wt_sub(WT_X_INT(0), RIB_SHIFT_MAX), RIB_SHIFT_MAX);
}

/* [T] SEL: rolling loss ~ Fz * v, more at lower pressure and with camber;
 * with sel_force the shear under the tangential force (T3).  A slow term:
 * it heats the bulk, liner and sidewalls only. */
static wt_w_t rolling_loss_w(const wt_params_t *p, int a, const wt_corner_loads_t *ld, wt_x_t v_x,
                             wt_x_t p_gauge_kpa)
{
    wt_w_t q = 0;
    if (wt_params_has(p, WT_EFFECT(STRAIN_ENERGY_LOSS))) {
        const wt_x_t p_factor = wt_clamp(
            wt_add(WT_X_INT(1), wt_mul(p->sel_p_sens_per_kpa[0], wt_sub(p->p_nom_kpa[0], p_gauge_kpa))),
            WT_X_RATIO(1, 2), WT_X_INT(2));
        q = wt_w_ratio(wt_w_scale(wt_power(ld->fz_n, wt_abs(v_x)), p_factor), p->sel_coeff[a]);
    }
    if (wt_params_has(p, WT_EFFECT(SEL_FORCE))) {                                /* T3 */
        q = wt_w_add(q, sel_force_w(p, ld, v_x));
    }
    return q;
}

/* What the two corners of an axle share in the load estimate. */
typedef struct {
    wt_x_t fz_long_n;       /* static load with the longitudinal transfer */
    wt_x_t d_lat_n;         /* lateral transfer, + on the right wheel */
    wt_x_t fz_aero_n;
    wt_x_t torque_nm;       /* brake torque, [B] eq 2 */
    wt_x_t fx_n;            /* its force and the drive share */
} axle_loads_t;

/* Brake torque over the rolling radius, and the drive share. */
static wt_x_t longitudinal_force(const wt_params_t *p, int a, wt_x_t a_x, wt_x_t torque_nm)
{
    /* off the brake the torque's force is 0, exactly: no product */
    const wt_x_t fx = (torque_nm == WT_X_INT(0)) ? WT_X_INT(0)
                                                 : wt_sub_fit(WT_X_INT(0), wt_mul_fit(torque_nm, p->inv_r_tyre_per_m[0]));
    /* a_x held: the drive share and the sum fit (test_long_chain_fits) */
    return (a_x > WT_X_INT(0)) ? wt_add_fit(fx, wt_mul_fit(p->fx_drive_per_ax[a], a_x)) : fx;
}

/* Per axle: vertical load (static + longitudinal transfer, to the rear when
 * accelerating, + lateral transfer, to the outer, right, wheels when a_y >
 * 0), the brake torque and the longitudinal force (brake torque over the
 * rolling radius, drive share).  Torque, its force and its power come from
 * DBC-clamped inputs and fit unsaturated (tests/c/test_range_proof.c); the
 * drive share does not. */
static void estimate_axle(const wt_model_t *restrict m, int a, const wt_model_inputs_t *restrict in,
                          const tick_common_t *tc, axle_loads_t *restrict al)
{
    const wt_params_t *p = m->params;
    const wt_x_t a_x = m->a_x_ms2;
    const wt_x_t d_long = wt_mul_fit(p->fz_per_ax[a], a_x);   /* a_x held: estimate_vehicle */
    al->d_lat_n = wt_mul_fit(p->fz_per_ay[a], m->a_y_ms2);   /* a_y held: estimate_vehicle */
    al->fz_long_n = (a == 0) ? wt_sub_fit(p->fz_static_n[a], d_long) : wt_add_fit(p->fz_static_n[a], d_long);
    al->fz_aero_n = wt_mul_fit(p->fz_aero_per_v2[a], tc->v2_m2s2);   /* v_x^2 saturated to Q16.16 */
    al->torque_nm = wt_mul_fit(in->p_brake_bar[a], p->brake_torque_per_bar[a]);  /* [B] eq 2 */
    al->fx_n = longitudinal_force(p, a, a_x, al->torque_nm);
}

/* The pad friction's change with its face temperature, mu / mu_0, held
 * within [1/2, 3/2]: P1, bites harder warm, 1 + k_mu (T_face - 293.15 K) /
 * 100 K (pad makers: race pads); P3, fades above its window, - k_f max(0,
 * T_face - T_fade) / 100 K, so that with both the friction peaks at T_fade. */
static wt_x_t pad_mu_ratio(const wt_params_t *p, int a, wt_x_t t_face_k)
{
    wt_x_t mu_ratio = WT_X_INT(1);
    if (wt_params_has(p, WT_EFFECT(PAD_MU_TEMPERATURE))) {                       /* P1 */
        const wt_x_t d_100k = wt_mul(wt_sub(t_face_k, WT_X_RATIO(29315, 100)), WT_X_RATIO(1, 100));
        mu_ratio = wt_add(mu_ratio, wt_mul(p->pad_mu_per_100k[a], d_100k));
    }
    if (wt_params_has(p, WT_EFFECT(PAD_MU_FADE)) && (t_face_k > p->pad_fade_onset_k[a])) {  /* P3 */
        const wt_x_t above_100k = wt_mul_fit(wt_sub_fit(t_face_k, p->pad_fade_onset_k[a]), WT_X_RATIO(1, 100));
        mu_ratio = wt_sub(mu_ratio, wt_mul_fit(p->pad_fade_per_100k[a], above_100k));
    }
    return wt_clamp(mu_ratio, WT_X_RATIO(1, 2), WT_X_RATIO(3, 2));
}

/* Fz, Fx, Fy, sliding speeds and the fast heat sources of one corner. */
static void estimate_loads(const wt_model_t *restrict m, int c, const wt_model_inputs_t *restrict in,
                           const tick_common_t *tc, const axle_loads_t *restrict al, wt_x_t v_wheel,
                           wt_x_t p_gauge_kpa, wt_corner_loads_t *restrict ld)
{
    const wt_params_t *p = m->params;
    const int a = CORNER_AXLE(c);
    const wt_x_t v_x = m->v_x_ms;

    /* the loads fit unsaturated (test_long_chain_fits); Fy = a_y / g Fz_body
     * does not (3 g x the largest corner load) and keeps its saturation */
    wt_x_t fz_body = CORNER_IS_RIGHT(c) ? wt_add_fit(al->fz_long_n, al->d_lat_n)
                                        : wt_sub_fit(al->fz_long_n, al->d_lat_n);
    fz_body = wt_max(fz_body, WT_X_INT(0));
    ld->fz_n = wt_add_fit(fz_body, al->fz_aero_n);

    const wt_x_t omega = in->omega_rad_s[c];
    wt_x_t torque_nm = al->torque_nm;
    ld->fx_n = al->fx_n;
    if (wt_params_has(p, WT_EFFECT(PAD_MU_TEMPERATURE) | WT_EFFECT(PAD_MU_FADE))) {  /* P1, P3 */
        const wt_x_t t_face = wt_tk_to_x_floor(m->corner[c].t_node[disc_face(p)]);
        const wt_x_t mu_ratio = pad_mu_ratio(p, a, t_face);
        if (mu_ratio != WT_X_INT(1)) {    /* P3 alone: 1 below the fade's onset, most of the time */
            torque_nm = wt_mul_fit(torque_nm, mu_ratio);
            ld->fx_n = longitudinal_force(p, a, m->a_x_ms2, torque_nm);
        }
    }
    ld->fy_n = wt_mul(tc->ay_over_g, fz_body);

    ld->v_wheel_ms = v_wheel;
    /* against the ground speed of this wheel, not of the car's centre (speeds
     * unsaturated: estimate_vehicle) */
    const wt_x_t v_ground = CORNER_IS_RIGHT(c) ? wt_add_fit(v_x, m->dv_side_ms) : wt_sub_fit(v_x, m->dv_side_ms);
    ld->v_slide_long_ms = wt_sub_fit(v_wheel, v_ground);
    ld->v_slide_lat_ms = tc->v_slide_lat_ms;

    /* [B] eqs 1, 6: Q_in = eta * M_brake * n_wheel.  Off the brake (most
     * ticks) the torque is 0 and so, exactly, are its products: not taken. */
    ld->q_brake_w = (torque_nm == WT_X_INT(0)) ? 0 : wt_w_scale_fit(wt_power_fit(torque_nm, omega), p->eta_disc[a]);

    /* [T] FP: tangential force times sliding speed, the tread's share (no
     * longitudinal product without a force: the free axle off the brake) */
    const wt_w_t fp_long = (ld->fx_n == WT_X_INT(0)) ? 0 : wt_power(wt_abs(ld->fx_n), wt_abs(ld->v_slide_long_ms));
    /* |Fx| |v_slide| keeps its saturation (brake and drive force at the slip
     * speeds the DBC's wheel speeds allow: past 2^23 W), |Fy| v_slide_lat
     * fits and the tread's share of the sum too (test_long_chain_fits) */
    const wt_w_t fp = wt_w_add(fp_long, wt_power_fit(wt_abs(ld->fy_n), ld->v_slide_lat_ms));
    ld->q_fp_w = wt_params_has(p, WT_EFFECT(FRICTION_POWER)) ? wt_w_scale_fit(fp, p->fp_to_tyre[0]) : 0;

    /* contact_patch (MODEL.md T1): L / L0 = 1 + e_F (Fz / Fz0 - 1) - e_p (p - p_nom) / p_nom */
    ld->patch_factor = WT_X_INT(1);
    if (wt_params_has(p, WT_EFFECT(CONTACT_PATCH))) {
        const wt_x_t d_load = wt_sub(wt_ratio_mul(ld->fz_n, p->inv_fz_static[a]), WT_X_INT(1));
        const wt_x_t d_p = wt_sub(p_gauge_kpa, p->p_nom_kpa[0]);
        ld->patch_factor = wt_clamp(wt_sub(wt_add(WT_X_INT(1), wt_mul(p->patch_load_exp[0], d_load)),
                                           wt_mul(p->patch_p_sens_per_kpa[0], d_p)),
                                    WT_X_RATIO(1, 4), WT_X_INT(3));
    }
}

/* Disc convection ([B] eq 7), split between faces and core with
 * disc_surface; returns the total, W (< 0 when the disc loses heat). */
static wt_w_t disc_convection(const wt_params_t *restrict p, const wt_model_conds_t *gc, int a, wt_share_t face_share,
                              wt_x_t g_conv, wt_x_t t_air_k, corner_flows_t *restrict f)
{
    if (!wt_params_has(p, WT_EFFECT(DISC_SURFACE))) {
        const wt_w_t q = wt_flux(wt_cond(g_conv), t_air_k, temp(f, WT_NODE_DISC));
        source(f, WT_NODE_DISC, q);
        return q;
    }
    const wt_x_t g_face = wt_mul_share_fit(g_conv, face_share);   /* conv_face_frac (wt_model_init) */
    const wt_w_t q_face = wt_flux(wt_cond(g_face), t_air_k, temp(f, WT_NODE_DISC_SURF));
    const wt_w_t q_core = wt_flux(wt_cond(wt_sub_fit(g_conv, g_face)), t_air_k, temp(f, WT_NODE_DISC));
    source(f, WT_NODE_DISC_SURF, q_face);
    source(f, WT_NODE_DISC, q_core);
    /* Fourier conduction from the rubbing layer into the core (MODEL.md D1) */
    flow(f, WT_NODE_DISC_SURF, WT_NODE_DISC,
         wt_flux(gc->disc_surf_core[a], temp(f, WT_NODE_DISC_SURF), temp(f, WT_NODE_DISC)));
    return wt_w_add_fit(q_face, q_core);
}

/* MODEL.md W1, the wheel well's air: the disc's convective loss -q_conv
 * heats it, the air through the well carries it away, c_p mdot (T_air -
 * T_well) with mdot = mdot_0 + rho v (A_well + A_duct phi(b)) (compiled per
 * blanking row, interpolated along blanking as k_conv is), and the rim's
 * share of outside area in the well exchanges with it (slow_brake_flows;
 * the hub too, with hub_conduction). */
static void well_air_flows(const wt_params_t *restrict p, int a, const tick_common_t *tc, wt_x_t blanking,
                           wt_x_t t_air_k, wt_w_t q_conv, corner_flows_t *restrict f)
{
    wt_x_t fb;
    const int32_t ib = table_index(wt_mul_fit(blanking, WT_X_RATIO(100, WT_KCONV_DB_PCT)), WT_KCONV_NB, &fb);
    const wt_x_t *per_v = &p->g_well_out_per_v[a * WT_KCONV_NB];
    const wt_x_t g_out = g_speed(p->g_well_out0[a], lerp(per_v[ib], per_v[ib + 1], fb), tc->v_air_ms);
    source(f, WT_NODE_WELL_AIR, -q_conv);
    source(f, WT_NODE_WELL_AIR, wt_flux(wt_cond(g_out), t_air_k, temp(f, WT_NODE_WELL_AIR)));
}

static wt_x_t corner_blanking(const wt_params_t *p, int c, const wt_model_inputs_t *in)
{
    return wt_params_has(p, WT_EFFECT(BLANKING_COOLING)) ? in->blanking_frac[c] : 0;
}

/* The brake's fast terms ([B] eq 7, MODEL.md D1, D2, W1): convection, the
 * rubbing layer's conduction into the core, the faces' radiation to the
 * surroundings; returns the disc's convective flow, W. */
static wt_w_t fast_brake_flows(const wt_model_t *m, int c, const wt_model_inputs_t *in,
                               const tick_common_t *tc, wt_kconv_cache_t *kc, corner_flows_t *restrict f)
{
    const wt_params_t *restrict p = m->params;
    const int a = CORNER_AXLE(c);
    const wt_x_t blanking = corner_blanking(p, c, in);
    const wt_w_t q_conv = disc_convection(p, &m->cond, a, m->conv_face_share[a], g_conv_disc(p, a, tc, blanking, kc), in->t_air_k,
                                          f); /* eq 7 */
    if (wt_params_has(p, WT_WELL_AIR_NODE_EFFECTS)) {                            /* W1 */
        well_air_flows(p, a, tc, blanking, in->t_air_k, q_conv, f);
    }
    if (wt_params_has(p, WT_EFFECT(DISC_AMBIENT_RADIATION))) {                        /* D2 */
        const int face = disc_face(p);
        source(f, face, wt_radiation_fit(p->rad_disc_amb[a], in->t_air_k, temp(f, face)));
    }
    return q_conv;
}

/* The brake's slow terms: every flow that reaches the rim or the hub ([B]
 * eqs 8, 9, MODEL.md D3, W1; D4 in slow_sources). */
static void slow_brake_flows(const wt_params_t *restrict p, int c, const wt_model_inputs_t *in,
                             const tick_common_t *tc, corner_flows_t *restrict f)
{
    const int a = CORNER_AXLE(c);
    const int face = disc_face(p);
    if (wt_params_has(p, WT_EFFECT(WELL_AIR))) {                                 /* W1 */
        flow(f, WT_NODE_WELL_AIR, WT_NODE_RIM,
             wt_flux(wt_cond(tc->g_rim_well), temp(f, WT_NODE_WELL_AIR), temp(f, WT_NODE_RIM)));
    }
    if (wt_params_has(p, WT_EFFECT(BRAKE_RADIATION))) {                          /* eq 8 */
        flow(f, WT_NODE_RIM, face, wt_radiation_fit(p->rad_disc_rim[a], temp(f, WT_NODE_RIM), temp(f, face)));
    }
    /* brake_conduction is the disc's conduction into the wheel: eq 9's bell
     * to rim, and with hub_conduction the bell to hub and hub to rim of D3 as
     * well; without it the hub is a mass in the air, conducting to nothing */
    const int conducts = wt_params_has(p, WT_EFFECT(BRAKE_CONDUCTION));
    if (conducts) {                                                              /* eq 9 */
        flow(f, WT_NODE_RIM, WT_NODE_DISC, wt_flux(wt_cond(p->g_disc_rim[a]), temp(f, WT_NODE_RIM), temp(f, WT_NODE_DISC)));
    }
    if (wt_params_has(p, WT_EFFECT(HUB_CONDUCTION))) {                           /* D3 */
        if (conducts) {
            flow(f, WT_NODE_DISC, WT_NODE_HUB,
                 wt_flux(wt_cond(p->g_disc_hub[a]), temp(f, WT_NODE_DISC), temp(f, WT_NODE_HUB)));
        }
        if (wt_params_has(p, WT_EFFECT(WELL_AIR))) {                             /* W1: the hub sits in the well */
            flow(f, WT_NODE_WELL_AIR, WT_NODE_HUB,
                 wt_flux(wt_cond(p->g_hub_air[a]), temp(f, WT_NODE_WELL_AIR), temp(f, WT_NODE_HUB)));
        } else {
            source(f, WT_NODE_HUB, wt_flux(wt_cond(p->g_hub_air[a]), in->t_air_k, temp(f, WT_NODE_HUB)));
        }
        if (conducts) {
            flow(f, WT_NODE_HUB, WT_NODE_RIM, wt_flux(wt_cond(p->g_hub_rim[a]), temp(f, WT_NODE_HUB), temp(f, WT_NODE_RIM)));
        }
    }
    source(f, WT_NODE_RIM, wt_flux(wt_cond(tc->g_rim_air), in->t_air_k, temp(f, WT_NODE_RIM)));
    if (wt_params_has(p, WT_EFFECT(RIM_TO_GAS))) {
        flow(f, WT_NODE_RIM, WT_NODE_GAS, wt_flux(wt_cond(tc->g_rim_gas), temp(f, WT_NODE_RIM), temp(f, WT_NODE_GAS)));
    }
}

/* What the disc sensor's junction sees: with disc_surface, the temperature
 * at its depth between the two node centres (D5); else the lumped disc. */
static wt_x_t disc_at_sensor(const wt_model_t *m, int a, wt_x_t t_core_k, wt_x_t t_surf_k)
{
    if (!wt_params_has(m->params, WT_EFFECT(DISC_SURFACE))) { return t_core_k; }
    /* lerp by sensor_core_weight, prepared (wt_model_init) */
    return wt_add_fit(t_surf_k, wt_mul_share_fit(wt_sub_fit(t_core_k, t_surf_k), m->sensor_core_share[a]));
}

/* MODEL.md P2: the pads ([B] eqs 3-5 for a node of their own): contact
 * conduction with the rubbing face while pressed, cooling through their
 * edges, pistons and caliper, and the friction heat the disc does not take,
 * (1 - eta) Q_f = Q_disc (1 - eta) / eta (eqs 3, 4, 6): the pads' one load
 * source, added last as load_sources adds the others. */
static void pad_flows(const wt_params_t *restrict p, const wt_model_conds_t *gc, int a, const wt_model_inputs_t *in,
                      wt_corner_loads_t *restrict ld, corner_flows_t *restrict f)
{
    if (in->p_brake_bar[a] > BRAKING_BAR) {
        const int face = disc_face(p);
        flow(f, face, WT_NODE_PAD, wt_flux(gc->pad_face[a], temp(f, face), temp(f, WT_NODE_PAD)));
    }
    source(f, WT_NODE_PAD, wt_flux(gc->pad_air[a], in->t_air_k, temp(f, WT_NODE_PAD)));
    ld->q_pad_w = (ld->q_brake_w == 0) ? 0 : wt_w_scale_fit(ld->q_brake_w, p->pad_per_disc[a]);  /* 0 off the brake */
    load_source(f, WT_NODE_PAD, ld->q_pad_w);
}

/* MODEL.md D7: grey iron's specific heat rises with temperature, taken as
 * c(T) = c_20 / (1 - beta (T - 293.15 K)) so that 1/c is affine in T: the
 * disc nodes' heat this tick is scaled by c_20 / c(T) at their temperature
 * (the node's gain is dt / (m c_20)) -- a multiply, not a division by C(T).
 * The factor is held within [1/2, 1]: c no lower than c_20 below 20 degC,
 * at most 2 c_20 (about 1400 degC). */
#define DISC_CP_T_REF_K WT_X_RATIO(29315, 100)
static wt_x_t disc_cp_share(const wt_params_t *p, int a, wt_x_t t_k)
{
    const wt_x_t rise = wt_x_ratio(wt_sub_fit(t_k, DISC_CP_T_REF_K), p->disc_cp_slope_per_k[a]);
    const wt_x_t share = wt_sub_fit(WT_X_INT(1), rise);
    return wt_clamp(share, WT_X_RATIO(1, 2), WT_X_INT(1));
}

static void disc_heat_capacity(const wt_params_t *restrict p, int a, corner_flows_t *restrict f)
{
    f->q[WT_NODE_DISC] = wt_w_scale_fit(f->q[WT_NODE_DISC], disc_cp_share(p, a, temp(f, WT_NODE_DISC)));
    if (wt_params_has(p, WT_EFFECT(DISC_SURFACE))) {
        f->q[WT_NODE_DISC_SURF] = wt_w_scale_fit(f->q[WT_NODE_DISC_SURF],
                                                 disc_cp_share(p, a, temp(f, WT_NODE_DISC_SURF)));
    }
}

/* The road's conductance ([T] eq 5), scaled by the patch length with
 * contact_patch (T1); without it the factor is exactly 1, so no product. */
static wt_x_t g_road_patch(const wt_params_t *p, const wt_corner_loads_t *ld)
{
    return wt_params_has(p, WT_EFFECT(CONTACT_PATCH)) ? wt_mul_fit(p->g_road[0], ld->patch_factor) : p->g_road[0];
}

/* g_road_patch for wt_flux: without contact_patch the one prepared at init. */
static wt_cond_t c_road_patch(const wt_params_t *p, const wt_model_conds_t *gc, const wt_corner_loads_t *ld)
{
    return wt_params_has(p, WT_EFFECT(CONTACT_PATCH)) ? wt_cond(g_road_patch(p, ld)) : gc->road;
}

/* MODEL.md T4: the tread surface as three ribs of a third of its width and
 * mass ([T] eqs 15-20): each rib its third of the outside air and of the
 * exhaust jet, road conduction by its load share ("the cooling terms due to
 * tire-road interaction", per rib), and Fourier conduction to its
 * neighbours (eq 17's lateral term); its third of the conduction to the one
 * bulk node (eq 5, whose T_surf,avg it is) is a slow term (slow_tyre_flows).  Out of line: the default set, without
 * it, keeps tyre_flows small enough to inline. */
static __attribute__((noinline)) void rib_flows(const wt_params_t *restrict p, int c, const wt_model_inputs_t *in,
                                                const tick_common_t *tc, const wt_corner_loads_t *restrict ld,
                                                corner_flows_t *restrict f)
{
    static const int rib[3] = { WT_NODE_SURF_IN, WT_NODE_SURF, WT_NODE_SURF_OUT };
    const wt_x_t third = WT_X_RATIO(1, 3);
    const wt_x_t g_air = wt_mul_fit(tc->g_surf_air, third);
    const wt_x_t g_road = wt_params_has(p, WT_EFFECT(ROAD_CONDUCTION)) ? g_road_patch(p, ld) : 0;
    const wt_x_t road_share[3] = { wt_add_fit(third, ld->rib_shift), third, wt_sub_fit(third, ld->rib_shift) };
    const wt_x_t g_exh = wt_params_has(p, WT_EFFECT(EXHAUST_HEATING))
        ? wt_mul_fit(wt_mul_fit(p->g_exh_full[CORNER_AXLE(c)], in->throttle_frac), third) : 0;
    for (int r = 0; r < 3; r++) {
        const int n = rib[r];
        const wt_x_t t_n = temp(f, n);
        source(f, n, wt_flux(wt_cond(g_air), in->t_air_k, t_n));
        source(f, n, wt_flux(wt_cond(wt_mul_fit(g_road, road_share[r])), in->t_track_k, t_n));
        source(f, n, wt_flux(wt_cond(g_exh), p->t_exh_k[0], t_n));                          /* eq 13 */
    }
    flow(f, WT_NODE_SURF_IN, WT_NODE_SURF, wt_flux(wt_cond(p->g_rib_lat[0]), temp(f, WT_NODE_SURF_IN), temp(f, WT_NODE_SURF)));
    flow(f, WT_NODE_SURF, WT_NODE_SURF_OUT, wt_flux(wt_cond(p->g_rib_lat[0]), temp(f, WT_NODE_SURF), temp(f, WT_NODE_SURF_OUT)));
}

/* The tread surface's fast terms: outside air, road ([T] eq 5), exhaust
 * ([T] eq 13); with tread_ribs per rib. */
static void fast_tyre_flows(const wt_params_t *restrict p, const wt_model_conds_t *gc, int c, const wt_model_inputs_t *in,
                            const tick_common_t *tc, const wt_corner_loads_t *restrict ld,
                            corner_flows_t *restrict f)
{
    if (wt_params_has(p, WT_EFFECT(TREAD_RIBS))) {                               /* T4 */
        rib_flows(p, c, in, tc, ld, f);
        return;
    }
    source(f, WT_NODE_SURF, wt_flux(tc->c_surf_air, in->t_air_k, temp(f, WT_NODE_SURF)));
    if (wt_params_has(p, WT_EFFECT(ROAD_CONDUCTION))) {
        source(f, WT_NODE_SURF, wt_flux(c_road_patch(p, gc, ld), in->t_track_k, temp(f, WT_NODE_SURF)));
    }
    if (wt_params_has(p, WT_EFFECT(EXHAUST_HEATING))) {                          /* eq 13 */
        const wt_x_t g_exh = wt_mul_fit(p->g_exh_full[CORNER_AXLE(c)], in->throttle_frac);
        source(f, WT_NODE_SURF, wt_flux(wt_cond(g_exh), p->t_exh_k[0], temp(f, WT_NODE_SURF)));
    }
}

/* [T] eqs 9-12 and MODEL.md S1: the two sidewalls, lumped into one surface
 * and one bulk node (identical walls in parallel between the same gas and
 * rim: their sum is exact for the gas, with each wall's outside air taken in
 * its share of the area).  Outside, eq 9's forced convection: the outboard
 * wall with the free air, the inboard one with the wheel well's air, which
 * the disc's convection heats (W1); inside, eq 10's with the gas; between,
 * conduction through the wall; and at the beads the rim's seats, by contact
 * and conduction through the bead (S1). */
static void sidewall_flows(const wt_params_t *restrict p, const wt_model_inputs_t *in, const tick_common_t *tc,
                           corner_flows_t *restrict f)
{
    const wt_x_t t_surf = temp(f, WT_NODE_SIDE_SURF), t_bulk = temp(f, WT_NODE_SIDE_BULK);
    source(f, WT_NODE_SIDE_SURF, wt_flux(wt_cond(tc->g_side_air), in->t_air_k, t_surf));                    /* eq 9 */
    flow(f, WT_NODE_WELL_AIR, WT_NODE_SIDE_SURF,                                                   /* eq 9, S1 */
         wt_flux(wt_cond(tc->g_side_well), temp(f, WT_NODE_WELL_AIR), t_surf));
    flow(f, WT_NODE_SIDE_BULK, WT_NODE_SIDE_SURF, wt_flux(wt_cond(p->g_side_cond[0]), t_bulk, t_surf));     /* eqs 9, 10 */
    flow(f, WT_NODE_GAS, WT_NODE_SIDE_BULK, wt_flux(wt_cond(tc->g_side_gas), temp(f, WT_NODE_GAS), t_bulk));   /* eq 10 */
    flow(f, WT_NODE_RIM, WT_NODE_SIDE_BULK, wt_flux(wt_cond(p->g_side_bead[0]), temp(f, WT_NODE_RIM), t_bulk)); /* S1 */
}

/* The TPMS body's mount on the rim (MODEL.md, TPMS lag): the sensor is
 * strapped or valve-mounted on the rim's well, so besides the gas it
 * exchanges with the rim through its mount, a share s of its whole
 * conductance G; with G (T_gas - T) taken as before, the mount adds
 * s G (T_rim - T_gas).  An observer: it loads neither the gas nor the rim. */
static void tpms_rim_flow(const wt_params_t *restrict p, corner_flows_t *restrict f)
{
    source(f, WT_NODE_TPMS, wt_flux(wt_cond(p->g_tpms_rim[0]), temp(f, WT_NODE_RIM), temp(f, WT_NODE_GAS)));
}

/* The tyre's slow terms: bulk, liner, gas ([T] eqs 5-8), sidewalls ([T]
 * eqs 9-12), TPMS sensor lag, and the surface's (or each rib's) conduction
 * to the bulk. */
static void slow_tyre_flows(const wt_params_t *restrict p, const wt_model_inputs_t *in, const tick_common_t *tc,
                            corner_flows_t *restrict f)
{
    if (wt_params_has(p, WT_EFFECT(TREAD_RIBS))) {                               /* T4, eq 5 */
        static const int rib[3] = { WT_NODE_SURF_IN, WT_NODE_SURF, WT_NODE_SURF_OUT };
        for (int r = 0; r < 3; r++) {
            flow(f, WT_NODE_BULK, rib[r], wt_flux(wt_cond(p->g_bulk_surf_rib[0]), temp(f, WT_NODE_BULK), temp(f, rib[r])));
        }
    } else {
        flow(f, WT_NODE_BULK, WT_NODE_SURF, wt_flux(wt_cond(p->g_bulk_surf[0]), temp(f, WT_NODE_BULK), temp(f, WT_NODE_SURF))); /* eq 7 */
    }
    flow(f, WT_NODE_LINER, WT_NODE_BULK, wt_flux(wt_cond(p->g_liner_bulk[0]), temp(f, WT_NODE_LINER), temp(f, WT_NODE_BULK))); /* eqs 7, 8 */
    flow(f, WT_NODE_GAS, WT_NODE_LINER, wt_flux(wt_cond(tc->g_liner_gas), temp(f, WT_NODE_GAS), temp(f, WT_NODE_LINER))); /* eq 8 */

    if (wt_params_has(p, WT_EFFECT(SIDEWALL_HEATING))) { sidewall_flows(p, in, tc, f); }
    /* The sensor observes the gas without loading it: its own heat path runs
     * through the rim, which the lag parameter stands for. */
    if (wt_params_has(p, WT_EFFECT(TPMS_LAG))) {
        source(f, WT_NODE_TPMS, wt_flux(wt_cond(p->g_tpms[0]), temp(f, WT_NODE_GAS), temp(f, WT_NODE_TPMS)));
        tpms_rim_flow(p, f);
    }
}

/* The estimator's fast heat sources ([B] eq 6, [T] FP), after the network's flows. */
static void fast_load_sources(const wt_params_t *restrict p, const wt_corner_loads_t *restrict ld,
                              corner_flows_t *restrict f)
{
    load_source(f, disc_face(p), ld->q_brake_w);
    if (wt_params_has(p, WT_EFFECT(TREAD_RIBS))) {                               /* T4 */
        /* FP by rib load: (1 + u, 1, 1 - u) / 3 */
        const wt_w_t fp_third = wt_w_scale_fit(ld->q_fp_w, WT_X_RATIO(1, 3));
        const wt_w_t fp_shift = wt_w_scale_fit(ld->q_fp_w, ld->rib_shift);
        load_source(f, WT_NODE_SURF_IN, wt_w_add_fit(fp_third, fp_shift));
        load_source(f, WT_NODE_SURF, fp_third);
        load_source(f, WT_NODE_SURF_OUT, wt_sub_fit(fp_third, fp_shift));
    } else {
        load_source(f, WT_NODE_SURF, ld->q_fp_w);
    }
}

/* The rolling loss's shares ([T] SEL, eqs 5, 6), a slow source. */
static void slow_load_sources(const wt_params_t *restrict p, const tick_common_t *tc,
                              const wt_corner_loads_t *restrict ld, corner_flows_t *restrict f)
{
    load_source(f, WT_NODE_BULK, wt_w_scale_fit(ld->q_sel_w, tc->sel_to_bulk));
    load_source(f, WT_NODE_LINER, wt_w_scale_fit(ld->q_sel_w, tc->sel_to_liner));
    if (wt_params_has(p, WT_EFFECT(SIDEWALL_HEATING))) {
        load_source(f, WT_NODE_SIDE_BULK, wt_w_scale_fit(ld->q_sel_w, p->sel_to_side[0]));
    }
}

/* MODEL.md T2: the cavity grows with pressure, V = V0 (1 + c (p - p_cold)), so
 * p V/V0 = p + c p (p - p_cold) is what the ideal gas fixes; this is the growth
 * term c p (p - p_cold), kPa, at absolute pressure p_abs_kpa. */
static wt_x_t cavity_growth_kpa(const wt_params_t *p, wt_x_t p_abs_kpa)
{
    const wt_x_t above_cold = wt_sub(p_abs_kpa, wt_add(p->p_nom_kpa[0], p->p_atm_kpa[0]));
    return wt_mul(above_cold, wt_ratio_mul(p_abs_kpa, p->cavity_growth_per_kpa[0]));
}

static wt_x_t gauge_pressure_kpa(const wt_params_t *p, const wt_corner_state_t *s)
{
    /* ideal gas: p_abs V/V0 = T_gas * (p_abs0 V0/V0 / T_gas0); with T2 the
     * pressure solves p + g(p) = pv: two fixed-point steps from pv (error
     * ~ (c (2p - p_cold))^2 g, below 0.1 mbar); a rigid cavity (c = 0, the
     * bundled table) skips them */
    const wt_x_t pv = wt_ratio_mul(wt_tk_to_x_fit(s->t_node[WT_NODE_GAS]), s->p_abs_per_k);
    wt_x_t p_abs = pv;
    if (p->cavity_growth_per_kpa[0] != 0) {
        for (int step = 0; step < 2; step++) { p_abs = wt_sub(pv, cavity_growth_kpa(p, p_abs)); }
    }
    return wt_sub(p_abs, p->p_atm_kpa[0]);
}

/* Explicit Euler.  The fast nodes every tick, the slow ones every
 * WT_SLOW_EVERY ticks with WT_SLOW_EVERY times the tick's gain.  The nodes
 * of disabled effects get no flow and a zero gain (wt_model_init): they keep
 * their start temperature.  Each list unrolled, in a function of its own: on
 * a Cortex-M4 five instructions a node (inlined into corner_step, its
 * registers are taken and the states spill), fewer than indexing the used ones. */
/* The last three of fast_nodes only with their effects: integrate_fast. */
static const uint8_t fast_nodes[] = { WT_NODE_DISC, WT_NODE_DISC_SURF, WT_NODE_DISC_SENSOR, WT_NODE_PAD,
                                      WT_NODE_SURF, WT_NODE_SURF_IN, WT_NODE_SURF_OUT, WT_NODE_WELL_AIR };
/* The last four of slow_nodes only with their effects: integrate_slow. */
static const uint8_t slow_nodes[] = { WT_NODE_RIM, WT_NODE_GAS, WT_NODE_LINER, WT_NODE_BULK,
                                      WT_NODE_SIDE_SURF, WT_NODE_SIDE_BULK, WT_NODE_TPMS, WT_NODE_HUB };
/* The fast nodes a slow term reaches (slow_brake_flows, slow_tyre_flows):
 * the disc and its faces (eqs 8, 9, D3), the tread surface or its ribs (eq
 * 5), the well's air (W1, S1); not the disc sensor's junction nor the pads,
 * whose every exchange is fast.  Only these hold a flow between slow ticks;
 * a slow term into another would be lost, which the reference build's
 * energy balance (wt_model_corner_heat_j, tests/c) would show. */
static const uint8_t held_nodes[] = { WT_NODE_DISC, WT_NODE_DISC_SURF, WT_NODE_SURF, WT_NODE_SURF_IN,
                                      WT_NODE_SURF_OUT, WT_NODE_WELL_AIR };
#define N_FAST (sizeof fast_nodes / sizeof fast_nodes[0])
#define N_SLOW (sizeof slow_nodes / sizeof slow_nodes[0])
#define N_HELD (sizeof held_nodes / sizeof held_nodes[0])

static int node_used(const wt_params_t *p, int n);
/* Whether node n's flows are summed and integrated: with the effect set
 * fixed, only the nodes it uses (a constant, so the others' code goes); with
 * the table's own set, every one the lists name, a node without its effect
 * taking no flow and a zero gain, so no test at run time. */
#ifdef WT_EFFECTS_FIXED
#define NODE_LIVE(p, n) node_used((p), (n))
#else
#define NODE_LIVE(p, n) 1
#endif

/* Out of line with the table's own effect set (the flows stay in memory
 * then: the out-of-line terms of the effects take their address); with the
 * set fixed, inline, so that the flows are never stored. */
#ifdef WT_EFFECTS_FIXED
#define INTEGRATE_FAST_INLINE inline
#else
#define INTEGRATE_FAST_INLINE __attribute__((noinline))
#endif

/* The fast nodes of the default effect set, then the others only with
 * their effect (tread_ribs, well_air): a node less is five instructions. */
static INTEGRATE_FAST_INLINE void integrate_fast(const wt_params_t *p, wt_tk_t *restrict t,
                                                     const wt_w_t *restrict q, const wt_gain_t *restrict gain)
{
#pragma GCC unroll 8
    for (unsigned k = 0; k < N_FAST - 3u; k++) {
        const int n = fast_nodes[k];
        if (NODE_LIVE(p, n)) { wt_integrate(&t[n], q[n], gain[n]); }
    }
    if (wt_params_has(p, WT_EFFECT(TREAD_RIBS))) {
        wt_integrate(&t[WT_NODE_SURF_IN], q[WT_NODE_SURF_IN], gain[WT_NODE_SURF_IN]);
        wt_integrate(&t[WT_NODE_SURF_OUT], q[WT_NODE_SURF_OUT], gain[WT_NODE_SURF_OUT]);
    }
    if (wt_params_has(p, WT_WELL_AIR_NODE_EFFECTS)) {
        wt_integrate(&t[WT_NODE_WELL_AIR], q[WT_NODE_WELL_AIR], gain[WT_NODE_WELL_AIR]);
    }
}

/* The slow nodes of every effect set, then the others only with their
 * effect (sidewall_heating, tpms_lag, hub_conduction): a node less is some
 * twelve instructions (wt_integrate_n's 64-bit check and n-fold step). */
static void integrate_slow(const wt_params_t *p, wt_tk_t *restrict t, const wt_w_t *restrict q,
                           const wt_gain_t *restrict gain)
{
#pragma GCC unroll 8
    for (unsigned k = 0; k < N_SLOW - 4u; k++) {
        const int n = slow_nodes[k];
        wt_integrate_n(&t[n], q[n], gain[n], WT_SLOW_EVERY);
    }
    if (wt_params_has(p, WT_EFFECT(SIDEWALL_HEATING))) {
        wt_integrate_n(&t[WT_NODE_SIDE_SURF], q[WT_NODE_SIDE_SURF], gain[WT_NODE_SIDE_SURF], WT_SLOW_EVERY);
        wt_integrate_n(&t[WT_NODE_SIDE_BULK], q[WT_NODE_SIDE_BULK], gain[WT_NODE_SIDE_BULK], WT_SLOW_EVERY);
    }
    if (wt_params_has(p, WT_EFFECT(TPMS_LAG))) {
        wt_integrate_n(&t[WT_NODE_TPMS], q[WT_NODE_TPMS], gain[WT_NODE_TPMS], WT_SLOW_EVERY);
    }
    if (wt_params_has(p, WT_EFFECT(HUB_CONDUCTION))) {
        wt_integrate_n(&t[WT_NODE_HUB], q[WT_NODE_HUB], gain[WT_NODE_HUB], WT_SLOW_EVERY);
    }
}

/* A corner's slow tick, first half ([B] eqs 8, 9, [T] eqs 5-12, MODEL.md
 * D3, W1, S1): every network term that reaches a slow node, from the states
 * at the start of the tick (as the fast terms), into flows of its own, kept
 * in s->q_held: the fast nodes' side is held and taken every tick until the
 * next slow tick (corner_step), so the heat one side loses is what the other
 * gains; the slow nodes' sums wait there for the second half, this tick.
 * Out of line, as slow_sources: they run on one tick in WT_SLOW_EVERY, and
 * the fast flows' address goes to neither (corner_step). */
static __attribute__((noinline)) void slow_flows(const wt_model_t *m, int c, const wt_model_inputs_t *in,
                                                 const tick_common_t *tc, wt_corner_state_t *restrict s)
{
    const wt_params_t *p = m->params;
    corner_flows_t f;
    f.state = s->t_node;
#pragma GCC unroll 8
    for (unsigned k = 0; k < N_SLOW; k++) { f.q[slow_nodes[k]] = 0; }
#pragma GCC unroll 8
    for (unsigned k = 0; k < N_FAST; k++) { f.q[fast_nodes[k]] = 0; }
    slow_brake_flows(p, c, in, tc, &f);
    slow_tyre_flows(p, in, tc, &f);
#pragma GCC unroll 8
    for (unsigned k = 0; k < N_HELD; k++) { s->q_held[held_nodes[k]] = f.q[held_nodes[k]]; }
#pragma GCC unroll 8
    for (unsigned k = 0; k < N_SLOW; k++) { s->q_held[slow_nodes[k]] = f.q[slow_nodes[k]]; }
}

/* Second half: the slow nodes' sums from the first, the slow sources -- the
 * rolling loss, sampled here, and the duct air's share of this tick's
 * convection (D4) -- then the slow nodes' step, the ten ticks' heat at once,
 * and the gas pressure it moves. */
static __attribute__((noinline)) void slow_sources(const wt_model_t *m, int c, const tick_common_t *tc,
                                                   wt_w_t q_conv, wt_corner_state_t *restrict s)
{
    const wt_params_t *p = m->params;
    const int a = CORNER_AXLE(c);
    corner_flows_t f;
    f.state = s->t_node;
#pragma GCC unroll 8
    for (unsigned k = 0; k < N_SLOW; k++) { f.q[slow_nodes[k]] = s->q_held[slow_nodes[k]]; }
    if (wt_params_has(p, WT_EFFECT(DUCT_AIR_HEATING)) && q_conv < 0) {               /* D4 */
        source(&f, WT_NODE_RIM, wt_w_scale_fit(q_conv, wt_sub_fit(WT_X_INT(0), p->duct_to_rim[a])));
    }
    s->loads.q_sel_w = rolling_loss_w(p, a, &s->loads, m->v_x_ms, gauge_pressure_kpa(p, s));
    slow_load_sources(p, tc, &s->loads, &f);
    WT_NUM_RELOAD();   /* the states read again, not kept from temp (wt_num.h) */
    integrate_slow(p, s->t_node, f.q, m->gain[a]);
    s->p_gauge_kpa = gauge_pressure_kpa(p, s);
}

/* One corner's tick.  The fast nodes' flows f start with the held slow side
 * (on the slow tick, from slow_flows first) and take the fast terms.  f is
 * this function's alone (its address goes to no out-of-line call): with the
 * effect set fixed (WT_EFFECTS_FIXED) the compiler keeps the used nodes'
 * flows in registers. */
static void corner_step(wt_model_t *m, int c, const wt_model_inputs_t *in, const wt_x_t *v_wheel,
                        const tick_common_t *tc, const axle_loads_t *al, int slow)
{
    const wt_params_t *p = m->params;
    wt_corner_state_t *s = &m->corner[c];
    corner_flows_t f;
    if (slow) { slow_flows(m, c, in, tc, s); }
#pragma GCC unroll 8
    for (unsigned k = 0; k < N_FAST; k++) { f.q[fast_nodes[k]] = 0; }
#pragma GCC unroll 8
    for (unsigned k = 0; k < N_HELD; k++) {
        const int n = held_nodes[k];
        if (NODE_LIVE(p, n)) { f.q[n] = s->q_held[n]; }
    }
    f.state = s->t_node;
    estimate_loads(m, c, in, tc, &al[CORNER_AXLE(c)], v_wheel[c], s->p_gauge_kpa, &s->loads);
    if (wt_params_has(p, WT_EFFECT(TREAD_RIBS))) { s->loads.rib_shift = rib_shift(p, c, tc); }  /* T4 */
    const wt_w_t q_conv = fast_brake_flows(m, c, in, tc, &s->kconv, &f);
    fast_tyre_flows(p, &m->cond, c, in, tc, &s->loads, &f);
    if (wt_params_has(p, WT_EFFECT(DISC_SENSOR))) {                                /* D5 */
        const int a = CORNER_AXLE(c);
        const wt_x_t seen = disc_at_sensor(m, a, temp(&f, WT_NODE_DISC), temp(&f, WT_NODE_DISC_SURF));
        source(&f, WT_NODE_DISC_SENSOR, wt_flux(m->cond.disc_sensor, seen, temp(&f, WT_NODE_DISC_SENSOR)));
    }
    if (slow) { slow_sources(m, c, tc, q_conv, s); }
    fast_load_sources(p, &s->loads, &f);
    if (wt_params_has(p, WT_EFFECT(PAD_NODE))) { pad_flows(p, &m->cond, CORNER_AXLE(c), in, &s->loads, &f); }  /* P2 */
    if (wt_params_has(p, WT_EFFECT(DISC_CP_TEMPERATURE))) { disc_heat_capacity(p, CORNER_AXLE(c), &f); }  /* D7 */
    WT_NUM_RELOAD();   /* the states read again, not kept from temp (wt_num.h) */
    integrate_fast(p, s->t_node, f.q, m->gain[CORNER_AXLE(c)]);
}

/* Whether the effect set gives node n any flow (wt_model.h, WT_NODES_USED). */
static int node_used(const wt_params_t *p, int n)
{
    return (WT_NODES_USED(wt_params_effects(p)) & WT_NODE_BIT(n)) != 0u;
}

void wt_model_init(wt_model_t *m, const wt_params_t *params)
{
    memset(m, 0, sizeof *m);
    m->params = params;
    for (int n = 0; n < WT_NODES; n++) {
        if (node_used(params, n)) {
            m->node[m->n_nodes] = (uint8_t)n;
            m->n_nodes++;
        }
    }
    m->cond.road = wt_cond(params->g_road[0]);
    m->cond.disc_sensor = wt_cond(params->g_disc_sensor[0]);
    for (int a = 0; a < WT_AXLES; a++) {
        wt_gain_t *g = m->gain[a];
        g[WT_NODE_DISC] = wt_params_has(params, WT_EFFECT(DISC_SURFACE)) ? params->gain_disc_core[a]
                                                                         : params->gain_disc[a];
        g[WT_NODE_DISC_SURF] = params->gain_disc_surf[a];
        g[WT_NODE_HUB] = params->gain_hub[a];
        g[WT_NODE_DISC_SENSOR] = params->gain_disc_sensor[a];
        g[WT_NODE_RIM] = params->gain_rim[0];
        g[WT_NODE_GAS] = params->gain_gas[0];
        g[WT_NODE_LINER] = params->gain_liner[0];
        g[WT_NODE_BULK] = params->gain_bulk[0];
        g[WT_NODE_SURF] = wt_params_has(params, WT_EFFECT(TREAD_RIBS)) ? params->gain_surf_rib[0]
                                                                       : params->gain_surf[0];
        g[WT_NODE_PAD] = params->gain_pad[a];
        g[WT_NODE_SURF_IN] = params->gain_surf_rib[0];
        g[WT_NODE_SURF_OUT] = params->gain_surf_rib[0];
        g[WT_NODE_SIDE_SURF] = params->gain_side_surf[0];
        g[WT_NODE_SIDE_BULK] = params->gain_side_bulk[0];
        g[WT_NODE_TPMS] = params->gain_tpms[0];
        g[WT_NODE_WELL_AIR] = params->gain_well[a];
        m->conv_face_share[a] = wt_share(params->conv_face_frac[a]);
        m->sensor_core_share[a] = wt_share(params->sensor_core_weight[a]);
        m->cond.disc_surf_core[a] = wt_cond(params->g_disc_surf_core[a]);
        m->cond.pad_face[a] = wt_cond(params->g_pad_face[a]);
        m->cond.pad_air[a] = wt_cond(params->g_pad_air[a]);
        for (int n = 0; n < WT_NODES; n++) {
            if (!node_used(params, n)) { g[n] = 0; }
        }
    }
}

void wt_model_start_corner(wt_model_t *m, int corner, wt_x_t t_gas_k, wt_x_t p_gauge_kpa,
                           wt_x_t t_air_k)
{
    wt_corner_state_t *s = &m->corner[corner];
    for (int n = 0; n < WT_NODES; n++) { s->t_node[n] = wt_tk_from_x(t_gas_k); }
    s->t_node[WT_NODE_DISC] = wt_tk_from_x(t_air_k);
    s->t_node[WT_NODE_DISC_SURF] = wt_tk_from_x(t_air_k);
    s->t_node[WT_NODE_DISC_SENSOR] = wt_tk_from_x(t_air_k);
    s->t_node[WT_NODE_HUB] = wt_tk_from_x(t_air_k);
    s->t_node[WT_NODE_PAD] = wt_tk_from_x(t_air_k);
    s->t_node[WT_NODE_WELL_AIR] = wt_tk_from_x(t_air_k);
    const wt_x_t p_abs0 = wt_add(p_gauge_kpa, m->params->p_atm_kpa[0]);
    s->p_abs_per_k = wt_ratio_div(wt_add(p_abs0, cavity_growth_kpa(m->params, p_abs0)), t_gas_k);
    memset(&s->loads, 0, sizeof s->loads);
    memset(s->q_held, 0, sizeof s->q_held);
    s->p_gauge_kpa = p_gauge_kpa;
    s->kconv.iv = -1;   /* no segment: the first step interpolates along blanking */
    s->started = 1u;
}

void wt_model_step(wt_model_t *m, const wt_model_inputs_t *in)
{
    wt_x_t v_wheel[WT_CORNERS];
    /* unrolled, as the corner loop below (GCC only: see there) */
#ifndef __clang__
#pragma GCC unroll 4
#endif
    for (int c = 0; c < WT_CORNERS; c++) { v_wheel[c] = wt_mul_fit(in->omega_rad_s[c], m->params->r_tyre_m[0]); }
    estimate_vehicle(m, in, v_wheel);
    tick_common_t tc;
    tick_common(m, &tc);
    /* the one corner (if any) whose slow tick this is: the slots rise with
     * the corner, so only the first corner at or past the phase can own it */
    const unsigned phase = m->slow_phase;
    int slow_corner = (int)((phase * WT_CORNERS + WT_SLOW_EVERY - 1u) / WT_SLOW_EVERY);
    if ((slow_corner >= WT_CORNERS) || (WT_SLOW_SLOT(slow_corner) != phase) || !m->corner[slow_corner].started) {
        slow_corner = WT_CORNERS;
    }
    if (slow_corner < WT_CORNERS) { slow_common(m->params, &tc); }
    axle_loads_t al[WT_AXLES];
    for (int a = 0; a < WT_AXLES; a++) { estimate_axle(m, a, in, &tc, &al[a]); }
    /* unrolled: each corner's side and axle are constants (on the M4 -57
     * instructions a tick for 3.3 KB of flash, which the fixed effect set
     * freed; tools/arm/arm.mk).  GCC only: clang (the fuzz build) takes the
     * pragma too, cannot unroll a loop this size at -O1 and fails -Werror. */
#ifndef __clang__
#pragma GCC unroll 4
#endif
    for (int c = 0; c < WT_CORNERS; c++) {
        if (m->corner[c].started) { corner_step(m, c, in, v_wheel, &tc, al, c == slow_corner); }
    }
    m->slow_corner = (uint8_t)slow_corner;
    m->slow_phase = (uint8_t)((m->slow_phase + 1u < WT_SLOW_EVERY) ? m->slow_phase + 1u : 0u);
}

void wt_model_corner_changed(wt_model_t *m, int corner)
{
    wt_corner_state_t *s = &m->corner[corner];
    s->p_gauge_kpa = gauge_pressure_kpa(m->params, s);
}

void wt_model_output(const wt_model_t *m, int corner, wt_corner_out_t *out)
{
    const wt_params_t *p = m->params;
    const wt_corner_state_t *s = &m->corner[corner];
    out->t_liner_k = wt_tk_to_x_fit(s->t_node[WT_NODE_LINER]);
    out->p_gauge_kpa = s->p_gauge_kpa;   /* the gas moves only on the slow tick, which refreshes it */
    out->t_gas_k = wt_params_has(p, WT_EFFECT(TPMS_LAG)) ? wt_tk_to_x_fit(s->t_node[WT_NODE_TPMS])
                                                          : wt_tk_to_x_fit(s->t_node[WT_NODE_GAS]);
    out->t_disc_k = wt_params_has(p, WT_EFFECT(DISC_SENSOR))
        ? wt_tk_to_x_fit(s->t_node[WT_NODE_DISC_SENSOR])
        : disc_at_sensor(m, CORNER_AXLE(corner), wt_tk_to_x_fit(s->t_node[WT_NODE_DISC]),
                         wt_tk_to_x_fit(s->t_node[WT_NODE_DISC_SURF]));
    out->t_rim_k = wt_tk_to_x_fit(s->t_node[WT_NODE_RIM]);
    out->t_bulk_k = wt_tk_to_x_fit(s->t_node[WT_NODE_BULK]);
    out->t_surf_k = wt_tk_to_x_fit(s->t_node[WT_NODE_SURF]);
    if (wt_params_has(p, WT_EFFECT(TREAD_RIBS))) {                               /* T4: equal masses */
        /* the mean as the centre plus a third of the shoulders' deviations:
         * the rounding of 1/3 then scales the deviations, not the whole temperature */
        const wt_x_t centre = out->t_surf_k;
        const wt_x_t dev = wt_add(wt_sub(wt_tk_to_x_fit(s->t_node[WT_NODE_SURF_IN]), centre),
                                  wt_sub(wt_tk_to_x_fit(s->t_node[WT_NODE_SURF_OUT]), centre));
        out->t_surf_k = wt_add(centre, wt_mul(dev, WT_X_RATIO(1, 3)));
    }
}

#ifdef WT_REFERENCE_DOUBLE
/* A node's heat, J, from 0 K at its base heat capacity C = dt / gain; the
 * disc nodes with disc_cp_temperature (D7) integrate C_20 / share(T) from
 * 293.15 K: C_20 (T_r + ln(1 / (1 - beta (T - T_r))) / beta) up to the
 * share's floor 1/2, 2 C_20 per K beyond it. */
static double node_heat_j(const wt_model_t *m, int corner, int n)
{
    const int a = CORNER_AXLE(corner);
    const double c_j_k = ((double)WT_DT_MS / 1000.0) / m->gain[a][n];
    const double t_k = m->corner[corner].t_node[n];
    const double beta = m->params->disc_cp_slope_per_k[a];
    const int varies = wt_params_has(m->params, WT_EFFECT(DISC_CP_TEMPERATURE))
                       && (n == WT_NODE_DISC || n == WT_NODE_DISC_SURF) && beta > 0.0;
    if (!varies || t_k <= DISC_CP_T_REF_K) { return c_j_k * t_k; }
    const double t_half_k = DISC_CP_T_REF_K + 0.5 / beta;
    const double dt_k = fmin(t_k, t_half_k) - DISC_CP_T_REF_K;
    return c_j_k * (DISC_CP_T_REF_K - log(1.0 - beta * dt_k) / beta + 2.0 * fmax(0.0, t_k - t_half_k));
}

double wt_model_corner_heat_j(const wt_model_t *m, int corner)
{
    const wt_corner_state_t *s = &m->corner[corner];
    double heat_j = 0.0;
    for (int n = 0; n < WT_NODES; n++) {
        if (n == WT_NODE_TPMS || n == WT_NODE_DISC_SENSOR) { continue; }  /* observers */
        if (!node_used(m->params, n)) { continue; }
        heat_j += node_heat_j(m, corner, n);
    }
    /* in transit: what the slow nodes gave or took at their last slow tick
     * and the fast nodes still take, a tick at a time, until the next one */
    const unsigned left = (WT_SLOW_SLOT(corner) + WT_SLOW_EVERY - m->slow_phase) % WT_SLOW_EVERY;
    for (int n = 0; n < WT_NODES; n++) {
        if (n == WT_NODE_TPMS || n == WT_NODE_DISC_SENSOR) { continue; }  /* observers */
        if (WT_NODE_BIT(n) & WT_SLOW_NODES) { continue; }
        heat_j += s->q_held[n] * ((double)WT_DT_MS / 1000.0) * left;
    }
    return heat_j;
}
#endif
