/*
 * test_params_hand.c - the parameter compiler checked by hand.
 *
 * Reads tests/data/car_asym.toml (a car whose front and rear differ in every
 * per-axle input), compiles it with wt_params_compile(), and compares every
 * compiled field with a value computed here from the TOML inputs and the
 * papers' equations:
 *   [B] paper 001 eqs 2-5, 7-9 (torque, heat partition, effusivity, disc
 *       balance, convection, radiation, conduction), paper 000 eq 4 (radiation
 *       geometry factor);
 *   [T] paper 002 eqs 4-13 (mono-node layers, sidewalls, exhaust);
 *   [M] docs/MODEL.md D1-D5, P1, T1, W1 (the disc's rubbing layer and core as
 *       [T] eq 4's half-layers in series, sensor depth and lag, radiation to
 *       the surroundings as [B] eq 8 with a black body, hub node, duct air,
 *       pad friction with temperature, the linearised contact patch, the
 *       wheel well's air);
 *   load transfer and downforce from the rigid-body balance of paper 000's
 *   load estimator (Fig. 3); the ideal gas law for the inflation gas.
 * Only the TOML is read for the inputs: a key the expectation needs and the
 * file lacks fails the test, so no default of wt_params.h enters.
 *
 * Reference build only (the compiler exists only there): tests/c/tests.mk.
 */
#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <cmocka.h>

#include "wt_params.h"

#ifndef CAR_ASYM_TOML
#define CAR_ASYM_TOML "tests/data/car_asym.toml"
#endif

#define G      9.80665          /* standard gravity, m/s^2 */
#define SIGMA  5.670374419e-8   /* Stefan-Boltzmann, W/m^2K^4 */
#define R_AIR  287.05           /* specific gas constant of air, J/kgK */
#define DT     0.01             /* s */
#define PI_D   3.14159265358979323846

/* --- a minimal TOML reader: [section], key = number | bool | [n, n, ...] */
#define MAX_KEYS 200
#define MAX_VALS 40
typedef struct {
    char name[128];         /* "brake_front.pad_mu" (schema spelling) */
    double v[MAX_VALS];
    int n;
} toml_kv_t;
static toml_kv_t kv[MAX_KEYS];
static int n_kv;

static void read_toml(const char *path)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) { fail_msg("cannot open %s (run from the repository root)", path); }
    char line[1024], section[40] = "";
    n_kv = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        char *hash = strchr(line, '#');
        if (hash != NULL) { *hash = '\0'; }
        char *s = line;
        while (*s == ' ' || *s == '\t') { s++; }
        if (*s == '[') {
            char *end = strchr(s, ']');
            assert_non_null(end);
            *end = '\0';
            snprintf(section, sizeof section, "%s", s + 1);
            for (char *d = section; *d; d++) { if (*d == '.') { *d = '_'; } }
            continue;
        }
        char *eq = strchr(s, '=');
        if (eq == NULL) { continue; }
        *eq = '\0';
        char key[60];
        if (sscanf(s, "%59s", key) != 1) { continue; }
        assert_true(n_kv < MAX_KEYS);
        toml_kv_t *e = &kv[n_kv++];
        snprintf(e->name, sizeof e->name, "%s.%s", section, key);
        char *val = eq + 1;
        e->n = 0;
        if (strstr(val, "true") != NULL) { e->v[e->n++] = 1.0; continue; }
        if (strstr(val, "false") != NULL) { e->v[e->n++] = 0.0; continue; }
        for (char *p = val; *p;) {
            if (*p == '[' || *p == ',' || *p == ' ' || *p == ']' || *p == '\n' || *p == '\t') { p++; continue; }
            char *next;
            const double x = strtod(p, &next);
            assert_true(next != p);
            assert_true(e->n < MAX_VALS);
            e->v[e->n++] = x;
            p = next;
        }
    }
    fclose(f);
}

static const toml_kv_t *find(const char *name)
{
    for (int i = 0; i < n_kv; i++) {
        if (strcmp(kv[i].name, name) == 0) { return &kv[i]; }
    }
    fail_msg("%s: %s missing (every input of the expectation must be given)", CAR_ASYM_TOML, name);
    return NULL;
}

/* One TOML input, by section.key (schema spelling: brake_front.pad_mu). */
static double T(const char *name) { return find(name)->v[0]; }
static double TB(int axle, const char *key)
{
    char name[80];
    snprintf(name, sizeof name, "%s.%s", axle == 0 ? "brake_front" : "brake_rear", key);
    return T(name);
}

/* The effects in WT_EFFECTS order, spelled here so that a renamed or moved
 * bit fails (the host and the tables name them by these keys). */
static const char *const effect_keys[] = {
    "brake_radiation", "brake_conduction", "blanking_cooling", "rim_to_gas", "friction_power",
    "strain_energy_loss", "road_conduction", "exhaust_heating", "sidewall_heating", "tpms_lag",
    "disc_surface", "disc_sensor", "disc_ambient_radiation", "hub_conduction", "duct_air_heating",
    "contact_patch", "pad_mu_temperature", "sel_force", "pad_node", "tread_ribs", "well_air",
    "disc_cp_temperature", "pad_mu_fade",
};

