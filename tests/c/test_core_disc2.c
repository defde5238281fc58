/*
 * test_core_disc2.c - the terms of issue 7 against values worked out by hand
 * from the physical inputs (wt_params.h defaults; data/params.toml does not
 * change these, data/car.toml only the fixed build's tyre radius and rear
 * rubbing ring, below): two-node disc, disc sensor depth and
 * lag, radiation to ambient, hub conduction, duct-air heating of the rim,
 * load- and pressure-dependent contact patch.  See docs/MODEL.md D1-D5, T1.
 *
 * Hand values (front axle unless said):
 *   C_disc   = 7.0 kg * 500 J/kgK                     = 3500 J/K  (rear 2250)
 *   C_surf   = 7200 * 500 * 0.09 m^2 * 0.003 m        =  972 J/K
 *   C_core   = C_disc - C_surf                        = 2528 J/K  (rear 1278)
 *   G_sc     = 53 W/mK * 0.09 m^2 / ((0.012 - 0.003) / 2) m = 1060 W/K
 *   the fixed build's rear takes data/car.toml's 705.2 cm^2 ring: C_surf 761.616,
 *   C_core 1488.384, G_sc 830.5689
 *   f_face   = 0.09 / 0.30                            = 0.3
 *   eps A    = 0.6 * 0.08 m^2                         = 0.048 m^2
 *   C_hub    = 4.0 kg * 470 J/kgK                     = 1880 J/K
 *   G_road   = 1500 W/m2K * 0.20 m * 0.12 m           = 36 W/K
 *   Fz0 rear = 1250 * 9.80665 * 0.45 / 2              = 2758.12 N
 */
#include "core_test.h"

#ifdef WT_REFERENCE_DOUBLE
#define REL_TOL 1e-9
#define ABS_TOL_K 1e-9
#else
/* relative to the one-tick changes under test (1e-3 .. 1 K) */
#define REL_TOL 1e-3
#define ABS_TOL_K 2e-5
#endif

#define DT_S 0.01
/* the tyre radius: the schema default in the reference build, data/car.toml's in the fixed */
#ifdef WT_REFERENCE_DOUBLE
#define R_TYRE_M 0.31
#else
#define R_TYRE_M 0.300
#endif
#define SIGMA 5.670374419e-8
static const double C_SURF = 972.0, C_CORE_F = 2528.0, C_DISC_F = 3500.0;
/* the rear ring: the schema default in the reference build, data/car.toml's in the fixed */
#ifdef WT_REFERENCE_DOUBLE
static const double C_SURF_R = 972.0, C_CORE_R = 1278.0, G_SC_R = 1060.0;
#else
static const double C_SURF_R = 761.616, C_CORE_R = 1488.384, G_SC_R = 830.5689;
#endif
static const double G_SC = 1060.0, F_FACE = 0.3, EPS_A = 0.048, C_HUB = 1880.0;
static const double C_RIM = 9.0 * 900.0;

static void start(double t_k) { start_soaked(t_k, dx(160.0)); }

/* D1: the friction heat enters the rubbing layer; the core sees it only
 * through G_sc. */
static void test_surface_layer_takes_friction_heat(void **state)
{
    (void)state;
    isolate(WT_EFFECT(DISC_SURFACE));
    start(300.0);
    IN.omega_rad_s[WT_FL] = dx(100.0);
    IN.p_brake_bar[0] = dx(50.0);
    wt_model_step(&M, &IN);
#ifndef WT_REFERENCE_DOUBLE
    const double q_w = (double)M.corner[WT_FL].loads.q_brake_w / 256.0;
#else
    const double q_w = M.corner[WT_FL].loads.q_brake_w;
#endif
    assert_true(q_w > 40000.0);  /* about 52 kW: a hard stop */
    assert_step(WT_FL, WT_NODE_DISC_SURF, 300.0, q_w * DT_S / C_SURF);
    assert_step(WT_FL, WT_NODE_DISC, 300.0, 0.0);
    /* the lumped disc of the model without disc_surface would have risen by
     * q dt / C_disc: the layer rises C_disc / C_surf = 3.6 times as fast */
    assert_close((node(WT_FL, WT_NODE_DISC_SURF) - 300.0) / (q_w * DT_S / C_DISC_F), C_DISC_F / C_SURF, 1e-3);
}

