/*
 * test_core_estimator.c - every path of the kinematic and load estimator
 * (paper 000, Fig. 3) and every per-axle parameter, on a car whose front and
 * rear differ in each of them (an axle-index mistake changes a result):
 *   vehicle speed by driven axle (0 front, 1 rear, 2 both) and under braking,
 *   yaw rate from the IMU or the free axle, longitudinal acceleration from
 *   the IMU or the filtered derivative of the speed, lateral from the IMU or
 *   v * yaw; per-corner load transfer, aero downforce, drive force share,
 *   sliding speeds against each wheel's ground speed; SEL's pressure factor
 *   (its sign and its clamps); the k_conv table at and beyond its edges;
 *   brake torque, heat partition, radiation, conduction, exhaust per axle.
 *
 * Built twice (tests/c/tests.mk).  Expectations are computed here in double
 * from the parameters in use (after quantisation in the fixed build) and the
 * inputs; tolerances: reference to rounding, fixed to a few LSB of the
 * quantity's Q format, about 3x the measured worst case (below).
 */
#include "core_test.h"

#ifdef WT_REFERENCE_DOUBLE
#define TOL_MS   1e-9   /* speeds, m/s */
#define TOL_MS2  1e-9   /* accelerations, m/s^2 */
#define TOL_N    1e-9   /* forces, N */
#define TOL_W    1e-9   /* powers, W */
#define TOL_REL_K 1e-9  /* one-tick temperature changes, relative */
#else
/* Fixed build, worst errors measured (WT_TEST_MEASURE=1): speeds 7.1e-6 m/s,
 * accelerations 1.6e-4 m/s^2 (a_y = v * yaw), forces 5.1e-6 N, powers
 * 6.7e-3 W (q_fp), one-tick temperature changes 8.3e-5 of the change (the
 * k_conv lookup); limits about 3x. */
#define TOL_MS   2e-5
#define TOL_MS2  5e-4
#define TOL_N    2e-5
#define TOL_W    0.02
#define TOL_REL_K 2.5e-4
#endif

#define NKC (WT_KCONV_NB * WT_KCONV_NV)

/* Front and rear different in every per-axle field. */
static void asym(uint32_t effects, double driven)
{
    P = base;
    P.effects[0] = (wt_flags_t)effects;
    P.driven_axle[0] = (wt_flags_t)driven;
    P.fz_static_n[0] = dx(3600.0);       P.fz_static_n[1] = dx(2300.0);
    P.fz_per_ax[0] = dx(101.0);          P.fz_per_ax[1] = dx(93.0);
    P.fz_per_ay[0] = dx(180.0);          P.fz_per_ay[1] = dx(130.0);
    P.fz_aero_per_v2[0] = dx(0.22);      P.fz_aero_per_v2[1] = dx(0.33);
    P.fx_drive_per_ax[0] = dx(driven == 1.0 ? 0.0 : (driven == 2.0 ? 312.5 : 625.0));
    P.fx_drive_per_ax[1] = dx(driven == 0.0 ? 0.0 : (driven == 2.0 ? 287.5 : 575.0));
    P.brake_torque_per_bar[0] = dx(11.3); P.brake_torque_per_bar[1] = dx(7.4);
    P.eta_disc[0] = dx(0.92);            P.eta_disc[1] = dx(0.87);
    P.sel_coeff[0] = dr(0.0122);         P.sel_coeff[1] = dr(0.0104);
    P.g_exh_full[0] = dx(1.5);           P.g_exh_full[1] = dx(3.0);
    P.rad_disc_rim[0] = dx(150000.0);    P.rad_disc_rim[1] = dx(110000.0);
    P.g_disc_rim[0] = dx(1.6);           P.g_disc_rim[1] = dx(1.1);
    P.gain_disc[0] = dg(0.01 / 3570.0);  P.gain_disc[1] = dg(0.01 / 2160.0);
    for (int i = 0; i < NKC; i++) {
        P.g_conv_disc[i] = 0;
        P.g_conv_disc[NKC + i] = 0;
    }
}

/* Only the listed conductances: every other exchange off. */
static void no_exchange(void)
{
    for (int i = 0; i < 2 * NKC; i++) { P.g_conv_disc[i] = 0; }
    P.g_rim_air0[0] = 0; P.g_rim_air_per_v[0] = 0;
    P.g_surf_air0[0] = 0; P.g_surf_air_per_v[0] = 0;
    P.g_side_air0[0] = 0; P.g_side_air_per_v[0] = 0;
    P.g_liner_gas0[0] = 0; P.g_liner_gas_per_v[0] = 0;
    P.g_liner_bulk[0] = 0; P.g_bulk_surf[0] = 0;
    P.g_rim_gas0[0] = 0; P.g_rim_gas_per_v[0] = 0;
}

static void start(double t_k) { start_soaked(t_k, P.p_nom_kpa[0]); }

static void wheels(double fl, double fr, double rl, double rr)
{
    const double v[4] = { fl, fr, rl, rr };
    for (int c = 0; c < 4; c++) { IN.omega_rad_s[c] = dx(v[c] / xd(P.r_tyre_m[0])); }
}