/* The bit mask a file's [effects] section asks for (every effect must be listed). */
static uint32_t effects_mask(double (*get)(const char *), const char *section)
{
    assert_int_equal(sizeof effect_keys / sizeof effect_keys[0], WT_EFFECT_COUNT);
    uint32_t mask = 0;
    for (int i = 0; i < WT_EFFECT_COUNT; i++) {
        char name[80];
        snprintf(name, sizeof name, "%s.%s", section, effect_keys[i]);
        assert_string_equal(wt_effect_name(i), effect_keys[i]);
        if (get(name) != 0.0) { mask |= 1u << i; }
    }
    return mask;
}

/* data/params.toml's [effects] (its other sections hold multi-line arrays,
 * which the reader above does not take). */
#ifndef PARAMS_TOML
#define PARAMS_TOML "data/params.toml"
#endif
static char eff_name[WT_EFFECT_COUNT + 8][80];
static double eff_on[WT_EFFECT_COUNT + 8];
static int n_eff;

static void read_effects(const char *path)
{
    FILE *f = fopen(path, "r");
    if (f == NULL) { fail_msg("cannot open %s (run from the repository root)", path); }
    char line[1024];
    int in_effects = 0;
    n_eff = 0;
    while (fgets(line, sizeof line, f) != NULL) {
        char *hash = strchr(line, '#');
        if (hash != NULL) { *hash = '\0'; }
        char key[60], val[16];
        if (sscanf(line, " [%59[^]]]", key) == 1) { in_effects = (strcmp(key, "effects") == 0); continue; }
        if (!in_effects || sscanf(line, " %59[a-z_] = %15s", key, val) != 2) { continue; }
        assert_true(n_eff < (int)(sizeof eff_on / sizeof eff_on[0]));
        assert_true(strcmp(val, "true") == 0 || strcmp(val, "false") == 0);
        snprintf(eff_name[n_eff], sizeof eff_name[0], "effects.%s", key);
        eff_on[n_eff++] = (strcmp(val, "true") == 0) ? 1.0 : 0.0;
    }
    fclose(f);
}

static double TE(const char *name)
{
    for (int i = 0; i < n_eff; i++) {
        if (strcmp(eff_name[i], name) == 0) { return eff_on[i]; }
    }
    fail_msg("%s: %s missing", PARAMS_TOML, name);
    return 0.0;
}

/* The TOML into a wt_phys_t through the schema (wt_phys_info), over the defaults. */
static void phys_from_toml(wt_phys_t *ph)
{
    wt_phys_defaults(ph);
    for (int i = 0; i < n_kv; i++) {
        const char *sec, *key;
        int count, flags;
        size_t off;
        int found = 0;
        for (int j = 0; wt_phys_info(j, &sec, &key, &count, &off, &flags) == 0; j++) {
            char name[80];
            snprintf(name, sizeof name, "%s.%s", sec, key);
            if (strcmp(name, kv[i].name) != 0) { continue; }
            assert_int_equal(count, kv[i].n);
            memcpy((char *)ph + off, kv[i].v, (size_t)count * sizeof(double));
            found = 1;
        }
        if (!found) { fail_msg("%s: unknown key %s", CAR_ASYM_TOML, kv[i].name); }
    }
}

static wt_phys_t PH;
static wt_params_t P;

static int setup(void **state)
{
    (void)state;
    read_toml(CAR_ASYM_TOML);
    phys_from_toml(&PH);
    char err[200];
    if (wt_params_compile(&PH, &P, err, sizeof err) != 0) { fail_msg("compile: %s", err); }
    return 0;
}

static void close_rel(const char *what, double got, double want)
{
    if (!(fabs(got - want) <= 1e-12 * fabs(want) + 1e-300)) {
        fail_msg("%s: compiled %.15g, by hand %.15g", what, got, want);
    }
}

/* [B] eq 2: torque per bar, mu * A_pistons * r_disc (1 bar = 1e5 Pa). */
static void test_brake_torque(void **state)
{
    (void)state;
    for (int a = 0; a < 2; a++) {
        const double want = 1e5 * TB(a, "pad_mu") * TB(a, "piston_area_cm2") * 1e-4
                            * TB(a, "effective_radius_mm") * 1e-3;
        close_rel("brake_torque_per_bar", P.brake_torque_per_bar[a], want);
    }
    /* the figure for the bundled front brake: about 11.3 N*m/bar */
    assert_true(fabs(1e5 * 0.45 * 18.74e-4 * 0.134 - 11.30) < 0.01);
    close_rel("front torque = 11.30", P.brake_torque_per_bar[0], 1e5 * 0.45 * 18.74e-4 * 0.134);
}

