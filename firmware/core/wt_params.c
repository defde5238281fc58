/*
 * wt_params.c - physical parameters to compiled parameters (reference build).
 *
 * Everything here runs on the host, at build or calibration time: the fixed
 * firmware links a table that tools/paramgen.py quantised from the output of
 * wt_params_compile().  Equation numbers: paper 001 (brake), paper 002 (tyre).
 */
#include "wt_params.h"

static const char *const effect_names[WT_EFFECT_COUNT] = {
#define WT_X_NAME(ID, name, on) #name,
    WT_EFFECTS(WT_X_NAME)
#undef WT_X_NAME
};

const char *wt_effect_name(int bit)
{
    return (bit >= 0 && bit < WT_EFFECT_COUNT) ? effect_names[bit] : NULL;
}

int wt_param_info(int i, const char **name, int *kind, int *count, size_t *offset)
{
    int k = 0;
#define WT_X_PINFO(nm, kd, n)                                           \
    if (k++ == i) {                                                     \
        *name = #nm; *kind = (kd); *count = (n);                        \
        *offset = offsetof(wt_params_t, nm);                            \
        return 0;                                                       \
    }
    WT_PARAM_FIELDS(WT_X_PINFO)
#undef WT_X_PINFO
    return -1;
}

#ifdef WT_REFERENCE_DOUBLE

#include <math.h>
#include <stdio.h>
#include <string.h>

#define G_MS2        9.80665
#define SIGMA_W_M2K4 5.670374419e-8
#define R_AIR_J_KGK  287.05
#define CP_AIR_J_KGK 1006.0
#define C_TO_K       273.15
#define PI           3.14159265358979323846
#define TWO_POW_40   1099511627776.0
#define DT_S         (WT_DT_MS / 1000.0)
/* Largest gain the fixed build holds (Q-9.40 in int32) and largest Q16.16. */
#define GAIN_MAX     (2147483647.0 / TWO_POW_40)
#define X_MAX        32767.0
/* Explicit Euler at dt: keep dt * sum(G) / C well inside the stable range. */
#define EULER_MAX    0.25
/* ... and at the slow nodes' step of WT_SLOW_EVERY ticks: no overshoot */
#define EULER_SLOW_MAX 1.0
#define V_MAX_MS     ((double)WT_V_AIR_MAX_MS)
/* Conductance of the disc sensor's lag node: an observer, any value with
 * dt * G / C = dt / tau works; this one keeps C well inside the gain range. */
#define DISC_SENSOR_G_W_K 50.0
/* pad backing plates: mild steel */
#define STEEL_CP_J_KGK 470.0
/* tread_ribs: the load shift u is held within +-RIB_U_MAX (a shoulder keeps
 * at least a fifth of a rib's load) */
#define RIB_U_MAX 0.8

static const double effect_defaults[WT_EFFECT_COUNT] = {
#define WT_X_ON(ID, name, on) (double)(on),
    WT_EFFECTS(WT_X_ON)
#undef WT_X_ON
};

/* Default k_conv law (notes/physics-parameters.md): the self-pumping floor
 * stays when the duct's flow is lost, k = h_pump(v) + (1 - x) * h_duct(v),
 * x the share of the open duct's flow lost (the table's rows). */
static double kconv_default_w_m2k(double v_ms, double flow_lost_frac)
{
    const double h_pump = 15.0 + 1.6 * v_ms;
    const double h_duct = 2.4 * v_ms;
    return h_pump + (1.0 - flow_lost_frac) * h_duct;
}

static void kconv_fill_default(double *table)
{
    for (int b = 0; b < WT_KCONV_NB; b++) {
        for (int v = 0; v < WT_KCONV_NV; v++) {
            table[b * WT_KCONV_NV + v] = kconv_default_w_m2k(
                (double)(v * WT_KCONV_DV_MS), (double)(b * WT_KCONV_DB_PCT) / 100.0);
        }
    }
}

