/*
 * wt_truth.c - the independent truth (contract in wt_truth.h, equations in
 * README.md).  References: [B] paper 000 (brake model, eqs 1-6), [D] paper
 * 001 (heat partition, eqs 3-5), [T] paper 002 (TRT EVO tyre, eqs 1-13);
 * textbook: Incropera (convection correlations, radiation exchange),
 * Pacejka (magic formula, combined slip by the similarity method).
 *
 * Per corner the thermal network is integrated explicitly at WTT_DT_S: each
 * flux is computed once and applied with opposite signs to its two nodes
 * (flow()), or booked against the outside (to_outside()), so the corner's
 * energy changes exactly by its sources minus what leaves it.
 */
#include "wt_truth.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

#define PI 3.14159265358979323846
#define G_MS2 9.80665
#define SIGMA 5.670374e-8
#define T0_K 273.15
#define T_REF_K 293.15
#define RHO_AIR 1.20
#define CP_AIR 1006.0
#define K_AIR 0.030
#define NU_AIR 1.8e-5
#define PR_AIR 0.71

#define N_RIB 3          /* inner (inboard), centre, outer */
#define N_CIRC 12        /* surface cells around the tyre */
#define N_DZ 5           /* layers through one disc cheek */
#define N_SUB 4          /* sub-instants for the rotating boundary conditions */

enum node {
    N_CHEEK0 = 0,                   /* rubbing face ... N_DZ-1 next to the vanes */
    N_VANE = N_CHEEK0 + N_DZ,
    N_BELL,
    N_PAD,
    N_CALIPER,
    N_HUB,
    N_RIM_BARREL,
    N_RIM_CENTRE,
    N_SURF0,                        /* [rib][circ] */
    N_TREAD0 = N_SURF0 + (N_RIB * N_CIRC),
    N_CARC0 = N_TREAD0 + N_RIB,
    N_LINER0 = N_CARC0 + N_RIB,
    N_SIDE_SURF0 = N_LINER0 + N_RIB, /* inboard, outboard */
    N_SIDE_BULK0 = N_SIDE_SURF0 + 2,
    N_GAS = N_SIDE_BULK0 + 2,
    N_NODES
};

#define SURF(r, j) (N_SURF0 + ((r) * N_CIRC) + (j))

static const char *const KEYS[WTT_PAR_COUNT] = {
#define WTT_X_KEY(name, key, def, doc) key,
    WTT_PARAMS(WTT_X_KEY)
#undef WTT_X_KEY
};
static const double DEFAULTS[WTT_PAR_COUNT] = {
#define WTT_X_DEF(name, key, def, doc) def,
    WTT_PARAMS(WTT_X_DEF)
#undef WTT_X_DEF
};
static const char *const DOCS[WTT_PAR_COUNT] = {
#define WTT_X_DOC(name, key, def, doc) doc,
    WTT_PARAMS(WTT_X_DOC)
#undef WTT_X_DOC
};

/* Per axle brake parameters, laid out alike for front and rear. */
#define BRAKE_SPAN (WTT_P_PISTON_R - WTT_P_PISTON_F)
#define BP(par, axle, name) ((par)[WTT_P_##name##_F + ((axle) * BRAKE_SPAN)])

typedef struct {
    double c0[N_NODES];     /* J/K */
    double c1[N_NODES];     /* J/K^2: heat capacity rising with T (disc iron) */
    double e[N_NODES];      /* J, enthalpy above T_REF_K */
    double t[N_NODES];      /* K */
    double q[N_NODES];      /* W, this tick */
    double q_amb_w;         /* W, this tick, + out of the corner */
    double q_src_w;         /* W, this tick, sources (brake friction, FP, SEL) */
    double m_gas_kg;
    double v_gas_m3;
    double w_gas_j;         /* expansion work done by the gas so far */
    double p_abs_pa;
    double phase_rad;
    double t_tpms_k, t_ir_k, t_tc_k;
} corner_t;

typedef struct {
    double fz_n, fx_n, fy_n, kappa, alpha_rad, camber_rad, omega, r_eff_m, v_wheel_ms;
    double m_brake_nm, p_brake_bar, mu_pad;
    double fp_w, sel_w;
} wheel_t;

int wtt_param_info(int i, const char **key, double *def, const char **doc)
{
    if (i < 0 || i >= WTT_PAR_COUNT) { return -1; }
    *key = KEYS[i];
    *def = DEFAULTS[i];
    *doc = DOCS[i];
    return 0;
}

const char *wtt_effect_name(int i)
{
    int seen = 0;
    for (int k = 0; k < WTT_PAR_COUNT; k++) {
        if (strncmp(KEYS[k], "effects.", 8) == 0) {
            if (seen == i) { return KEYS[k] + 8; }
            seen++;
        }
    }
    return NULL;
}

/* ---- small helpers -------------------------------------------------------- */

static double clampd(double x, double lo, double hi) { return fmin(fmax(x, lo), hi); }

static void flow(corner_t *k, int from, int to, double q_w)
{
    k->q[from] -= q_w;
    k->q[to] += q_w;
}

static void cond(corner_t *k, int a, int b, double g_w_k)
{
    flow(k, a, b, g_w_k * (k->t[a] - k->t[b]));
}

/* Heat q_w from node into the outside (air, road, exhaust: + leaves the corner). */
static void to_outside(corner_t *k, int node, double q_w)
{
    k->q[node] -= q_w;
    k->q_amb_w += q_w;
}

static void source(corner_t *k, int node, double q_w)
{
    k->q[node] += q_w;
    k->q_src_w += q_w;
}

static double t_from_e(double e, double c0, double c1)
{
    if (c1 <= 0.0) { return T_REF_K + (e / c0); }
    /* e = c0 dT + c1 dT^2 / 2 */
    return T_REF_K + ((sqrt((c0 * c0) + (2.0 * c1 * e)) - c0) / c1);
}

static double e_from_t(double t_k, double c0, double c1)
{
    const double d = t_k - T_REF_K;
    return (c0 * d) + (0.5 * c1 * d * d);
}

static double lag(double y, double x, double tau_s) { return y + ((x - y) * (1.0 - exp(-WTT_DT_S / tau_s))); }

/* Net radiation between two grey surfaces through the geometry factor c ([B] eqs 4-5). */
static double radiation_w(double t_hot_k, double t_cold_k, double c_geom)
{
    const double a = t_hot_k * t_hot_k, b = t_cold_k * t_cold_k;
    return SIGMA * (a + b) * (t_hot_k + t_cold_k) * (t_hot_k - t_cold_k) / c_geom;
}