/* [B] eqs 3-4: eta = xi_d S_d / (xi_d S_d + xi_p S_p), xi = sqrt(k rho cp). */
static void test_heat_partition(void **state)
{
    (void)state;
    for (int a = 0; a < 2; a++) {
        const double xi_d = sqrt(TB(a, "disc_k_w_mk") * TB(a, "disc_density_kg_m3") * TB(a, "disc_cp_j_kgk"));
        const double xi_p = sqrt(TB(a, "pad_k_w_mk") * TB(a, "pad_density_kg_m3") * TB(a, "pad_cp_j_kgk"));
        const double s_d = TB(a, "disc_rub_area_cm2") * 1e-4, s_p = TB(a, "pad_area_cm2") * 1e-4;
        close_rel("eta_disc", P.eta_disc[a], xi_d * s_d / (xi_d * s_d + xi_p * s_p));
    }
    assert_true(fabs(P.eta_disc[0] - P.eta_disc[1]) > 1e-3);  /* the car tells the axles apart */
}

/* [M] D6: the share of the open duct's flow left at blanking b.  Ram
 * pressure across the taped inlet and the vane passages in series, equal
 * discharge coefficients: mdot ~ 1 / sqrt(1/A_open^2 + 1/A_vane^2), with
 * A_vane = 1 and A_open = (1 - b) * ratio. */
static double duct_flow_share(double b, double ratio)
{
    if (b >= 1.0) { return 0.0; }
    if (ratio == 0.0) { return 1.0 - b; }
    const double a_open = (1.0 - b) * ratio, a_full = ratio;
    return (1.0 / sqrt(1.0 / (a_open * a_open) + 1.0)) / (1.0 / sqrt(1.0 / (a_full * a_full) + 1.0));
}

/* [B] eq 5 (disc gain dt / (m cp)), eq 7 (k_conv * A_disc), eq 9 (k_cond);
 * [M] D6: blanking row b of the table read at the duct flow it loses. */
static void test_disc_node(void **state)
{
    (void)state;
    for (int a = 0; a < 2; a++) {
        close_rel("gain_disc", P.gain_disc[a], DT / (TB(a, "disc_mass_kg") * TB(a, "disc_cp_j_kgk")));
        close_rel("g_disc_rim", P.g_disc_rim[a], TB(a, "k_cond_w_k"));
        char name[80];
        snprintf(name, sizeof name, "%s.kconv_w_m2k", a == 0 ? "brake_front" : "brake_rear");
        const toml_kv_t *k = find(name);
        assert_int_equal(k->n, WT_KCONV_NB * WT_KCONV_NV);
        const double ratio = TB(a, "duct_vane_area_ratio");
        for (int row = 0; row < WT_KCONV_NB; row++) {
            const double lost = 1.0 - duct_flow_share(0.25 * row, ratio);  /* rows at 0, 25, ... 100 % */
            const int j = lost >= 1.0 ? WT_KCONV_NB - 2 : (int)(lost * 4.0);
            const double f = lost * 4.0 - j;
            for (int v = 0; v < WT_KCONV_NV; v++) {
                const double kconv = (1.0 - f) * k->v[j * WT_KCONV_NV + v] + f * k->v[(j + 1) * WT_KCONV_NV + v];
                close_rel("g_conv_disc", P.g_conv_disc[(a * WT_KCONV_NB + row) * WT_KCONV_NV + v],
                          kconv * TB(a, "disc_area_m2"));
            }
        }
        /* open and closed rows are the table's; half-blanked keeps more flow than half */
        assert_true(duct_flow_share(0.5, ratio) > 0.7);
    }
}

/* paper 000 eq 4 and [B] eq 8: c = (1-e_d)/(A_d e_d) + 1/(A_d k_v) + (1-e_w)/(A_w e_w);
 * the model holds sigma / c scaled by 2^40. */
static void test_radiation_geometry(void **state)
{
    (void)state;
    const double e_w = T("rim.emissivity"), a_w = T("rim.area_out_m2");
    for (int a = 0; a < 2; a++) {
        const double e_d = TB(a, "disc_emissivity"), a_d = TB(a, "disc_area_m2"), k_v = TB(a, "view_factor");
        const double k_geom = (1.0 - e_d) / (a_d * e_d) + 1.0 / (a_d * k_v) + (1.0 - e_w) / (a_w * e_w);
        close_rel("rad_disc_rim", P.rad_disc_rim[a], SIGMA / k_geom * 1099511627776.0);
    }
}

/* Rigid-body load balance: static share, longitudinal transfer m h a_x / L
 * over two wheels, lateral transfer m h a_y / track split by roll stiffness,
 * downforce split by the aero balance, drive force over the driven wheels. */
