/*
 * test_core_model.c - every model term against hand-computed values, energy
 * conservation of a closed corner, steady states against closed forms.
 *
 * Built twice (tests/c/tests.mk): reference build, where the expectations
 * hold to rounding; fixed build, where a one-tick change holds relative to
 * the change (CHG_REL) and every other figure to about 3x its measured error.
 * A node no flow reaches must keep its temperature exactly.  Expectations are computed here from the parameter struct in
 * use, in double, independently of the model's code path.
 */
#include "core_test.h"

#ifdef WT_REFERENCE_DOUBLE
#define CHG_REL 1e-9     /* a one-tick change, relative to the change */
#define NEAR_TOL(tol, want) (1e-9 * (1.0 + fabs(want)))  /* any other quantity: to rounding */
#else
/* Fixed build, measured with WT_TEST_MEASURE=1: a one-tick change is off by
 * at most 8.3e-5 of itself (Q23.8 powers times the gain; the tread
 * bulk and liner, with the smallest changes, worst); limit 3x.  Other limits: 3x the measured error,
 * beside each check. */
#define CHG_REL 2.5e-4
#define NEAR_TOL(tol, want) (tol)
#endif

static void start(double t_k) { start_soaked(t_k, dx(160.0)); }

/* WT_TEST_MEASURE=1 prints each check's error and limit (core_test.h). */
#define check(line, got, want, tol) check_near("check", (line), (got), (want), (tol))

/* A quantity to an absolute limit (fixed build: tol; reference: rounding). */
#define assert_near(got, want, tol) check(__LINE__, (got), (want), NEAR_TOL(tol, want))
/* A one-tick temperature change, relative to the change itself. */
#define assert_change(got, want) check(__LINE__, (got), (want), CHG_REL * fabs(want) + 1e-15)
/* A node no flow reaches keeps its temperature exactly, in both builds. */
#define assert_same(got, want) check(__LINE__, (got), (want), 0.0)

/* [B] eqs 1, 2, 6: Q_in = eta * p * mu * A_pistons * r_disc * omega into the disc. */
static void test_brake_friction_power(void **state)
{
    (void)state;
    isolate(0);
    start(300.0);
    IN.omega_rad_s[WT_FL] = dx(100.0);
    IN.p_brake_bar[0] = dx(50.0);
    wt_model_step(&M, &IN);
    const double q = xd(P.eta_disc[0]) * 50.0 * xd(P.brake_torque_per_bar[0]) * 100.0;
    assert_near(wd(M.corner[WT_FL].loads.q_brake_w), q, 5e-3);  /* measured 1.5e-3 W */
    assert_change(node(WT_FL, WT_NODE_DISC) - 300.0, q * gd(P.gain_disc[0]));
    /* torque per bar is eq 2 of the car's front brake: mu * A * r * 1e5 */
    check(__LINE__, xd(P.brake_torque_per_bar[0]), 1e5 * 0.45 * 18.74e-4 * 0.134, 1e-5);  /* 11.30 N*m/bar */
    assert_same(node(WT_FR, WT_NODE_DISC), 300.0);  /* no omega: no heat */
}

/* [B] eq 7 with the k_conv lookup, bilinear in air speed and blanking. */
static void test_disc_convection_lookup(void **state)
{
    (void)state;
    isolate(WT_EFFECT(BLANKING_COOLING));
    for (int i = 0; i < WT_KCONV_NB * WT_KCONV_NV; i++) { P.g_conv_disc[i] = dx(1.0 + 0.5 * i); }
    start(300.0);
    set_node(WT_FL, WT_NODE_DISC, 500.0);
    const double v = 25.0;  /* 2.5 segments of 10 m/s */
    for (int c = 0; c < WT_CORNERS; c++) { IN.omega_rad_s[c] = dx(v / xd(P.r_tyre_m[0])); }
    IN.blanking_frac[WT_FL] = dx(0.375);  /* 1.5 segments of 25 % */
    wt_model_step(&M, &IN);
    /* g(b, v) = 1 + 0.5 * (b_idx * NV + v_idx) is linear in both: exact at any point */
    const double g = 1.0 + 0.5 * (1.5 * WT_KCONV_NV + 2.5);
    assert_change(node(WT_FL, WT_NODE_DISC) - 500.0, g * (300.0 - 500.0) * gd(P.gain_disc[0]));
    /* blanking_cooling off: the duct counts as open (row 0) */
    P.effects[0] = 0;
    set_node(WT_FL, WT_NODE_DISC, 500.0);
    wt_model_step(&M, &IN);
    const double g_open = 1.0 + 0.5 * 2.5;
    assert_change(node(WT_FL, WT_NODE_DISC) - 500.0, g_open * (300.0 - 500.0) * gd(P.gain_disc[0]));
}