/* D1: Fourier conduction between the layer and the core, rear axle too. */
static void test_surface_to_core_conduction(void **state)
{
    (void)state;
    isolate(WT_EFFECT(DISC_SURFACE));
    start(300.0);
    set_node(WT_FL, WT_NODE_DISC_SURF, 600.0);
    set_node(WT_FL, WT_NODE_DISC, 400.0);
    set_node(WT_RR, WT_NODE_DISC_SURF, 450.0);
    set_node(WT_RR, WT_NODE_DISC, 350.0);
    wt_model_step(&M, &IN);
    assert_step(WT_FL, WT_NODE_DISC_SURF, 600.0, -G_SC * 200.0 * DT_S / C_SURF);
    assert_step(WT_FL, WT_NODE_DISC, 400.0, G_SC * 200.0 * DT_S / C_CORE_F);
    /* rear: its own ring (G_sc, C_surf) and a lighter core */
    assert_step(WT_RR, WT_NODE_DISC_SURF, 450.0, -G_SC_R * 100.0 * DT_S / C_SURF_R);
    assert_step(WT_RR, WT_NODE_DISC, 350.0, G_SC_R * 100.0 * DT_S / C_CORE_R);
}

/* eq 7 split: the faces' share of A_disc cools the layer, the rest the core. */
static void test_convection_split(void **state)
{
    (void)state;
    isolate(WT_EFFECT(DISC_SURFACE));
    const double g = 60.0;
    for (int i = 0; i < WT_KCONV_NB * WT_KCONV_NV; i++) { P.g_conv_disc[i] = dx(g); }
    P.g_disc_surf_core[0] = 0;
    start(300.0);
    set_node(WT_FL, WT_NODE_DISC_SURF, 500.0);
    set_node(WT_FL, WT_NODE_DISC, 400.0);
    wt_model_step(&M, &IN);
    assert_step(WT_FL, WT_NODE_DISC_SURF, 500.0, F_FACE * g * -200.0 * DT_S / C_SURF);
    assert_step(WT_FL, WT_NODE_DISC, 400.0, (1.0 - F_FACE) * g * -100.0 * DT_S / C_CORE_F);
}

/* The k_conv cache ([B] eq 7's blanking step, redone only when blanking or the
 * air-speed segment moves) follows the car down into the lowest segment: a
 * model whose cache is thrown away before every tick ends bit-identical. */
static void test_kconv_cache_follows_the_speed_band(void **state)
{
    static wt_model_t fresh;
    (void)state;
    P = base;
    start(300.0);
    set_node(WT_FL, WT_NODE_DISC, 700.0);
    set_node(WT_FL, WT_NODE_DISC_SURF, 720.0);
    for (int c = 0; c < WT_CORNERS; c++) { IN.omega_rad_s[c] = dx(35.0 / R_TYRE_M); }   /* segment 3 */
    for (int k = 0; k < 50; k++) { wt_model_step(&M, &IN); }
    fresh = M;
    for (int c = 0; c < WT_CORNERS; c++) { IN.omega_rad_s[c] = dx(4.0 / R_TYRE_M); }    /* segment 0 */
    for (int k = 0; k < 200; k++) {
        for (int c = 0; c < WT_CORNERS; c++) { fresh.corner[c].kconv.iv = -1; }
        wt_model_step(&M, &IN);
        wt_model_step(&fresh, &IN);
    }
    assert_true(xd(M.v_x_ms) < (double)WT_KCONV_DV_MS);
    assert_true(M.corner[WT_FL].t_node[WT_NODE_DISC] == fresh.corner[WT_FL].t_node[WT_NODE_DISC]);
    assert_true(M.corner[WT_FL].t_node[WT_NODE_DISC_SURF] == fresh.corner[WT_FL].t_node[WT_NODE_DISC_SURF]);
}

/* Constant heat into the layer, convection from the core only: closed form
 * T_core = T_air + Q / G_conv, T_surf = T_core + Q / G_sc. */
