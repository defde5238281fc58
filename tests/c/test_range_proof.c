/*
 * The range proof of the fixed build's heat-flow network (wt_num.h: wt_flux,
 * wt_radiation_fit, wt_integrate and the *_fit operations, none of which
 * saturates).
 *
 * Each test takes the worst case of the operands one kind of operation is
 * given in firmware/core/wt_model.c, from what bounds them and from nothing
 * else -- the DBC clamps (wt_can_scale.h), WT_G_MAX_W_K, the state bounds the
 * app holds (WT_APP_T_*_CK, applied after every step) inside the model's
 * contract WT_T_STATE_MAX_K, and the parameter table the firmware links --
 * and shows that the result fits its type, with the margin printed.  A change
 * to the DBC, the bounds or the parameters that breaks an assumption fails
 * here, naming it, before anything can wrap.
 *
 * What is not proven here keeps its saturation: in the load estimator the
 * derivative and filter of the speed before the acceleration's hold
 * (estimate_vehicle), v_x^2, Fy = a_y / g Fz_body (3 g x the largest
 * corner load, past Q16.16), |Fx| |v_slide_long| (the DBC's wheel speeds
 * allow slip speeds past 2^23 W at the largest force) and the friction
 * power's sum, the rolling loss (q_sel), the contact patch's terms; and each
 * node's sum of heat flows (saturated once, in wt_integrate).  The speeds
 * (test_speed_chain_fits), the lateral terms (test_lateral_chain_fits), the
 * loads, the forces Fx and the lateral friction power (test_long_chain_fits)
 * are proven.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <stdint.h>
#include <stdio.h>
#include <cmocka.h>

#include "wt_app.h"
#include "wt_can_scale.h"
#include "wt_model.h"
#include "wt_params.h"
#include "wt_port.h"

wt_port_rc_t wt_port_send(wt_port_t *port, uint32_t id, const uint8_t *data, uint8_t len)
{
    (void)port; (void)id; (void)data; (void)len;
    return WT_PORT_OK;
}

static const wt_params_t *P = &wt_params_default;

#define Q16 65536.0
#define INT32_LIMIT 2147483648.0     /* |result| < 2^31 */
#define W_LIMIT (INT32_LIMIT / 256.0)  /* Q23.8: |P| < 2^23 W */

static double x(wt_x_t v) { return (double)v / Q16; }

/* A signal's physical range, through the firmware's own conversion. */
typedef struct { double lo, hi; } range_t;
#define SIG_RANGE(NAME) sig_range(WT_CAN_##NAME##_RAW_MIN, WT_CAN_##NAME##_RAW_MAX, WT_CAN_##NAME##_NUM, \
                                  WT_CAN_##NAME##_DEN, WT_CAN_##NAME##_OFF)
static range_t sig_range(int32_t raw_min, int32_t raw_max, int32_t num, int32_t den, int32_t off)
{
    const double a = x(wt_x_from_raw(raw_min, num, den, off)), b = x(wt_x_from_raw(raw_max, num, den, off));
    range_t r = { a < b ? a : b, a < b ? b : a };
    return r;
}

static double ck_to_k(int32_t ck) { return ((double)ck + 27315.0) / 100.0; }

/* Every temperature a flux or radiation term sees, K: the states (held by the
 * app), the air and track (DBC), the exhaust and the cold fallback (params),
 * the start states (TPMS gas temperature of the DBC, or the fallback). */
static range_t temperatures(void)
{
    range_t t = { ck_to_k(WT_APP_T_MIN_CK), ck_to_k(WT_APP_T_DISC_MAX_CK) };
    const range_t ins[] = { SIG_RANGE(TAIR), SIG_RANGE(TTRACK), SIG_RANGE(TTYREGASFL),
                            { ck_to_k(WT_APP_T_TYRE_MAX_CK), ck_to_k(WT_APP_T_TYRE_MAX_CK) },
                            { x(P->t_exh_k[0]), x(P->t_exh_k[0]) }, { x(P->t_cold_k[0]), x(P->t_cold_k[0]) } };
    for (size_t i = 0; i < sizeof ins / sizeof ins[0]; i++) {
        if (ins[i].lo < t.lo) { t.lo = ins[i].lo; }
        if (ins[i].hi > t.hi) { t.hi = ins[i].hi; }
    }
    return t;
}

static void fits(const char *what, double worst, double limit)
{
    printf("  %-58s worst %14.1f of %14.1f (%5.1f %%)\n", what, worst, limit, 100.0 * worst / limit);
    if (!(worst < limit)) { fail_msg("%s: worst case %g does not fit below %g", what, worst, limit); }
}

/* The state range lies inside the model's contract [0, WT_T_STATE_MAX_K) and
 * every input temperature inside the state range's span. */