/* [B] eq 8: sigma (T_rim^4 - T_disc^4) / k_geom, leaving the disc, reaching the rim. */
static void test_radiation(void **state)
{
    (void)state;
    isolate(WT_EFFECT(BRAKE_RADIATION));
    start(300.0);
    set_node(WT_RL, WT_NODE_DISC, 800.0);
    set_node(WT_RL, WT_NODE_RIM, 350.0);
    step_slow(WT_RL);
    const double p = xd(P.rad_disc_rim[1]) / 1099511627776.0 * (pow(350.0, 4) - pow(800.0, 4));
    assert_true(p < -500.0);  /* a hot disc loses a kilowatt or so */
    assert_change(node(WT_RL, WT_NODE_DISC) - 800.0, p * gd(P.gain_disc[1]));
    assert_change(node(WT_RL, WT_NODE_RIM) - 350.0, -p * SLOW * gd(P.gain_rim[0]));
}

/* [B] eq 9: k_cond (T_rim - T_disc). */
static void test_conduction(void **state)
{
    (void)state;
    isolate(WT_EFFECT(BRAKE_CONDUCTION));
    P.g_disc_rim[0] = base.g_disc_rim[0];
    start(300.0);
    set_node(WT_FR, WT_NODE_DISC, 600.0);
    step_slow(WT_FR);
    const double p = xd(P.g_disc_rim[0]) * (300.0 - 600.0);
    assert_change(node(WT_FR, WT_NODE_DISC) - 600.0, p * gd(P.gain_disc[0]));
    assert_change(node(WT_FR, WT_NODE_RIM) - 300.0, -p * SLOW * gd(P.gain_rim[0]));
}

/* rim <-> gas, h growing with speed; and the ideal gas law at constant volume. */
static void test_rim_to_gas_and_gas_law(void **state)
{
    (void)state;
    isolate(WT_EFFECT(RIM_TO_GAS));
    P.g_rim_gas0[0] = base.g_rim_gas0[0];
    P.g_rim_gas_per_v[0] = base.g_rim_gas_per_v[0];
    start(300.0);
    set_node(WT_RR, WT_NODE_RIM, 360.0);
    const double v = 30.0;
    for (int c = 0; c < WT_CORNERS; c++) { IN.omega_rad_s[c] = dx(v / xd(P.r_tyre_m[0])); }
    step_slow(WT_RR);
    const double g = xd(P.g_rim_gas0[0]) + xd(P.g_rim_gas_per_v[0]) * v;
    const double p = g * (360.0 - 300.0);
    assert_change(node(WT_RR, WT_NODE_GAS) - 300.0, p * SLOW * gd(P.gain_gas[0]));
    /* p_abs / T constant: started at 160 kPa gauge and 300 K */
    wt_corner_out_t o;
    wt_model_output(&M, WT_RR, &o);
    const double p_abs0 = 160.0 + xd(P.p_atm_kpa[0]);
    assert_near(xd(o.p_gauge_kpa), p_abs0 * node(WT_RR, WT_NODE_GAS) / 300.0 - xd(P.p_atm_kpa[0]), 3e-5);  /* 8.4e-6 kPa */
}

