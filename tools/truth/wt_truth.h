/*
 * wt_truth.h - an independent "real car" for wheeltherm's tests and sample
 * sessions.  Host-only (tools/), never part of the firmware, and written
 * apart from firmware/core: it includes no firmware header and links nothing
 * of it (tests/py/test_truth.py checks the built library's symbols).  The
 * equations, with the papers' equation numbers, are in tools/truth/README.md
 * and beside the code in wt_truth.c.
 *
 * Contract
 *   - Parameters are a flat array of doubles, par[WTT_PAR_COUNT], indexed by
 *     the WTT_P_* names generated from WTT_PARAMS below; wtt_param_info()
 *     gives each one's "section.key" name and default, so the host reads a
 *     TOML file without repeating this table.  Effects are parameters too
 *     ("effects.<name>", 0 off / 1 on): the catalogue the diagnose tests
 *     switch (brake_radiation ... tpms_lag) plus truth-only structure.
 *   - wtt_run() simulates n ticks of WTT_DT_S for the four corners (FL, FR,
 *     RL, RR) from the driver's inputs in[n][WTT_IN_COUNT] and writes
 *     out[n][4][WTT_OUT_COUNT].  Vehicle dynamics are the truth's own: from
 *     speed, accelerations and brake balance it finds wheel loads, forces,
 *     slips, wheel speeds and the brake pressure the driver needs.
 *   - start[4][2]: per corner the soaked temperature of the whole corner (K)
 *     and the gauge pressure set at that temperature (kPa).
 *   - Sensor physics (thermal lags, the IR spot, the thermocouple depth) is
 *     here; sampling, latency, quantisation and noise are the caller's.
 *   - Returns 0, or -1 with a message in err.  Deterministic, no state
 *     between calls, no allocation.
 */
#ifndef WT_TRUTH_H
#define WT_TRUTH_H

#include <stddef.h>

#define WTT_DT_S 0.01
#define WTT_CORNERS 4