static void test_temperatures_inside_the_contract(void **state)
{
    (void)state;
    const range_t t = temperatures();
    printf("  temperatures %.2f .. %.2f K\n", t.lo, t.hi);
    assert_true(t.lo >= 0.0);
    fits("highest temperature, K (WT_T_STATE_MAX_K)", t.hi, WT_T_STATE_MAX_K);
    fits("highest radiating temperature, K (WT_RAD_T_MAX_K)", t.hi, WT_RAD_T_MAX_K);
    /* wt_flux's difference is an int32 subtraction of Q16.16 temperatures,
     * which it takes to Q20 (t_a - t_b) 2^20 for its SMMULR */
    fits("temperature difference in Q16.16", (t.hi - t.lo) * Q16, INT32_LIMIT);
    fits("temperature difference in Q20 (wt_flux)", (t.hi - t.lo) * Q16 * 16.0, INT32_LIMIT);
    fits("temperature difference in Q20 at WT_T_STATE_MAX_K (wt_flux)", ((double)WT_T_STATE_MAX_K * Q16 - 1.0) * 16.0,
         INT32_LIMIT);
}

/* The largest conductance each flux of wt_model.c is given, W/K. */
static double conductance_max(void)
{
    const double v = WT_V_AIR_MAX_MS;
    double g = 0.0;
    const double speed[][2] = {
        { x(P->g_rim_air0[0]), x(P->g_rim_air_per_v[0]) }, { x(P->g_rim_gas0[0]), x(P->g_rim_gas_per_v[0]) },
        { x(P->g_liner_gas0[0]), x(P->g_liner_gas_per_v[0]) }, { x(P->g_surf_air0[0]), x(P->g_surf_air_per_v[0]) },
        { x(P->g_side_air0[0]), x(P->g_side_air_per_v[0]) },  /* and the share of it in the well air */
        { x(P->g_side_gas[0]), x(P->g_side_gas_per_v[0]) },   /* sidewall_heating: eq 10 with speed */
    };
    for (size_t i = 0; i < sizeof speed / sizeof speed[0]; i++) {
        /* g0 + g_per_v v is linear in v in [0, v_max]: extreme at an end */
        assert_true(speed[i][1] * v < 32768.0);  /* wt_mul_fit's product in Q16.16 */
        const double a = speed[i][0] < 0 ? -speed[i][0] : speed[i][0];
        const double b = speed[i][0] + speed[i][1] * v;
        if (a > g) { g = a; }
        if ((b < 0 ? -b : b) > g) { g = b < 0 ? -b : b; }
    }
    /* k_conv table (bilinear: between its entries); the faces' share and the
     * core's rest are parts of it */
    for (size_t i = 0; i < WT_AXLES * WT_KCONV_NB * WT_KCONV_NV; i++) {
        assert_true(P->g_conv_disc[i] >= 0);
        if (x(P->g_conv_disc[i]) > g) { g = x(P->g_conv_disc[i]); }
    }
    /* well_air: c_p mdot = g0 + g_per_v v per blanking row, linear in v, and
     * interpolated between rows: largest at a row's top speed */
    for (int a = 0; a < WT_AXLES; a++) {
        for (int i = 0; i < WT_KCONV_NB; i++) {
            const double per_v = x(P->g_well_out_per_v[a * WT_KCONV_NB + i]);
            assert_true(per_v >= 0.0 && x(P->g_well_out0[a]) >= 0.0 && per_v * v < 32768.0);
            if (x(P->g_well_out0[a]) + per_v * v > g) { g = x(P->g_well_out0[a]) + per_v * v; }
        }
    }
    const wt_x_t *fixed[] = { P->g_disc_rim, P->g_disc_surf_core, P->g_disc_hub, P->g_hub_air, P->g_hub_rim,
                              P->g_pad_face, P->g_pad_air };
    for (size_t i = 0; i < sizeof fixed / sizeof fixed[0]; i++) {
        for (int a = 0; a < WT_AXLES; a++) {
            const double ga = x(fixed[i][a]) < 0 ? -x(fixed[i][a]) : x(fixed[i][a]);
            if (ga > g) { g = ga; }
        }
    }
    const double single[] = { x(P->g_liner_bulk[0]), x(P->g_bulk_surf[0]), x(P->g_side_cond[0]),
                              x(P->g_side_bead[0]), x(P->g_tpms[0]), x(P->g_tpms_rim[0]), x(P->g_disc_sensor[0]),
                              3.0 * x(P->g_road[0]),  /* times the contact patch factor, clamped to 3 */
                              x(P->g_exh_full[0]), x(P->g_exh_full[1]),  /* times throttle in [0, 1] */
                              /* tread_ribs: each rib's air, exhaust and road terms are shares (<= 1.8/3) of the above */
                              x(P->g_bulk_surf_rib[0]), x(P->g_rib_lat[0]) };
    for (size_t i = 0; i < sizeof single / sizeof single[0]; i++) {
        const double ga = single[i] < 0 ? -single[i] : single[i];
        if (ga > g) { g = ga; }
    }
    return g;
}