static void test_loads(void **state)
{
    (void)state;
    const double m = T("vehicle.mass_kg"), l = T("vehicle.wheelbase_m"), h = T("vehicle.cg_height_m");
    const double track = T("vehicle.track_m"), ff = T("vehicle.front_mass_fraction");
    const double rf = T("vehicle.roll_front_fraction"), af = T("vehicle.aero_front_fraction");
    const double down = T("vehicle.downforce_n_per_ms2");
    const double axle_share[2] = { ff, 1.0 - ff }, roll[2] = { rf, 1.0 - rf }, aero[2] = { af, 1.0 - af };
    for (int a = 0; a < 2; a++) {
        close_rel("fz_static_n", P.fz_static_n[a], m * G * axle_share[a] / 2.0);
        close_rel("fz_per_ax", P.fz_per_ax[a], m * h / l / 2.0);
        close_rel("fz_per_ay", P.fz_per_ay[a], m * h / track * roll[a]);
        close_rel("fz_aero_per_v2", P.fz_aero_per_v2[a], down * aero[a] / 2.0);
    }
    /* front-driven: the front wheels share m a_x, the rear none */
    assert_true(T("vehicle.driven_axle") == 0.0);
    close_rel("fx_drive_per_ax front", P.fx_drive_per_ax[0], m / 2.0);
    assert_true(P.fx_drive_per_ax[1] == 0.0);
    assert_true(P.driven_axle[0] == 0.0);
    /* the same car driven at the rear, then on all four wheels */
    wt_phys_t ph = PH;
    wt_params_t q;
    char err[200];
    ph.vehicle_driven_axle[0] = 1.0;
    assert_int_equal(wt_params_compile(&ph, &q, err, sizeof err), 0);
    assert_true(q.fx_drive_per_ax[0] == 0.0);
    close_rel("fx_drive_per_ax rear", q.fx_drive_per_ax[1], m / 2.0);
    ph.vehicle_driven_axle[0] = 2.0;
    assert_int_equal(wt_params_compile(&ph, &q, err, sizeof err), 0);
    close_rel("fx_drive_per_ax 4wd front", q.fx_drive_per_ax[0], m / 4.0);
    close_rel("fx_drive_per_ax 4wd rear", q.fx_drive_per_ax[1], m / 4.0);
    assert_true(q.driven_axle[0] == 2.0);
    /* Fy = m_wheel a_y = Fz a_y / g; slip angle alpha = Fy / C_alpha, C_alpha = k Fz */
    close_rel("inv_g_s2_per_m", P.inv_g_s2_per_m[0], 1.0 / G);
    close_rel("alpha_per_ay", P.alpha_per_ay[0], 1.0 / (G * T("vehicle.cornering_stiffness_per_load")));
}

/* Geometry and time base of the estimator. */
static void test_vehicle_scalars(void **state)
{
    (void)state;
    const double r = T("vehicle.tyre_radius_m"), track = T("vehicle.track_m");
    close_rel("r_tyre_m", P.r_tyre_m[0], r);
    close_rel("inv_r_tyre_per_m", P.inv_r_tyre_per_m[0], 1.0 / r);
    close_rel("inv_track_per_m", P.inv_track_per_m[0], 1.0 / track);
    close_rel("half_track_m", P.half_track_m[0], track / 2.0);
    close_rel("inv_dt_per_s", P.inv_dt_per_s[0], 1.0 / DT);
    /* first-order filter y += alpha (x - y), implicit Euler: alpha = dt / (tau + dt) */
    const double tau = T("vehicle.accel_filter_tau_s");
    close_rel("ax_filter_alpha", P.ax_filter_alpha[0], DT / (tau + DT));
    close_rel("fp_to_tyre", P.fp_to_tyre[0], T("tyre.fp_to_tyre"));
    /* the effects the file sets, each at its bit of WT_EFFECTS */
    close_rel("effects", P.effects[0], (double)effects_mask(T, "effects"));
    assert_true(P.effects[0] != (double)((1u << WT_EFFECT_COUNT) - 1u));  /* the file turns some off */
}

/* With no file at all, the default set is the one data/params.toml states
 * (every effect listed there), not all of them. */
static void test_default_effects(void **state)
{
    (void)state;
    read_effects(PARAMS_TOML);
    wt_phys_t ph;
    wt_params_t q;
    char err[200];
    wt_phys_defaults(&ph);
    assert_int_equal(wt_params_compile(&ph, &q, err, sizeof err), 0);
    close_rel("default effects", q.effects[0], (double)effects_mask(TE, "effects"));
    assert_true(q.effects[0] != (double)((1u << WT_EFFECT_COUNT) - 1u));
    /* the issue 7 terms' split: D1-D3 and D5 on, D4, T1 and P1 off */
    assert_true(wt_params_has(&q, WT_EFFECT(DISC_SURFACE)) && wt_params_has(&q, WT_EFFECT(HUB_CONDUCTION)));
    assert_false(wt_params_has(&q, WT_EFFECT(DUCT_AIR_HEATING)) || wt_params_has(&q, WT_EFFECT(CONTACT_PATCH))
                 || wt_params_has(&q, WT_EFFECT(PAD_MU_TEMPERATURE)));
    /* P2 on (it paid on held-out data), T4 off (it moves no CAN output) */
    assert_true(wt_params_has(&q, WT_EFFECT(PAD_NODE)));
    assert_false(wt_params_has(&q, WT_EFFECT(TREAD_RIBS)));
}