/* Fraction of a cell [a, a + w) of the circumference inside the arc [-h, h] (angles mod 2 pi). */
static double arc_overlap(double a_rad, double w_rad, double h_rad)
{
    double rel = fmod(a_rad + h_rad, 2.0 * PI);
    if (rel < 0.0) { rel += 2.0 * PI; }
    const double span = 2.0 * h_rad;
    double o = fmax(0.0, fmin(rel + w_rad, span) - rel);
    o += fmax(0.0, fmin(rel + w_rad, 2.0 * PI + span) - fmax(rel, 2.0 * PI));
    return o / w_rad;
}

/* ---- the truth's vehicle dynamics -------------------------------------------- */

/* Pad friction against its face temperature: cold bite, a window, fade. */
static double pad_mu(const double *par, int axle, double t_face_k)
{
    const double mu_nom = BP(par, axle, PAD_MU);
    if (par[WTT_P_FX_PAD_MU_T] < 0.5) { return mu_nom; }
    const double t_pk = BP(par, axle, MU_PEAK_T) + T0_K;
    const double cold = BP(par, axle, MU_COLD);
    double s;
    if (t_face_k < t_pk) {
        s = (t_face_k - T_REF_K) / (t_pk - T_REF_K);
        s = clampd(s, 0.0, 1.0);
        return mu_nom * (cold + ((1.0 - cold) * s * (2.0 - s)));
    }
    s = (t_face_k - t_pk) / 300.0;
    return mu_nom * (1.0 - (BP(par, axle, MU_FADE) * s * s));
}

/*
 * Combined slip (Pacejka's similarity method): with the normalised slip
 * s = |(kappa / kappa_pk, tan(alpha) / tan(alpha_pk))|, the resultant force is
 * F = mu Fz sin(C atan(B s)), B = tan(pi / 2C) so that the peak is at s = 1,
 * and it points along the normalised slip vector.  Inverted here: the forces
 * the car needs give the slips (rising branch, |F| capped below the peak as
 * a driver or ABS would).
 */
static void tyre_slips(const double *par, wheel_t *w)
{
    const double fz0 = par[WTT_P_FZ_NOM];
    const double mu = par[WTT_P_MU_TYRE] * (1.0 - (par[WTT_P_MU_LOAD_SENS] * ((w->fz_n / fz0) - 1.0)));
    double f = hypot(w->fx_n, w->fy_n);
    const double f_max = 0.97 * mu * w->fz_n;
    if (f > f_max) {
        w->fx_n *= f_max / f;
        w->fy_n *= f_max / f;
        f = f_max;
    }
    w->kappa = 0.0;
    w->alpha_rad = 0.0;
    if (f <= 0.0) { return; }
    const double c = par[WTT_P_MF_C];
    const double b = tan(PI / (2.0 * c));
    const double s = tan(asin(f / (mu * w->fz_n)) / c) / b;
    w->kappa = par[WTT_P_KAPPA_PEAK] * s * w->fx_n / f;
    w->alpha_rad = atan(tan(par[WTT_P_ALPHA_PEAK] * PI / 180.0) * s * w->fy_n / f);
}

static int is_right(int c) { return (c % 2) == 1; }
static int axle_of(int c) { return c / 2; }

/*
 * Loads, forces, slips and wheel speeds of the four wheels; the brake line
 * pressure the driver needs for the deceleration at the pads' present mu.
 */
static void vehicle(const double *par, const double *row, const corner_t *k, const double p_gauge_pa[4],
                    wheel_t w[4])
{
    const double m = par[WTT_P_MASS], l = par[WTT_P_WHEELBASE], h = par[WTT_P_CG_HEIGHT];
    const double tr = par[WTT_P_TRACK], ff = par[WTT_P_FRONT_FRAC];
    const double v = fmax(row[WTT_IN_V], 0.0), ax = row[WTT_IN_A_LONG], ay = row[WTT_IN_A_LAT];
    const double yaw = row[WTT_IN_YAW], bb = clampd(row[WTT_IN_BRAKE_BAL], 0.0, 1.0);
    const int moving = v > 0.1;

    const double down = par[WTT_P_DOWNFORCE] * v * v;
    const double drag = par[WTT_P_DRAG] * v * v;
    const double f_need = moving ? ((m * ax) + drag + (par[WTT_P_ROLL_RESIST] * ((m * G_MS2) + down))) : 0.0;
    const double f_brake = fmax(-f_need, 0.0), f_drive = fmax(f_need, 0.0);
    const int driven = (int)lround(par[WTT_P_DRIVEN_AXLE]);

    for (int c = 0; c < 4; c++) {
        const int a = axle_of(c);
        const double share = a == 0 ? ff : 1.0 - ff;
        const double aero = (a == 0 ? par[WTT_P_AERO_FRONT] : 1.0 - par[WTT_P_AERO_FRONT]) * down;
        const double roll = a == 0 ? par[WTT_P_ROLL_FRONT] : 1.0 - par[WTT_P_ROLL_FRONT];
        const double side = is_right(c) ? 1.0 : -1.0;        /* right wheels gain in a left turn */
        double fz = (0.5 * share * m * G_MS2) + (0.5 * aero)
                    + ((a == 0 ? -1.0 : 1.0) * m * ax * h / (2.0 * l))
                    + (side * roll * m * ay * h / tr);
        w[c].fz_n = fmax(fz, 150.0);
    }
    for (int a = 0; a < 2; a++) {
        const int cl = 2 * a, cr = cl + 1;
        const double fz_ax = w[cl].fz_n + w[cr].fz_n;
        const double fy_ax = m * ay * (a == 0 ? ff : 1.0 - ff);   /* moment balance, no yaw accel */
        const double brake_ax = f_brake * (a == 0 ? bb : 1.0 - bb);
        const double n_driven = driven == 2 ? 4.0 : 2.0;
        for (int c = cl; c <= cr; c++) {
            w[c].fy_n = fy_ax * w[c].fz_n / fz_ax;
            w[c].fx_n = -0.5 * brake_ax;
            if (driven == a || driven == 2) { w[c].fx_n += f_drive / n_driven; }
        }
    }
    for (int c = 0; c < 4; c++) {
        const int a = axle_of(c);
        tyre_slips(par, &w[c]);
        /* effective rolling radius: free radius grown by speed, less a third of the deflection */
        const double kz = par[WTT_P_KZ0] + (par[WTT_P_KZ_P] * p_gauge_pa[c] / 1e5);
        const double r_free = par[WTT_P_R_FREE] + (par[WTT_P_R_GROWTH] * v * v);
        w[c].r_eff_m = r_free - (w[c].fz_n / kz / 3.0);
        const double side = is_right(c) ? 1.0 : -1.0;
        w[c].v_wheel_ms = fmax(v + (side * yaw * tr / 2.0), 0.0);
        w[c].omega = moving ? w[c].v_wheel_ms * (1.0 + w[c].kappa) / w[c].r_eff_m : 0.0;
        /* camber to the road: body roll moves the outer wheel towards positive */
        const double outer = ((ay > 0.0) == (is_right(c) != 0)) ? 1.0 : -1.0;
        const double cam0 = (a == 0 ? par[WTT_P_CAMBER_F] : par[WTT_P_CAMBER_R]) * PI / 180.0;
        w[c].camber_rad = cam0 + (outer * par[WTT_P_CAMBER_GAIN] * (PI / 180.0) * fabs(ay) / G_MS2);
    }
    /* the hydraulic line pressure serves both wheels of an axle ([B] eq 2 inverted) */
    for (int a = 0; a < 2; a++) {
        const int cl = 2 * a, cr = cl + 1;
        const double arm = BP(par, a, PISTON) * 1e-4 * BP(par, a, R_DISC) * 1e-3;
        const double mu_l = pad_mu(par, a, k[cl].t[N_CHEEK0]), mu_r = pad_mu(par, a, k[cr].t[N_CHEEK0]);
        double torque = 0.0;
        for (int c = cl; c <= cr; c++) {
            if (w[c].fx_n < 0.0) { torque += -w[c].fx_n * w[c].r_eff_m; }
        }
        double p_pa = torque / (arm * (mu_l + mu_r));
        p_pa = clampd(p_pa, 0.0, 250e5);
        for (int c = cl; c <= cr; c++) {
            w[c].p_brake_bar = p_pa / 1e5;
            w[c].mu_pad = c == cl ? mu_l : mu_r;
            w[c].m_brake_nm = p_pa * w[c].mu_pad * arm;                   /* [B] eq 2 */
        }
    }
}