/* wt_flux: |g (t_a - t_b)| in Q23.8, for every conductance and temperature pair;
 * also for the disc's two convective parts together (their conductances sum
 * to k_conv A). */
static void test_fluxes_fit(void **state)
{
    (void)state;
    const range_t t = temperatures();
    const double g = conductance_max();
    fits("largest conductance, W/K (WT_G_MAX_W_K)", g, WT_G_MAX_W_K);
    /* prepared for wt_flux as g 2^19 (wt_cond) */
    fits("largest conductance in Q12.19 (wt_cond)", g * Q16 * 8.0, INT32_LIMIT);
    fits("conductance in Q12.19 at WT_G_MAX_W_K (wt_cond)", ((double)WT_G_MAX_W_K * Q16 - 1.0) * 8.0, INT32_LIMIT);
    /* the product rounds once: at most half an LSB above the exact value */
    fits("largest |flux| in Q23.8 (wt_flux, disc convection sum)", g * (t.hi - t.lo) * 256.0 + 0.5, INT32_LIMIT);
    /* and the type-level bound the header states, independent of the table */
    fits("|flux| at the limits WT_G_MAX_W_K x WT_T_STATE_MAX_K, Q23.8",
         ((double)WT_G_MAX_W_K * Q16 - 1.0) * ((double)WT_T_STATE_MAX_K * Q16 - 1.0) / 16777216.0 + 0.5,
         INT32_LIMIT);
}

/* The factors wt_w_scale_fit and the conductance products take are shares in
 * [0, 1], so |p k| <= |p| and g k <= g. */
static void test_shares_in_unit_range(void **state)
{
    (void)state;
    const range_t throttle = SIG_RANGE(RTHROTTLE), blanking = SIG_RANGE(BLANKINGFL);
    /* SEL: the sidewalls' share, then the band's rest split liner / bulk (S1) */
    const double band = 1.0 - x(P->sel_to_side[0]);
    const double shares[] = { x(P->sel_to_liner[0]), x(P->sel_to_side[0]), band,
                              band * x(P->sel_to_liner[0]), band * (1.0 - x(P->sel_to_liner[0])),
                              1.0 - x(P->sel_to_liner[0]),                          /* to the bulk, no sidewall */
                              x(P->side_well_frac[0]),
                              x(P->conv_face_frac[0]), x(P->conv_face_frac[1]),
                              x(P->sensor_core_weight[0]), x(P->sensor_core_weight[1]),
                              x(P->duct_to_rim[0]), x(P->duct_to_rim[1]), x(P->rim_well_frac[0]),
                              throttle.lo, throttle.hi, blanking.lo, blanking.hi };
    for (size_t i = 0; i < sizeof shares / sizeof shares[0]; i++) {
        if (!(shares[i] >= 0.0 && shares[i] <= 1.0)) { fail_msg("share %zu = %g outside [0, 1]", i, shares[i]); }
    }
    printf("  %zu shares in [0, 1]\n", sizeof shares / sizeof shares[0]);
    /* the values a prepared share multiplies (wt_mul_share_fit: the k_conv
     * span along air speed, the faces' conductance, the disc's two
     * temperatures' difference) within WT_SHARE_A_MAX, by the type-level
     * bounds; the k_conv fraction itself in [0, 1] (table_index) */
    fits("largest conductance against WT_SHARE_A_MAX, W/K", (double)WT_G_MAX_W_K, WT_SHARE_A_MAX);
    fits("largest temperature difference against WT_SHARE_A_MAX, K", (double)WT_T_STATE_MAX_K, WT_SHARE_A_MAX);
}

/* wt_radiation_fit: c (T_a^4 - T_b^4) / 2^40 at the temperature extremes, and
 * its intermediate steps inside their words (temperatures below WT_RAD_T_MAX_K). */