void wt_phys_defaults(wt_phys_t *phys)
{
    memset(phys, 0, sizeof *phys);
#define WT_X_DEF(sec, key, n, def, flags) \
    for (int i = 0; i < (n); i++) { phys->sec##_##key[i] = (def); }
    WT_PHYS_FIELDS(WT_X_DEF)
#undef WT_X_DEF
    kconv_fill_default(phys->brake_front_kconv_w_m2k);
    kconv_fill_default(phys->brake_rear_kconv_w_m2k);
    memcpy(phys->effects, effect_defaults, sizeof effect_defaults);
}

int wt_phys_info(int i, const char **section, const char **key, int *count,
                 size_t *offset, int *flags)
{
    int k = 0;
#define WT_X_INFO(sec, name, n, def, fl)                          \
    if (k++ == i) {                                               \
        *section = #sec; *key = #name; *count = (n);              \
        *offset = offsetof(wt_phys_t, sec##_##name); *flags = (fl); \
        return 0;                                                 \
    }
    WT_PHYS_FIELDS(WT_X_INFO)
#undef WT_X_INFO
    if (i >= k && i < k + WT_EFFECT_COUNT) {
        *section = "effects";
        *key = effect_names[i - k];
        *count = 1;
        *offset = offsetof(wt_phys_t, effects) + (size_t)(i - k) * sizeof(double);
        *flags = 0;
        return 0;
    }
    return -1;
}

/* Eq 4 (paper 001): thermal effusivity. */
static double effusivity(double k_w_mk, double rho_kg_m3, double cp_j_kgk)
{
    return sqrt(k_w_mk * rho_kg_m3 * cp_j_kgk);
}

/* Geometry factor of wheel-to-disc radiation (paper 000 eq 4), 1/m^2. */
static double k_geom_per_m2(double e_disc, double a_disc_m2, double view_factor,
                            double e_wheel, double a_wheel_m2)
{
    return (1.0 - e_disc) / (a_disc_m2 * e_disc) + 1.0 / (a_disc_m2 * view_factor)
           + (1.0 - e_wheel) / (a_wheel_m2 * e_wheel);
}

/* Duct flow with the inlet blanked by b, as a share of the open duct's
 * (paper 000 Figs 12-14: half-blanked cools almost like open).  Ram pressure
 * drives the air through the taped inlet A_open = (1 - b) A_duct and the vane
 * passages A_vane in series, dp = mdot^2 / (2 rho) (1/A_open^2 + 1/A_vane^2),
 * so mdot ~ A_open / sqrt(1 + (A_open / A_vane)^2); ratio = A_duct / A_vane,
 * 0 = the inlet is the only restriction (flow linear in 1 - b). */
static double duct_flow_frac(double blanking_frac, double ratio)
{
    const double open = 1.0 - blanking_frac;
    return open * sqrt(1.0 + ratio * ratio) / sqrt(1.0 + open * open * ratio * ratio);
}

/* k_conv at blanking row b and speed column v: the table's rows are the
 * duct's flow lost 0, 25, ... 100 %, read at the flow this blanking loses. */
static double kconv_at_blanking(const double *table, int b, int v, double ratio)
{
    const double x = (1.0 - duct_flow_frac((double)(b * WT_KCONV_DB_PCT) / 100.0, ratio)) * (WT_KCONV_NB - 1);
    const int row = (int)fmin(floor(x), (double)(WT_KCONV_NB - 2));
    const double f = x - (double)row;
    return ((1.0 - f) * table[row * WT_KCONV_NV + v]) + (f * table[(row + 1) * WT_KCONV_NV + v]);
}

/* Conductance of two half-layers in series between node centres, W/K. */
static double series_g_w_k(double area_m2, double t1_m, double k1, double t2_m, double k2)
{
    return area_m2 / (0.5 * t1_m / k1 + 0.5 * t2_m / k2);
}

typedef struct {
    char *err;
    size_t len;
    int failed;
} check_t;

static void fail(check_t *c, const char *what, double value, const char *why)
{
    if (!c->failed) {
        snprintf(c->err, c->len, "%s = %g: %s", what, value, why);
        c->failed = 1;
    }
}

static void need_positive(check_t *c, const char *what, double value)
{
    if (!(value > 0.0)) { fail(c, what, value, "must be > 0"); }
}

/* lo <= value <= hi (NaN fails); unit, if any, follows the bounds in the message. */
/* 1 if lo <= value <= hi; else the failure is recorded and 0. */
static int need_range(check_t *c, const char *what, double value, double lo, double hi, const char *unit)
{
    if (!(value >= lo && value <= hi)) {
        char why[64];
        (void)snprintf(why, sizeof why, "must be within [%g, %g]%s%s", lo, hi, (unit[0] != '\0') ? " " : "", unit);
        fail(c, what, value, why);
        return 0;
    }
    return 1;
}

static void need_fraction(check_t *c, const char *what, double value)
{
    (void)need_range(c, what, value, 0.0, 1.0, "");
}

/* A node integrates stably and its gain fits the fixed build. */
static void need_node(check_t *c, const char *what, double gain, double g_sum_w_k)
{
    if (!(gain > 0.0 && gain < GAIN_MAX)) {
        fail(c, what, gain, "dt/C outside the fixed-point gain range (heat capacity too small)");
    } else if (gain * g_sum_w_k > EULER_MAX) {
        fail(c, what, gain * g_sum_w_k, "dt*G/C too large for explicit Euler at 10 ms");
    }
}

/* A slow node (wt_model.h) steps WT_SLOW_EVERY ticks at once: explicit
 * Euler at that step must not overshoot (dt G / C <= 1).  Not the one-tick
 * margin: the gas, the fastest slow node, is at 0.08 with the default car
 * and at 0.33 with calibration's widest cavity convection (4x), where the
 * step still lands short of the node's equilibrium. */
static void need_slow_node(check_t *c, const char *what, double gain, double g_sum_w_k)
{
    need_node(c, what, gain, g_sum_w_k);
    if (gain * WT_SLOW_EVERY * g_sum_w_k > EULER_SLOW_MAX) {
        fail(c, what, gain * WT_SLOW_EVERY * g_sum_w_k,
             "dt*G/C too large for explicit Euler at the slow nodes' step (WT_SLOW_EVERY ticks)");
    }
}

/* A fast node takes its exchange with the slow nodes, g_held_w_k, held for
 * WT_SLOW_EVERY ticks: that lag must be small against its time constant. */
static void need_held(check_t *c, const char *what, double gain, double g_held_w_k)
{
    if (gain * WT_SLOW_EVERY * g_held_w_k > EULER_SLOW_MAX) {
        fail(c, what, gain * WT_SLOW_EVERY * g_held_w_k,
             "dt*G/C of the exchange with the slow nodes too large for its step (WT_SLOW_EVERY ticks)");
    }
}

typedef struct {
    const char *sec;  /* as the TOML spells it ("brake.front"), for messages */
    double piston_m2, r_m, mu, m_disc, cp, a_disc, k_disc, rho_disc, rub_m2;
    double k_pad, rho_pad, cp_pad, pad_m2, e_disc, view, k_cond;
    const double *kconv_w_m2k;
    double duct_vane_ratio;
    double cheek_m, surf_m, sensor_m, sensor_tau_s, rad_amb_m2;
    double hub_kg, hub_cp, hub_g, hub_air, hub_rim, duct_frac, mu_per_100k;
    double pad_t_m, pad_backing_kg, pad_air;
    double well_area_m2, well_floor_kg_s, duct_area_m2, well_air_j_k;
    double cp_700c, fade_onset_c, fade_per_100k;
} brake_phys_t;

#define BRAKE_PHYS(ph, sec, toml_sec) { toml_sec,                               \
    (ph)->sec##_piston_area_cm2[0] * 1e-4, (ph)->sec##_effective_radius_mm[0] / 1000.0, \
    (ph)->sec##_pad_mu[0], (ph)->sec##_disc_mass_kg[0], (ph)->sec##_disc_cp_j_kgk[0], \
    (ph)->sec##_disc_area_m2[0], (ph)->sec##_disc_k_w_mk[0], (ph)->sec##_disc_density_kg_m3[0], \
    (ph)->sec##_disc_rub_area_cm2[0] * 1e-4, (ph)->sec##_pad_k_w_mk[0],           \
    (ph)->sec##_pad_density_kg_m3[0], (ph)->sec##_pad_cp_j_kgk[0],                 \
    (ph)->sec##_pad_area_cm2[0] * 1e-4, (ph)->sec##_disc_emissivity[0],           \
    (ph)->sec##_view_factor[0], (ph)->sec##_k_cond_w_k[0], (ph)->sec##_kconv_w_m2k, \
    (ph)->sec##_duct_vane_area_ratio[0],                                          \
    (ph)->sec##_cheek_mm[0] / 1000.0, (ph)->sec##_surf_layer_mm[0] / 1000.0,     \
    (ph)->sec##_sensor_depth_mm[0] / 1000.0, (ph)->sec##_sensor_tau_s[0],         \
    (ph)->sec##_rad_ambient_area_m2[0], (ph)->sec##_hub_mass_kg[0],               \
    (ph)->sec##_hub_cp_j_kgk[0], (ph)->sec##_hub_g_w_k[0], (ph)->sec##_hub_air_w_k[0], \
    (ph)->sec##_hub_rim_w_k[0], (ph)->sec##_duct_to_rim_frac[0], (ph)->sec##_pad_mu_per_100k[0], \
    (ph)->sec##_pad_thickness_mm[0] / 1000.0, (ph)->sec##_pad_backing_kg[0], (ph)->sec##_pad_air_w_k[0], \
    (ph)->sec##_well_flow_area_m2[0], (ph)->sec##_well_floor_kg_s[0], (ph)->sec##_duct_area_m2[0], \
    (ph)->sec##_well_air_j_k[0], (ph)->sec##_disc_cp_700c_j_kgk[0],                \
    (ph)->sec##_pad_fade_onset_c[0], (ph)->sec##_pad_fade_per_100k[0] }

/* A brake check named by the brake's own section and key, in the file's units. */
static const char *brake_key(const brake_phys_t *b, const char *key, char *buf, size_t len)
{
    snprintf(buf, len, "%s.%s", b->sec, key);
    return buf;
}

/* pad_node (MODEL.md P2): Fourier conduction through half the friction
 * material, from the rubbing face to the pad's node centre, over S_p. */
static double pad_face_g_w_k(const brake_phys_t *b)
{
    return (b->pad_t_m > 0.0) ? b->k_pad * b->pad_m2 / (0.5 * b->pad_t_m) : 0.0;
}

/* pad_node: both pads (friction material and steel backing) as one node
 * that takes the 1 - eta of eqs 3-4 the disc does not. */
static void pad_compile(const brake_phys_t *b, int axle, wt_params_t *o, check_t *c)
{
    char k[64];
    need_positive(c, brake_key(b, "pad_thickness_mm", k, sizeof k), b->pad_t_m * 1000.0);
    need_positive(c, brake_key(b, "pad_area_cm2", k, sizeof k), b->pad_m2 * 1e4);
    need_positive(c, brake_key(b, "pad_density_kg_m3", k, sizeof k), b->rho_pad);
    need_positive(c, brake_key(b, "pad_cp_j_kgk", k, sizeof k), b->cp_pad);
    need_positive(c, brake_key(b, "pad_k_w_mk", k, sizeof k), b->k_pad);
    if (!(b->pad_backing_kg >= 0.0)) { fail(c, brake_key(b, "pad_backing_kg", k, sizeof k), b->pad_backing_kg, "must be >= 0"); }
    if (!(b->pad_air >= 0.0)) { fail(c, brake_key(b, "pad_air_w_k", k, sizeof k), b->pad_air, "must be >= 0"); }
    const double c_pad = b->rho_pad * b->cp_pad * b->pad_m2 * b->pad_t_m + b->pad_backing_kg * STEEL_CP_J_KGK;
    o->pad_per_disc[axle] = (1.0 - o->eta_disc[axle]) / o->eta_disc[axle];
    /* the model scales the disc's heat by this share (wt_w_scale_fit: at most 1) */
    if ((((uint32_t)o->effects[0]) & WT_EFFECT(PAD_NODE)) && !(o->pad_per_disc[axle] <= 1.0)) {
        fail(c, brake_key(b, "pad_area_cm2 (pad_node: pads' share of the friction heat)", k, sizeof k),
             1.0 - o->eta_disc[axle], "must be <= 0.5");
    }
    o->g_pad_face[axle] = pad_face_g_w_k(b);
    o->g_pad_air[axle] = b->pad_air;
    o->gain_pad[axle] = (c_pad > 0.0) ? DT_S / c_pad : 0.0;
    need_node(c, brake_key(b, "pad_thickness_mm (pad heat capacity)", k, sizeof k), o->gain_pad[axle],
              o->g_pad_face[axle] + b->pad_air);
}

/* well_air (MODEL.md W1): the wheel well's air as a node of heat capacity
 * C_w, heated by the disc's convection and carried away by the air through
 * the well, c_p mdot (T_air - T_well), mdot = mdot_0 + rho v (A_well + A_duct
 * phi(b)) with phi(b) the duct flow the tape leaves (D6).  The rim's share of
 * outside area in the well exchanges with it instead of the free air.
 * Compiled: c_p mdot_0, and c_p rho (A_well + A_duct phi) per blanking row of
 * the k_conv table (the model interpolates along blanking as it does k_conv). */
static void well_air_compile(const brake_phys_t *b, int axle, const wt_phys_t *ph, wt_params_t *o, check_t *c)
{
    char k[64];
    need_range(c, brake_key(b, "well_flow_area_m2", k, sizeof k), b->well_area_m2, 0.0, 0.05, "m^2");
    need_range(c, brake_key(b, "well_floor_kg_s", k, sizeof k), b->well_floor_kg_s, 0.0, 0.5, "kg/s");
    need_range(c, brake_key(b, "duct_area_m2", k, sizeof k), b->duct_area_m2, 0.0, 0.02, "m^2");
    /* air at 20 degC and the ambient pressure */
    const double rho = ph->env_p_atm_kpa[0] * 1000.0 / (R_AIR_J_KGK * (20.0 + C_TO_K));
    const double ratio = (b->duct_vane_ratio >= 0.0 && b->duct_vane_ratio <= 100.0) ? b->duct_vane_ratio : 0.0;
    double per_v_max = 0.0;
    for (int i = 0; i < WT_KCONV_NB; i++) {
        const double phi = duct_flow_frac((double)(i * WT_KCONV_DB_PCT) / 100.0, ratio);
        const double per_v = CP_AIR_J_KGK * rho * (b->well_area_m2 + b->duct_area_m2 * phi);
        o->g_well_out_per_v[(axle * WT_KCONV_NB) + i] = per_v;
        per_v_max = fmax(per_v_max, per_v);
    }
    o->g_well_out0[axle] = CP_AIR_J_KGK * b->well_floor_kg_s;
    const double g_out_max = o->g_well_out0[axle] + per_v_max * V_MAX_MS;
    if (!(g_out_max < WT_G_MAX_W_K)) {
        fail(c, brake_key(b, "well_flow_area_m2 + duct_area_m2", k, sizeof k), g_out_max,
             "c_p mdot at WT_V_AIR_MAX_MS beyond WT_G_MAX_W_K");
    }
    need_positive(c, brake_key(b, "well_air_j_k", k, sizeof k), b->well_air_j_k);
    o->gain_well[axle] = DT_S / b->well_air_j_k;
    const double g_rim_max = ph->rim_well_area_frac[0] * ph->rim_area_out_m2[0]
                             * (ph->rim_h_out_w_m2k[0] + ph->rim_h_out_per_v[0] * V_MAX_MS);
    need_node(c, brake_key(b, "well_air_j_k", k, sizeof k), o->gain_well[axle], g_out_max + g_rim_max);
    if (ph->effects[WT_EFFECT_BIT_WELL_AIR] != 0.0) {   /* its exchange with rim and hub exists only then */
        need_held(c, brake_key(b, "well_air_j_k", k, sizeof k), o->gain_well[axle], g_rim_max + b->hub_air);
    }
}

/* disc_cp_temperature (MODEL.md D7): grey cast iron's specific heat rises
 * with temperature, from disc_cp_j_kgk at 20 degC to disc_cp_700c_j_kgk at
 * 700 degC.  The model takes c(T) = c_20 / (1 - beta (T - 293.15 K)), so that
 * 1/c, the factor on a node's heat, is affine in T (no division per tick);
 * beta puts c(700 degC) on the given value.  Below 20 degC c stays c_20, and
 * the factor is held at 1/2 or more (c at most 2 c_20: beta 3.6e-4 /K reaches
 * it at 1400 degC).  Bounds: c(700 degC) / c_20 within [1, 1.8] -- iron-carbon
 * alloys below their 727 degC eutectoid rise 30-70 % (EN 1993-1-2 3.4.1.2,
 * carbon steel: +73 % at 600 degC; grey iron's graphite rises less). */
#define DISC_CP_T_REF_K  (20.0 + C_TO_K)
#define DISC_CP_T_700C_K (700.0 + C_TO_K)
static void disc_cp_compile(const brake_phys_t *b, int axle, wt_params_t *o, check_t *c)
{
    char k[64];
    const double rise = b->cp_700c / b->cp;
    o->disc_cp_slope_per_k[axle] = need_range(c, brake_key(b, "disc_cp_700c_j_kgk (over disc_cp_j_kgk)", k, sizeof k),
                                              rise, 1.0, 1.8, "")
        ? (1.0 - 1.0 / rise) / (DISC_CP_T_700C_K - DISC_CP_T_REF_K) : 0.0;
}

/* pad_mu_fade (MODEL.md P3): above its window the pad's friction fades,
 * mu / mu_0 falls by pad_fade_per_100k per 100 K of face temperature above
 * pad_fade_onset_c (race pads' window 315-815 degC: notes). */
static void pad_fade_compile(const brake_phys_t *b, int axle, wt_params_t *o, check_t *c)
{
    char k[64];
    need_range(c, brake_key(b, "pad_fade_onset_c", k, sizeof k), b->fade_onset_c, 200.0, 1200.0, "degC");
    need_range(c, brake_key(b, "pad_fade_per_100k", k, sizeof k), b->fade_per_100k, 0.0, 0.5, "");
    o->pad_fade_onset_k[axle] = b->fade_onset_c + C_TO_K;
    o->pad_fade_per_100k[axle] = b->fade_per_100k;
}

static void brake_compile(const brake_phys_t *b, int axle, const wt_phys_t *ph,
                          wt_params_t *o, check_t *c)
{
    char k[64];
    need_positive(c, brake_key(b, "piston_area_cm2", k, sizeof k), b->piston_m2 * 1e4);
    need_positive(c, brake_key(b, "effective_radius_mm", k, sizeof k), b->r_m * 1000.0);
    need_positive(c, brake_key(b, "disc_mass_kg", k, sizeof k), b->m_disc);
    need_positive(c, brake_key(b, "disc_area_m2", k, sizeof k), b->a_disc);
    need_fraction(c, brake_key(b, "disc_emissivity", k, sizeof k), b->e_disc);
    need_fraction(c, brake_key(b, "view_factor", k, sizeof k), b->view);

    o->brake_torque_per_bar[axle] = 1e5 * b->mu * b->piston_m2 * b->r_m;     /* eq 2 */
    const double xs_d = effusivity(b->k_disc, b->rho_disc, b->cp) * b->rub_m2;
    const double xs_p = effusivity(b->k_pad, b->rho_pad, b->cp_pad) * b->pad_m2;
    o->eta_disc[axle] = xs_d / (xs_d + xs_p);                                 /* eq 3 */
    double g_conv_max = 0.0;
    for (int i = 0; i < WT_KCONV_NB * WT_KCONV_NV; i++) {
        if (b->kconv_w_m2k[i] < 0.0) { fail(c, brake_key(b, "kconv_w_m2k", k, sizeof k), b->kconv_w_m2k[i], "must be >= 0"); }
    }
    const int ratio_ok = (b->duct_vane_ratio >= 0.0 && b->duct_vane_ratio <= 100.0);
    need_range(c, brake_key(b, "duct_vane_area_ratio", k, sizeof k), b->duct_vane_ratio, 0.0, 100.0, "");
    for (int i = 0; i < WT_KCONV_NB * WT_KCONV_NV; i++) {
        const double kconv = kconv_at_blanking(b->kconv_w_m2k, i / WT_KCONV_NV, i % WT_KCONV_NV,
                                               ratio_ok ? b->duct_vane_ratio : 0.0);
        const double g = kconv * b->a_disc;                                   /* eq 7 */
        o->g_conv_disc[(axle * WT_KCONV_NB * WT_KCONV_NV) + i] = g;
        g_conv_max = fmax(g_conv_max, g);
    }
    const double sigma_over_kgeom = SIGMA_W_M2K4
        / k_geom_per_m2(b->e_disc, b->a_disc, b->view, ph->rim_emissivity[0], ph->rim_area_out_m2[0]);
    o->rad_disc_rim[axle] = sigma_over_kgeom * TWO_POW_40;                    /* eq 8 */
    o->g_disc_rim[axle] = b->k_cond;                                          /* eq 9 */
    o->gain_disc[axle] = DT_S / (b->m_disc * b->cp);                          /* eq 5 */
    /* radiation linearised at a 1000 K disc bounds its conductance */
    const double g_rad_max = 4.0 * sigma_over_kgeom * 1e9;
    const double g_pad_face = pad_face_g_w_k(b);
    need_node(c, brake_key(b, "disc_mass_kg * disc_cp_j_kgk", k, sizeof k), o->gain_disc[axle],
              g_conv_max + b->k_cond + g_rad_max + g_pad_face);

    /* disc_surface: the rubbing layer of both faces as its own node (paper
     * 002 eq 4's layering applied to the disc's Fourier diffusion); the core
     * keeps the rest of the disc's heat capacity.  Node centres are at half
     * the layer depth and at half the cheek: G = k A_rub / ((cheek - d) / 2). */
    need_positive(c, brake_key(b, "surf_layer_mm", k, sizeof k), b->surf_m * 1000.0);
    need_positive(c, brake_key(b, "disc_rub_area_cm2", k, sizeof k), b->rub_m2 * 1e4);
    if (!(b->cheek_m > b->surf_m)) { fail(c, brake_key(b, "cheek_mm", k, sizeof k), b->cheek_m * 1000.0, "must exceed surf_layer_mm"); }
    const double c_total = b->m_disc * b->cp;
    const double c_surf = b->rho_disc * b->cp * b->rub_m2 * b->surf_m;
    if (!(c_surf < 0.5 * c_total)) {
        fail(c, brake_key(b, "surf_layer_mm", k, sizeof k), b->surf_m * 1000.0, "surface layer heavier than half the disc");
    }
    const double half_gap_m = 0.5 * (b->cheek_m - b->surf_m);
    o->g_disc_surf_core[axle] = b->k_disc * b->rub_m2 / half_gap_m;
    o->gain_disc_surf[axle] = DT_S / c_surf;
    o->gain_disc_core[axle] = DT_S / (c_total - c_surf);
    o->conv_face_frac[axle] = fmin(1.0, b->rub_m2 / b->a_disc);
    const double g_rad_amb_max = 4.0 * SIGMA_W_M2K4 * b->e_disc * b->rad_amb_m2 * 1e9;
    need_node(c, brake_key(b, "surf_layer_mm", k, sizeof k), o->gain_disc_surf[axle],
              o->g_disc_surf_core[axle] + g_conv_max + g_rad_max + g_rad_amb_max + g_pad_face);
    need_node(c, brake_key(b, "disc_mass_kg * disc_cp_j_kgk (core)", k, sizeof k), o->gain_disc_core[axle],
              o->g_disc_surf_core[axle] + g_conv_max + b->k_cond + b->hub_g);
    need_held(c, brake_key(b, "disc_mass_kg * disc_cp_j_kgk", k, sizeof k), o->gain_disc[axle],
              b->k_cond + g_rad_max + b->hub_g);
    need_held(c, brake_key(b, "surf_layer_mm", k, sizeof k), o->gain_disc_surf[axle], g_rad_max);
    need_held(c, brake_key(b, "disc_mass_kg * disc_cp_j_kgk (core)", k, sizeof k), o->gain_disc_core[axle],
              b->k_cond + b->hub_g);

    /* disc_sensor: a thermocouple at sensor_depth_mm reads the linear
     * interpolation between the two node centres, through a first-order lag */
    o->sensor_core_weight[axle] = fmin(1.0, fmax(0.0, (b->sensor_m - 0.5 * b->surf_m) / half_gap_m));
    if (!(b->sensor_m >= 0.0 && b->sensor_m <= b->cheek_m)) {
        fail(c, brake_key(b, "sensor_depth_mm", k, sizeof k), b->sensor_m * 1000.0, "must be within [0, cheek_mm]");
    }
    if (!(b->sensor_tau_s >= 0.05)) { fail(c, brake_key(b, "sensor_tau_s", k, sizeof k), b->sensor_tau_s, "must be >= 0.05 s"); }
    o->g_disc_sensor[0] = DISC_SENSOR_G_W_K;
    o->gain_disc_sensor[axle] = DT_S / (b->sensor_tau_s * DISC_SENSOR_G_W_K);
    /* the junction is a node of DISC_SENSOR_G_W_K: its gain must fit the fixed build too */
    need_node(c, brake_key(b, "sensor_tau_s", k, sizeof k), o->gain_disc_sensor[axle], DISC_SENSOR_G_W_K);

    /* disc_ambient_radiation: the exposed faces to the surroundings at T_air,
     * eq 8 with the surroundings a black body: 1/k_geom = eps * A */
    if (!(b->rad_amb_m2 >= 0.0)) { fail(c, brake_key(b, "rad_ambient_area_m2", k, sizeof k), b->rad_amb_m2, "must be >= 0"); }
    o->rad_disc_amb[axle] = SIGMA_W_M2K4 * b->e_disc * b->rad_amb_m2 * TWO_POW_40;

    /* hub_conduction: hub and bell as one node between disc, air and rim */
    need_positive(c, brake_key(b, "hub_mass_kg", k, sizeof k), b->hub_kg);
    need_positive(c, brake_key(b, "hub_cp_j_kgk", k, sizeof k), b->hub_cp);
    if (!(b->hub_g >= 0.0)) { fail(c, brake_key(b, "hub_g_w_k", k, sizeof k), b->hub_g, "must be >= 0"); }
    if (!(b->hub_air >= 0.0)) { fail(c, brake_key(b, "hub_air_w_k", k, sizeof k), b->hub_air, "must be >= 0"); }
    if (!(b->hub_rim >= 0.0)) { fail(c, brake_key(b, "hub_rim_w_k", k, sizeof k), b->hub_rim, "must be >= 0"); }
    o->gain_hub[axle] = DT_S / (b->hub_kg * b->hub_cp);
    o->g_disc_hub[axle] = b->hub_g;
    o->g_hub_air[axle] = b->hub_air;
    o->g_hub_rim[axle] = b->hub_rim;
    need_slow_node(c, brake_key(b, "hub_mass_kg * hub_cp_j_kgk", k, sizeof k), o->gain_hub[axle],
                   b->hub_g + b->hub_air + b->hub_rim);

    /* duct_air_heating: the air that cooled the disc passes the rim */
    need_fraction(c, brake_key(b, "duct_to_rim_frac", k, sizeof k), b->duct_frac);
    o->duct_to_rim[axle] = b->duct_frac;

    /* pad_mu_temperature: mu / mu_0 = 1 + k (T_face - 293.15 K) / 100 K (P1) */
    need_range(c, brake_key(b, "pad_mu_per_100k", k, sizeof k), b->mu_per_100k, -0.5, 0.5, "");
    o->pad_mu_per_100k[axle] = b->mu_per_100k;

    pad_compile(b, axle, o, c);
    well_air_compile(b, axle, ph, o, c);
    disc_cp_compile(b, axle, o, c);
    pad_fade_compile(b, axle, o, c);
}

/* tread_ribs (MODEL.md T4): the surface layer as three ribs of equal width
 * and mass, inboard, centre, outboard ([T] Fig 7, eqs 15-20 with the
 * masses equal as in its Fig 11); u, the load moved to the inboard
 * shoulder, from camber and the lateral force, compiled as u/3. */
static void ribs_compile(const wt_phys_t *ph, wt_params_t *o, check_t *c, const double *camber_rad,
                         double c_surf_j_k, double w_m, double a_cross_m2, double k_w_mk)
{
    const double k_gamma = ph->tyre_rib_shift_per_rad[0], k_y = ph->tyre_rib_shift_per_g[0];
    need_range(c, "tyre.rib_shift_per_rad", k_gamma, 0.0, 20.0, "");
    need_range(c, "tyre.rib_shift_per_g", k_y, 0.0, 2.0, "");
    for (int a = 0; a < WT_AXLES; a++) {
        /* negative camber leans the wheel's top inboard and loads the inboard shoulder */
        o->rib_shift_static[a] = fmax(-RIB_U_MAX, fmin(RIB_U_MAX, -k_gamma * camber_rad[a])) / 3.0;
    }
    o->rib_shift_per_ay_g[0] = k_y / 3.0;
    o->gain_surf_rib[0] = (c_surf_j_k > 0.0) ? DT_S / (c_surf_j_k / 3.0) : 0.0;
    o->g_bulk_surf_rib[0] = o->g_bulk_surf[0] / 3.0;
    /* [T] eq 17's lateral term: k over the rib pitch W/3, across the surface
     * layer's section around the tyre */
    o->g_rib_lat[0] = (w_m > 0.0) ? k_w_mk * a_cross_m2 / (w_m / 3.0) : 0.0;
}

int wt_params_compile(const wt_phys_t *ph, wt_params_t *o, char *err, size_t err_len)
{
    check_t c = { err, err_len, 0 };
    if (err_len > 0) { err[0] = '\0'; }
    memset(o, 0, sizeof *o);

    uint32_t effects = 0;
    for (int i = 0; i < WT_EFFECT_COUNT; i++) {
        if (ph->effects[i] != 0.0) { effects |= 1u << i; }
    }
    o->effects[0] = (double)effects;

    /* vehicle and the load estimator (paper 000, Figure 3) */
    const double m = ph->vehicle_mass_kg[0], l = ph->vehicle_wheelbase_m[0];
    const double h = ph->vehicle_cg_height_m[0], track = ph->vehicle_track_m[0];
    const double ff = ph->vehicle_front_mass_fraction[0], r = ph->vehicle_tyre_radius_m[0];
    const double rf = ph->vehicle_roll_front_fraction[0], af = ph->vehicle_aero_front_fraction[0];
    const double driven = ph->vehicle_driven_axle[0];
    need_positive(&c, "vehicle.mass_kg", m);
    need_positive(&c, "vehicle.wheelbase_m", l);
    need_positive(&c, "vehicle.cg_height_m", h);
    need_positive(&c, "vehicle.track_m", track);
    need_positive(&c, "vehicle.tyre_radius_m", r);
    need_fraction(&c, "vehicle.front_mass_fraction", ff);
    need_fraction(&c, "vehicle.roll_front_fraction", rf);
    need_fraction(&c, "vehicle.aero_front_fraction", af);
    need_positive(&c, "vehicle.cornering_stiffness_per_load", ph->vehicle_cornering_stiffness_per_load[0]);
    if (!(driven == 0.0 || driven == 1.0 || driven == 2.0)) {
        fail(&c, "vehicle.driven_axle", driven, "must be 0 (front), 1 (rear) or 2 (both)");
    }
    o->driven_axle[0] = driven;
    o->r_tyre_m[0] = r;
    o->inv_r_tyre_per_m[0] = 1.0 / r;
    o->inv_track_per_m[0] = 1.0 / track;
    o->half_track_m[0] = track / 2.0;
    o->inv_dt_per_s[0] = 1.0 / DT_S;
    need_positive(&c, "vehicle.accel_filter_tau_s", ph->vehicle_accel_filter_tau_s[0]);
    o->ax_filter_alpha[0] = DT_S / (ph->vehicle_accel_filter_tau_s[0] + DT_S);
    o->inv_g_s2_per_m[0] = 1.0 / G_MS2;
    const double axle_frac[WT_AXLES] = { ff, 1.0 - ff };
    const double roll_frac[WT_AXLES] = { rf, 1.0 - rf };
    const double aero_frac[WT_AXLES] = { af, 1.0 - af };
    const double camber_rad[WT_AXLES] = { ph->vehicle_camber_front_deg[0] * PI / 180.0,
                                          ph->vehicle_camber_rear_deg[0] * PI / 180.0 };
    const int n_driven = (driven == 2.0) ? 4 : 2;
    for (int a = 0; a < WT_AXLES; a++) {
        o->fz_static_n[a] = m * G_MS2 * axle_frac[a] / 2.0;
        need_positive(&c, "vehicle.front_mass_fraction (static wheel load)", o->fz_static_n[a]);
        o->inv_fz_static[a] = (o->fz_static_n[a] > 0.0) ? 1.0 / o->fz_static_n[a] : 0.0;
        o->fz_per_ax[a] = m * h / (2.0 * l);
        o->fz_per_ay[a] = m * h * roll_frac[a] / track;
        o->fz_aero_per_v2[a] = ph->vehicle_downforce_n_per_ms2[0] * aero_frac[a] / 2.0;
        const int is_driven = (driven == 2.0) || ((int)driven == a);
        o->fx_drive_per_ax[a] = is_driven ? m / n_driven : 0.0;
        /* SEL grows with camber (paper 000 §4.2): camber factor folded in */
        o->sel_coeff[a] = ph->tyre_sel_coeff[0]
            * (1.0 + ph->tyre_sel_camber_sens_per_rad2[0] * camber_rad[a] * camber_rad[a]);
        if (!(o->sel_coeff[a] >= 0.0 && o->sel_coeff[a] < 0.5)) {
            fail(&c, "tyre.sel_coeff (with camber)", o->sel_coeff[a], "must be within [0, 0.5)");
        }
        o->g_exh_full[a] = (a == 1) ? ph->tyre_exhaust_h_w_m2k[0] * ph->tyre_exhaust_area_m2[0] : 0.0;
    }
    o->alpha_per_ay[0] = 1.0 / (G_MS2 * ph->vehicle_cornering_stiffness_per_load[0]);
    need_fraction(&c, "tyre.fp_to_tyre", ph->tyre_fp_to_tyre[0]);
    o->fp_to_tyre[0] = ph->tyre_fp_to_tyre[0];

    /* tyre geometry: the unrolled mono-node layers of paper 002 eq 4 */
    const double w = ph->tyre_width_m[0], len = 2.0 * PI * r;
    const double a_tread = w * len;
    const double t_s = ph->tyre_surf_thickness_m[0], t_b = ph->tyre_tread_thickness_m[0];
    const double t_c = ph->tyre_carcass_thickness_m[0];
    const double k_t = ph->tyre_tread_k_w_mk[0], k_c = ph->tyre_carcass_k_w_mk[0];
    const double rc_t = ph->tyre_tread_density_kg_m3[0] * ph->tyre_tread_cp_j_kgk[0];
    const double rc_c = ph->tyre_carcass_density_kg_m3[0] * ph->tyre_carcass_cp_j_kgk[0];
    need_positive(&c, "tyre.width_m", w);
    need_positive(&c, "tyre.surf_thickness_m", t_s);
    need_positive(&c, "tyre.tread_thickness_m", t_b);
    need_positive(&c, "tyre.carcass_thickness_m", t_c);
    need_positive(&c, "tyre.cavity_volume_l", ph->tyre_cavity_volume_l[0]);
    const double patch_frac = ph->tyre_patch_length_m[0] / len;
    need_fraction(&c, "tyre.patch_length_m / circumference", patch_frac);

    const double h_out = ph->tyre_h_out_w_m2k[0], h_out_v = ph->tyre_h_out_per_v[0];
    const double h_in = ph->tyre_h_in_w_m2k[0], h_in_v = ph->tyre_h_in_per_v[0];
    const double a_air = a_tread * (1.0 - patch_frac);
    o->g_surf_air0[0] = h_out * a_air;
    o->g_surf_air_per_v[0] = h_out_v * a_air;
    o->g_road[0] = ph->tyre_road_h_w_m2k[0] * w * ph->tyre_patch_length_m[0];
    /* contact_patch: L = L0 (Fz / Fz0)^e_F (p / p_nom)^-e_p, linearised */
    o->patch_load_exp[0] = ph->tyre_patch_load_exp[0];
    const double p_nom_kpa = ph->tyre_cold_pressure_bar[0] * 100.0;
    o->patch_p_sens_per_kpa[0] = (p_nom_kpa > 0.0) ? ph->tyre_patch_pressure_exp[0] / p_nom_kpa : 0.0;
    need_range(&c, "tyre.patch_load_exp", ph->tyre_patch_load_exp[0], 0.0, 2.0, "");
    need_range(&c, "tyre.patch_pressure_exp", ph->tyre_patch_pressure_exp[0], 0.0, 2.0, "");
    o->g_bulk_surf[0] = series_g_w_k(a_tread, t_b, k_t, t_s, k_t);          /* eq 7 */
    o->g_liner_bulk[0] = series_g_w_k(a_tread, t_c, k_c, t_b, k_t);         /* eq 7, 8 */
    o->g_liner_gas0[0] = h_in * a_tread;                                    /* eq 8 */
    o->g_liner_gas_per_v[0] = h_in_v * a_tread;
    o->gain_surf[0] = DT_S / (rc_t * a_tread * t_s);
    o->gain_bulk[0] = DT_S / (rc_t * a_tread * t_b);
    o->gain_liner[0] = DT_S / (rc_c * a_tread * t_c);
    ribs_compile(ph, o, &c, camber_rad, rc_t * a_tread * t_s, w, len * t_s, k_t);

    /* inflation gas: constant volume, mass fixed by the cold fill */
    const double p_atm = ph->env_p_atm_kpa[0];
    const double p_cold_abs_pa = (ph->tyre_cold_pressure_bar[0] * 100.0 + p_atm) * 1000.0;
    const double t_cold_k = ph->tyre_cold_temp_c[0] + C_TO_K;
    const double m_gas = p_cold_abs_pa * ph->tyre_cavity_volume_l[0] / 1000.0 / (R_AIR_J_KGK * t_cold_k);
    o->gain_gas[0] = DT_S / (m_gas * ph->tyre_gas_cv_j_kgk[0]);
    o->p_atm_kpa[0] = p_atm;
    o->p_cold_kpa[0] = ph->tyre_cold_pressure_bar[0] * 100.0;
    o->t_cold_k[0] = t_cold_k;
    o->p_nom_kpa[0] = ph->tyre_cold_pressure_bar[0] * 100.0;
    /* T2: the carcass grows with pressure, V = V0 (1 + c (p - p_cold)) */
    const double growth = ph->tyre_cavity_growth_per_bar[0];
    need_range(&c, "tyre.cavity_growth_per_bar", growth, 0.0, 0.1, "");
    o->cavity_growth_per_kpa[0] = growth / 100.0;
    o->sel_p_sens_per_kpa[0] = ph->tyre_sel_p_sens_per_bar[0] / 100.0;
    /* T3 sel_force: SEL / (Fz v) grows with (F_t / Fz)^2 (wt_w_ratio takes < 0.5) */
    const double sel_mu2 = ph->tyre_sel_mu2_coeff[0];
    if (!(sel_mu2 >= 0.0 && sel_mu2 < 0.5)) { fail(&c, "tyre.sel_mu2_coeff", sel_mu2, "must be within [0, 0.5)"); }
    o->sel_mu2_coeff[0] = sel_mu2;

    /* SEL split (paper 002 eqs 5-6, and "a large fraction of SEL is dissipated
     * inside the sidewalls"); the model gives the bulk what is left */
    const double to_liner = ph->tyre_sel_to_liner[0], to_side = ph->tyre_sel_to_side[0];
    need_fraction(&c, "tyre.sel_to_liner", to_liner);
    need_fraction(&c, "tyre.sel_to_side", to_side);
    if (to_liner + to_side > 1.0) { fail(&c, "tyre.sel_to_liner + sel_to_side", to_liner + to_side, "must be <= 1"); }
    o->sel_to_liner[0] = to_liner;
    o->sel_to_side[0] = to_side;
    o->t_exh_k[0] = ph->tyre_exhaust_temp_c[0] + C_TO_K;

    /* sidewalls: both walls lumped into one surface and one bulk node (eqs 9-12) */
    /* each wall's unrolled length at its mean radius, times its height ([T] eqs 9-12) */
    const double a_side = 2.0 * 2.0 * PI * (r - (0.5 * ph->tyre_sidewall_height_m[0])) * ph->tyre_sidewall_height_m[0];
    const double t_side = ph->tyre_sidewall_thickness_m[0];
    need_positive(&c, "tyre.sidewall_thickness_m", t_side);
    need_positive(&c, "tyre.sidewall_height_m", ph->tyre_sidewall_height_m[0]);
    o->g_side_air0[0] = h_out * a_side;
    o->g_side_air_per_v[0] = h_out_v * a_side;
    o->g_side_gas[0] = h_in * a_side;
    o->g_side_cond[0] = series_g_w_k(a_side, t_side / 2.0, k_c, t_side / 2.0, k_c);
    o->gain_side_surf[0] = DT_S / (rc_c * a_side * t_side / 2.0);
    o->gain_side_bulk[0] = o->gain_side_surf[0];
    /* MODEL.md S1: the beads clamped on the rim's seats conduct between rim
     * and sidewall bulk; the inboard wall's outside faces the wheel well's air */
    const double g_bead = ph->tyre_bead_g_w_k[0];
    need_range(&c, "tyre.bead_g_w_k", g_bead, 0.0, 20.0, "W/K");
    need_fraction(&c, "tyre.sidewall_well_frac", ph->tyre_sidewall_well_frac[0]);
    o->g_side_bead[0] = 2.0 * g_bead;
    o->g_side_gas_per_v[0] = h_in_v * a_side;                               /* eq 10, as eq 8 */
    o->side_well_frac[0] = ph->tyre_sidewall_well_frac[0];

    /* TPMS sensor body: a first-order lag of time constant tau = C / G, G
     * its whole conductance, the share s of it through its mount to the rim
     * (MODEL.md TPMS lag): (1 - s) G (T_gas - T) + s G (T_rim - T)
     * = G (T_gas - T) + s G (T_rim - T_gas) */
    o->g_tpms[0] = 5.0;
    need_positive(&c, "tyre.tpms_tau_s", ph->tyre_tpms_tau_s[0]);
    need_range(&c, "tyre.tpms_rim_share", ph->tyre_tpms_rim_share[0], 0.0, 0.9, "");
    o->gain_tpms[0] = DT_S / (ph->tyre_tpms_tau_s[0] * o->g_tpms[0]);
    o->g_tpms_rim[0] = ph->tyre_tpms_rim_share[0] * o->g_tpms[0];

    /* rim */
    const double a_rim_in = ph->rim_area_in_m2[0], a_rim_out = ph->rim_area_out_m2[0];
    need_positive(&c, "rim.mass_kg", ph->rim_mass_kg[0]);
    need_positive(&c, "rim.area_out_m2", a_rim_out);
    need_positive(&c, "rim.area_in_m2", a_rim_in);
    need_fraction(&c, "rim.emissivity", ph->rim_emissivity[0]);
    o->gain_rim[0] = DT_S / (ph->rim_mass_kg[0] * ph->rim_cp_j_kgk[0]);
    o->g_rim_air0[0] = ph->rim_h_out_w_m2k[0] * a_rim_out;
    o->g_rim_air_per_v[0] = ph->rim_h_out_per_v[0] * a_rim_out;
    o->g_rim_gas0[0] = h_in * a_rim_in;
    o->g_rim_gas_per_v[0] = h_in_v * a_rim_in;
    need_fraction(&c, "rim.well_area_frac", ph->rim_well_area_frac[0]);
    o->rim_well_frac[0] = ph->rim_well_area_frac[0];

    const brake_phys_t brake[WT_AXLES] = { BRAKE_PHYS(ph, brake_front, "brake.front"),
                                               BRAKE_PHYS(ph, brake_rear, "brake.rear") };
    for (int a = 0; a < WT_AXLES; a++) { brake_compile(&brake[a], a, ph, o, &c); }

    /* stability and representability of every node at the top speed */
    const double v = V_MAX_MS;
    need_node(&c, "tyre surface", o->gain_surf[0],
              o->g_surf_air0[0] + o->g_surf_air_per_v[0] * v + o->g_road[0] + o->g_bulk_surf[0]
              + o->g_exh_full[1]);
    need_node(&c, "tyre surface rib (tread_ribs)", o->gain_surf_rib[0],
              (o->g_surf_air0[0] + o->g_surf_air_per_v[0] * v + o->g_bulk_surf[0] + o->g_exh_full[1]) / 3.0
              + 3.0 * o->g_road[0] * (1.0 + RIB_U_MAX) / 3.0 + 2.0 * o->g_rib_lat[0]);
    need_held(&c, "tyre surface", o->gain_surf[0], o->g_bulk_surf[0]);
    need_held(&c, "tyre surface rib (tread_ribs)", o->gain_surf_rib[0], o->g_bulk_surf_rib[0]);
    need_slow_node(&c, "tyre bulk", o->gain_bulk[0], o->g_bulk_surf[0] + o->g_liner_bulk[0]);
    need_slow_node(&c, "tyre liner", o->gain_liner[0],
              o->g_liner_bulk[0] + o->g_liner_gas0[0] + o->g_liner_gas_per_v[0] * v);
    need_slow_node(&c, "inflation gas", o->gain_gas[0],
              o->g_liner_gas0[0] + (o->g_liner_gas_per_v[0] + o->g_rim_gas_per_v[0] + o->g_side_gas_per_v[0]) * v
              + o->g_rim_gas0[0] + o->g_side_gas[0]);
    need_slow_node(&c, "rim", o->gain_rim[0], o->g_rim_air0[0] + o->g_rim_air_per_v[0] * v
              + o->g_rim_gas0[0] + o->g_rim_gas_per_v[0] * v + o->g_disc_rim[0] + o->g_disc_rim[1]
              + o->g_hub_rim[0] + o->g_hub_rim[1] + o->g_side_bead[0]);
    need_slow_node(&c, "sidewall", o->gain_side_surf[0],
              o->g_side_air0[0] + o->g_side_air_per_v[0] * v + o->g_side_cond[0] + o->g_side_gas[0]
              + o->g_side_gas_per_v[0] * v + o->g_side_bead[0]);
    if (ph->effects[WT_EFFECT_BIT_SIDEWALL_HEATING] != 0.0) {   /* S1: the well's air takes it held */
        for (int a = 0; a < WT_AXLES; a++) {
            need_held(&c, a == 0 ? "brake.front.well_air_j_k (sidewall_heating)" : "brake.rear.well_air_j_k (sidewall_heating)",
                      o->gain_well[a], o->side_well_frac[0] * (o->g_side_air0[0] + o->g_side_air_per_v[0] * v)
                      + (ph->effects[WT_EFFECT_BIT_WELL_AIR] != 0.0 ? o->g_hub_air[a] + o->rim_well_frac[0]
                         * (o->g_rim_air0[0] + o->g_rim_air_per_v[0] * v) : 0.0));
        }
    }
    need_slow_node(&c, "tpms sensor (tyre.tpms_tau_s)", o->gain_tpms[0], o->g_tpms[0]);

    /* every Q16.16 field must fit, and every conductance, at the top air
     * speed, within what a flux takes (wt_num.h) */
    const double g_at_v_max[] = {
        o->g_rim_air0[0] + o->g_rim_air_per_v[0] * V_MAX_MS, o->g_rim_gas0[0] + o->g_rim_gas_per_v[0] * V_MAX_MS,
        o->g_liner_gas0[0] + o->g_liner_gas_per_v[0] * V_MAX_MS, o->g_surf_air0[0] + o->g_surf_air_per_v[0] * V_MAX_MS,
        o->g_side_air0[0] + o->g_side_air_per_v[0] * V_MAX_MS, o->g_side_gas[0] + o->g_side_gas_per_v[0] * V_MAX_MS,
    };
    for (size_t i = 0; i < sizeof g_at_v_max / sizeof g_at_v_max[0]; i++) {
        if (g_at_v_max[i] >= WT_G_MAX_W_K) { fail(&c, "air-speed conductance at WT_V_AIR_MAX_MS", g_at_v_max[i], "beyond WT_G_MAX_W_K"); }
    }
    for (int i = 0; !c.failed; i++) {
        const char *name; int kind, count; size_t off;
        if (wt_param_info(i, &name, &kind, &count, &off) != 0) { break; }
        if (kind != WT_KIND_X) { continue; }
        const double *f = (const double *)(const void *)((const char *)o + off);
        const int is_conductance = (strncmp(name, "g_", 2) == 0);
        for (int j = 0; j < count; j++) {
            if (!(fabs(f[j]) < X_MAX)) { fail(&c, name, f[j], "outside the Q16.16 range of the fixed build"); }
            if (is_conductance && f[j] >= WT_G_MAX_W_K) { fail(&c, name, f[j], "conductance beyond WT_G_MAX_W_K"); }
        }
    }
    return c.failed ? -1 : 0;
}

#endif /* WT_REFERENCE_DOUBLE */