/* ---- per corner heat ------------------------------------------------------------ */

typedef struct {
    double c_rib[N_RIB];        /* friction power share per rib */
    double expo[N_CIRC];        /* in-patch exposure of each surface column this tick */
    double expo_exh[N_CIRC];    /* exposure to the exhaust jet */
    double patch_len_m;
} patch_t;

/* Rib load shares: camber and lateral force move load to a shoulder, pressure to the centre. */
static void rib_shares(const double *par, int c, const wheel_t *w, double p_rel, double share[N_RIB])
{
    /* positive u loads the outboard shoulder; negative camber loads the inboard one */
    double u = par[WTT_P_RIB_CAMBER] * w->camber_rad;
    /* lateral force towards the car's left (fy > 0) pushes load to the patch's right side */
    const double right_side_is_outboard = is_right(c) ? 1.0 : -1.0;
    u += par[WTT_P_RIB_LAT] * right_side_is_outboard * w->fy_n / w->fz_n;
    u = clampd(u, -par[WTT_P_RIB_MAX], par[WTT_P_RIB_MAX]);
    const double centre = clampd(1.0 + (par[WTT_P_RIB_PRESS] * (p_rel - 1.0)), 0.6, 1.4);
    double s[N_RIB] = { (1.0 - u), centre, (1.0 + u) };
    const double sum = s[0] + s[1] + s[2];
    for (int r = 0; r < N_RIB; r++) { share[r] = s[r] / sum; }
}

static void exposure(double phase0, double dphase, double half_arc, double centre_rad, double out[N_CIRC])
{
    const double cell = 2.0 * PI / N_CIRC;
    for (int j = 0; j < N_CIRC; j++) {
        double e = 0.0;
        for (int s = 0; s < N_SUB; s++) {
            const double ph = phase0 + (dphase * ((double)s + 0.5) / N_SUB);
            e += arc_overlap((ph + (j * cell)) - centre_rad, cell, half_arc);
        }
        out[j] = e / N_SUB;
    }
}

static double h_pow(double a, double b, double x, double ex) { return a + (b * pow(fmax(x, 0.0), ex)); }

/* Tyre conduction with k(T) ([T] eq 2): per unit area over two half-layers. */
static double g_layers(double k_a, double dz_a, double k_b, double dz_b, double t_mean_k, double k_per_k,
                       double area)
{
    const double f = 1.0 + (k_per_k * (t_mean_k - T_REF_K));
    return area * f / ((0.5 * dz_a / k_a) + (0.5 * dz_b / k_b));
}

typedef struct {
    double a_cell, a_rib, a_liner_rib, a_side;
    double c_gas_cv;
} geom_t;