/* MODEL.md P2 and T4: the pad node and the tread ribs' compiled fields. */
static void test_pad_and_ribs(void **state)
{
    (void)state;
    for (int a = 0; a < 2; a++) {
        const double xi_d = sqrt(TB(a, "disc_k_w_mk") * TB(a, "disc_density_kg_m3") * TB(a, "disc_cp_j_kgk"));
        const double xi_p = sqrt(TB(a, "pad_k_w_mk") * TB(a, "pad_density_kg_m3") * TB(a, "pad_cp_j_kgk"));
        const double s_d = TB(a, "disc_rub_area_cm2") * 1e-4, s_p = TB(a, "pad_area_cm2") * 1e-4;
        const double eta = xi_d * s_d / (xi_d * s_d + xi_p * s_p);
        const double t_p = TB(a, "pad_thickness_mm") / 1000.0;
        close_rel("pad_per_disc", P.pad_per_disc[a], (1.0 - eta) / eta);
        close_rel("gain_pad", P.gain_pad[a], 0.01 / (TB(a, "pad_density_kg_m3") * TB(a, "pad_cp_j_kgk") * s_p * t_p
                                                     + TB(a, "pad_backing_kg") * 470.0));
        close_rel("g_pad_face", P.g_pad_face[a], TB(a, "pad_k_w_mk") * s_p / (t_p / 2.0));
        close_rel("g_pad_air", P.g_pad_air[a], TB(a, "pad_air_w_k"));
    }
    assert_true(fabs(P.g_pad_face[0] - P.g_pad_face[1]) > 0.1);
    const double r = T("vehicle.tyre_radius_m"), w = T("tyre.width_m");
    const double t_s = T("tyre.surf_thickness_m"), t_b = T("tyre.tread_thickness_m"), k_t = T("tyre.tread_k_w_mk");
    const double a_tread = w * 2.0 * PI_D * r;
    close_rel("gain_surf_rib", P.gain_surf_rib[0],
              0.01 / (T("tyre.tread_density_kg_m3") * T("tyre.tread_cp_j_kgk") * a_tread * t_s / 3.0));
    close_rel("g_bulk_surf_rib", P.g_bulk_surf_rib[0], 2.0 * k_t * a_tread / (t_b + t_s) / 3.0);
    close_rel("g_rib_lat", P.g_rib_lat[0], k_t * 2.0 * PI_D * r * t_s / (w / 3.0));
    /* negative camber moves load to the inboard rib: u = -k_gamma gamma, compiled as u / 3 */
    close_rel("rib_shift_static front", P.rib_shift_static[0],
              -T("tyre.rib_shift_per_rad") * T("vehicle.camber_front_deg") * PI_D / 180.0 / 3.0);
    close_rel("rib_shift_static rear", P.rib_shift_static[1],
              -T("tyre.rib_shift_per_rad") * T("vehicle.camber_rear_deg") * PI_D / 180.0 / 3.0);
    close_rel("rib_shift_per_ay_g", P.rib_shift_per_ay_g[0], T("tyre.rib_shift_per_g") / 3.0);
}

/* MODEL.md D7 and P3: c(T) = c_20 / (1 - beta (T - 20 degC)) through the
 * file's c at 20 and at 700 degC; the fade's onset in kelvin and its slope. */
static void test_disc_cp_and_pad_fade(void **state)
{
    (void)state;
    for (int a = 0; a < 2; a++) {
        const double c20 = TB(a, "disc_cp_j_kgk"), c700 = TB(a, "disc_cp_700c_j_kgk");
        const double beta = (1.0 - c20 / c700) / 680.0;
        close_rel("disc_cp_slope_per_k", P.disc_cp_slope_per_k[a], beta);
        /* at 700 degC the share is c_20 / c_700 */
        close_rel("disc_cp share at 700 degC", 1.0 - P.disc_cp_slope_per_k[a] * 680.0, c20 / c700);
        close_rel("pad_fade_onset_k", P.pad_fade_onset_k[a], TB(a, "pad_fade_onset_c") + 273.15);
        close_rel("pad_fade_per_100k", P.pad_fade_per_100k[a], TB(a, "pad_fade_per_100k"));
    }
    assert_true(fabs(P.disc_cp_slope_per_k[0] - P.disc_cp_slope_per_k[1]) > 1e-6);
}

/* [T] eqs 4-8: unrolled layers of area w * 2 pi r; two half-layers in series
 * between node centres; the contact patch conducts to the road, the rest of
 * the tread convects to the air. */
static void test_tyre_layers(void **state)
{
    (void)state;
    const double r = T("vehicle.tyre_radius_m"), w = T("tyre.width_m");
    const double a = w * 2.0 * PI_D * r;
    const double l_patch = T("tyre.patch_length_m");
    const double a_air = w * (2.0 * PI_D * r - l_patch);
    const double t_s = T("tyre.surf_thickness_m"), t_b = T("tyre.tread_thickness_m");
    const double t_c = T("tyre.carcass_thickness_m");
    const double k_t = T("tyre.tread_k_w_mk"), k_c = T("tyre.carcass_k_w_mk");
    const double h_out = T("tyre.h_out_w_m2k"), h_out_v = T("tyre.h_out_per_v");
    const double h_in = T("tyre.h_in_w_m2k"), h_in_v = T("tyre.h_in_per_v");
    close_rel("g_surf_air0", P.g_surf_air0[0], h_out * a_air);
    close_rel("g_surf_air_per_v", P.g_surf_air_per_v[0], h_out_v * a_air);
    close_rel("g_road", P.g_road[0], T("tyre.road_h_w_m2k") * w * l_patch);
    close_rel("g_bulk_surf", P.g_bulk_surf[0], 2.0 * k_t * a / (t_b + t_s));
    close_rel("g_liner_bulk", P.g_liner_bulk[0], a / (t_c / (2.0 * k_c) + t_b / (2.0 * k_t)));
    close_rel("g_liner_gas0", P.g_liner_gas0[0], h_in * a);
    close_rel("g_liner_gas_per_v", P.g_liner_gas_per_v[0], h_in_v * a);
    const double rc_t = T("tyre.tread_density_kg_m3") * T("tyre.tread_cp_j_kgk");
    const double rc_c = T("tyre.carcass_density_kg_m3") * T("tyre.carcass_cp_j_kgk");
    close_rel("gain_surf", P.gain_surf[0], DT / (rc_t * a * t_s));
    close_rel("gain_bulk", P.gain_bulk[0], DT / (rc_t * a * t_b));
    close_rel("gain_liner", P.gain_liner[0], DT / (rc_c * a * t_c));
}