/* MODEL.md T2: a cavity that grows with pressure.  The start fixes
 * p_abs (1 + g(p_abs)/p_abs) / T with g(p) = c p (p - p_cold); hot, the
 * pressure solves p + g(p) = p_v, here by the quadratic formula. */
static void test_gas_law_with_cavity_growth(void **state)
{
    (void)state;
    isolate(0u);
    const double c = 1e-4;  /* per kPa: 1 %/bar */
    P.cavity_growth_per_kpa[0] = dr(c);
    start(300.0);
    set_node(WT_RR, WT_NODE_GAS, 360.0);
    wt_corner_out_t o;
    wt_model_output(&M, WT_RR, &o);
    const double p_atm = xd(P.p_atm_kpa[0]), p_cold = xd(P.p_nom_kpa[0]) + p_atm;
    const double p0 = 160.0 + p_atm;
    const double pv = (p0 + c * p0 * (p0 - p_cold)) * 360.0 / 300.0;
    const double b = 1.0 - c * p_cold;
    const double p = (-b + sqrt(b * b + 4.0 * c * pv)) / (2.0 * c);
    assert_true(pv - p > 0.5);  /* the growth is worth more than 5 mbar here */
    /* two fixed-point steps, not an exact solve: 0.1 mbar in both builds (0.02 measured) */
    check(__LINE__, xd(o.p_gauge_kpa), p - p_atm, 0.01);
}

/* [T] eqs 5-8: conduction surface-bulk-liner, convection liner-gas. */
static void test_tyre_layers(void **state)
{
    (void)state;
    isolate(0);
    P.g_bulk_surf[0] = base.g_bulk_surf[0];
    P.g_liner_bulk[0] = base.g_liner_bulk[0];
    P.g_liner_gas0[0] = base.g_liner_gas0[0];
    start(300.0);
    set_node(WT_FL, WT_NODE_SURF, 340.0);
    set_node(WT_FL, WT_NODE_BULK, 330.0);
    set_node(WT_FL, WT_NODE_LINER, 320.0);
    step_slow(WT_FL);
    const double p_bs = xd(P.g_bulk_surf[0]) * (330.0 - 340.0);
    const double p_lb = xd(P.g_liner_bulk[0]) * (320.0 - 330.0);
    const double p_gl = xd(P.g_liner_gas0[0]) * (300.0 - 320.0);
    assert_change(node(WT_FL, WT_NODE_SURF) - 340.0, p_bs * gd(P.gain_surf[0]));
    assert_change(node(WT_FL, WT_NODE_BULK) - 330.0, (p_lb - p_bs) * SLOW * gd(P.gain_bulk[0]));
    assert_change(node(WT_FL, WT_NODE_LINER) - 320.0, (p_gl - p_lb) * SLOW * gd(P.gain_liner[0]));
    assert_change(node(WT_FL, WT_NODE_GAS) - 300.0, -p_gl * SLOW * gd(P.gain_gas[0]));
}

/* road conduction over the patch and speed-dependent forced convection. */
static void test_road_and_air(void **state)
{
    (void)state;
    isolate(WT_EFFECT(ROAD_CONDUCTION));
    P.g_surf_air0[0] = base.g_surf_air0[0];
    P.g_surf_air_per_v[0] = base.g_surf_air_per_v[0];
    start(300.0);
    IN.t_track_k = dx(320.0);
    IN.t_air_k = dx(290.0);
    const double v = 40.0;
    for (int c = 0; c < WT_CORNERS; c++) { IN.omega_rad_s[c] = dx(v / xd(P.r_tyre_m[0])); }
    wt_model_step(&M, &IN);
    const double p = xd(P.g_road[0]) * 20.0
                     + (xd(P.g_surf_air0[0]) + xd(P.g_surf_air_per_v[0]) * v) * (290.0 - 300.0);
    assert_change(node(WT_RL, WT_NODE_SURF) - 300.0, p * gd(P.gain_surf[0]));
}