static void test_steady_two_node_disc(void **state)
{
    (void)state;
    isolate(WT_EFFECT(DISC_SURFACE));
    const double g = 60.0;
    for (int i = 0; i < WT_KCONV_NB * WT_KCONV_NV; i++) { P.g_conv_disc[i] = dx(g); }
    P.conv_face_frac[0] = 0;
    start(300.0);
    IN.omega_rad_s[WT_FL] = dx(20.0);
    IN.p_brake_bar[0] = dx(2.5);
    wt_model_step(&M, &IN);
#ifdef WT_REFERENCE_DOUBLE
    const double q = M.corner[WT_FL].loads.q_brake_w;
#else
    const double q = (double)M.corner[WT_FL].loads.q_brake_w / 256.0;
#endif
    for (int i = 0; i < 100 * 1200; i++) { wt_model_step(&M, &IN); }  /* 20 tau */
    assert_close(node(WT_FL, WT_NODE_DISC), 300.0 + q / g, 2e-2);
    assert_close(node(WT_FL, WT_NODE_DISC_SURF) - node(WT_FL, WT_NODE_DISC), q / G_SC, 2e-3);
}

/* D5: the sensor at the face follows the layer through tau = 0.5 s. */
static void test_disc_sensor_lag(void **state)
{
    (void)state;
    isolate(WT_EFFECT(DISC_SURFACE) | WT_EFFECT(DISC_SENSOR));
    P.g_disc_surf_core[0] = 0;
    start(300.0);
    set_node(WT_FL, WT_NODE_DISC_SURF, 600.0);
    set_node(WT_FL, WT_NODE_DISC, 400.0);
    wt_model_step(&M, &IN);
    assert_step(WT_FL, WT_NODE_DISC_SENSOR, 300.0, 300.0 * DT_S / 0.5);
    assert_step(WT_FL, WT_NODE_DISC_SURF, 600.0, 0.0);  /* an observer */
    for (int i = 0; i < 499; i++) { wt_model_step(&M, &IN); }  /* 5 s = 10 tau */
    wt_corner_out_t o;
    wt_model_output(&M, WT_FL, &o);
    assert_close(xd(o.t_disc_k), 600.0 - 300.0 * pow(1.0 - DT_S / 0.5, 500), 1e-3);
    /* without the lag the output is the layer itself */
    P.effects[0] = (wt_flags_t)WT_EFFECT(DISC_SURFACE);
    wt_model_output(&M, WT_FL, &o);
    assert_close(xd(o.t_disc_k), 600.0, 1e-3);
    /* and without the layer, the lumped disc */
    P.effects[0] = 0;
    wt_model_output(&M, WT_FL, &o);
    assert_close(xd(o.t_disc_k), 400.0, 1e-3);
}

/* D2: radiation of the faces to the surroundings, sigma eps A (T^4 - T_air^4). */
static void test_radiation_to_ambient(void **state)
{
    (void)state;
    isolate(WT_EFFECT(DISC_SURFACE) | WT_EFFECT(DISC_AMBIENT_RADIATION));
    P.g_disc_surf_core[0] = 0;
    P.g_disc_surf_core[1] = 0;
    start(300.0);
    set_node(WT_FL, WT_NODE_DISC_SURF, 800.0);
    set_node(WT_RL, WT_NODE_DISC, 800.0);  /* the rear core does not radiate with disc_surface */
    wt_model_step(&M, &IN);
    const double p = SIGMA * EPS_A * (pow(800.0, 4) - pow(300.0, 4));  /* about 1.1 kW */
    assert_step(WT_FL, WT_NODE_DISC_SURF, 800.0, -p * DT_S / C_SURF);
    assert_step(WT_RL, WT_NODE_DISC, 800.0, 0.0);
    /* without disc_surface the lumped disc radiates */
    isolate(WT_EFFECT(DISC_AMBIENT_RADIATION));
    start(300.0);
    set_node(WT_RL, WT_NODE_DISC, 800.0);
    wt_model_step(&M, &IN);
    assert_step(WT_RL, WT_NODE_DISC, 800.0, -p * DT_S / 2250.0);
}

/* The hub cases: front-right disc 500 K, hub 350 K, rim 320 K in 300 K air,
 * one slow step of the effects in `effects`. */