/* The wheel speed the model sees: omega * r of the quantised omega. */
static double vw(int c) { return xd(IN.omega_rad_s[c]) * xd(P.r_tyre_m[0]); }

/* WT_TEST_MEASURE=1 prints every error against its limit (core_test.h). */
#define near(what, got, want, tol) check_near((what), __LINE__, (got), (want), (tol))

/* A one-tick temperature change against its expected value, relative to the change. */
static void near_change(const char *what, double got, double want)
{
    near(what, got, want, TOL_REL_K * fabs(want) + 1e-12);
}

/* IMU valid: accelerations and yaw are the IMU's; speed from the free axle. */
static void test_imu_path(void **state)
{
    (void)state;
    asym(0, 1.0);
    start(300.0);
    wheels(30.0, 30.0, 31.0, 31.6);  /* rear (driven) spinning faster */
    IN.a_long_ms2 = dx(3.0);
    IN.a_lat_ms2 = dx(-4.0);
    IN.yaw_rate_rad_s = dx(0.3);
    wt_model_step(&M, &IN);
    near("a_x", xd(M.a_x_ms2), 3.0, TOL_MS2);
    near("a_y", xd(M.a_y_ms2), -4.0, TOL_MS2);
    near("v_x (front, free axle)", xd(M.v_x_ms), 0.5 * (vw(0) + vw(1)), TOL_MS);
    /* the IMU's yaw, not the wheels' (the front wheels turn equally) */
    near("dv_side", xd(M.dv_side_ms), 0.3 * xd(P.half_track_m[0]), TOL_MS);
}

/* No IMU: yaw rate from the free axle's right-minus-left over the track,
 * a_y = v_x * yaw; the driven axle's speeds are not used. */
static void test_no_imu_yaw_from_free_axle(void **state)
{
    (void)state;
    const double drv[3] = { 0.0, 1.0, 2.0 };
    for (int k = 0; k < 3; k++) {
        asym(0, drv[k]);
        start(300.0);
        IN.imu_valid = 0;
        IN.a_long_ms2 = dx(9.0);  /* ignored without the IMU */
        IN.a_lat_ms2 = dx(9.0);
        IN.yaw_rate_rad_s = dx(9.0);
        wheels(20.0, 20.4, 21.0, 22.2);
        wt_model_step(&M, &IN);
        const int free_axle = (drv[k] == 0.0) ? 1 : 0;
        const double yaw = (vw(2 * free_axle + 1) - vw(2 * free_axle)) * xd(P.inv_track_per_m[0]);
        near("dv_side", xd(M.dv_side_ms), yaw * xd(P.half_track_m[0]), TOL_MS);
        near("a_y = v yaw", xd(M.a_y_ms2), xd(M.v_x_ms) * yaw, TOL_MS2);
        near("a_x first tick", xd(M.a_x_ms2), 0.0, TOL_MS2);  /* no previous speed yet */
    }
}

/* No IMU: a_x is dv/dt through the first-order filter a += alpha (dv/dt - a). */
static void test_no_imu_accel_filter(void **state)
{
    (void)state;
    asym(0, 1.0);
    start(300.0);
    IN.imu_valid = 0;
    const double alpha = xd(P.ax_filter_alpha[0]);
    assert_true(alpha > 0.01 && alpha < 0.5);
    double v = 20.0, a_prev = 0.0, v_prev = 0.0;
    const int n = 60;
    for (int i = 0; i < n; i++) {
        wheels(v, v, v, v);
        wt_model_step(&M, &IN);
        const double v_now = xd(M.v_x_ms);
        const double want = (i == 0) ? 0.0 : a_prev + alpha * ((v_now - v_prev) * 100.0 - a_prev);
        near("a_x one step", xd(M.a_x_ms2), want, TOL_MS2);
        a_prev = xd(M.a_x_ms2);
        v_prev = v_now;
        v += 0.05;  /* 5 m/s^2 */
    }
    /* closed form after n - 1 steps of the ramp */
    near("a_x ramp", a_prev, 5.0 * (1.0 - pow(1.0 - alpha, n - 1)), 3.0 * TOL_MS2);
    /* and down again: braking-free deceleration reads negative */
    for (int i = 0; i < 200; i++) {
        v -= 0.03;
        wheels(v, v, v, v);
        wt_model_step(&M, &IN);
    }
    near("a_x decel", xd(M.a_x_ms2), -3.0, 3.0 * TOL_MS2 + 1e-6);  /* 8 (1 - alpha)^200 is left */
}

/* The longitudinal acceleration the loads use is held within
 * WT_A_LONG_MAX_MS2 (3 g), from either source: a wheel-speed ramp of
 * 100 m/s^2 (a spinning, then locking, axle) reads the bound, exactly, every
 * tick it lasts, and so do the longitudinal transfer and the drive share;
 * an IMU value beyond it too.  Inside it nothing moves (the filter test
 * above, the bundled session bit-identical). */