static void tyre_step(const double *par, int c, corner_t *k, const wheel_t *w, const double *row,
                      const geom_t *g, double t_well_k, int isolated)
{
    const double v = fmax(row[WTT_IN_V], 0.0);
    const double t_air = row[WTT_IN_T_AIR_K], t_road = row[WTT_IN_T_TRACK_K];
    const double omega_r = w->omega * par[WTT_P_R_FREE];
    const double p_gauge_bar = (k->p_abs_pa / 1000.0 - par[WTT_P_P_ATM]) / 100.0;
    const double amb = isolated ? 0.0 : 1.0;

    /* contact patch from the deflection: chord of the deflected circle */
    const double kz = par[WTT_P_KZ0] + (par[WTT_P_KZ_P] * fmax(p_gauge_bar, 0.0));
    const double r = par[WTT_P_R_FREE];
    const double defl = clampd(w->fz_n / kz, 0.0, 0.3 * r);
    patch_t pt;
    pt.patch_len_m = 2.0 * sqrt((2.0 * r * defl) - (defl * defl));
    const double half_arc = asin(0.5 * pt.patch_len_m / r);
    const double dphase = w->omega * WTT_DT_S;
    exposure(k->phase_rad, dphase, half_arc, 0.0, pt.expo);
    exposure(k->phase_rad, dphase, 0.5 * par[WTT_P_EXH_ARC], 0.75 * PI, pt.expo_exh);
    k->phase_rad = fmod(k->phase_rad + dphase, 2.0 * PI);
    rib_shares(par, c, w, p_gauge_bar / par[WTT_P_P_REF], pt.c_rib);
    double expo_sum = 0.0;
    for (int j = 0; j < N_CIRC; j++) { expo_sum += pt.expo[j]; }

    const double h_out = h_pow(par[WTT_P_H_OUT0], par[WTT_P_H_OUT_V], v, 0.85) * amb;
    const double h_in = h_pow(par[WTT_P_H_IN0], par[WTT_P_H_IN_V], omega_r, 0.8);
    const int exh = par[WTT_P_FX_EXHAUST] > 0.5 && axle_of(c) == 1 && !isolated;
    const double thr = clampd(row[WTT_IN_THROTTLE], 0.0, 1.0);
    const double t_exh = t_air + ((par[WTT_P_EXH_TEMP] + T0_K - t_air) * sqrt(thr));
    const double road = par[WTT_P_FX_ROAD] > 0.5 ? par[WTT_P_H_ROAD] * amb : 0.0;

    /* heat sources: FP ([T] FP term, shared by rib load) and SEL */
    const double fp_tyre = par[WTT_P_FX_FRICTION_POWER] > 0.5 ? par[WTT_P_FP_TO_TYRE] * w->fp_w : 0.0;
    for (int rb = 0; rb < N_RIB; rb++) {
        for (int j = 0; j < N_CIRC; j++) {
            const int n = SURF(rb, j);
            if (expo_sum > 0.0) { source(k, n, fp_tyre * pt.c_rib[rb] * pt.expo[j] / expo_sum); }
            /* road over the patch, outside air elsewhere, the exhaust jet on the rear */
            to_outside(k, n, road * g->a_cell * pt.expo[j] * (k->t[n] - t_road));
            to_outside(k, n, h_out * g->a_cell * (1.0 - pt.expo[j]) * (k->t[n] - t_air));
            if (exh) { to_outside(k, n, par[WTT_P_H_EXH] * g->a_cell * pt.expo_exh[j] * (k->t[n] - t_exh)); }
        }
    }
    const int side = par[WTT_P_FX_SIDEWALL] > 0.5;
    if (par[WTT_P_FX_SEL] > 0.5) {
        const double sel_share_side = side ? par[WTT_P_SEL_SIDE] : 0.0;
        const double sel_carc = 1.0 - par[WTT_P_SEL_TREAD] - par[WTT_P_SEL_LINER] - sel_share_side;
        for (int rb = 0; rb < N_RIB; rb++) {
            source(k, N_TREAD0 + rb, w->sel_w * par[WTT_P_SEL_TREAD] * pt.c_rib[rb]);
            source(k, N_CARC0 + rb, w->sel_w * sel_carc * pt.c_rib[rb]);
            source(k, N_LINER0 + rb, w->sel_w * par[WTT_P_SEL_LINER] * pt.c_rib[rb]);
        }
        for (int s = 0; s < 2; s++) { source(k, N_SIDE_BULK0 + s, 0.5 * w->sel_w * sel_share_side); }
    }

    /* conduction ([T] eqs 5-6 per rib, with the surface grid over the tread base) */
    const double kpk = par[WTT_P_K_PER_K];
    const double kt = par[WTT_P_TREAD_K], kc = par[WTT_P_CARC_K], kl = par[WTT_P_LINER_K];
    const double ds = par[WTT_P_SURF_THICK], dt = par[WTT_P_TREAD_THICK];
    const double dc = par[WTT_P_CARC_THICK], dl = par[WTT_P_LINER_THICK];
    const double w_rib = par[WTT_P_WIDTH] / N_RIB, cell_len = 2.0 * PI * r / N_CIRC;
    for (int rb = 0; rb < N_RIB; rb++) {
        for (int j = 0; j < N_CIRC; j++) {
            const int n = SURF(rb, j), tb = N_TREAD0 + rb;
            cond(k, n, tb, g_layers(kt, ds, kt, dt, 0.5 * (k->t[n] + k->t[tb]), kpk, g->a_cell));
            /* circumferential and lateral neighbours within the surface layer */
            const int nj = SURF(rb, (j + 1) % N_CIRC);
            cond(k, n, nj, kt * (1.0 + (kpk * (k->t[n] - T_REF_K))) * ds * w_rib / cell_len);
            if (rb + 1 < N_RIB) {
                cond(k, n, SURF(rb + 1, j), kt * ds * cell_len / w_rib);
            }
        }
        const int tb = N_TREAD0 + rb, cb = N_CARC0 + rb, lb = N_LINER0 + rb;
        cond(k, tb, cb, g_layers(kt, dt, kc, dc, 0.5 * (k->t[tb] + k->t[cb]), kpk, g->a_rib));
        cond(k, cb, lb, g_layers(kc, dc, kl, dl, 0.5 * (k->t[cb] + k->t[lb]), kpk, g->a_rib));
        if (rb + 1 < N_RIB) {
            const double lat = 2.0 * PI * r / w_rib;
            cond(k, tb, tb + 1, kt * dt * lat);
            cond(k, cb, cb + 1, kc * dc * lat);
            cond(k, lb, lb + 1, kl * dl * lat);
        }
        /* liner to gas: cavity convection growing with rotation */
        cond(k, lb, N_GAS, h_in * g->a_liner_rib);
    }
    /* sidewalls ([T] eqs 9-12): shoulder carcass - sidewall bulk - sidewall surface - air.
     * The inboard one sees the wheel-well air the brake heated. */
    const double ks = par[WTT_P_CARC_K], dsw = par[WTT_P_SIDE_THICK];
    for (int s = 0; s < 2; s++) {
        const int sb = N_SIDE_BULK0 + s, ss = N_SIDE_SURF0 + s;
        const int shoulder = N_CARC0 + (s == 0 ? 0 : N_RIB - 1);
        cond(k, shoulder, sb, ks * dsw * 2.0 * PI * r / (0.5 * par[WTT_P_SIDE_H]));
        cond(k, sb, ss, g->a_side * ks / (0.5 * dsw));
        const double t_out = (s == 0 && par[WTT_P_FX_DUCT_AIR] > 0.5) ? t_well_k : t_air;
        to_outside(k, ss, h_out * g->a_side * (k->t[ss] - t_out));
        if (exh && s == 1) {
            to_outside(k, ss, par[WTT_P_H_EXH] * g->a_side * (0.5 * par[WTT_P_EXH_ARC] / PI) * (k->t[ss] - t_exh));
        }
        if (side) { cond(k, sb, N_GAS, h_in * g->a_side); }
        cond(k, N_RIM_BARREL, sb, par[WTT_P_G_BEAD]);
    }
    /* rim barrel to gas */
    if (par[WTT_P_FX_RIM_TO_GAS] > 0.5) {
        cond(k, N_RIM_BARREL, N_GAS, h_pow(par[WTT_P_H_RIM_GAS0], par[WTT_P_H_RIM_GAS_V], omega_r, 0.8)
                                         * par[WTT_P_RIM_A_GAS]);
    }
}