/* [T] FP = |Fx| |v_slide_long| + |Fy| v_slide_lat, tread share; Fz from load transfer. */
static void test_friction_power_and_loads(void **state)
{
    (void)state;
    isolate(WT_EFFECT(FRICTION_POWER));
    start(300.0);
    const double r = xd(P.r_tyre_m[0]);
    /* braking 30 bar at 30 m/s, FL wheel 5 % slower, 8 m/s^2 decel, 6 m/s^2 left */
    for (int c = 0; c < WT_CORNERS; c++) { IN.omega_rad_s[c] = dx(30.0 / r); }
    IN.omega_rad_s[WT_FL] = dx(28.5 / r);
    IN.p_brake_bar[0] = dx(30.0);
    IN.a_long_ms2 = dx(-8.0);
    IN.a_lat_ms2 = dx(6.0);
    wt_model_step(&M, &IN);
    const wt_corner_loads_t *ld = &M.corner[WT_FL].loads;
    const double fz = xd(P.fz_static_n[0]) + xd(P.fz_per_ax[0]) * 8.0 - xd(P.fz_per_ay[0]) * 6.0;
    assert_near(xd(ld->fz_n), fz, 2e-5);  /* exact; one Q16.16 LSB */
    const double fx = -30.0 * xd(P.brake_torque_per_bar[0]) * xd(P.inv_r_tyre_per_m[0]);
    assert_near(xd(ld->fx_n), fx, 2e-5);  /* 3.3e-8 N */
    const double fy = 6.0 * fz * xd(P.inv_g_s2_per_m[0]);
    assert_near(xd(ld->fy_n), fy, 2e-5);  /* 5.2e-6 N */
    const double v_lat = 30.0 * 6.0 * xd(P.alpha_per_ay[0]);
    const double fp = xd(P.fp_to_tyre[0]) * (fabs(fx) * 1.5 + fy * v_lat);
    assert_near(wd(ld->q_fp_w), fp, 6e-3);  /* 2.0e-3 W */
    assert_change(node(WT_FL, WT_NODE_SURF) - 300.0, wd(ld->q_fp_w) * gd(P.gain_surf[0]));
    /* the outer (right) front wheel carries more than the inner one */
    assert_true(xd(M.corner[WT_FR].loads.fz_n) > xd(ld->fz_n));
}

/* [T] SEL = c Fz v (1 + k_p (p_nom - p)), split between bulk and liner. */
static void test_strain_energy_loss(void **state)
{
    (void)state;
    isolate(WT_EFFECT(STRAIN_ENERGY_LOSS));
    start(300.0);
    const double v = 40.0;
    for (int c = 0; c < WT_CORNERS; c++) { IN.omega_rad_s[c] = dx(v / xd(P.r_tyre_m[0])); }
    step_slow(WT_RR);
    const wt_corner_loads_t *ld = &M.corner[WT_RR].loads;
    const double fz = xd(P.fz_static_n[1]);
    const double sel = rd(P.sel_coeff[1]) * fz * v;  /* at p = p_nom */
    assert_near(wd(ld->q_sel_w), sel, 5e-3);  /* 1.6e-3 W */
    assert_change(node(WT_RR, WT_NODE_BULK) - 300.0, sel * (1.0 - xd(P.sel_to_liner[0])) * SLOW * gd(P.gain_bulk[0]));
    assert_change(node(WT_RR, WT_NODE_LINER) - 300.0, sel * xd(P.sel_to_liner[0]) * SLOW * gd(P.gain_liner[0]));
}

/* [T] eq 13: exhaust gas heats the rear treads with the throttle. */
static void test_exhaust_heating(void **state)
{
    (void)state;
    isolate(WT_EFFECT(EXHAUST_HEATING));
    start(300.0);
    IN.throttle_frac = dx(0.5);
    wt_model_step(&M, &IN);
    const double p = xd(P.g_exh_full[1]) * 0.5 * (xd(P.t_exh_k[0]) - 300.0);
    assert_true(p > 1.0);
    assert_change(node(WT_RL, WT_NODE_SURF) - 300.0, p * gd(P.gain_surf[0]));
    assert_same(node(WT_FL, WT_NODE_SURF), 300.0);  /* fronts untouched */
}