static void test_radiation_fits(void **state)
{
    (void)state;
    const range_t t = temperatures();
    const double k4 = t.hi * t.hi * t.hi * t.hi - t.lo * t.lo * t.lo * t.lo;
    const wt_x_t *c[] = { P->rad_disc_rim, P->rad_disc_amb };
    double worst = 0.0;
    for (size_t i = 0; i < 2; i++) {
        for (int a = 0; a < WT_AXLES; a++) {
            assert_true(c[i][a] >= 0);
            const double p = x(c[i][a]) * k4 / 1099511627776.0;
            if (p > worst) { worst = p; }
        }
    }
    fits("largest radiated power, W (Q23.8 limit 2^23 W)", worst + 1.0, W_LIMIT);
    /* wt_radiation_k4's steps at the temperatures above (Q16.16 a >= b >= 0):
     * a^2 + b^2 in Q32 below 2^64, its Q8 K^2 below 2^32 (unsigned), that
     * times (a + b) below 2^64, K^3 / 32 inside int32, K^3 / 32 x (a - b) below
     * 2^62 (SMLAL into the rounding constant), K^4 / 2^16 inside int32 */
    const double a = t.hi * Q16, d = (t.hi - t.lo) * Q16;
    const double s2 = 2.0 * a * a, s2_q8 = s2 / 16777216.0 + 1.0, k3 = s2_q8 * 2.0 * a / 536870912.0 + 1.0;
    fits("wt_radiation_k4: a^2 + b^2 (2^64)", s2, 18446744073709551616.0);
    fits("wt_radiation_k4: K^2 Q8 (2^32, unsigned)", s2_q8, 4294967296.0);
    fits("wt_radiation_k4: K^2 Q8 x (a + b) (2^64)", s2_q8 * 2.0 * a, 18446744073709551616.0);
    fits("wt_radiation_k4: K^3 / 32 (2^31)", k3, 2147483648.0);
    fits("wt_radiation_k4: K^3 / 32 x (a - b) (2^62)", k3 * d, 4611686018427387904.0);
    fits("wt_radiation_k4: K^4 / 2^16 (2^31)", k3 * d / 134217728.0 + 1.0, 2147483648.0);
    /* wt_radiation_k4_fit (wt_radiation_fit) scales the operands of both
     * rounded shifts into int32: K^2 Q8 signed, (a + b) x 8, K^3 / 32 x 2,
     * (a - b) x 16; at the table's temperatures and at the contract's top */
    const double tops[] = { a, (double)WT_T_STATE_MAX_K * Q16 - 1.0 };
    for (size_t i = 0; i < 2; i++) {
        const double at = tops[i], s2_fit = 2.0 * ((at * at + 8388608.0) / 16777216.0);
        const double k3_fit = (s2_fit * 2.0 * at + 268435456.0) / 536870912.0;
        fits("wt_radiation_k4_fit: a x 16 (2^31)", at * 16.0, 2147483648.0);
        fits("wt_radiation_k4_fit: K^2 Q8 (2^31, signed)", s2_fit, 2147483648.0);
        fits("wt_radiation_k4_fit: (a + b) x 8 (2^31)", 2.0 * at * 8.0, 2147483648.0);
        fits("wt_radiation_k4_fit: K^3 / 32 x 2 (2^31)", 2.0 * k3_fit, 2147483648.0);
        fits("wt_radiation_k4_fit: |a - b| x 16 (2^31)", (i == 0 ? d : at) * 16.0, 2147483648.0);
    }
}

/* Each node's sum of network flows (wt_model.c corner_flows_t, added without
 * saturation before the estimator's source): bounded by the sum of every
 * flow term of a corner -- each conductance, at its largest, across the
 * whole temperature span, the radiation terms, the duct share -- which
 * must fit Q23.8. */