/* Disc (through-thickness grid), pad, caliper, bell, hub, rim; duct and wheel-well air. */
static double brake_step(const double *par, int c, corner_t *k, const wheel_t *w, const double *row,
                         int isolated)
{
    const int a = axle_of(c);
    const double v = fmax(row[WTT_IN_V], 0.0), t_air = row[WTT_IN_T_AIR_K];
    const double amb = isolated ? 0.0 : 1.0;
    const double r_o = BP(par, a, R_OUT), r_i = BP(par, a, R_IN);
    const double a_rub = 2.0 * PI * ((r_o * r_o) - (r_i * r_i));           /* both faces */
    const double a_pad = BP(par, a, PAD_AREA) * 1e-4;

    /* friction power (eqs 1-2 of [B]), split by effusivity ([D] eqs 3-4) */
    const double q_f = w->m_brake_nm * w->omega;
    const double xi_d = sqrt(BP(par, a, DISC_K) * 7150.0 * BP(par, a, DISC_CP0));
    const double eta = (xi_d * a_rub) / ((xi_d * a_rub) + (BP(par, a, PAD_XI) * a_pad));
    source(k, N_CHEEK0, eta * q_f);
    source(k, N_PAD, (1.0 - eta) * q_f);
    if (w->p_brake_bar > 0.5) {      /* pads pressed: contact conduction */
        cond(k, N_CHEEK0, N_PAD, BP(par, a, H_PAD_CONTACT) * a_pad);
    }
    cond(k, N_PAD, N_CALIPER, BP(par, a, G_PAD_CAL));

    /* conduction through the cheek ([D] eq 5 resolved in depth) */
    const double dz = BP(par, a, CHEEK_THICK) / N_DZ;
    const double g_layer = BP(par, a, DISC_K) * a_rub / dz;
    for (int i = 0; i + 1 < N_DZ; i++) { cond(k, N_CHEEK0 + i, N_CHEEK0 + i + 1, g_layer); }
    cond(k, N_CHEEK0 + N_DZ - 1, N_VANE, BP(par, a, G_CHEEK_VANE));
    if (par[WTT_P_FX_BRAKE_CONDUCTION] > 0.5) {                                  /* [B] eq 6 */
        cond(k, N_VANE, N_BELL, BP(par, a, G_VANE_BELL));
        cond(k, N_BELL, N_HUB, BP(par, a, G_BELL_HUB));
        cond(k, N_HUB, N_RIM_CENTRE, BP(par, a, G_HUB_RIM));
    }
    cond(k, N_RIM_CENTRE, N_RIM_BARREL, par[WTT_P_RIM_G_BC]);

    /* duct flow: duct opening and vane inlet as two orifices in series, so a
     * partly blanked duct flows almost like an open one; plus vane pumping */
    double b = clampd(row[WTT_IN_BLANKING + c], 0.0, 1.0);
    if (par[WTT_P_FX_BLANKING_COOLING] < 0.5) { b = 0.0; }
    const double a_open = (1.0 - b) * BP(par, a, DUCT_AREA), a_vane = BP(par, a, VANE_FLOW_AREA);
    double m_duct = 0.0;
    if (a_open > 1e-9) {
        m_duct = RHO_AIR * v * sqrt(BP(par, a, DUCT_CP)) / sqrt((1.0 / (a_open * a_open)) + (1.0 / (a_vane * a_vane)));
    }
    const double m_pump = RHO_AIR * a_vane * BP(par, a, PUMP) * w->omega * r_i;
    const double m_vane = (m_duct + m_pump + 2e-4) * amb;
    /* vane convection, Dittus-Boelter with a laminar floor; the air warms along the passage */
    const double u = m_vane / (RHO_AIR * a_vane);
    const double dh = BP(par, a, VANE_DH);
    const double re = u * dh / NU_AIR;
    const double nu = fmax(0.023 * pow(re, 0.8) * pow(PR_AIR, 0.4), 4.0);
    const double ha = nu * K_AIR / dh * BP(par, a, VANE_AREA);
    const double cap = m_vane * CP_AIR;
    const double q_vane = cap > 0.0 ? cap * (1.0 - exp(-ha / cap)) * (k->t[N_VANE] - t_air) : 0.0;
    to_outside(k, N_VANE, q_vane);
    /* faces: rotating-disc convection (Limpert form, rim speed), outside the pads */
    const double d = 2.0 * r_o;
    const double re_f = w->omega * r_o * d / NU_AIR;
    const double h_face = (6.0 + (0.04 * K_AIR / d * pow(re_f, 0.8))) * amb;
    const double a_face = a_rub * 0.85 + (2.0 * PI * r_o * 0.032);
    const double q_face = h_face * a_face * (k->t[N_CHEEK0] - t_air);
    to_outside(k, N_CHEEK0, q_face);

    /* radiation from the faces: to the rim barrel ([B] eqs 4-5) and to ambient */
    const double eps_d = BP(par, a, DISC_EMISS), eps_r = par[WTT_P_RIM_EMISS];
    if (par[WTT_P_FX_BRAKE_RADIATION] > 0.5) {
        const double kv = BP(par, a, VIEW_RIM);
        const double c_geom = ((1.0 - eps_d) / (a_face * eps_d)) + (1.0 / (a_face * kv))
                              + ((1.0 - eps_r) / (par[WTT_P_RIM_A_WELL] * eps_r));
        flow(k, N_CHEEK0, N_RIM_BARREL, radiation_w(k->t[N_CHEEK0], k->t[N_RIM_BARREL], c_geom));
        if (par[WTT_P_FX_AMB_RAD] > 0.5 && !isolated) {
            const double c_amb = 1.0 / (a_face * eps_d * BP(par, a, VIEW_AMB));
            to_outside(k, N_CHEEK0, radiation_w(k->t[N_CHEEK0], t_air, c_amb));
        }
    }

    /* wheel-well air: the duct outflow and the disc faces' heat mixed into the
     * air passing the wheel well; caliper, hub, rim and inboard sidewall see it */
    const double m_well = (m_vane + (RHO_AIR * par[WTT_P_WELL_AREA] * v) + par[WTT_P_WELL_FLOOR]) * amb;
    double t_well = t_air;
    if (m_well > 0.0) { t_well = t_air + ((q_vane + q_face) / (m_well * CP_AIR)); }
    const double t_see = par[WTT_P_FX_DUCT_AIR] > 0.5 ? t_well : t_air;
    const double fv = (1.0 + (v / 10.0)) * amb;
    to_outside(k, N_CALIPER, BP(par, a, CAL_HA) * fv * (k->t[N_CALIPER] - t_see));
    to_outside(k, N_HUB, BP(par, a, HUB_HA) * fv * (k->t[N_HUB] - t_see));
    to_outside(k, N_PAD, 0.08 * fv * (k->t[N_PAD] - t_see));
    to_outside(k, N_BELL, 0.25 * fv * (k->t[N_BELL] - t_see));
    const double h_rim = h_pow(par[WTT_P_H_RIM_AIR0], par[WTT_P_H_RIM_AIR_V], v, 0.8) * amb;
    to_outside(k, N_RIM_BARREL, h_rim * par[WTT_P_RIM_A_WELL] * (k->t[N_RIM_BARREL] - t_see));
    to_outside(k, N_RIM_CENTRE, h_rim * par[WTT_P_RIM_A_FACE] * (k->t[N_RIM_CENTRE] - t_air));
    if (!isolated) {
        const double c_amb = 1.0 / (par[WTT_P_RIM_A_FACE] * eps_r);
        to_outside(k, N_RIM_CENTRE, radiation_w(k->t[N_RIM_CENTRE], t_air, c_amb));
    }
    return t_well;
}