static void test_accel_held(void **state)
{
    (void)state;
    const double a_max = xd(WT_A_LONG_MAX_MS2);
    assert_true(a_max > 25.0 && a_max < 35.0);  /* "3 g": wt_model.h */
    asym(0, 1.0);
    start(300.0);
    IN.imu_valid = 0;
    double v = 20.0;
    int held = 0;
    for (int i = 0; i < 100; i++) {
        wheels(v, v, v, v);
        wt_model_step(&M, &IN);
        assert_true(xd(M.a_x_ms2) <= a_max);
        if (M.a_x_ms2 == WT_A_LONG_MAX_MS2) { held++; }
        v += 1.0;
    }
    /* alpha (0.01 .. 0.5: the filter test) reaches 3 g of 100 m/s^2 within
     * 40 ticks and stays there */
    assert_true(held >= 60);
    assert_true(M.a_x_ms2 == WT_A_LONG_MAX_MS2);
    const double vx = xd(M.v_x_ms);
    near("Fz RL at the held a_x", xd(M.corner[WT_RL].loads.fz_n),
         xd(P.fz_static_n[1]) + xd(P.fz_per_ax[1]) * a_max + xd(P.fz_aero_per_v2[1]) * vx * vx, 1e-6 + 4.0 * TOL_N);
    near("Fx RL drive share at the held a_x", xd(M.corner[WT_RL].loads.fx_n), xd(P.fx_drive_per_ax[1]) * a_max,
         2.0 * TOL_N);
    held = 0;
    for (int i = 0; i < 100; i++) {
        v -= 1.0;
        wheels(v, v, v, v);
        wt_model_step(&M, &IN);
        assert_true(xd(M.a_x_ms2) >= -a_max);
        if (M.a_x_ms2 == wt_sub(WT_X_INT(0), WT_A_LONG_MAX_MS2)) { held++; }
    }
    assert_true(held >= 60);
    near("Fz FL at the held deceleration", xd(M.corner[WT_FL].loads.fz_n),
         xd(P.fz_static_n[0]) + xd(P.fz_per_ax[0]) * a_max + xd(P.fz_aero_per_v2[0]) * v * v, 1e-6 + 4.0 * TOL_N);
    /* the IMU's value: held the same way, inside the bound used as is */
    IN.imu_valid = 1;
    IN.a_lat_ms2 = dx(0.0);
    IN.yaw_rate_rad_s = dx(0.0);
    IN.a_long_ms2 = dx(45.0);
    wt_model_step(&M, &IN);
    assert_true(M.a_x_ms2 == WT_A_LONG_MAX_MS2);
    IN.a_long_ms2 = dx(-45.0);
    wt_model_step(&M, &IN);
    assert_true(M.a_x_ms2 == wt_sub(WT_X_INT(0), WT_A_LONG_MAX_MS2));
    IN.a_long_ms2 = dx(12.5);
    wt_model_step(&M, &IN);
    near("IMU a_x inside the bound", xd(M.a_x_ms2), 12.5, TOL_MS2);
}

/* Vehicle speed: the free axle's mean (rear driven: front; front driven:
 * rear); four driven: the slowest centre-line speed; braking: the fastest. */
static void test_speed_rules(void **state)
{
    (void)state;
    const double yaw = 0.2;
    /* slow: the wheel made the slowest (-1: none), so that each of the four
     * decides the four-wheel-drive minimum once */
    for (int drv = 0; drv <= 2; drv++) {
        for (int braking = 0; braking <= 1; braking++) for (int slow = -1; slow < 4; slow++) {
            double v[4] = { 30.0, 30.9, 31.4, 30.2 };
            if (slow >= 0) { v[slow] = 29.5; }
            asym(0, drv);
            start(300.0);
            IN.yaw_rate_rad_s = dx(yaw);
            wheels(v[0], v[1], v[2], v[3]);
            if (braking) { IN.p_brake_bar[1] = dx(2.5); }  /* rear alone, just above 2 bar */
            else { IN.p_brake_bar[0] = dx(2.0); }         /* at the threshold: not braking */
            wt_model_step(&M, &IN);
            const double ds = yaw * xd(P.half_track_m[0]);
            const double centre[4] = { vw(0) + ds, vw(1) - ds, vw(2) + ds, vw(3) - ds };
            double want;
            if (braking) {
                want = fmax(fmax(centre[0], centre[1]), fmax(centre[2], centre[3]));
            } else if (drv == 2) {
                want = fmin(fmin(centre[0], centre[1]), fmin(centre[2], centre[3]));
            } else {
                const int fa = (drv == 0) ? 1 : 0;
                want = 0.5 * (vw(2 * fa) + vw(2 * fa + 1));
            }
            if (!(fabs(xd(M.v_x_ms) - want) <= TOL_MS)) {
                fail_msg("driven %d braking %d slow %d: v_x %.6f, want %.6f", drv, braking, slow, xd(M.v_x_ms), want);
            }
        }
    }
}

/* Fz per corner: static + longitudinal transfer (rear gains when
 * accelerating) + lateral (right gains in a left turn) + downforce (v^2). */