static void test_node_sums_fit(void **state)
{
    (void)state;
    const range_t t = temperatures();
    const double span = t.hi - t.lo, v = WT_V_AIR_MAX_MS;
    double g_sum = 0.0, conv = 0.0;
    for (size_t i = 0; i < WT_AXLES * WT_KCONV_NB * WT_KCONV_NV; i++) {
        if (x(P->g_conv_disc[i]) > conv) { conv = x(P->g_conv_disc[i]); }
    }
    g_sum += 3.0 * conv;  /* faces + core (their sum), and the duct's share of it (<= 1), and the well's */
    double well = 0.0;    /* well_air: the air through the well, c_p mdot at the top speed */
    for (int a = 0; a < WT_AXLES; a++) {
        for (int i = 0; i < WT_KCONV_NB; i++) {
            const double gw = x(P->g_well_out0[a]) + x(P->g_well_out_per_v[a * WT_KCONV_NB + i]) * v;
            if (gw > well) { well = gw; }
        }
    }
    g_sum += well;
    const double speed[] = { x(P->g_rim_air0[0]) + x(P->g_rim_air_per_v[0]) * v,
                             x(P->g_rim_gas0[0]) + x(P->g_rim_gas_per_v[0]) * v,
                             x(P->g_liner_gas0[0]) + x(P->g_liner_gas_per_v[0]) * v,
                             x(P->g_surf_air0[0]) + x(P->g_surf_air_per_v[0]) * v,
                             x(P->g_side_air0[0]) + x(P->g_side_air_per_v[0]) * v,
                             x(P->g_side_gas[0]) + x(P->g_side_gas_per_v[0]) * v };
    for (size_t i = 0; i < sizeof speed / sizeof speed[0]; i++) { g_sum += speed[i] < 0 ? -speed[i] : speed[i]; }
    const wt_x_t *axle[] = { P->g_disc_rim, P->g_disc_surf_core, P->g_disc_hub, P->g_hub_air, P->g_hub_rim,
                             P->g_exh_full, P->g_pad_face, P->g_pad_air };
    for (size_t i = 0; i < sizeof axle / sizeof axle[0]; i++) {
        const double a = x(axle[i][0]) > x(axle[i][1]) ? x(axle[i][0]) : x(axle[i][1]);
        g_sum += a < 0 ? -a : a;
    }
    const double single[] = { x(P->g_liner_bulk[0]), x(P->g_bulk_surf[0]), x(P->g_side_cond[0]),
                              x(P->g_side_bead[0]), x(P->g_tpms[0]), x(P->g_tpms_rim[0]), x(P->g_disc_sensor[0]),
                              3.0 * x(P->g_road[0]), 2.0 * x(P->g_rib_lat[0]) };  /* a rib's two neighbours */
    for (size_t i = 0; i < sizeof single / sizeof single[0]; i++) { g_sum += single[i] < 0 ? -single[i] : single[i]; }
    const double k4 = t.hi * t.hi * t.hi * t.hi - t.lo * t.lo * t.lo * t.lo;
    double rad = 0.0;
    for (int a = 0; a < WT_AXLES; a++) {
        const double r = (x(P->rad_disc_rim[a]) + x(P->rad_disc_amb[a])) * k4 / 1099511627776.0;
        if (r > rad) { rad = r; }
    }
    /* each term rounds once: half an LSB each, at most 32 terms */
    fits("a node's sum of network flows, W (Q23.8 limit 2^23 W)", g_sum * span + rad + 32.0 / 256.0, W_LIMIT);
}

/* wt_integrate adds P * gain to a state inside the contract: |T| < 2^11 K is
 * 2^59 in Q48, |P * gain| <= 2^31 * 2^31 = 2^62, so the sum is below
 * 2^63 whatever the gain.  The app's bound holds the state inside the
 * contract after every step (catch-up steps included). */
static void test_integration_fits(void **state)
{
    (void)state;
    const double t_max_q48 = (double)WT_T_STATE_MAX_K * 281474976710656.0;
    fits("state + P gain in Q48 (2^63)", t_max_q48 + 2147483648.0 * 2147483648.0, 9223372036854775808.0);
    /* a slow node's step (wt_model.h): wt_integrate_n holds P * gain within
     * 2^62 / WT_SLOW_EVERY before taking it WT_SLOW_EVERY times; the flows it
     * takes (and holds for the fast nodes) are the network's, computed from
     * states inside the contract on their slow tick, so the sums above hold */
    const double lim = (double)(((int64_t)1 << 62) / WT_SLOW_EVERY);
    fits("state + slow step in Q48 (2^63)", t_max_q48 + lim * WT_SLOW_EVERY, 9223372036854775808.0);
    /* a node the effect set does not use keeps its start value, which the
     * app therefore need not bound: the TPMS gas temperature (tyre nodes),
     * the air temperature (brake nodes) or the cold fallback */
    const range_t gas = SIG_RANGE(TTYREGASFL), air = SIG_RANGE(TAIR);
    const double t_lo = ck_to_k(WT_APP_T_MIN_CK), t_tyre = ck_to_k(WT_APP_T_TYRE_MAX_CK);
    assert_true(gas.lo >= t_lo && gas.hi <= t_tyre);
    assert_true(air.lo >= t_lo && air.hi <= t_tyre);
    assert_true(x(P->t_cold_k[0]) >= t_lo && x(P->t_cold_k[0]) <= t_tyre);
    /* the app's bounds inside the contract, so each step starts in it */
    assert_true(ck_to_k(WT_APP_T_MIN_CK) >= 0.0);
    assert_true(ck_to_k(WT_APP_T_DISC_MAX_CK) < WT_T_STATE_MAX_K);
    assert_true(ck_to_k(WT_APP_T_TYRE_MAX_CK) < WT_T_STATE_MAX_K);
}

/* What the fit operations of the k_conv lookup are given: the table position
 * of the air speed (clamped to WT_V_AIR_MAX_MS) and of the blanking share. */
static void test_table_positions_fit(void **state)
{
    (void)state;
    fits("k_conv air-speed position", (double)WT_V_AIR_MAX_MS / WT_KCONV_DV_MS, 32768.0);
    fits("k_conv blanking position", SIG_RANGE(BLANKINGFL).hi * 100.0 / WT_KCONV_DB_PCT, 32768.0);
}