/* Friction power and strain energy loss of one wheel. */
static void tyre_powers(const double *par, wheel_t *w, double p_gauge_pa)
{
    /* FP: global forces times sliding speeds ([T] FP term) */
    const double v_sx = w->kappa * w->v_wheel_ms;
    const double v_sy = w->v_wheel_ms * tan(w->alpha_rad);
    w->fp_w = fabs(w->fx_n * v_sx) + fabs(w->fy_n * v_sy);
    /* SEL: rolling loss rising with load, force and camber, falling with pressure */
    const double p_rel = fmax(p_gauge_pa / 1e5, 0.3) / par[WTT_P_P_REF];
    const double ft = hypot(w->fx_n, w->fy_n) / w->fz_n;
    const double coef = (par[WTT_P_SEL_C0] * pow(1.0 / p_rel, par[WTT_P_SEL_P_EXP])
                         * pow(w->fz_n / par[WTT_P_FZ_NOM], par[WTT_P_SEL_LOAD_EXP]))
                        + (par[WTT_P_SEL_FORCE] * ft * ft) + (par[WTT_P_SEL_CAMBER] * w->camber_rad * w->camber_rad);
    w->sel_w = coef * w->fz_n * w->v_wheel_ms;
}

/* ---- set-up and the run ---------------------------------------------------------- */

static int check(const double *par, char *err, size_t err_len)
{
    static const int positive[] = { WTT_P_MASS, WTT_P_WHEELBASE, WTT_P_TRACK, WTT_P_R_FREE, WTT_P_WIDTH,
                                    WTT_P_KZ0, WTT_P_VOLUME, WTT_P_SURF_THICK, WTT_P_TREAD_THICK,
                                    WTT_P_CARC_THICK, WTT_P_LINER_THICK, WTT_P_RIM_BARREL_KG,
                                    WTT_P_RIM_CENTRE_KG, WTT_P_MU_TYRE, WTT_P_FZ_NOM, WTT_P_MF_C,
                                    WTT_P_DISC_KG_F, WTT_P_DISC_KG_R, WTT_P_PAD_MU_F, WTT_P_PAD_MU_R,
                                    WTT_P_CHEEK_THICK_F, WTT_P_CHEEK_THICK_R, WTT_P_IR_TAU,
                                    WTT_P_TPMS_TAU_SLOW, WTT_P_TPMS_TAU_FAST, WTT_P_TC_TAU_F, WTT_P_TC_TAU_R };
    for (size_t i = 0; i < sizeof positive / sizeof positive[0]; i++) {
        if (!(par[positive[i]] > 0.0) || !isfinite(par[positive[i]])) {
            (void)snprintf(err, err_len, "%s = %g: must be > 0", KEYS[positive[i]], par[positive[i]]);
            return -1;
        }
    }
    for (int i = 0; i < WTT_PAR_COUNT; i++) {
        if (!isfinite(par[i])) {
            (void)snprintf(err, err_len, "%s: not a finite number", KEYS[i]);
            return -1;
        }
    }
    if (par[WTT_P_MF_C] <= 1.0 || par[WTT_P_MF_C] >= 2.0) {
        (void)snprintf(err, err_len, "%s = %g: must be within (1, 2)", KEYS[WTT_P_MF_C], par[WTT_P_MF_C]);
        return -1;
    }
    for (int a = 0; a < 2; a++) {
        if (BP(par, a, TC_DEPTH) < 0.0 || BP(par, a, TC_DEPTH) > BP(par, a, CHEEK_THICK)) {
            (void)snprintf(err, err_len, "%s: the thermocouple must sit within the cheek",
                           KEYS[WTT_P_TC_DEPTH_F + (a * BRAKE_SPAN)]);
            return -1;
        }
        if (BP(par, a, CHEEK_FRAC) + BP(par, a, BELL_FRAC) >= 1.0) {
            (void)snprintf(err, err_len, "%s + bell_mass_fraction: must leave mass for the vanes",
                           KEYS[WTT_P_CHEEK_FRAC_F + (a * BRAKE_SPAN)]);
            return -1;
        }
    }
    return 0;
}