/* [T] eqs 9-12: sidewall nodes between outside air and the gas; the beads
 * between the bulk and the rim (MODEL.md S1; test_core_sidewall.c has the rest). */
static void test_sidewall(void **state)
{
    (void)state;
    isolate(WT_EFFECT(SIDEWALL_HEATING));
    P.g_side_bead[0] = dx(3.0);   /* 0 by default */
    start(300.0);
    set_node(WT_FL, WT_NODE_SIDE_BULK, 330.0);
    step_slow(WT_FL);
    const double p_gas = xd(P.g_side_gas[0]) * (300.0 - 330.0);
    const double p_cond = xd(P.g_side_cond[0]) * (330.0 - 300.0);
    const double p_bead = xd(P.g_side_bead[0]) * (300.0 - 330.0);
    assert_change(node(WT_FL, WT_NODE_GAS) - 300.0, -p_gas * SLOW * gd(P.gain_gas[0]));
    assert_change(node(WT_FL, WT_NODE_RIM) - 300.0, -p_bead * SLOW * gd(P.gain_rim[0]));
    assert_change(node(WT_FL, WT_NODE_SIDE_SURF) - 300.0, p_cond * SLOW * gd(P.gain_side_surf[0]));
    assert_change(node(WT_FL, WT_NODE_SIDE_BULK) - 330.0,
                  (p_gas + p_bead - p_cond) * SLOW * gd(P.gain_side_bulk[0]));
}

/* tpms_lag: the reported gas temperature follows the gas with tau = C/G,
 * towards T_gas + s (T_rim - T_gas) with the body's mount on the rim (s =
 * g_tpms_rim / g_tpms; the rim held at the start here). */
static void test_tpms_lag(void **state)
{
    (void)state;
    isolate(WT_EFFECT(TPMS_LAG));
    P.g_tpms_rim[0] = dx(0.25 * xd(P.g_tpms[0]));  /* both builds: the schema's share is 0 */
    start(300.0);
    set_node(WT_FL, WT_NODE_GAS, 310.0);
    const double tau_s = 0.01 / (gd(P.gain_tpms[0]) * xd(P.g_tpms[0]));
    const int n = (int)lround(tau_s / (0.01 * SLOW));   /* slow ticks, one in SLOW steps */
    for (int i = 0; i < n * WT_SLOW_EVERY; i++) { wt_model_step(&M, &IN); }
    wt_corner_out_t o;
    wt_model_output(&M, WT_FL, &o);
    /* after one time constant, 1 - 1/e of the step (explicit Euler at the
     * slow step: (1 - SLOW dt/tau)^n) */
    const double share = xd(P.g_tpms_rim[0]) / xd(P.g_tpms[0]);
    const double want = 300.0 + (10.0 + share * (300.0 - 310.0)) * (1.0 - pow(1.0 - 0.01 * SLOW / tau_s, n));
    /* fixed 9.1e-6 K (each slow step takes SLOW ticks of a Q23.8 power's
     * rounding at once; 1.3e-6 K at one tick a step), reference 3e-13 K */
    check(__LINE__, xd(o.t_gas_k), want, 3e-5);
    assert_same(node(WT_FL, WT_NODE_GAS), 310.0);  /* an observer: gas untouched */
    assert_same(node(WT_FL, WT_NODE_RIM), 300.0);  /* ... and the rim */
}