static void test_loads_per_corner(void **state)
{
    (void)state;
    asym(0, 1.0);
    start(300.0);
    const double v = 50.0, ax = 4.0, ay = 6.0;
    wheels(v, v, v, v);
    IN.a_long_ms2 = dx(ax);
    IN.a_lat_ms2 = dx(ay);
    wt_model_step(&M, &IN);
    const double vx = xd(M.v_x_ms);
    const double sgn_x[4] = { -1, -1, 1, 1 }, sgn_y[4] = { -1, 1, -1, 1 };
    for (int c = 0; c < 4; c++) {
        const int a = c / 2;
        const double body = xd(P.fz_static_n[a]) + sgn_x[c] * xd(P.fz_per_ax[a]) * ax
                            + sgn_y[c] * xd(P.fz_per_ay[a]) * ay;
        const double fz = body + xd(P.fz_aero_per_v2[a]) * vx * vx;
        near("Fz", xd(M.corner[c].loads.fz_n), fz, TOL_N);
        /* Fy from the body load (no aero): a_y / g * Fz */
        near("Fy", xd(M.corner[c].loads.fy_n), ay * xd(P.inv_g_s2_per_m[0]) * body, TOL_N);
    }
    /* downforce at 50 m/s is hundreds of newtons, and more at the rear */
    assert_true(xd(M.corner[WT_RL].loads.fz_n) - (xd(P.fz_static_n[1]) + 4.0 * xd(P.fz_per_ax[1]) - 6.0 * xd(P.fz_per_ay[1])) > 800.0);
    /* a lateral load transfer beyond the static load: the inner wheel's body
     * load stops at zero, the downforce still pushes; the estimator holds
     * a_y within 3 g (29.42 m/s^2), so 40 m/s^2 loads the outer wheel as 3 g */
    IN.a_lat_ms2 = dx(40.0);
    IN.a_long_ms2 = 0;
    wt_model_step(&M, &IN);
    near("a_y held at 3 g", xd(M.a_y_ms2), 29.42, 1e-4);
    near("Fz inner, unloaded", xd(M.corner[WT_FL].loads.fz_n), xd(P.fz_aero_per_v2[0]) * vx * vx, TOL_N);
    near("Fy inner, unloaded", xd(M.corner[WT_FL].loads.fy_n), 0.0, TOL_N);
    near("Fz outer", xd(M.corner[WT_RR].loads.fz_n),
         xd(P.fz_static_n[1]) + xd(M.a_y_ms2) * xd(P.fz_per_ay[1]) + xd(P.fz_aero_per_v2[1]) * vx * vx, TOL_N);
    IN.a_lat_ms2 = dx(-40.0);
    wt_model_step(&M, &IN);
    near("a_y held at -3 g", xd(M.a_y_ms2), -29.42, 1e-4);
}

/* Fx: minus brake torque over the radius, plus the drive share when accelerating. */
static void test_drive_and_brake_force(void **state)
{
    (void)state;
    for (int drv = 0; drv <= 2; drv++) {
        asym(0, drv);
        start(300.0);
        wheels(25.0, 25.0, 25.0, 25.0);
        IN.a_long_ms2 = dx(3.0);
        IN.p_brake_bar[0] = dx(10.0);
        IN.p_brake_bar[1] = dx(0.0);
        wt_model_step(&M, &IN);
        for (int c = 0; c < 4; c++) {
            const int a = c / 2;
            const double brake = -xd(IN.p_brake_bar[a]) * xd(P.brake_torque_per_bar[a]) * xd(P.inv_r_tyre_per_m[0]);
            near("Fx accelerating", xd(M.corner[c].loads.fx_n), brake + xd(P.fx_drive_per_ax[a]) * 3.0, TOL_N);
        }
        assert_true(xd(M.corner[drv == 0 ? WT_RL : WT_FL].loads.fx_n) <= 0.0 || drv == 2);
        IN.a_long_ms2 = dx(0.25);  /* any acceleration above zero drives */
        wt_model_step(&M, &IN);
        near("Fx drive at 0.25 m/s^2", xd(M.corner[drv == 0 ? WT_FL : WT_RR].loads.fx_n),
             -xd(IN.p_brake_bar[drv == 0 ? 0 : 1]) * xd(P.brake_torque_per_bar[drv == 0 ? 0 : 1]) * xd(P.inv_r_tyre_per_m[0])
             + xd(P.fx_drive_per_ax[drv == 0 ? 0 : 1]) * 0.25, TOL_N);
        assert_true(P.fx_drive_per_ax[drv == 0 ? 0 : 1] > 0);
        IN.a_long_ms2 = dx(-3.0);  /* decelerating: no drive force */
        wt_model_step(&M, &IN);
        for (int c = 0; c < 4; c++) {
            const int a = c / 2;
            const double brake = -xd(IN.p_brake_bar[a]) * xd(P.brake_torque_per_bar[a]) * xd(P.inv_r_tyre_per_m[0]);
            near("Fx decelerating", xd(M.corner[c].loads.fx_n), brake, TOL_N);
        }
    }
}