static void step_hub_case(uint32_t effects)
{
    isolate(effects);
    start(300.0);
    set_node(WT_FR, WT_NODE_DISC, 500.0);
    set_node(WT_FR, WT_NODE_HUB, 350.0);
    set_node(WT_FR, WT_NODE_RIM, 320.0);
    step_slow(WT_FR);
}

/* D3: disc -> hub -> air and rim, the conduction path of brake_conduction
 * (isolate() zeroes eq 9's direct conductance). */
static void test_hub_conduction(void **state)
{
    (void)state;
    step_hub_case(WT_EFFECT(HUB_CONDUCTION) | WT_EFFECT(BRAKE_CONDUCTION));
    const double p_dh = 3.0 * 150.0, p_ha = 1.5 * -50.0, p_hr = 2.0 * 30.0;
    assert_step(WT_FR, WT_NODE_DISC, 500.0, -p_dh * DT_S / C_DISC_F);
    assert_step(WT_FR, WT_NODE_HUB, 350.0, (p_dh + p_ha - p_hr) * SLOW * DT_S / C_HUB);
    assert_step(WT_FR, WT_NODE_RIM, 320.0, p_hr * SLOW * DT_S / C_RIM);
}

/* D3 without brake_conduction: the hub is a mass in the air; disc and rim
 * conduct nothing to it (the truth's switch, tools/truth: vane, bell, hub and
 * rim conduct under one effect, the hub's air path stays). */
static void test_hub_without_the_conduction_path(void **state)
{
    (void)state;
    step_hub_case(WT_EFFECT(HUB_CONDUCTION));
    const double p_ha = 1.5 * -50.0;
    assert_step(WT_FR, WT_NODE_DISC, 500.0, 0.0);
    assert_step(WT_FR, WT_NODE_HUB, 350.0, p_ha * SLOW * DT_S / C_HUB);
    assert_step(WT_FR, WT_NODE_RIM, 320.0, 0.0);
}

/* D4: a share of the disc's convective loss warms the rim; none when the
 * disc is colder than the air. */
static void test_duct_air_heating(void **state)
{
    (void)state;
    isolate(WT_EFFECT(DUCT_AIR_HEATING));
    const double g = 60.0;
    for (int i = 0; i < WT_KCONV_NB * WT_KCONV_NV; i++) { P.g_conv_disc[i] = dx(g); }
    start(300.0);
    set_node(WT_FL, WT_NODE_DISC, 500.0);
    set_node(WT_FR, WT_NODE_DISC, 290.0);
    step_slow(WT_FL);
    assert_step(WT_FL, WT_NODE_RIM, 300.0, 0.05 * g * 200.0 * SLOW * DT_S / C_RIM);
    assert_step(WT_FL, WT_NODE_DISC, 500.0, -g * 200.0 * DT_S / C_DISC_F);
    for (int i = 0; i < WT_SLOW_EVERY; i++) { wt_model_step(&M, &IN); }  /* FR's slow tick among them */
    assert_step(WT_FR, WT_NODE_RIM, 300.0, 0.0);
}

/* T1: road conductance follows the patch length, longer with load, shorter
 * with pressure. */
static void test_contact_patch(void **state)
{
    (void)state;
    isolate(WT_EFFECT(ROAD_CONDUCTION) | WT_EFFECT(CONTACT_PATCH));
    start(300.0);
    /* RL at 200 kPa gauge instead of the nominal 160 */
    wt_model_start_corner(&M, WT_RL, dx(300.0), dx(200.0), dx(300.0));
    IN.t_track_k = dx(330.0);
    IN.a_long_ms2 = dx(4.0);  /* accelerating: load to the rear */
    wt_model_step(&M, &IN);
    const double fz0 = 1250.0 * 9.80665 * 0.45 / 2.0;
    const double dfz = 1250.0 * 0.45 / (2.0 * 2.60) * 4.0;
    const double factor_rr = 1.0 + 0.8 * dfz / fz0;
    const double factor_rl = factor_rr - 0.6 * 40.0 / 160.0;
    const double c_surf = 1150.0 * 2000.0 * 0.20 * (2.0 * 3.14159265358979 * R_TYRE_M) * 0.0015;
    assert_close(xd(M.corner[WT_RR].loads.patch_factor), factor_rr, 1e-4);
    assert_close(xd(M.corner[WT_RL].loads.patch_factor), factor_rl, 1e-4);
    assert_step(WT_RR, WT_NODE_SURF, 300.0, 36.0 * factor_rr * 30.0 * DT_S / c_surf);
    assert_step(WT_RL, WT_NODE_SURF, 300.0, 36.0 * factor_rl * 30.0 * DT_S / c_surf);
    /* the unloaded front: shorter patch */
    assert_true(xd(M.corner[WT_FL].loads.patch_factor) < 1.0);
}