/* Closed corner: internal links only, no sources, no losses: heat constant. */
static void test_energy_conservation(void **state)
{
    (void)state;
    isolate(WT_EFFECT(BRAKE_RADIATION) | WT_EFFECT(BRAKE_CONDUCTION) | WT_EFFECT(RIM_TO_GAS)
            | WT_EFFECT(SIDEWALL_HEATING));
    P.g_disc_rim[0] = base.g_disc_rim[0];
    P.g_rim_gas0[0] = base.g_rim_gas0[0];
    P.g_liner_gas0[0] = base.g_liner_gas0[0];
    P.g_liner_bulk[0] = base.g_liner_bulk[0];
    P.g_bulk_surf[0] = base.g_bulk_surf[0];
    start(300.0);
    set_node(WT_FL, WT_NODE_DISC, 700.0);
    set_node(WT_FL, WT_NODE_SURF, 350.0);
    set_node(WT_FL, WT_NODE_SIDE_SURF, 320.0);
    double heat0 = 0.0, heat1 = 0.0, c_sum = 0.0;
    const wt_gain_t gains[] = { P.gain_disc[0], P.gain_rim[0], P.gain_gas[0], P.gain_liner[0],
                                P.gain_bulk[0], P.gain_surf[0], P.gain_side_surf[0], P.gain_side_bulk[0] };
    for (int n = 0; n < 8; n++) { heat0 += node(WT_FL, n) * 0.01 / gd(gains[n]); c_sum += 0.01 / gd(gains[n]); }
    /* sidewall_heating runs the well's air (its inboard wall's outside), at the air's temperature here */
    const double well_j = 0.01 / gd(P.gain_well[0]) * node(WT_FL, WT_NODE_WELL_AIR);
    heat0 += well_j;
    for (int i = 0; i < 60000; i++) { wt_model_step(&M, &IN); }  /* ten minutes */
    check(__LINE__, node(WT_FL, WT_NODE_WELL_AIR) * 0.01 / gd(P.gain_well[0]), well_j, 0.0);
    heat1 += well_j;
    for (int n = 0; n < 8; n++) { heat1 += node(WT_FL, n) * 0.01 / gd(gains[n]); }
    assert_true(node(WT_FL, WT_NODE_DISC) < 600.0);  /* it did exchange heat */
    assert_true(node(WT_FL, WT_NODE_GAS) > 300.5);
#ifdef WT_REFERENCE_DOUBLE
    check(__LINE__, wt_model_corner_heat_j(&M, WT_FL), heat1, 1e-6);
    check(__LINE__, heat1, heat0, 3e-14 * heat0);  /* measured 7.8e-15 of it */
#else
    /* fixed: each flow is applied with both signs; only the Q48 rounding of
     * P * gain per node remains: far below 1 mK of mean temperature */
    check(__LINE__, heat1, heat0, 1e-9 * c_sum);  /* measured 0: the gains multiply exactly */
#endif
}

/* Disc with a constant heat input and convection only: T = T_air + Q / G. */
static void test_steady_state_disc(void **state)
{
    (void)state;
    isolate(0);
    const double g = 60.0;
    for (int i = 0; i < WT_KCONV_NB * WT_KCONV_NV; i++) { P.g_conv_disc[i] = dx(g); }
    start(300.0);
    const double omega = 20.0, p_bar = 2.5;  /* light drag: about 550 W */
    IN.omega_rad_s[WT_FL] = dx(omega);
    IN.p_brake_bar[0] = dx(p_bar);
    const double q = xd(P.eta_disc[0]) * p_bar * xd(P.brake_torque_per_bar[0]) * omega;
    for (int i = 0; i < 100 * 1200; i++) { wt_model_step(&M, &IN); }  /* 20 tau */
    /* the fixed build's fluxes round in Q7 (wt_num.h wt_flux): the state
     * settles where g dT rounds to the input, within 2^-8 W / g of it
     * (6.5e-5 K; measured 3.1e-5 K, 5e-7 K with the Q8 rounding before);
     * reference 1e-8 K */
    check(__LINE__, node(WT_FL, WT_NODE_DISC), 300.0 + q / g, 1.0 / 256.0 / g + 1e-6);
}

/* Tyre chain losing heat only at the surface, to air and road:
 * every node settles at (G_air T_air + G_road T_road) / (G_air + G_road). */