/* Sliding: longitudinal against this wheel's ground speed (v_x -+ yaw * t/2),
 * lateral v_air * |a_y| * alpha_per_ay; FP from both with the tread's share. */
static void test_sliding_and_friction_power(void **state)
{
    (void)state;
    asym(WT_EFFECT(FRICTION_POWER), 1.0);
    start(300.0);
    const double yaw = 0.4;
    wheels(27.0, 28.6, 27.9, 28.4);
    IN.yaw_rate_rad_s = dx(yaw);
    IN.a_lat_ms2 = dx(-7.0);
    IN.a_long_ms2 = dx(-6.0);
    IN.p_brake_bar[0] = dx(20.0);
    IN.p_brake_bar[1] = dx(14.0);
    wt_model_step(&M, &IN);
    const double vx = xd(M.v_x_ms), ds = yaw * xd(P.half_track_m[0]);
    const double ground[4] = { vx - ds, vx + ds, vx - ds, vx + ds };
    const double v_lat = vx * 7.0 * xd(P.alpha_per_ay[0]);
    for (int c = 0; c < 4; c++) {
        const wt_corner_loads_t *ld = &M.corner[c].loads;
        near("v_slide_long", xd(ld->v_slide_long_ms), vw(c) - ground[c], TOL_MS);
        near("v_slide_lat", xd(ld->v_slide_lat_ms), v_lat, TOL_MS);
        const double fp = xd(P.fp_to_tyre[0]) * (fabs(xd(ld->fx_n)) * fabs(vw(c) - ground[c])
                                                 + fabs(xd(ld->fy_n)) * v_lat);
        near("q_fp", wd(ld->q_fp_w), fp, TOL_W);
    }
    /* friction_power off: no tread heat */
    P.effects[0] = 0;
    wt_model_step(&M, &IN);
    assert_true(M.corner[WT_FL].loads.q_fp_w == 0);
}

/* SEL = c_axle Fz v * clamp(1 + k (p_nom - p), 0.5, 2): more below nominal
 * pressure, less above, per axle coefficient. */
static void test_sel_pressure_factor(void **state)
{
    (void)state;
    asym(WT_EFFECT(STRAIN_ENERGY_LOSS), 1.0);
    P.sel_p_sens_per_kpa[0] = dx(0.02);
    const double p_nom = xd(P.p_nom_kpa[0]);
    const double p_start[4] = { p_nom - 20.0, p_nom + 20.0, p_nom - 80.0, p_nom + 40.0 };
    wt_model_init(&M, &P);
    for (int c = 0; c < 4; c++) { wt_model_start_corner(&M, c, dx(300.0), dx(p_start[c]), dx(300.0)); }
    memset(&IN, 0, sizeof IN);
    IN.imu_valid = 1;
    IN.t_air_k = dx(300.0);
    IN.t_track_k = dx(300.0);
    const double v = 40.0;
    wheels(v, v, v, v);
    for (int i = 0; i < WT_SLOW_EVERY; i++) { wt_model_step(&M, &IN); }  /* every corner's slow tick */
    const double vx = xd(M.v_x_ms);
    const double k = xd(P.sel_p_sens_per_kpa[0]);
    for (int c = 0; c < 4; c++) {
        const int a = c / 2;
        const double factor = fmin(fmax(1.0 + k * (p_nom - p_start[c]), 0.5), 2.0);
        const double sel = rd(P.sel_coeff[a]) * xd(M.corner[c].loads.fz_n) * vx * factor;
        near("q_sel", wd(M.corner[c].loads.q_sel_w), sel, TOL_W);
    }
    /* the sign: FL (below nominal) 1.4x, FR (above) 0.6x, same axle and load */
    const double ratio = wd(M.corner[WT_FL].loads.q_sel_w) / wd(M.corner[WT_FR].loads.q_sel_w);
    near("SEL ratio below/above", ratio, 1.4 / 0.6, 1.5e-3);  /* measured 4.8e-4 */
    /* the clamps: RL at 2x, RR at 0.5x */
    const double rl = rd(P.sel_coeff[1]) * xd(M.corner[WT_RL].loads.fz_n) * vx;
    near("SEL clamp 2", wd(M.corner[WT_RL].loads.q_sel_w) / rl, 2.0, 1e-3);
    const double rr = rd(P.sel_coeff[1]) * xd(M.corner[WT_RR].loads.fz_n) * vx;
    near("SEL clamp 0.5", wd(M.corner[WT_RR].loads.q_sel_w) / rr, 0.5, 1e-3);
    /* the effect off: none */
    P.effects[0] = 0;
    wt_model_step(&M, &IN);
    assert_true(M.corner[WT_FL].loads.q_sel_w == 0);
}

/* MODEL.md T3, sel_force: SEL + c_F Fz |v| ((Fx/Fz)^2 + (Fy/Fz)^2), each ratio
 * held within 2; braking and cornering at once, the inner rear wheel over its limit. */