/* X(name, "section.key", default, "unit / meaning") */
#define WTT_PARAMS(X)                                                                          \
    /* vehicle: the real car as weighed and measured, driver and fuel aboard */                \
    X(MASS, "vehicle.mass_kg", 1296.0, "kg")                                                   \
    X(WHEELBASE, "vehicle.wheelbase_m", 2.60, "m")                                             \
    X(CG_HEIGHT, "vehicle.cg_height_m", 0.47, "m")                                             \
    X(TRACK, "vehicle.track_m", 1.55, "m")                                                     \
    X(FRONT_FRAC, "vehicle.front_mass_fraction", 0.56, "static front weight share")            \
    X(ROLL_FRONT, "vehicle.roll_front_fraction", 0.58, "front share of lateral load transfer") \
    X(DOWNFORCE, "vehicle.downforce_n_per_ms2", 0.42, "N per (m/s)^2, total")                  \
    X(AERO_FRONT, "vehicle.aero_front_fraction", 0.42, "")                                     \
    X(DRAG, "vehicle.drag_n_per_ms2", 0.46, "N per (m/s)^2")                                   \
    X(ROLL_RESIST, "vehicle.rolling_resistance", 0.014, "of the wheel load")                   \
    X(DRIVEN_AXLE, "vehicle.driven_axle", 1.0, "0 front, 1 rear, 2 both")                      \
    X(CAMBER_F, "vehicle.camber_front_deg", -2.8, "static")                                    \
    X(CAMBER_R, "vehicle.camber_rear_deg", -1.7, "static")                                     \
    X(CAMBER_GAIN, "vehicle.camber_roll_deg_per_g", 0.9, "outer wheel towards positive")       \
    /* tyre force law: combined slip, magic-formula shape, load sensitive */                  \
    X(MU_TYRE, "tyre.mu_peak", 1.25, "at the nominal load")                                    \
    X(MU_LOAD_SENS, "tyre.mu_load_sensitivity", 0.12, "d mu / d(Fz/Fz0)")                      \
    X(FZ_NOM, "tyre.fz_nominal_n", 3300.0, "N")                                                \
    X(MF_C, "tyre.shape_c", 1.6, "magic-formula shape factor")                                 \
    X(KAPPA_PEAK, "tyre.slip_ratio_peak", 0.10, "")                                            \
    X(ALPHA_PEAK, "tyre.slip_angle_peak_deg", 7.0, "")                                         \
    /* tyre geometry, stiffness and cavity */                                                 \
    X(R_FREE, "tyre.radius_free_m", 0.3015, "unloaded, at rest")                               \
    X(R_GROWTH, "tyre.radius_growth_per_v2", 5.0e-7, "m per (m/s)^2 (centrifugal)")            \
    X(WIDTH, "tyre.tread_width_m", 0.180, "m")                                                 \
    X(KZ0, "tyre.kz0_n_m", 80.0e3, "vertical stiffness at 0 bar gauge")                        \
    X(KZ_P, "tyre.kz_per_bar_n_m", 85.0e3, "vertical stiffness per bar gauge")                 \
    X(VOLUME, "tyre.cavity_volume_l", 22.6, "at the reference pressure")                       \
    X(VOL_COMPLIANCE, "tyre.volume_per_bar", 0.018, "relative volume growth per bar")          \
    X(P_REF, "tyre.reference_pressure_bar", 1.6, "gauge, where the volume is cavity_volume_l") \
    X(GAS_CV, "tyre.gas_cv_j_kgk", 743.0, "nitrogen")                                          \
    X(GAS_R, "tyre.gas_r_j_kgk", 296.8, "nitrogen")                                            \
    /* tyre layers (paper 002 Fig 3: tread zone dZ1, carcass zone dZ2) */                     \
    X(SURF_THICK, "tyre.surface_thickness_m", 0.0012, "surface grid layer")                    \
    X(TREAD_THICK, "tyre.tread_base_thickness_m", 0.0055, "")                                  \
    X(CARC_THICK, "tyre.carcass_thickness_m", 0.0038, "belts and plies")                       \
    X(LINER_THICK, "tyre.liner_thickness_m", 0.0015, "")                                       \
    X(TREAD_RHO, "tyre.tread_density_kg_m3", 1140.0, "")                                       \
    X(TREAD_CP, "tyre.tread_cp_j_kgk", 1950.0, "")                                             \
    X(TREAD_K, "tyre.tread_k_w_mk", 0.24, "at 20 degC")                                        \
    X(K_PER_K, "tyre.k_per_k", 0.0015, "relative rise of k per K (paper 002 k(z,T))")          \
    X(CARC_RHO, "tyre.carcass_density_kg_m3", 1350.0, "")                                      \
    X(CARC_CP, "tyre.carcass_cp_j_kgk", 1600.0, "")                                            \
    X(CARC_K, "tyre.carcass_k_w_mk", 0.38, "")                                                 \
    X(LINER_RHO, "tyre.liner_density_kg_m3", 1250.0, "")                                       \
    X(LINER_CP, "tyre.liner_cp_j_kgk", 1700.0, "")                                             \
    X(LINER_K, "tyre.liner_k_w_mk", 0.30, "")                                                  \
    X(LINER_R, "tyre.liner_radius_m", 0.262, "crown liner radius")                             \
    X(SIDE_H, "tyre.sidewall_height_m", 0.095, "")                                             \
    X(SIDE_THICK, "tyre.sidewall_thickness_m", 0.009, "")                                      \
    /* tyre heat exchange */                                                                  \
    X(H_OUT0, "tyre.h_out_w_m2k", 6.5, "outside forced convection h = a + b v^0.85")           \
    X(H_OUT_V, "tyre.h_out_per_v085", 3.9, "")                                                 \
    X(H_IN0, "tyre.h_in_w_m2k", 12.0, "cavity convection h = a + b (omega r)^0.8")             \
    X(H_IN_V, "tyre.h_in_per_v08", 1.9, "")                                                    \
    X(H_ROAD, "tyre.road_h_w_m2k", 2200.0, "contact conductance over the patch")               \
    X(FP_TO_TYRE, "tyre.fp_to_tyre", 0.55, "share of the friction power into the tread")       \
    X(SEL_C0, "tyre.sel_c0", 0.0115, "SEL / (Fz v) at the nominal load and pressure")          \
    X(SEL_P_EXP, "tyre.sel_pressure_exp", 0.45, "SEL ~ (p_ref/p)^exp")                         \
    X(SEL_LOAD_EXP, "tyre.sel_load_exp", 0.20, "SEL/(Fz v) ~ (Fz/Fz0)^exp")                    \
    X(SEL_FORCE, "tyre.sel_force_coeff", 0.045, "extra SEL/(Fz v) per (F_tangential/Fz)^2")    \
    X(SEL_CAMBER, "tyre.sel_camber_coeff", 0.6, "extra SEL/(Fz v) per rad^2")                  \
    X(SEL_TREAD, "tyre.sel_to_tread", 0.50, "SEL shares: tread base ...")                      \
    X(SEL_LINER, "tyre.sel_to_liner", 0.15, "... liner; the rest the carcass")                 \
    X(SEL_SIDE, "tyre.sel_to_sidewalls", 0.28, "taken from the carcass with sidewall_heating")  \
    X(RIB_CAMBER, "tyre.rib_camber_shift_per_rad", 2.6, "shoulder load shift per rad camber")  \
    X(RIB_LAT, "tyre.rib_lateral_shift", 0.10, "shoulder load shift per Fy/Fz")                \
    X(RIB_PRESS, "tyre.rib_pressure_shift", 0.30, "centre load gain per relative pressure")    \
    X(RIB_MAX, "tyre.rib_shift_max", 0.30, "")                                                 \
    X(H_EXH, "tyre.exhaust_h_w_m2k", 95.0, "paper 002 eq 13, rear tyres")                      \
    X(EXH_ARC, "tyre.exhaust_arc_rad", 0.9, "sector of the tyre the jet hits")                 \
    X(EXH_TEMP, "tyre.exhaust_temp_c", 340.0, "jet temperature at full throttle")              \
    X(TPMS_TAU_SLOW, "tyre.tpms_body_tau_s", 24.0, "element in its housing (tpms_lag)")        \
    X(TPMS_RIM, "tyre.tpms_rim_coupling", 0.15, "share of the rim in the housing's balance")   \
    X(TPMS_TAU_FAST, "tyre.tpms_bare_tau_s", 1.5, "element without housing lag")               \
    X(IR_TAU, "tyre.ir_tau_s", 0.15, "IR thermopile")                                          \
    X(IR_CENTRE, "tyre.ir_spot_centre", 0.6, "spot weight of the centre rib, rest shoulders")  \
    /* rim and wheel well */                                                                  \
    X(RIM_BARREL_KG, "rim.barrel_mass_kg", 5.9, "")                                            \
    X(RIM_CENTRE_KG, "rim.centre_mass_kg", 2.7, "spokes and hub face")                         \
    X(RIM_CP, "rim.cp_j_kgk", 900.0, "aluminium")                                              \
    X(RIM_G_BC, "rim.g_barrel_centre_w_k", 22.0, "")                                           \
    X(RIM_A_GAS, "rim.area_gas_m2", 0.17, "barrel, cavity side")                               \
    X(RIM_A_WELL, "rim.area_well_m2", 0.15, "barrel, brake side")                              \
    X(RIM_A_FACE, "rim.area_face_m2", 0.10, "centre, outside")                                 \
    X(H_RIM_GAS0, "rim.h_gas_w_m2k", 10.0, "rim to gas h = a + b (omega r)^0.8")               \
    X(H_RIM_GAS_V, "rim.h_gas_per_v08", 1.7, "")                                               \
    X(H_RIM_AIR0, "rim.h_air_w_m2k", 7.0, "rim to air h = a + b v^0.8")                        \
    X(H_RIM_AIR_V, "rim.h_air_per_v08", 1.4, "")                                               \
    X(RIM_EMISS, "rim.emissivity", 0.33, "")                                                   \
    X(G_BEAD, "rim.g_bead_w_k", 2.4, "rim to sidewall bulk, per bead")                         \
    X(WELL_AREA, "rim.well_flow_area_m2", 0.010, "air through the wheel well, A v")            \
    X(WELL_FLOOR, "rim.well_flow_floor_kg_s", 0.004, "natural draught at rest")                \
    /* brakes, per axle */                                                                    \
    WTT_BRAKE_PARAMS(X, F, "brake.front", 18.74, 134.0, 0.49, 7.6, 0.166, 0.105, 0.011, 0.0046) \
    WTT_BRAKE_PARAMS(X, R, "brake.rear", 17.62, 105.0, 0.46, 4.8, 0.140, 0.088, 0.009, 0.0030) \
    /* environment */                                                                         \
    X(P_ATM, "env.p_atm_kpa", 101.325, "")                                                     \
    X(ISOLATED, "env.isolated", 0.0, "1: no exchange with air, road or exhaust (energy test)") \
    /* effects: the catalogue the diagnose tests switch, then truth-only structure */         \
    X(FX_BRAKE_RADIATION, "effects.brake_radiation", 1.0, "disc radiation [B] eqs 4-5")       \
    X(FX_BRAKE_CONDUCTION, "effects.brake_conduction", 1.0, "disc-bell-hub-rim [B] eq 6")     \
    X(FX_BLANKING_COOLING, "effects.blanking_cooling", 1.0, "blanking cuts the duct flow")    \
    X(FX_RIM_TO_GAS, "effects.rim_to_gas", 1.0, "rim barrel to cavity gas")                   \
    X(FX_FRICTION_POWER, "effects.friction_power", 1.0, "FP into the tread")                  \
    X(FX_SEL, "effects.strain_energy_loss", 1.0, "SEL")                                       \
    X(FX_ROAD, "effects.road_conduction", 1.0, "tread to road over the patch")                \
    X(FX_EXHAUST, "effects.exhaust_heating", 0.0, "[T] eq 13, rear tyres")                    \
    X(FX_SIDEWALL, "effects.sidewall_heating", 0.0, "SEL into sidewalls, sidewall-gas")       \
    X(FX_TPMS_LAG, "effects.tpms_lag", 0.0, "TPMS element in a slow housing")                 \
    X(FX_DUCT_AIR, "effects.duct_air_heating", 1.0, "disc-heated air over rim and tyre")      \
    X(FX_PAD_MU_T, "effects.pad_mu_temperature", 1.0, "pad mu follows the disc face")         \
    X(FX_AMB_RAD, "effects.disc_ambient_radiation", 1.0, "disc radiation to ambient")