static void test_steady_state_tyre(void **state)
{
    (void)state;
    isolate(WT_EFFECT(ROAD_CONDUCTION));
    P.g_surf_air0[0] = base.g_surf_air0[0];
    P.g_liner_gas0[0] = base.g_liner_gas0[0];
    P.g_liner_bulk[0] = base.g_liner_bulk[0];
    P.g_bulk_surf[0] = base.g_bulk_surf[0];
    start(300.0);
    IN.t_air_k = dx(290.0);
    IN.t_track_k = dx(320.0);
    const double ga = xd(P.g_surf_air0[0]), gr = xd(P.g_road[0]);
    const double t_ss = (ga * 290.0 + gr * 320.0) / (ga + gr);
    for (int i = 0; i < 100 * 6000; i++) { wt_model_step(&M, &IN); }
    /* not quite settled after 6000 s (the residual, same in both builds, is most of the error) */
    check(__LINE__, node(WT_FL, WT_NODE_SURF), t_ss, 2e-3);  /* 6.7e-4 K */
    check(__LINE__, node(WT_FL, WT_NODE_LINER), t_ss, 6e-3);  /* 1.9e-3 K */
    check(__LINE__, node(WT_FL, WT_NODE_GAS), t_ss, 6.5e-3);  /* 2.1e-3 K */
}

/* Held, not wrapped: with the largest inputs the DBC allows and nothing to
 * cool it, the disc heats to the top of the model's state contract
 * [0, WT_T_STATE_MAX_K), where the caller holds it after every step (as the
 * app's bound_states does, tighter); it never once drops on the way, and at
 * the top the network's unsaturated fluxes and radiation stay the right sign
 * (tests/c/test_range_proof.c proves they fit). */
static void test_held_at_the_state_contract(void **state)
{
    (void)state;
    isolate(WT_EFFECT(BRAKE_RADIATION));
    start(300.0);
    for (int c = 0; c < WT_CORNERS; c++) { IN.omega_rad_s[c] = dx(400.0); }
    IN.p_brake_bar[0] = dx(250.0);
    IN.p_brake_bar[1] = dx(250.0);
    const wt_tk_t top = wt_tk_from_x(dx(WT_T_STATE_MAX_K - 1.0));
    double t_prev = node(WT_FL, WT_NODE_DISC), rim_prev = node(WT_FL, WT_NODE_RIM);
    int held = 0;
    for (int i = 0; i < 12000; i++) {
        wt_model_step(&M, &IN);
        for (int c = 0; c < WT_CORNERS; c++) {
            for (int n = 0; n < WT_NODES; n++) {
                if (M.corner[c].t_node[n] > top) { M.corner[c].t_node[n] = top; held = 1; }
            }
        }
        const double t = node(WT_FL, WT_NODE_DISC), rim = node(WT_FL, WT_NODE_RIM);
        if (t < t_prev || rim < rim_prev) { fail_msg("tick %d: disc %.3f -> %.3f K, rim %.3f -> %.3f K", i, t_prev, t, rim_prev, rim); }
        t_prev = t;
        rim_prev = rim;
    }
    assert_true(held);
    assert_true(t_prev > WT_T_STATE_MAX_K - 1.001 && t_prev <= WT_T_STATE_MAX_K - 1.0);
}

int main(void)
{
    load_base();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_brake_friction_power),
        cmocka_unit_test(test_disc_convection_lookup),
        cmocka_unit_test(test_radiation),
        cmocka_unit_test(test_conduction),
        cmocka_unit_test(test_rim_to_gas_and_gas_law),
        cmocka_unit_test(test_gas_law_with_cavity_growth),
        cmocka_unit_test(test_tyre_layers),
        cmocka_unit_test(test_road_and_air),
        cmocka_unit_test(test_friction_power_and_loads),
        cmocka_unit_test(test_strain_energy_loss),
        cmocka_unit_test(test_exhaust_heating),
        cmocka_unit_test(test_sidewall),
        cmocka_unit_test(test_tpms_lag),
        cmocka_unit_test(test_energy_conservation),
        cmocka_unit_test(test_steady_state_disc),
        cmocka_unit_test(test_steady_state_tyre),
        cmocka_unit_test(test_held_at_the_state_contract),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