/* wt_ratio_mul splits its ratio into two int32 halves: |r| < 2^15 for the
 * gas law's p_abs / T_gas (from the TPMS ranges of the DBC, or the cold
 * fallback) and 1 / Fz_static. */
static void test_ratios_fit(void **state)
{
    (void)state;
    const range_t p = SIG_RANGE(PTYREFL), t = SIG_RANGE(TTYREGASFL);
    const double atm = x(P->p_atm_kpa[0]);
    const double gas = (p.hi + atm) / t.lo, cold = (x(P->p_cold_kpa[0]) + atm) / x(P->t_cold_k[0]);
    assert_true(t.lo > 0.0);
    fits("gas law p_abs / T_gas, kPa/K (wt_ratio_mul: 2^15)", gas > cold ? gas : cold, 32768.0);
    for (int a = 0; a < WT_AXLES; a++) {
        fits("1 / Fz_static, 1/N (wt_ratio_mul: 2^15)", (double)P->inv_fz_static[a] / 4294967296.0, 32768.0);
    }
}

/* The brake chain of estimate_loads, from DBC-clamped inputs (the app's
 * wheel fallbacks take another wheel's value, so the same range): wheel speed
 * omega r, torque p_brake k (times the pad friction ratio, at most 1.5), its
 * force torque / r and its power torque omega, the disc's share eta <= 1. */
static void test_brake_chain_fits(void **state)
{
    (void)state;
    const range_t omega = SIG_RANGE(NWHEELFL), pf = SIG_RANGE(PBRAKEF), pr = SIG_RANGE(PBRAKER);
    const double w = omega.hi > -omega.lo ? omega.hi : -omega.lo;
    const double p = pf.hi > pr.hi ? pf.hi : pr.hi;
    double k = 0.0;
    for (int a = 0; a < WT_AXLES; a++) {
        const double ka = x(P->brake_torque_per_bar[a]) < 0 ? -x(P->brake_torque_per_bar[a]) : x(P->brake_torque_per_bar[a]);
        if (ka > k) { k = ka; }
        if (!(x(P->eta_disc[a]) >= 0.0 && x(P->eta_disc[a]) <= 1.0)) { fail_msg("eta_disc outside [0, 1]"); }
    }
    assert_true(pf.lo >= 0.0 && pr.lo >= 0.0);
    fits("wheel speed omega r, m/s (Q16.16)", w * x(P->r_tyre_m[0]), 32768.0);
    fits("brake torque p k, N m (Q16.16)", p * k, 32768.0);
    fits("brake torque x pad friction ratio 1.5, N m (Q16.16)", p * k * 1.5, 32768.0);
    fits("brake force torque / r, N (Q16.16)", p * k * 1.5 * x(P->inv_r_tyre_per_m[0]), 32768.0);
    fits("brake power torque omega, W (Q23.8 limit 2^23 W)", p * k * 1.5 * w + 1.0, W_LIMIT);
}

/* The speed chain of estimate_vehicle and estimate_loads, unsaturated: the
 * wheels' speeds omega r (DBC), the yaw rate (the IMU's, DBC, or the free
 * axle's difference over the track), the side difference yaw * track / 2,
 * the centre-line speeds v_wheel -+ that, the car's speed (a max, min or mean
 * of those or of the wheels), the wheel's ground speed and its slip. */
static void test_speed_chain_fits(void **state)
{
    (void)state;
    const range_t omega = SIG_RANGE(NWHEELFL), yaw_imu = SIG_RANGE(YAWRATE);
    const double w = (omega.hi > -omega.lo ? omega.hi : -omega.lo) * x(P->r_tyre_m[0]);
    const double wheel_diff = 2.0 * w;
    const double yaw_wheels = wheel_diff * x(P->inv_track_per_m[0]);
    const double yaw = yaw_wheels > yaw_imu.hi ? (yaw_wheels > -yaw_imu.lo ? yaw_wheels : -yaw_imu.lo)
                                               : (yaw_imu.hi > -yaw_imu.lo ? yaw_imu.hi : -yaw_imu.lo);
    const double dv_side = yaw * x(P->half_track_m[0]);
    assert_true(x(P->inv_track_per_m[0]) >= 0.0 && x(P->half_track_m[0]) >= 0.0);
    fits("right minus left wheel speed, m/s (Q16.16)", wheel_diff, 32768.0);
    fits("yaw rate from the wheels, rad/s (Q16.16)", yaw_wheels, 32768.0);
    fits("side speed difference yaw track / 2, m/s (Q16.16)", dv_side + 1.0, 32768.0);
    fits("centre-line speed, car speed, m/s (Q16.16)", w + dv_side + 1.0, 32768.0);
    fits("two wheels' speeds summed (mean), m/s (Q16.16)", 2.0 * w, 32768.0);
    fits("ground speed of a wheel, m/s (Q16.16)", w + 2.0 * dv_side + 2.0, 32768.0);
    fits("wheel slip speed, m/s (Q16.16)", 2.0 * w + 2.0 * dv_side + 3.0, 32768.0);
}