/* [T] eqs 9-12: both sidewalls (2 x the unrolled length at the wall's mean
 * radius x height) as a surface and a bulk half of the wall, the gas's
 * forced convection on them growing with speed as on the liner (eq 10 as
 * eq 8); MODEL.md S1: the beads, the inboard wall's share in the well air;
 * [T] eq 13: the exhaust reaches the rear tyres. */
static void test_sidewall_and_exhaust(void **state)
{
    (void)state;
    const double r = T("vehicle.tyre_radius_m");
    const double a_side = 2.0 * 2.0 * PI_D * (r - T("tyre.sidewall_height_m") / 2.0) * T("tyre.sidewall_height_m");
    const double t = T("tyre.sidewall_thickness_m"), k_c = T("tyre.carcass_k_w_mk");
    const double rc_c = T("tyre.carcass_density_kg_m3") * T("tyre.carcass_cp_j_kgk");
    close_rel("g_side_air0", P.g_side_air0[0], T("tyre.h_out_w_m2k") * a_side);
    close_rel("g_side_air_per_v", P.g_side_air_per_v[0], T("tyre.h_out_per_v") * a_side);
    close_rel("g_side_gas", P.g_side_gas[0], T("tyre.h_in_w_m2k") * a_side);
    close_rel("g_side_gas_per_v", P.g_side_gas_per_v[0], T("tyre.h_in_per_v") * a_side);
    close_rel("g_side_bead", P.g_side_bead[0], 2.0 * T("tyre.bead_g_w_k"));
    close_rel("side_well_frac", P.side_well_frac[0], T("tyre.sidewall_well_frac"));
    /* centre to centre of two halves of t/2 each: a path of t/2 */
    close_rel("g_side_cond", P.g_side_cond[0], k_c * a_side / (t / 2.0));
    close_rel("gain_side_surf", P.gain_side_surf[0], DT / (rc_c * a_side * t / 2.0));
    close_rel("gain_side_bulk", P.gain_side_bulk[0], DT / (rc_c * a_side * t / 2.0));
    assert_true(P.g_exh_full[0] == 0.0);
    close_rel("g_exh_full rear", P.g_exh_full[1], T("tyre.exhaust_h_w_m2k") * T("tyre.exhaust_area_m2"));
    close_rel("t_exh_k", P.t_exh_k[0], T("tyre.exhaust_temp_c") + 273.15);
}

/* Inflation gas: m = p_abs V / (R T) at the cold fill; gain dt / (m c_v). */
static void test_gas(void **state)
{
    (void)state;
    const double p_atm_kpa = T("env.p_atm_kpa"), p_cold_bar = T("tyre.cold_pressure_bar");
    const double t_cold_k = T("tyre.cold_temp_c") + 273.15;
    const double p_abs_pa = p_cold_bar * 1e5 + p_atm_kpa * 1e3;
    const double m_gas = p_abs_pa * T("tyre.cavity_volume_l") * 1e-3 / (R_AIR * t_cold_k);
    assert_true(m_gas > 0.05 && m_gas < 0.09);  /* tens of grams of air */
    close_rel("gain_gas", P.gain_gas[0], DT / (m_gas * T("tyre.gas_cv_j_kgk")));
    close_rel("p_atm_kpa", P.p_atm_kpa[0], p_atm_kpa);
    close_rel("p_cold_kpa", P.p_cold_kpa[0], p_cold_bar * 100.0);
    close_rel("p_nom_kpa", P.p_nom_kpa[0], p_cold_bar * 100.0);
    close_rel("t_cold_k", P.t_cold_k[0], t_cold_k);
    /* [M] T2: V = V0 (1 + c (p - p_cold)), c given per bar, held per kPa */
    close_rel("cavity_growth_per_kpa", P.cavity_growth_per_kpa[0], T("tyre.cavity_growth_per_bar") / 100.0);
    /* TPMS body: first-order lag of tau = C / G */
    close_rel("gain_tpms", P.gain_tpms[0], DT / (T("tyre.tpms_tau_s") * P.g_tpms[0]));
    /* ... its mount on the rim: the share s of G, s G (T_rim - T_gas) */
    close_rel("g_tpms_rim", P.g_tpms_rim[0], T("tyre.tpms_rim_share") * P.g_tpms[0]);
}