/* P1: brake torque and friction power follow the face temperature:
 * mu / mu0 = 1 + 0.04 (T_face - 293.15 K) / 100 K, clamped to [1/2, 3/2]. */
static void test_pad_mu_temperature(void **state)
{
    (void)state;
    isolate(WT_EFFECT(DISC_SURFACE));
    start(293.15);
    IN.omega_rad_s[WT_FL] = dx(100.0);
    IN.omega_rad_s[WT_FR] = dx(100.0);
    IN.p_brake_bar[0] = dx(50.0);
    wt_model_step(&M, &IN);
    const double q_cold = (double)M.corner[WT_FL].loads.q_brake_w;
    P.effects[0] = (wt_flags_t)(WT_EFFECT(DISC_SURFACE) | WT_EFFECT(PAD_MU_TEMPERATURE));
    set_node(WT_FL, WT_NODE_DISC_SURF, 793.15);   /* 500 K above the reference: x1.2 */
    set_node(WT_FR, WT_NODE_DISC_SURF, 2293.15);  /* far above: clamped at x1.5 */
    wt_model_step(&M, &IN);
    assert_close((double)M.corner[WT_FL].loads.q_brake_w / q_cold, 1.2, 2e-4);
    assert_close((double)M.corner[WT_FR].loads.q_brake_w / q_cold, 1.5, 2e-4);
    /* the lumped disc's temperature is the face without disc_surface */
    P.effects[0] = (wt_flags_t)WT_EFFECT(PAD_MU_TEMPERATURE);
    set_node(WT_FL, WT_NODE_DISC, 543.15);
    wt_model_step(&M, &IN);
    assert_close((double)M.corner[WT_FL].loads.q_brake_w / q_cold, 1.1, 2e-4);
    /* a fading pad (mu falling with temperature): 1 - 0.2 * 3 = 0.4, held at x0.5;
     * 1 - 0.2 * 1 = 0.8 inside the clamps */
    P.pad_mu_per_100k[0] = dx(-0.2);
    set_node(WT_FL, WT_NODE_DISC, 593.15);
    set_node(WT_FR, WT_NODE_DISC, 393.15);
    wt_model_step(&M, &IN);
    assert_close((double)M.corner[WT_FL].loads.q_brake_w / q_cold, 0.5, 2e-4);
    assert_close((double)M.corner[WT_FR].loads.q_brake_w / q_cold, 0.8, 2e-4);
}

/* A closed corner with all the new internal links keeps its heat. */
static void test_energy_conservation(void **state)
{
    (void)state;
    isolate(WT_EFFECT(DISC_SURFACE) | WT_EFFECT(HUB_CONDUCTION) | WT_EFFECT(DISC_SENSOR)
            | WT_EFFECT(BRAKE_CONDUCTION) | WT_EFFECT(BRAKE_RADIATION));
    P.g_hub_air[0] = 0;
    P.g_disc_rim[0] = base.g_disc_rim[0];
    start(300.0);
    set_node(WT_FL, WT_NODE_DISC_SURF, 900.0);
    set_node(WT_FL, WT_NODE_DISC, 600.0);
    const int nodes[] = { WT_NODE_DISC, WT_NODE_DISC_SURF, WT_NODE_HUB, WT_NODE_RIM };
    const double cap[] = { C_CORE_F, C_SURF, C_HUB, C_RIM };
    double heat0 = 0.0, heat1 = 0.0;
    for (int i = 0; i < 4; i++) { heat0 += node(WT_FL, nodes[i]) * cap[i]; }
#ifdef WT_REFERENCE_DOUBLE
    const double corner0 = wt_model_corner_heat_j(&M, WT_FL);
#endif
    for (int i = 0; i < 30000; i++) { wt_model_step(&M, &IN); }
    for (int i = 0; i < 4; i++) { heat1 += node(WT_FL, nodes[i]) * cap[i]; }
    assert_true(node(WT_FL, WT_NODE_HUB) > 310.0);
    assert_true(node(WT_FL, WT_NODE_DISC_SURF) < 800.0);
#ifdef WT_REFERENCE_DOUBLE
    assert_close(heat1, heat0, 1e-9 * heat0);
    /* the model's own account counts the layer and the hub, not the sensor */
    assert_close(wt_model_corner_heat_j(&M, WT_FL), corner0, 1e-9 * corner0);
#else
    assert_close(heat1, heat0, 1e-3 * (C_CORE_F + C_SURF + C_HUB + C_RIM));
#endif
}