static void capacities(const double *par, int c, corner_t *k, geom_t *g)
{
    const int a = axle_of(c);
    const double r = par[WTT_P_R_FREE], wd = par[WTT_P_WIDTH];
    const double disc = BP(par, a, DISC_KG);
    const double cp0 = BP(par, a, DISC_CP0), cp1 = BP(par, a, DISC_CP1);
    memset(k, 0, sizeof *k);
    for (int i = 0; i < N_DZ; i++) {
        k->c0[N_CHEEK0 + i] = disc * BP(par, a, CHEEK_FRAC) / N_DZ * cp0;
        k->c1[N_CHEEK0 + i] = disc * BP(par, a, CHEEK_FRAC) / N_DZ * cp1;
    }
    const double vane_frac = 1.0 - BP(par, a, CHEEK_FRAC) - BP(par, a, BELL_FRAC);
    k->c0[N_VANE] = disc * vane_frac * cp0;
    k->c1[N_VANE] = disc * vane_frac * cp1;
    k->c0[N_BELL] = disc * BP(par, a, BELL_FRAC) * cp0;
    k->c1[N_BELL] = disc * BP(par, a, BELL_FRAC) * cp1;
    k->c0[N_PAD] = BP(par, a, PAD_KG) * BP(par, a, PAD_CP);
    k->c0[N_CALIPER] = BP(par, a, CAL_KG) * 900.0;
    k->c0[N_HUB] = BP(par, a, HUB_KG) * BP(par, a, HUB_CP);
    k->c0[N_RIM_BARREL] = par[WTT_P_RIM_BARREL_KG] * par[WTT_P_RIM_CP];
    k->c0[N_RIM_CENTRE] = par[WTT_P_RIM_CENTRE_KG] * par[WTT_P_RIM_CP];
    g->a_rib = 2.0 * PI * r * wd / N_RIB;
    g->a_cell = g->a_rib / N_CIRC;
    const double rho_c_t = par[WTT_P_TREAD_RHO] * par[WTT_P_TREAD_CP];
    for (int i = 0; i < N_RIB * N_CIRC; i++) { k->c0[N_SURF0 + i] = rho_c_t * g->a_cell * par[WTT_P_SURF_THICK]; }
    for (int rb = 0; rb < N_RIB; rb++) {
        k->c0[N_TREAD0 + rb] = rho_c_t * g->a_rib * par[WTT_P_TREAD_THICK];
        k->c0[N_CARC0 + rb] = par[WTT_P_CARC_RHO] * par[WTT_P_CARC_CP] * g->a_rib * par[WTT_P_CARC_THICK];
        k->c0[N_LINER0 + rb] = par[WTT_P_LINER_RHO] * par[WTT_P_LINER_CP] * g->a_rib * par[WTT_P_LINER_THICK];
    }
    g->a_liner_rib = 2.0 * PI * par[WTT_P_LINER_R] * wd / N_RIB;
    g->a_side = 2.0 * PI * (r - (0.5 * par[WTT_P_SIDE_H])) * par[WTT_P_SIDE_H];
    for (int s = 0; s < 2; s++) {
        const double cs = par[WTT_P_CARC_RHO] * par[WTT_P_CARC_CP] * g->a_side * 0.5 * par[WTT_P_SIDE_THICK];
        k->c0[N_SIDE_SURF0 + s] = cs;
        k->c0[N_SIDE_BULK0 + s] = cs;
    }
}

/* The gas: ideal gas in a cavity whose volume grows with pressure. */
static double volume_m3(const double *par, double p_abs_pa)
{
    const double p_gauge_bar = (p_abs_pa / 1000.0 - par[WTT_P_P_ATM]) / 100.0;
    return par[WTT_P_VOLUME] * 1e-3 * (1.0 + (par[WTT_P_VOL_COMPLIANCE] * (p_gauge_bar - par[WTT_P_P_REF])));
}

static double solve_pressure(const double *par, const corner_t *k, double p_guess)
{
    double p = p_guess;
    for (int i = 0; i < 4; i++) { p = k->m_gas_kg * par[WTT_P_GAS_R] * k->t[N_GAS] / volume_m3(par, p); }
    return p;
}

static double disc_at_depth(const double *par, int a, const corner_t *k)
{
    /* layer centres at (i + 0.5) dz; linear between them, the face layer's value above its centre */
    const double dz = BP(par, a, CHEEK_THICK) / N_DZ;
    const double x = (BP(par, a, TC_DEPTH) / dz) - 0.5;
    if (x <= 0.0) { return k->t[N_CHEEK0]; }
    int i = (int)x;
    if (i >= N_DZ - 1) { return k->t[N_CHEEK0 + N_DZ - 1]; }
    const double f = x - i;
    return ((1.0 - f) * k->t[N_CHEEK0 + i]) + (f * k->t[N_CHEEK0 + i + 1]);
}

static double corner_energy(const corner_t *k)
{
    double e = k->w_gas_j;
    for (int n = 0; n < N_NODES; n++) { e += k->e[n]; }
    return e;
}