#ifdef WT_REFERENCE_DOUBLE
#define TOL_SEL_F_W 1e-9
#else
#define TOL_SEL_F_W 0.1  /* the force ratios in Q16.16; measured 0.028 W on 1.2-4 kW */
#endif
static void test_sel_force(void **state)
{
    (void)state;
    asym(WT_EFFECT(STRAIN_ENERGY_LOSS) | WT_EFFECT(SEL_FORCE), 1.0);
    P.sel_mu2_coeff[0] = dr(0.025);
    wt_model_init(&M, &P);
    start(300.0);
    memset(&IN, 0, sizeof IN);
    IN.imu_valid = 1;
    IN.t_air_k = dx(300.0);
    IN.t_track_k = dx(300.0);
    IN.a_long_ms2 = dx(-8.0);
    IN.a_lat_ms2 = dx(6.0);
    IN.p_brake_bar[0] = dx(30.0);
    IN.p_brake_bar[1] = dx(150.0);  /* rear |Fx| / Fz above 2 */
    wheels(30.0, 30.0, 30.0, 30.0);
    for (int i = 0; i < WT_SLOW_EVERY; i++) { wt_model_step(&M, &IN); }  /* every corner's slow tick */
    const double vx = xd(M.v_x_ms), c_f = rd(P.sel_mu2_coeff[0]);
    int clamped = 0;  /* bit per corner */
    for (int c = 0; c < 4; c++) {
        const wt_corner_loads_t *ld = &M.corner[c].loads;
        const double fz = xd(ld->fz_n);
        const double mu_x = fmin(fmax(xd(ld->fx_n) / fz, -2.0), 2.0), mu_y = fmin(fmax(xd(ld->fy_n) / fz, -2.0), 2.0);
        clamped |= (fabs(xd(ld->fx_n) / fz) > 2.0) << c;
        const double sel = rd(P.sel_coeff[c / 2]) * fz * vx + c_f * fz * vx * (mu_x * mu_x + mu_y * mu_y);
        near("q_sel with sel_force", wd(ld->q_sel_w), sel, TOL_SEL_F_W);
    }
    assert_int_equal(clamped, 1 << WT_RL);  /* the unloaded inner rear wheel only */
    /* the front: by hand, mu^2 = (Fx^2 + Fy^2) / Fz^2 from the estimator's forces */
    const wt_corner_loads_t *fl = &M.corner[WT_FL].loads;
    const double f_t2 = xd(fl->fx_n) * xd(fl->fx_n) + xd(fl->fy_n) * xd(fl->fy_n);
    const double extra = wd(fl->q_sel_w) - rd(P.sel_coeff[0]) * xd(fl->fz_n) * vx;
    near("sel_force front, c_F |v| F_t^2 / Fz", extra, c_f * vx * f_t2 / xd(fl->fz_n), TOL_SEL_F_W);
    assert_true(extra > 100.0);
    /* the effect off: the rolling loss alone */
    P.effects[0] = WT_EFFECT(STRAIN_ENERGY_LOSS);
    wt_model_step(&M, &IN);
    near("sel_force off", wd(M.corner[WT_FL].loads.q_sel_w), rd(P.sel_coeff[0]) * xd(M.corner[WT_FL].loads.fz_n) * vx,
         TOL_SEL_F_W);
}

/* k_conv: bilinear in air speed (0..70 m/s) and blanking (0..100 %), clamped
 * at both edges; air speed itself clamped to WT_V_AIR_MAX_MS.  A table that
 * is not linear (so that a segment or fraction mistake shows), per axle. */
static double kc(int axle, int b, int v) { return (axle ? 3.0 : 1.0) + 0.05 * v * v + (axle ? 0.9 : 0.4) * b * b + 0.1 * b * v; }

static double bilinear(int axle, double v_ms, double blank)
{
    double pv = fmin(fmax(v_ms / 10.0, 0.0), 7.0), pb = fmin(fmax(blank * 4.0, 0.0), 4.0);
    int iv = (int)pv, ib = (int)pb;
    if (iv > 6) { iv = 6; }
    if (ib > 3) { ib = 3; }
    const double fv = pv - iv, fb = pb - ib;
    const double g0 = xd(P.g_conv_disc[axle * NKC + ib * 8 + iv]) * (1 - fv) + xd(P.g_conv_disc[axle * NKC + ib * 8 + iv + 1]) * fv;
    const double g1 = xd(P.g_conv_disc[axle * NKC + (ib + 1) * 8 + iv]) * (1 - fv) + xd(P.g_conv_disc[axle * NKC + (ib + 1) * 8 + iv + 1]) * fv;
    return g0 * (1 - fb) + g1 * fb;
}