/* The lateral terms of tick_common and estimate_axle, unsaturated: a_y held
 * within WT_A_LAT_MAX_MS2 (estimate_vehicle, every step), the air speed
 * within WT_V_AIR_MAX_MS: the lateral slip speed v |a_y| alpha, a_y / g, the
 * lateral load transfer a_y Fz/a_y of each axle, and the k_conv position. */
static void test_lateral_chain_fits(void **state)
{
    (void)state;
    const double ay = x(WT_A_LAT_MAX_MS2), v = WT_V_AIR_MAX_MS;
    const double alpha = x(P->alpha_per_ay[0]) < 0 ? -x(P->alpha_per_ay[0]) : x(P->alpha_per_ay[0]);
    const double inv_g = x(P->inv_g_s2_per_m[0]) < 0 ? -x(P->inv_g_s2_per_m[0]) : x(P->inv_g_s2_per_m[0]);
    double fz_per_ay = 0.0;
    for (int a = 0; a < WT_AXLES; a++) {
        const double k = x(P->fz_per_ay[a]) < 0 ? -x(P->fz_per_ay[a]) : x(P->fz_per_ay[a]);
        if (k > fz_per_ay) { fz_per_ay = k; }
    }
    fits("slip angle |a_y| alpha, rad (Q16.16)", ay * alpha + 1.0, 32768.0);
    fits("lateral slip speed v |a_y| alpha, m/s (Q16.16)", v * (ay * alpha + 1.0), 32768.0);
    fits("a_y / g (Q16.16)", ay * inv_g + 1.0, 32768.0);
    fits("lateral load transfer a_y Fz/a_y, N (Q16.16)", ay * fz_per_ay + 1.0, 32768.0);
    fits("k_conv position v / dv (Q16.16)", v / WT_KCONV_DV_MS + 1.0, 32768.0);
}

/* The longitudinal chain of estimate_axle and estimate_loads, unsaturated:
 * a_x held within WT_A_LONG_MAX_MS2 (estimate_vehicle, every step; the IMU's
 * DBC range inside it), a_y within WT_A_LAT_MAX_MS2, v_x^2 saturated to
 * Q16.16 where made (tick_common: v_x itself is only proven within the
 * speed chain's bound): the longitudinal transfer, the axle's and the
 * corner's loads, the drive share, Fx (brake force, at the pad friction's
 * 1.5, plus the drive share), Fy = a_y / g Fz_body and the friction power
 * |Fx| |v_slide| + |Fy| v_slide_lat, the tread's share of it. */