int wtt_run(const double par[WTT_PAR_COUNT], const double start[WTT_CORNERS][2],
            const double *in, size_t n, double *out, char *err, size_t err_len)
{
    static corner_t k[WTT_CORNERS];     /* host tool: static keeps the stack small */
    geom_t g[WTT_CORNERS];
    if (check(par, err, err_len) != 0) { return -1; }
    const int isolated = par[WTT_P_ISOLATED] > 0.5;
    for (int c = 0; c < WTT_CORNERS; c++) {
        capacities(par, c, &k[c], &g[c]);
        const double t0 = start[c][0];
        if (!(t0 > 150.0 && t0 < 500.0) || !(start[c][1] > 0.0 && start[c][1] < 1000.0)) {
            (void)snprintf(err, err_len, "start of corner %d: %.1f K, %.1f kPa out of range", c, t0, start[c][1]);
            return -1;
        }
        k[c].c0[N_GAS] = 1.0;   /* set below, once the gas mass is known */
        k[c].p_abs_pa = (start[c][1] + par[WTT_P_P_ATM]) * 1000.0;
        k[c].v_gas_m3 = volume_m3(par, k[c].p_abs_pa);
        k[c].m_gas_kg = k[c].p_abs_pa * k[c].v_gas_m3 / (par[WTT_P_GAS_R] * t0);
        k[c].c0[N_GAS] = k[c].m_gas_kg * par[WTT_P_GAS_CV];
        for (int i = 0; i < N_NODES; i++) {
            k[c].t[i] = t0;
            k[c].e[i] = e_from_t(t0, k[c].c0[i], k[c].c1[i]);
        }
        k[c].t_tpms_k = k[c].t_ir_k = k[c].t_tc_k = t0;
        k[c].phase_rad = 0.7 * c;
    }

    for (size_t s = 0; s < n; s++) {
        const double *row = in + (s * WTT_IN_COUNT);
        wheel_t w[WTT_CORNERS];
        double p_gauge_pa[WTT_CORNERS];
        for (int c = 0; c < WTT_CORNERS; c++) { p_gauge_pa[c] = k[c].p_abs_pa - (par[WTT_P_P_ATM] * 1000.0); }
        vehicle(par, row, k, p_gauge_pa, w);
        for (int c = 0; c < WTT_CORNERS; c++) {
            corner_t *kc = &k[c];
            const int a = axle_of(c);
            tyre_powers(par, &w[c], p_gauge_pa[c]);
            memset(kc->q, 0, sizeof kc->q);
            kc->q_amb_w = 0.0;
            kc->q_src_w = 0.0;
            const double t_well = brake_step(par, c, kc, &w[c], row, isolated);
            tyre_step(par, c, kc, &w[c], row, &g[c], t_well, isolated);
            for (int i = 0; i < N_NODES; i++) {
                kc->e[i] += kc->q[i] * WTT_DT_S;
                kc->t[i] = t_from_e(kc->e[i], kc->c0[i], kc->c1[i]);
            }
            /* the gas expands against the carcass: dU = dQ - p dV */
            const double p_new = solve_pressure(par, kc, kc->p_abs_pa);
            const double v_new = volume_m3(par, p_new);
            const double work = 0.5 * (p_new + kc->p_abs_pa) * (v_new - kc->v_gas_m3);
            kc->e[N_GAS] -= work;
            kc->w_gas_j += work;
            kc->t[N_GAS] = t_from_e(kc->e[N_GAS], kc->c0[N_GAS], 0.0);
            kc->v_gas_m3 = v_new;
            kc->p_abs_pa = kc->m_gas_kg * par[WTT_P_GAS_R] * kc->t[N_GAS] / v_new;

            /* sensors: TPMS element, IR spot over the liner ribs, thermocouple at depth */
            if (par[WTT_P_FX_TPMS_LAG] > 0.5) {
                const double beta = par[WTT_P_TPMS_RIM];
                const double target = ((1.0 - beta) * kc->t[N_GAS]) + (beta * kc->t[N_RIM_BARREL]);
                kc->t_tpms_k = lag(kc->t_tpms_k, target, par[WTT_P_TPMS_TAU_SLOW]);
            } else {
                kc->t_tpms_k = lag(kc->t_tpms_k, kc->t[N_GAS], par[WTT_P_TPMS_TAU_FAST]);
            }
            const double wc = par[WTT_P_IR_CENTRE];
            const double spot = (wc * kc->t[N_LINER0 + 1])
                                + (0.5 * (1.0 - wc) * (kc->t[N_LINER0] + kc->t[N_LINER0 + 2]));
            kc->t_ir_k = lag(kc->t_ir_k, spot, par[WTT_P_IR_TAU]);
            kc->t_tc_k = lag(kc->t_tc_k, disc_at_depth(par, a, kc), BP(par, a, TC_TAU));

            double *y = out + (((s * WTT_CORNERS) + (size_t)c) * WTT_OUT_COUNT);
            y[WTT_OUT_OMEGA] = w[c].omega;
            y[WTT_OUT_P_BRAKE_BAR] = w[c].p_brake_bar;
            y[WTT_OUT_T_LINER_IR_K] = kc->t_ir_k;
            y[WTT_OUT_P_GAUGE_KPA] = kc->p_abs_pa / 1000.0 - par[WTT_P_P_ATM];
            y[WTT_OUT_T_TPMS_K] = kc->t_tpms_k;
            y[WTT_OUT_T_DISC_TC_K] = kc->t_tc_k;
            y[WTT_OUT_T_GAS_K] = kc->t[N_GAS];
            y[WTT_OUT_T_DISC_FACE_K] = kc->t[N_CHEEK0];
            double ce = 0.0, cc = 0.0;
            for (int i = N_CHEEK0; i <= N_BELL; i++) {
                const double ci = kc->c0[i] + (kc->c1[i] * (kc->t[i] - T_REF_K));
                ce += ci * kc->t[i];
                cc += ci;
            }
            y[WTT_OUT_T_DISC_MEAN_K] = ce / cc;
            y[WTT_OUT_T_RIM_K] = kc->t[N_RIM_BARREL];
            y[WTT_OUT_T_LINER_K] = kc->t[N_LINER0 + 1];
            y[WTT_OUT_T_BULK_K] = (kc->t[N_TREAD0] + kc->t[N_TREAD0 + 1] + kc->t[N_TREAD0 + 2]) / 3.0;
            for (int rb = 0; rb < N_RIB; rb++) {
                double m = 0.0;
                for (int j = 0; j < N_CIRC; j++) { m += kc->t[SURF(rb, j)]; }
                y[WTT_OUT_T_RIB_K + rb] = m / N_CIRC;
            }
            y[WTT_OUT_T_PAD_K] = kc->t[N_PAD];
            y[WTT_OUT_T_CALIPER_K] = kc->t[N_CALIPER];
            y[WTT_OUT_T_HUB_K] = kc->t[N_HUB];
            y[WTT_OUT_T_WELL_AIR_K] = t_well;
            y[WTT_OUT_FZ_N] = w[c].fz_n;
            y[WTT_OUT_FX_N] = w[c].fx_n;
            y[WTT_OUT_FY_N] = w[c].fy_n;
            y[WTT_OUT_SLIP_RATIO] = w[c].kappa;
            y[WTT_OUT_SLIP_ANGLE_RAD] = w[c].alpha_rad;
            {
                const double kz = par[WTT_P_KZ0] + (par[WTT_P_KZ_P] * fmax(p_gauge_pa[c], 0.0) / 1e5);
                const double r = par[WTT_P_R_FREE];
                const double defl = clampd(w[c].fz_n / kz, 0.0, 0.3 * r);
                y[WTT_OUT_PATCH_LENGTH_M] = 2.0 * sqrt((2.0 * r * defl) - (defl * defl));
            }
            y[WTT_OUT_MU_PAD] = w[c].mu_pad;
            y[WTT_OUT_Q_BRAKE_W] = w[c].m_brake_nm * w[c].omega;
            y[WTT_OUT_Q_TYRE_W] = kc->q_src_w - (w[c].m_brake_nm * w[c].omega);
            y[WTT_OUT_Q_AMB_W] = kc->q_amb_w;
            y[WTT_OUT_HEAT_J] = corner_energy(kc);
        }
    }
    return 0;
}