static void test_kconv_table_edges(void **state)
{
    (void)state;
    const double speeds[] = { 0.0, 3.0, 25.0, 38.0, 65.0, 70.0, 90.0, 135.0 };
    const double blank[4] = { 0.0, 0.6, 1.0, 1.3 };
    for (size_t s = 0; s < sizeof speeds / sizeof speeds[0]; s++) {
        asym(WT_EFFECT(BLANKING_COOLING), 1.0);
        no_exchange();
        for (int a = 0; a < 2; a++) {
            for (int b = 0; b < 5; b++) {
                for (int v = 0; v < 8; v++) { P.g_conv_disc[a * NKC + b * 8 + v] = dx(kc(a, b, v)); }
            }
        }
        start(300.0);
        for (int c = 0; c < 4; c++) { set_node(c, WT_NODE_DISC, 600.0); IN.blanking_frac[c] = dx(blank[c]); }
        wheels(speeds[s], speeds[s], speeds[s], speeds[s]);
        wt_model_step(&M, &IN);
        /* beyond the table, air speed counts at 70 m/s; beyond WT_V_AIR_MAX_MS, there */
        const double v_air = fmin(fabs(xd(M.v_x_ms)), WT_V_AIR_MAX_MS);
        for (int c = 0; c < 4; c++) {
            const int a = c / 2;
            const double g = bilinear(a, v_air, fmin(fmax(blank[c], 0.0), 1.0));
            const double want = g * (300.0 - 600.0) * gd(P.gain_disc[a]);
            if (getenv("WT_TEST_MEASURE") != NULL) {
                fprintf(stderr, "measure kconv rel %.3g of %.3g\n", fabs((node(c, WT_NODE_DISC) - 600.0) - want) / fabs(want), TOL_REL_K);
            }
            if (!(fabs((node(c, WT_NODE_DISC) - 600.0) - want) <= TOL_REL_K * fabs(want))) {
                fail_msg("v %.0f m/s corner %d blanking %.2f: dT %.9g, want %.9g (g %.4f)",
                         speeds[s], c, blank[c], node(c, WT_NODE_DISC) - 600.0, want, g);
            }
        }
    }
    /* blanking_cooling off: every duct counts as open, whatever the input */
    asym(0, 1.0);
    no_exchange();
    for (int i = 0; i < 2 * NKC; i++) { P.g_conv_disc[i] = dx(kc(i / NKC, (i % NKC) / 8, i % 8)); }
    start(300.0);
    set_node(WT_RR, WT_NODE_DISC, 600.0);
    IN.blanking_frac[WT_RR] = dx(1.0);
    wheels(45.0, 45.0, 45.0, 45.0);
    wt_model_step(&M, &IN);
    near_change("open duct", node(WT_RR, WT_NODE_DISC) - 600.0,
                bilinear(1, xd(M.v_x_ms), 0.0) * -300.0 * gd(P.gain_disc[1]));
}

/* Brake heat, radiation, conduction and exhaust, each with its own axle's
 * parameters: every corner from the same state, expected per corner. */
static void test_brake_and_exhaust_per_axle(void **state)
{
    (void)state;
    asym(WT_EFFECT(BRAKE_RADIATION) | WT_EFFECT(BRAKE_CONDUCTION) | WT_EFFECT(EXHAUST_HEATING), 1.0);
    no_exchange();
    const double omega = 60.0;
    for (int c = 0; c < 4; c++) {
        /* each corner on its own slow tick, where its rim takes SLOW ticks of the disc's exchange */
        start(300.0);
        for (int k = 0; k < 4; k++) {
            set_node(k, WT_NODE_DISC, 700.0);
            set_node(k, WT_NODE_RIM, 350.0);
            set_node(k, WT_NODE_SURF, 320.0);
        }
        for (int k = 0; k < 4; k++) { IN.omega_rad_s[k] = dx(omega); }
        IN.p_brake_bar[0] = dx(20.0);
        IN.p_brake_bar[1] = dx(12.0);
        IN.throttle_frac = dx(0.75);
        step_slow(c);
        const int a = c / 2;
        const double q = xd(P.eta_disc[a]) * xd(IN.p_brake_bar[a]) * xd(P.brake_torque_per_bar[a]) * omega;
        near("q_brake", wd(M.corner[c].loads.q_brake_w), q, TOL_W);
        const double rad = xd(P.rad_disc_rim[a]) / 1099511627776.0 * (pow(350.0, 4) - pow(700.0, 4));
        const double cond = xd(P.g_disc_rim[a]) * (350.0 - 700.0);
        near_change("disc", node(c, WT_NODE_DISC) - 700.0, (q + rad + cond) * gd(P.gain_disc[a]));
        near_change("rim", node(c, WT_NODE_RIM) - 350.0, -(rad + cond) * SLOW * gd(P.gain_rim[0]));
        const double exh = xd(P.g_exh_full[a]) * 0.75 * (xd(P.t_exh_k[0]) - 320.0);
        near_change("surface (exhaust)", node(c, WT_NODE_SURF) - 320.0, exh * gd(P.gain_surf[0]));
    }
}

/* A corner starts soaked, with no loads; its outputs are its nodes (the gas
 * as the TPMS reads it with tpms_lag) and the gas law's pressure. */
/* A started corner is soaked: the brake's nodes (disc, its surface layer and
 * sensor junction, hub, pads) and the wheel well's air at the air, every other node at the gas, whatever the
 * corner held before. */