#ifdef WT_REFERENCE_DOUBLE
/* The compiler: sensor depth between the node centres, and refusals. */
static void test_compile_sensor_depth_and_checks(void **state)
{
    (void)state;
    wt_phys_t phys;
    wt_params_t out;
    char err[200];
    wt_phys_defaults(&phys);
    phys.brake_front_sensor_depth_mm[0] = 3.75;  /* half-way: (3.75 - 1.5) / 4.5 */
    phys.brake_rear_sensor_depth_mm[0] = 8.0;    /* past the core's centre: clamped */
    assert_int_equal(wt_params_compile(&phys, &out, err, sizeof err), 0);
    assert_close(out.sensor_core_weight[0], 0.5, 1e-12);
    assert_close(out.sensor_core_weight[1], 1.0, 1e-12);
    assert_close(out.g_disc_surf_core[0], G_SC, 1e-9);
    assert_close(DT_S / out.gain_disc_surf[0], C_SURF, 1e-9);
    assert_close(DT_S / out.gain_disc_core[1], C_CORE_R, 1e-9);
    assert_close(out.conv_face_frac[0], F_FACE, 1e-12);
    assert_close(out.rad_disc_amb[0], SIGMA * EPS_A * 1099511627776.0, 1e-9);
    assert_close(DT_S / out.gain_hub[0], C_HUB, 1e-9);
    assert_close(out.inv_fz_static[1] * 1250.0 * 9.80665 * 0.45 / 2.0, 1.0, 1e-12);

    wt_phys_defaults(&phys);
    phys.brake_front_surf_layer_mm[0] = 12.0;
    assert_compile_refuses(&phys, "brake.front.cheek_mm");
    wt_phys_defaults(&phys);
    phys.brake_rear_sensor_tau_s[0] = 0.01;
    assert_compile_refuses(&phys, "brake.rear.sensor_tau_s");
    wt_phys_defaults(&phys);
    phys.brake_front_duct_to_rim_frac[0] = 1.5;
    assert_compile_refuses(&phys, "brake.front.duct_to_rim_frac");
    wt_phys_defaults(&phys);
    phys.tyre_patch_pressure_exp[0] = -0.1;
    assert_compile_refuses(&phys, "tyre.patch_pressure_exp");
}
#endif

int main(void)
{
    load_base();
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_surface_layer_takes_friction_heat),
        cmocka_unit_test(test_surface_to_core_conduction),
        cmocka_unit_test(test_convection_split),
        cmocka_unit_test(test_kconv_cache_follows_the_speed_band),
        cmocka_unit_test(test_steady_two_node_disc),
        cmocka_unit_test(test_disc_sensor_lag),
        cmocka_unit_test(test_radiation_to_ambient),
        cmocka_unit_test(test_hub_conduction),
        cmocka_unit_test(test_hub_without_the_conduction_path),
        cmocka_unit_test(test_duct_air_heating),
        cmocka_unit_test(test_contact_patch),
        cmocka_unit_test(test_pad_mu_temperature),
        cmocka_unit_test(test_energy_conservation),
#ifdef WT_REFERENCE_DOUBLE
        cmocka_unit_test(test_compile_sensor_depth_and_checks),
#endif
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