#define WTT_BRAKE_PARAMS(X, A, sec, piston_cm2, radius_mm, mu, disc_kg, r_out, r_in, cheek, duct) \
    X(PISTON_##A, sec ".piston_area_cm2", piston_cm2, "both sides of one caliper")             \
    X(R_DISC_##A, sec ".effective_radius_mm", radius_mm, "")                                   \
    X(PAD_MU_##A, sec ".pad_mu", mu, "at the middle of its window")                            \
    X(MU_COLD_##A, sec ".pad_mu_cold", 0.86, "mu/mu_nom at 20 degC")                           \
    X(MU_PEAK_T_##A, sec ".pad_mu_peak_c", 420.0, "face temperature of the peak")              \
    X(MU_FADE_##A, sec ".pad_mu_fade", 0.10, "mu/mu_nom lost 300 K above the peak")            \
    X(DISC_KG_##A, sec ".disc_mass_kg", disc_kg, "")                                           \
    X(CHEEK_FRAC_##A, sec ".cheek_mass_fraction", 0.64, "rubbing cheeks")                      \
    X(BELL_FRAC_##A, sec ".bell_mass_fraction", 0.10, "bell/hat; the rest are vanes")          \
    X(R_OUT_##A, sec ".disc_r_out_m", r_out, "")                                               \
    X(R_IN_##A, sec ".disc_r_in_m", r_in, "")                                                  \
    X(CHEEK_THICK_##A, sec ".cheek_thickness_m", cheek, "")                                    \
    X(TC_DEPTH_##A, sec ".thermocouple_depth_m", 0.0015, "below the rubbing face")             \
    X(TC_TAU_##A, sec ".thermocouple_tau_s", 0.6, "")                                          \
    X(DISC_K_##A, sec ".disc_k_w_mk", 50.0, "grey iron")                                       \
    X(DISC_CP0_##A, sec ".disc_cp_j_kgk", 445.0, "at 20 degC ...")                             \
    X(DISC_CP1_##A, sec ".disc_cp_per_k", 0.32, "... rising per K")                            \
    X(DISC_EMISS_##A, sec ".disc_emissivity", 0.64, "oxidised iron")                           \
    X(VIEW_RIM_##A, sec ".view_factor_rim", 0.42, "k_v of [B] eq 4")                           \
    X(VIEW_AMB_##A, sec ".view_factor_ambient", 0.22, "")                                      \
    X(VANE_AREA_##A, sec ".vane_area_m2", 0.17, "wetted vane passages")                        \
    X(VANE_FLOW_AREA_##A, sec ".vane_flow_area_m2", 0.0060, "vane inlet")                      \
    X(VANE_DH_##A, sec ".vane_hydraulic_diameter_m", 0.010, "")                                \
    X(PUMP_##A, sec ".vane_pumping", 0.22, "vane inlet speed per omega r_in")                  \
    X(DUCT_AREA_##A, sec ".duct_area_m2", duct, "open duct")                                   \
    X(DUCT_CP_##A, sec ".duct_pressure_recovery", 0.55, "of the dynamic pressure")             \
    X(G_CHEEK_VANE_##A, sec ".g_cheek_vane_w_k", 650.0, "fin root conductance")                \
    X(G_VANE_BELL_##A, sec ".g_disc_bell_w_k", 18.0, "")                                       \
    X(G_BELL_HUB_##A, sec ".g_bell_hub_w_k", 5.5, "bell-hub bolted joint")                     \
    X(G_HUB_RIM_##A, sec ".g_hub_rim_w_k", 3.2, "hub face to rim centre")                      \
    X(HUB_KG_##A, sec ".hub_mass_kg", 6.0, "hub, bearing, upright")                            \
    X(HUB_CP_##A, sec ".hub_cp_j_kgk", 560.0, "")                                              \
    X(HUB_HA_##A, sec ".hub_ha_w_k", 0.9, "hub/upright to well air per (1 + v/10)")           \
    X(PAD_KG_##A, sec ".pad_mass_kg", 0.95, "both pads")                                       \
    X(PAD_CP_##A, sec ".pad_cp_j_kgk", 1000.0, "")                                             \
    X(PAD_AREA_##A, sec ".pad_area_cm2", 120.0, "both pads, rubbing")                          \
    X(PAD_XI_##A, sec ".pad_effusivity", 1950.0, "sqrt(k rho c), [D] eq 4")                    \
    X(G_PAD_CAL_##A, sec ".g_pad_caliper_w_k", 1.6, "backing plates and pistons")             \
    X(H_PAD_CONTACT_##A, sec ".pad_contact_h_w_m2k", 1800.0, "pad-disc, pressed")              \
    X(CAL_KG_##A, sec ".caliper_mass_kg", 3.3, "aluminium")                                    \
    X(CAL_HA_##A, sec ".caliper_ha_w_k", 0.45, "caliper to well air per (1 + v/10)")

enum wtt_param {
#define WTT_X_ENUM(name, key, def, doc) WTT_P_##name,
    WTT_PARAMS(WTT_X_ENUM)
#undef WTT_X_ENUM
    WTT_PAR_COUNT
};

/* Per tick inputs: what the driver does and the weather. */
enum wtt_in {
    WTT_IN_V = 0,           /* vehicle speed, m/s */
    WTT_IN_A_LONG,          /* m/s^2, + accelerating */
    WTT_IN_A_LAT,           /* m/s^2, + left turn */
    WTT_IN_YAW,             /* rad/s, + left */
    WTT_IN_BRAKE_BAL,       /* front share of the brake force */
    WTT_IN_THROTTLE,        /* 0..1 */
    WTT_IN_T_AIR_K,
    WTT_IN_T_TRACK_K,
    WTT_IN_BLANKING,        /* 4 corners, 0 open .. 1 closed */
    WTT_IN_COUNT = WTT_IN_BLANKING + WTT_CORNERS
};

/* Per tick and corner outputs. */
enum wtt_out {
    WTT_OUT_OMEGA = 0,          /* wheel speed, rad/s */
    WTT_OUT_P_BRAKE_BAR,        /* line pressure of the corner's axle */
    WTT_OUT_T_LINER_IR_K,       /* IR liner sensor: spot over the ribs, lagged */
    WTT_OUT_P_GAUGE_KPA,        /* cavity pressure (the TPMS membrane is instant) */
    WTT_OUT_T_TPMS_K,           /* TPMS temperature element */
    WTT_OUT_T_DISC_TC_K,        /* disc thermocouple junction (depth, lag) */
    WTT_OUT_T_GAS_K,
    WTT_OUT_T_DISC_FACE_K,      /* rubbing face layer */
    WTT_OUT_T_DISC_MEAN_K,      /* mass-weighted disc (cheeks, vanes, bell) */
    WTT_OUT_T_RIM_K,            /* barrel */
    WTT_OUT_T_LINER_K,          /* centre rib liner, true */
    WTT_OUT_T_BULK_K,           /* tread base, rib mean */
    WTT_OUT_T_RIB_K,            /* 3: surface of the inner, centre, outer rib (circumferential mean) */
    WTT_OUT_T_PAD_K = WTT_OUT_T_RIB_K + 3,
    WTT_OUT_T_CALIPER_K,
    WTT_OUT_T_HUB_K,
    WTT_OUT_T_WELL_AIR_K,       /* air leaving the wheel well */
    WTT_OUT_FZ_N,
    WTT_OUT_FX_N,
    WTT_OUT_FY_N,
    WTT_OUT_SLIP_RATIO,
    WTT_OUT_SLIP_ANGLE_RAD,
    WTT_OUT_PATCH_LENGTH_M,
    WTT_OUT_MU_PAD,
    WTT_OUT_Q_BRAKE_W,          /* friction power at the pads, M omega */
    WTT_OUT_Q_TYRE_W,           /* FP into the tread + SEL */
    WTT_OUT_Q_AMB_W,            /* net heat to air, road and exhaust (+ out of the corner) */
    WTT_OUT_HEAT_J,             /* corner energy: nodes' enthalpy + gas work, J */
    WTT_OUT_COUNT
};

/* Parameter schema: returns 0, or -1 past the end. */
int wtt_param_info(int i, const char **key, double *def, const char **doc);
/* Effect names, for the host's catalogue: "effects." stripped; NULL past the end. */
const char *wtt_effect_name(int i);

int wtt_run(const double par[WTT_PAR_COUNT], const double start[WTT_CORNERS][2],
            const double *in, size_t n, double *out, char *err, size_t err_len);

#endif /* WT_TRUTH_H */