static void test_start_soaks_every_node(void **state)
{
    (void)state;
    asym(0, 1.0);
    start(300.0);
    for (int n = 0; n < WT_NODES; n++) { set_node(WT_RR, n, 500.0); }
    wt_model_start_corner(&M, WT_RR, dx(310.0), P.p_nom_kpa[0], dx(290.0));
    for (int n = 0; n < WT_NODES; n++) {
        const int brake = (n == WT_NODE_DISC) || (n == WT_NODE_DISC_SURF) || (n == WT_NODE_DISC_SENSOR)
                          || (n == WT_NODE_HUB) || (n == WT_NODE_PAD)
                          || (n == WT_NODE_WELL_AIR);
        near("start node", node(WT_RR, n), brake ? 290.0 : 310.0, 1e-6);
    }
}

static void test_start_and_outputs(void **state)
{
    (void)state;
    asym(0, 1.0);
    wt_model_init(&M, &P);
    memset(&M.corner[WT_RL].loads, 0x5A, sizeof M.corner[WT_RL].loads);
    wt_model_start_corner(&M, WT_RL, dx(295.0), dx(150.0), dx(290.0));
    const wt_corner_loads_t *ld = &M.corner[WT_RL].loads;
    assert_true(ld->fz_n == 0 && ld->fx_n == 0 && ld->fy_n == 0 && ld->v_wheel_ms == 0 && ld->v_slide_long_ms == 0
                && ld->v_slide_lat_ms == 0 && ld->q_brake_w == 0 && ld->q_fp_w == 0 && ld->q_sel_w == 0);
    assert_true(M.corner[WT_RL].started && !M.corner[WT_FL].started);
    const double t_k[WT_NODES] = { 610.0, 350.0, 305.0, 320.0, 330.0, 340.0, 315.0, 318.0, 301.0 };
    for (int n = 0; n < WT_NODES; n++) { set_node(WT_RL, n, t_k[n]); }
    wt_corner_out_t o;
    for (int lag = 0; lag <= 1; lag++) {
        P.effects[0] = lag ? WT_EFFECT(TPMS_LAG) : 0;
        wt_model_output(&M, WT_RL, &o);
        near("t_liner", xd(o.t_liner_k), 320.0, 2e-5);
        near("t_disc", xd(o.t_disc_k), 610.0, 2e-5);
        near("t_rim", xd(o.t_rim_k), 350.0, 2e-5);
        near("t_bulk", xd(o.t_bulk_k), 330.0, 2e-5);
        near("t_surf", xd(o.t_surf_k), 340.0, 2e-5);
        near("t_gas", xd(o.t_gas_k), lag ? 301.0 : 305.0, 2e-5);
        const double p_atm = xd(P.p_atm_kpa[0]);
        near("p_gauge", xd(o.p_gauge_kpa), (150.0 + p_atm) * 305.0 / 295.0 - p_atm, 1e-3);
    }
}

/* Raw CAN values to model units and back, in both builds (the reference
 * build's conversion is what the host's replay through hostlib uses). */
static void test_raw_conversions(void **state)
{
    (void)state;
    near("from_raw", xd(wt_x_from_raw(1234, 1, 10, -400)), 83.4, 2e-5);
    near("from_raw neg", xd(wt_x_from_raw(-1234, 3, 20, 7)), (-1234.0 * 3.0 + 7.0) / 20.0, 2e-5);
    assert_int_equal(wt_x_to_raw(dx(83.4), 1, 10, -400), 1234);
    assert_int_equal(wt_x_to_raw(dx(83.4), 3, 20, 7), 554);    /* (1668 - 7) / 3 = 553.67 */
    assert_int_equal(wt_x_to_raw(dx(-0.24), 1, 10, 0), -2);    /* to nearest, both signs */
    assert_int_equal(wt_x_to_raw(dx(-0.26), 1, 10, 0), -3);
    assert_int_equal(wt_x_to_raw(dx(0.26), 1, 10, 0), 3);
    assert_int_equal(wt_x_to_raw(dx(30000.0), 1, 1000000, 0), INT32_MAX);
    assert_int_equal(wt_x_to_raw(dx(-30000.0), 1, 1000000, 0), INT32_MIN);
    assert_int_equal(wt_x_to_raw(dx(0.0), 1, 1, -100000), 100000);
}

int main(void)
{
    load_base();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_imu_path),
        cmocka_unit_test(test_no_imu_yaw_from_free_axle),
        cmocka_unit_test(test_no_imu_accel_filter),
        cmocka_unit_test(test_accel_held),
        cmocka_unit_test(test_speed_rules),
        cmocka_unit_test(test_loads_per_corner),
        cmocka_unit_test(test_drive_and_brake_force),
        cmocka_unit_test(test_sliding_and_friction_power),
        cmocka_unit_test(test_sel_pressure_factor),
        cmocka_unit_test(test_sel_force),
        cmocka_unit_test(test_kconv_table_edges),
        cmocka_unit_test(test_brake_and_exhaust_per_axle),
        cmocka_unit_test(test_start_soaks_every_node),
        cmocka_unit_test(test_start_and_outputs),
        cmocka_unit_test(test_raw_conversions),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