/* SEL = c (1 + k_camber gamma^2) Fz v (camber per axle, in rad), the pressure
 * sensitivity per kPa, and the split between liner, sidewall and bulk. */
static void test_sel(void **state)
{
    (void)state;
    const double c0 = T("tyre.sel_coeff"), k = T("tyre.sel_camber_sens_per_rad2");
    const double gamma[2] = { T("vehicle.camber_front_deg") * PI_D / 180.0,
                              T("vehicle.camber_rear_deg") * PI_D / 180.0 };
    for (int a = 0; a < 2; a++) { close_rel("sel_coeff", P.sel_coeff[a], c0 * (1.0 + k * gamma[a] * gamma[a])); }
    assert_true(P.sel_coeff[0] > P.sel_coeff[1]);  /* more camber at the front */
    close_rel("sel_p_sens_per_kpa", P.sel_p_sens_per_kpa[0], T("tyre.sel_p_sens_per_bar") / 100.0);
    close_rel("sel_mu2_coeff", P.sel_mu2_coeff[0], T("tyre.sel_mu2_coeff"));  /* [M] T3, as given */
    close_rel("sel_to_liner", P.sel_to_liner[0], T("tyre.sel_to_liner"));
    close_rel("sel_to_side", P.sel_to_side[0], T("tyre.sel_to_side"));
}

/* Rim: lumped node, convection outside with speed, to the gas inside. */
static void test_rim(void **state)
{
    (void)state;
    close_rel("gain_rim", P.gain_rim[0], DT / (T("rim.mass_kg") * T("rim.cp_j_kgk")));
    close_rel("g_rim_air0", P.g_rim_air0[0], T("rim.h_out_w_m2k") * T("rim.area_out_m2"));
    close_rel("g_rim_air_per_v", P.g_rim_air_per_v[0], T("rim.h_out_per_v") * T("rim.area_out_m2"));
    close_rel("g_rim_gas0", P.g_rim_gas0[0], T("tyre.h_in_w_m2k") * T("rim.area_in_m2"));
    close_rel("g_rim_gas_per_v", P.g_rim_gas_per_v[0], T("tyre.h_in_per_v") * T("rim.area_in_m2"));
}

/* [M] D1: the rubbing layer of depth d over A_rub holds rho c A_rub d; the
 * core the rest of m c; node centres at d/2 and cheek/2, so the path between
 * them is (cheek - d)/2 of disc steel; the faces take A_rub of A_disc's
 * convection. */
static void test_disc_layers(void **state)
{
    (void)state;
    for (int a = 0; a < 2; a++) {
        const double d = TB(a, "surf_layer_mm") * 1e-3, cheek = TB(a, "cheek_mm") * 1e-3;
        const double a_rub = TB(a, "disc_rub_area_cm2") * 1e-4, cp = TB(a, "disc_cp_j_kgk");
        const double c_surf = TB(a, "disc_density_kg_m3") * cp * a_rub * d;
        const double c_total = TB(a, "disc_mass_kg") * cp;
        close_rel("gain_disc_surf", P.gain_disc_surf[a], DT / c_surf);
        close_rel("gain_disc_core", P.gain_disc_core[a], DT / (c_total - c_surf));
        close_rel("g_disc_surf_core", P.g_disc_surf_core[a], TB(a, "disc_k_w_mk") * a_rub / ((cheek - d) / 2.0));
        close_rel("conv_face_frac", P.conv_face_frac[a], a_rub / TB(a, "disc_area_m2"));
    }
    assert_true(P.conv_face_frac[0] < 1.0 && P.conv_face_frac[1] < 1.0);  /* the min(1, .) not reached */
}

/* [M] D5: the sensor at depth z reads T_s + w (T_c - T_s), w the position of
 * z between the node centres, clamped; the lag is tau = C/G, so gain * G = dt/tau. */
static void test_disc_sensor(void **state)
{
    (void)state;
    for (int a = 0; a < 2; a++) {
        const double d = TB(a, "surf_layer_mm") * 1e-3, cheek = TB(a, "cheek_mm") * 1e-3;
        const double w = (TB(a, "sensor_depth_mm") * 1e-3 - d / 2.0) / ((cheek - d) / 2.0);
        close_rel("sensor_core_weight", P.sensor_core_weight[a], w < 0.0 ? 0.0 : (w > 1.0 ? 1.0 : w));
        close_rel("gain_disc_sensor * g_disc_sensor", P.gain_disc_sensor[a] * P.g_disc_sensor[0],
                  DT / TB(a, "sensor_tau_s"));
    }
    close_rel("sensor weight front (4 mm of 3/13)", P.sensor_core_weight[0], 0.5);
    assert_true(P.sensor_core_weight[1] == 0.0);  /* 1 mm: above the surface node's centre */
    assert_true(P.g_disc_sensor[0] > 0.0);
}

/* [M] D2, [B] eq 8 with the surroundings black: 1/k_geom = eps_disc A_exposed;
 * held as sigma / k_geom * 2^40 like rad_disc_rim. */
static void test_disc_ambient_radiation(void **state)
{
    (void)state;
    for (int a = 0; a < 2; a++) {
        close_rel("rad_disc_amb", P.rad_disc_amb[a],
                  SIGMA * TB(a, "disc_emissivity") * TB(a, "rad_ambient_area_m2") * 1099511627776.0);
    }
}