static void test_long_chain_fits(void **state)
{
    (void)state;
    const double ax = x(WT_A_LONG_MAX_MS2), ay = x(WT_A_LAT_MAX_MS2), v = WT_V_AIR_MAX_MS;
    const range_t along = SIG_RANGE(ALONG), omega = SIG_RANGE(NWHEELFL), pf = SIG_RANGE(PBRAKEF),
                  pr = SIG_RANGE(PBRAKER);
    assert_true(ax > 0.0 && ay > 0.0);
    /* the IMU's value is held too (as a_y is): beyond 3 g it is no
     * acceleration of this car */
    printf("  IMU a_long %.3f .. %.3f m/s^2, held within %.3f\n", along.lo, along.hi, ax);
    double fz_static = 0.0, fz_per_ax = 0.0, fz_aero = 0.0, fx_drive = 0.0, fz_per_ay = 0.0, k = 0.0;
    for (int a = 0; a < WT_AXLES; a++) {
        const double fs = x(P->fz_static_n[a]), fa = x(P->fz_per_ax[a]), fv = x(P->fz_aero_per_v2[a]);
        const double fd = x(P->fx_drive_per_ax[a]), fy = x(P->fz_per_ay[a]);
        const double kb = x(P->brake_torque_per_bar[a]);
        assert_true(fs >= 0.0 && fa >= 0.0 && fv >= 0.0 && fd >= 0.0);
        if (fs > fz_static) { fz_static = fs; }
        if (fa > fz_per_ax) { fz_per_ax = fa; }
        if (fv > fz_aero) { fz_aero = fv; }
        if (fd > fx_drive) { fx_drive = fd; }
        if ((fy < 0 ? -fy : fy) > fz_per_ay) { fz_per_ay = fy < 0 ? -fy : fy; }
        if ((kb < 0 ? -kb : kb) > k) { k = kb < 0 ? -kb : kb; }
    }
    /* each product rounds once: at most one LSB above the exact value */
    const double lsb = 1.0 / Q16;
    const double d_long = ax * fz_per_ax + lsb;
    const double fz_long = fz_static + d_long;
    const double d_lat = ay * fz_per_ay + lsb;
    const double fz_body = fz_long + d_lat;
    const double fz = fz_body + fz_aero * 32768.0 + lsb;  /* v_x^2 saturated below 2^15 */
    const double drive = ax * fx_drive + lsb;
    const double p = pf.hi > pr.hi ? pf.hi : pr.hi;
    const double fx_brake = p * k * 1.5 * x(P->inv_r_tyre_per_m[0]) + 2.0 * lsb;
    const double fx = fx_brake + drive;
    const double ay_g = ay * (x(P->inv_g_s2_per_m[0]) < 0 ? -x(P->inv_g_s2_per_m[0]) : x(P->inv_g_s2_per_m[0])) + lsb;
    /* Fy keeps its saturation (3 g x the largest corner load does not fit) */
    const double fy_exact = ay_g * fz_body + lsb, fy = fy_exact < 32768.0 ? fy_exact : 32768.0;
    printf("  lateral force a_y / g Fz_body %.1f N: saturated to %.1f\n", fy_exact, fy);
    const double w = (omega.hi > -omega.lo ? omega.hi : -omega.lo) * x(P->r_tyre_m[0]);
    const double yaw_imu = SIG_RANGE(YAWRATE).hi, yaw_wheels = 2.0 * w * x(P->inv_track_per_m[0]);
    const double dv_side = (yaw_wheels > yaw_imu ? yaw_wheels : yaw_imu) * x(P->half_track_m[0]) + 1.0;
    const double v_slide = 2.0 * w + 2.0 * dv_side + 3.0;  /* test_speed_chain_fits' wheel slip speed */
    const double alpha = x(P->alpha_per_ay[0]) < 0 ? -x(P->alpha_per_ay[0]) : x(P->alpha_per_ay[0]);
    const double v_lat = v * (ay * alpha + 1.0);
    const double fp_lat = fy * v_lat + 1.0;
    /* |Fx| |v_slide| keeps its saturation (its worst case below is past
     * 2^23 W), so the sum's and the share's worst case is 2^23 W + fp_lat */
    printf("  longitudinal friction power |Fx| |v_slide| %.0f W: saturated\n", fx * v_slide + 1.0);
    fits("longitudinal transfer a_x Fz/a_x, N (Q16.16)", d_long, 32768.0);
    fits("axle load with it Fz_static + a_x Fz/a_x, N (Q16.16)", fz_long, 32768.0);
    fits("corner body load with the lateral transfer, N (Q16.16)", fz_body, 32768.0);
    fits("downforce Fz/v^2 v^2 (v^2 < 2^15), N (Q16.16)", fz_aero * 32768.0 + lsb, 32768.0);
    fits("corner load Fz with downforce, N (Q16.16)", fz, 32768.0);
    fits("drive share a_x m / n_driven, N (Q16.16)", drive, 32768.0);
    fits("longitudinal force brake + drive, N (Q16.16)", fx, 32768.0);
    fits("lateral friction power |Fy| v_slide_lat, W (Q23.8)", fp_lat, W_LIMIT);
    /* the sum saturates (wt_w_add) to 2^23 W at most; the tread's share
     * fp_to_tyre <= 1 of it rounds to no more than its operand */
    if (!(x(P->fp_to_tyre[0]) >= 0.0 && x(P->fp_to_tyre[0]) <= 1.0)) { fail_msg("fp_to_tyre outside [0, 1]"); }
    fits("tread's share of the friction power, Q23.8 LSB (2^31)", (INT32_LIMIT - 1.0) * x(P->fp_to_tyre[0]) + 0.5,
         INT32_LIMIT);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_temperatures_inside_the_contract),
        cmocka_unit_test(test_fluxes_fit),
        cmocka_unit_test(test_shares_in_unit_range),
        cmocka_unit_test(test_radiation_fits),
        cmocka_unit_test(test_node_sums_fit),
        cmocka_unit_test(test_integration_fits),
        cmocka_unit_test(test_table_positions_fit),
        cmocka_unit_test(test_ratios_fit),
        cmocka_unit_test(test_brake_chain_fits),
        cmocka_unit_test(test_speed_chain_fits),
        cmocka_unit_test(test_lateral_chain_fits),
        cmocka_unit_test(test_long_chain_fits),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