/* [M] D3: the hub and bell, one node of m c between disc core, air and rim;
 * [M] D4: the duct air's share that reaches the rim; [M] P1: mu's slope. */
static void test_hub_duct_pad(void **state)
{
    (void)state;
    for (int a = 0; a < 2; a++) {
        close_rel("gain_hub", P.gain_hub[a], DT / (TB(a, "hub_mass_kg") * TB(a, "hub_cp_j_kgk")));
        close_rel("g_disc_hub", P.g_disc_hub[a], TB(a, "hub_g_w_k"));
        close_rel("g_hub_air", P.g_hub_air[a], TB(a, "hub_air_w_k"));
        close_rel("g_hub_rim", P.g_hub_rim[a], TB(a, "hub_rim_w_k"));
        close_rel("duct_to_rim", P.duct_to_rim[a], TB(a, "duct_to_rim_frac"));
        close_rel("pad_mu_per_100k", P.pad_mu_per_100k[a], TB(a, "pad_mu_per_100k"));
    }
}

/* [M] T1: L/L0 = 1 + e_F (Fz/Fz0 - 1) - e_p (p - p_nom)/p_nom, so the model
 * holds 1/Fz0 per axle (the static wheel load), e_F, and e_p / p_nom (kPa). */
static void test_contact_patch(void **state)
{
    (void)state;
    const double m = T("vehicle.mass_kg"), ff = T("vehicle.front_mass_fraction");
    const double axle_share[2] = { ff, 1.0 - ff };
    for (int a = 0; a < 2; a++) {
        close_rel("inv_fz_static", P.inv_fz_static[a], 1.0 / (m * G * axle_share[a] / 2.0));
    }
    close_rel("patch_load_exp", P.patch_load_exp[0], T("tyre.patch_load_exp"));
    close_rel("patch_p_sens_per_kpa", P.patch_p_sens_per_kpa[0],
              T("tyre.patch_pressure_exp") / (T("tyre.cold_pressure_bar") * 100.0));
}

/* [M] W1: the well's air, C_w = well_air_j_k; the air through it c_p mdot =
 * c_p mdot_0 + c_p rho v (A_well + A_duct phi(b)) per blanking row 0, 25, ...
 * 100 %, rho at 20 degC and the file's ambient pressure, phi(b) = (1-b)
 * sqrt(1+r^2)/sqrt(1+(1-b)^2 r^2) with the axle's duct/vane ratio r (D6). */
static void test_well_air(void **state)
{
    (void)state;
    const double cp = 1006.0, rho = T("env.p_atm_kpa") * 1000.0 / (R_AIR * 293.15);
    for (int a = 0; a < 2; a++) {
        close_rel("gain_well", P.gain_well[a], DT / TB(a, "well_air_j_k"));
        close_rel("g_well_out0", P.g_well_out0[a], cp * TB(a, "well_floor_kg_s"));
        const double r = TB(a, "duct_vane_area_ratio");
        for (int i = 0; i < WT_KCONV_NB; i++) {
            const double open = 1.0 - 0.25 * i;
            const double phi = open * sqrt(1.0 + r * r) / sqrt(1.0 + open * open * r * r);
            close_rel("g_well_out_per_v", P.g_well_out_per_v[a * WT_KCONV_NB + i],
                      cp * rho * (TB(a, "well_flow_area_m2") + TB(a, "duct_area_m2") * phi));
        }
    }
    close_rel("rim_well_frac", P.rim_well_frac[0], T("rim.well_area_frac"));
}

/* Every compiled field is checked above (the count guards a new field). */
static void test_every_field_named(void **state)
{
    (void)state;
    int n = 0;
    const char *name;
    int kind, count;
    size_t off;
    while (wt_param_info(n, &name, &kind, &count, &off) == 0) { n++; }
    assert_int_equal(n, 95);  /* a new compiled field needs a hand check here */
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_brake_torque),
        cmocka_unit_test(test_heat_partition),
        cmocka_unit_test(test_disc_node),
        cmocka_unit_test(test_radiation_geometry),
        cmocka_unit_test(test_loads),
        cmocka_unit_test(test_vehicle_scalars),
        cmocka_unit_test(test_tyre_layers),
        cmocka_unit_test(test_sidewall_and_exhaust),
        cmocka_unit_test(test_gas),
        cmocka_unit_test(test_sel),
        cmocka_unit_test(test_rim),
        cmocka_unit_test(test_disc_layers),
        cmocka_unit_test(test_disc_sensor),
        cmocka_unit_test(test_disc_ambient_radiation),
        cmocka_unit_test(test_hub_duct_pad),
        cmocka_unit_test(test_contact_patch),
        cmocka_unit_test(test_well_air),
        cmocka_unit_test(test_default_effects),
        cmocka_unit_test(test_pad_and_ribs),
        cmocka_unit_test(test_disc_cp_and_pad_fade),
        cmocka_unit_test(test_every_field_named),
    };
    return cmocka_run_group_tests(tests, setup, NULL);
}
