/*
 * wt_params.h - parameters of the corner model, in two forms.
 *
 * Physical parameters (wt_phys_t, reference build only) are what a car file
 * and a parameter file say, in SI-ish units named in each key.  They are
 * listed once, in WT_PHYS_FIELDS, with section, key, element count, default
 * and flags; the host reads that list through wt_phys_info() to parse and
 * validate TOML, so the list here is the single source of the schema.
 *
 * Compiled parameters (wt_params_t, both builds) are what the 100 Hz step
 * consumes: conductances, gains dt/C, per-axle coefficients.
 * wt_params_compile() derives them from the physical ones (reference build);
 * tools/paramgen.py quantises them into the const table the fixed firmware
 * links (build/gen/wt_params_table.c).  Every field's numeric kind (and so its
 * Q format) is listed in WT_PARAM_FIELDS.
 *
 * Axle index: 0 front, 1 rear.  Corner index: see wt_model.h.
 */
#ifndef WT_PARAMS_H
#define WT_PARAMS_H

#include <stddef.h>
#include <stdint.h>
#include "wt_num.h"

#define WT_DT_MS        10      /* task period */
#define WT_SLOW_EVERY   10      /* the slow nodes' step, ticks (wt_model.h) */
#define WT_AXLES        2
#define WT_KCONV_NV     8       /* air-speed breakpoints 0, 10, ... 70 m/s */
#define WT_KCONV_NB     5       /* blanking breakpoints 0, 25, ... 100 % */
#define WT_KCONV_DV_MS  10
#define WT_KCONV_DB_PCT 25
/* Top air speed the model uses (400 rad/s, the DBC's top wheel speed, on a
 * 0.3 m tyre); conductances are checked for it at compile time. */
#define WT_V_AIR_MAX_MS 120

/* Named physical effects: a parameter set enables or disables each. */
#define WT_EFFECTS(X)                                                  \
    X(BRAKE_RADIATION,    brake_radiation,    1)                       \
    X(BRAKE_CONDUCTION,   brake_conduction,   1)                       \
    X(BLANKING_COOLING,   blanking_cooling,   1)                       \
    X(RIM_TO_GAS,         rim_to_gas,         1)                       \
    X(FRICTION_POWER,     friction_power,     1)                       \
    X(STRAIN_ENERGY_LOSS, strain_energy_loss, 1)                       \
    X(ROAD_CONDUCTION,    road_conduction,    1)                       \
    X(EXHAUST_HEATING,    exhaust_heating,    0)                       \
    X(SIDEWALL_HEATING,   sidewall_heating,   0)                       \
    X(TPMS_LAG,           tpms_lag,           0)                       \
    X(DISC_SURFACE,       disc_surface,       1)                       \
    X(DISC_SENSOR,        disc_sensor,        1)                       \
    X(DISC_AMBIENT_RADIATION, disc_ambient_radiation, 1)               \
    X(HUB_CONDUCTION,     hub_conduction,     1)                       \
    X(DUCT_AIR_HEATING,   duct_air_heating,   0)                       \
    X(CONTACT_PATCH,      contact_patch,      0)                       \
    X(PAD_MU_TEMPERATURE, pad_mu_temperature, 0)                       \
    X(SEL_FORCE,          sel_force,          0)                       \
    X(PAD_NODE,           pad_node,           1)                       \
    X(TREAD_RIBS,         tread_ribs,         0)                       \
    X(WELL_AIR,           well_air,           0)                       \
    X(DISC_CP_TEMPERATURE, disc_cp_temperature, 0)                     \
    X(PAD_MU_FADE,        pad_mu_fade,        0)

enum wt_effect_bit {
#define WT_X_BIT(ID, name, on) WT_EFFECT_BIT_##ID,
    WT_EFFECTS(WT_X_BIT)
#undef WT_X_BIT
    WT_EFFECT_COUNT
};
#define WT_EFFECT(ID) (1u << WT_EFFECT_BIT_##ID)

/* numeric kinds of compiled fields: fixed Q format in wt_num.h */
enum wt_kind { WT_KIND_X = 0, WT_KIND_GAIN = 1, WT_KIND_RATIO = 2, WT_KIND_FLAGS = 3 };

/*
 * Compiled parameters: X(name, kind, count).  Units: conductances g_* in W/K,
 * *_per_v in W/K per m/s, gains in K/W per tick, temperatures in K, pressures
 * in kPa, forces in N.
 */
#define WT_PARAM_FIELDS(X)                                                            \
    X(effects,            WT_KIND_FLAGS, 1)  /* WT_EFFECT() bits                  */ \
    X(driven_axle,        WT_KIND_FLAGS, 1)  /* 0 front, 1 rear, 2 both           */ \
    X(r_tyre_m,           WT_KIND_X, 1)                                              \
    X(inv_r_tyre_per_m,   WT_KIND_X, 1)                                              \
    X(inv_track_per_m,    WT_KIND_X, 1)                                              \
    X(half_track_m,       WT_KIND_X, 1)                                              \
    X(inv_dt_per_s,       WT_KIND_X, 1)                                              \
    X(ax_filter_alpha,    WT_KIND_X, 1)  /* first-order filter of dv/dt, per tick */ \
    X(fz_static_n,        WT_KIND_X, WT_AXLES)  /* per wheel                      */ \
    X(fz_per_ax,          WT_KIND_X, WT_AXLES)  /* N per m/s^2, + on rear accel   */ \
    X(fz_per_ay,          WT_KIND_X, WT_AXLES)  /* N per m/s^2, + on outer wheel  */ \
    X(fz_aero_per_v2,     WT_KIND_X, WT_AXLES)  /* N per (m/s)^2 per wheel        */ \
    X(inv_g_s2_per_m,     WT_KIND_X, 1)         /* Fy = a_y * Fz(no aero) / g     */ \
    X(fx_drive_per_ax,    WT_KIND_X, WT_AXLES)  /* N per m/s^2 per driven wheel   */ \
    X(alpha_per_ay,       WT_KIND_X, 1)         /* slip angle, rad per m/s^2      */ \
    X(fp_to_tyre,         WT_KIND_X, 1)         /* share of FP into the tread     */ \
    X(brake_torque_per_bar, WT_KIND_X, WT_AXLES) /* mu * A_pistons * r_disc, N*m/bar */ \
    X(eta_disc,           WT_KIND_X, WT_AXLES)  /* disc share of friction heat    */ \
    X(g_conv_disc,        WT_KIND_X, WT_AXLES * WT_KCONV_NB * WT_KCONV_NV)          \
    X(rad_disc_rim,       WT_KIND_X, WT_AXLES)  /* sigma/k_geom * 2^40, wt_radiation */ \
    X(g_disc_rim,         WT_KIND_X, WT_AXLES)                                       \
    X(gain_disc,          WT_KIND_GAIN, WT_AXLES)                                    \
    X(gain_rim,           WT_KIND_GAIN, 1)                                           \
    X(g_rim_air0,         WT_KIND_X, 1)                                              \
    X(g_rim_air_per_v,    WT_KIND_X, 1)                                              \
    X(g_rim_gas0,         WT_KIND_X, 1)                                              \
    X(g_rim_gas_per_v,    WT_KIND_X, 1)                                              \
    X(gain_gas,           WT_KIND_GAIN, 1)                                           \
    X(g_liner_gas0,       WT_KIND_X, 1)                                              \
    X(g_liner_gas_per_v,  WT_KIND_X, 1)                                              \
    X(gain_liner,         WT_KIND_GAIN, 1)                                           \
    X(g_liner_bulk,       WT_KIND_X, 1)                                              \
    X(gain_bulk,          WT_KIND_GAIN, 1)                                           \
    X(g_bulk_surf,        WT_KIND_X, 1)                                              \
    X(gain_surf,          WT_KIND_GAIN, 1)                                           \
    X(g_surf_air0,        WT_KIND_X, 1)                                              \
    X(g_surf_air_per_v,   WT_KIND_X, 1)                                              \
    X(g_road,             WT_KIND_X, 1)                                              \
    X(sel_coeff,          WT_KIND_RATIO, WT_AXLES) /* SEL / (Fz v), camber included */ \
    X(sel_p_sens_per_kpa, WT_KIND_X, 1)                                              \
    X(sel_mu2_coeff,      WT_KIND_RATIO, 1)     /* sel_force: SEL / (Fz v) per (F_t/Fz)^2 (MODEL.md T3) */ \
    X(p_nom_kpa,          WT_KIND_X, 1)         /* gauge                          */ \
    X(sel_to_liner,       WT_KIND_X, 1)                                              \
    X(sel_to_side,        WT_KIND_X, 1)         /* with sidewall_heating; else bulk */ \
    X(g_exh_full,         WT_KIND_X, WT_AXLES)  /* at full throttle               */ \
    X(t_exh_k,            WT_KIND_X, 1)                                              \
    X(gain_side_surf,     WT_KIND_GAIN, 1)                                           \
    X(gain_side_bulk,     WT_KIND_GAIN, 1)                                           \
    X(g_side_air0,        WT_KIND_X, 1)                                              \
    X(g_side_air_per_v,   WT_KIND_X, 1)                                              \
    X(g_side_cond,        WT_KIND_X, 1)                                              \
    X(g_side_gas,         WT_KIND_X, 1)                                              \
    X(gain_tpms,          WT_KIND_GAIN, 1)                                           \
    X(g_tpms,             WT_KIND_X, 1)                                              \
    X(g_tpms_rim,         WT_KIND_X, 1)         /* tpms_lag: the body's mount on the rim */ \
    X(gain_disc_core,     WT_KIND_GAIN, WT_AXLES) /* disc minus its surface layer */ \
    X(gain_disc_surf,     WT_KIND_GAIN, WT_AXLES) /* rubbing surface layer        */ \
    X(g_disc_surf_core,   WT_KIND_X, WT_AXLES)                                       \
    X(conv_face_frac,     WT_KIND_X, WT_AXLES)  /* share of A_disc on the faces   */ \
    X(sensor_core_weight, WT_KIND_X, WT_AXLES)  /* disc sensor: 0 surface, 1 core */ \
    X(gain_disc_sensor,   WT_KIND_GAIN, WT_AXLES)                                    \
    X(g_disc_sensor,      WT_KIND_X, 1)                                              \
    X(rad_disc_amb,       WT_KIND_X, WT_AXLES)  /* sigma*eps*A * 2^40, wt_radiation */ \
    X(gain_hub,           WT_KIND_GAIN, WT_AXLES)                                    \
    X(g_disc_hub,         WT_KIND_X, WT_AXLES)                                       \
    X(g_hub_air,          WT_KIND_X, WT_AXLES)                                       \
    X(g_hub_rim,          WT_KIND_X, WT_AXLES)                                       \
    X(duct_to_rim,        WT_KIND_X, WT_AXLES)  /* share of the disc's convective loss */ \
    X(inv_fz_static,      WT_KIND_RATIO, WT_AXLES) /* 1 / fz_static_n             */ \
    X(patch_load_exp,     WT_KIND_X, 1)         /* d ln(L_patch) / d ln(Fz)       */ \
    X(patch_p_sens_per_kpa, WT_KIND_X, 1)       /* -d ln(L_patch) / d p           */ \
    X(pad_mu_per_100k,    WT_KIND_X, WT_AXLES)  /* pad_mu_temperature: d(mu/mu0) per 100 K */ \
    X(p_atm_kpa,          WT_KIND_X, 1)                                              \
    X(cavity_growth_per_kpa, WT_KIND_RATIO, 1) /* relative cavity volume growth (MODEL.md T2) */ \
    X(p_cold_kpa,         WT_KIND_X, 1)         /* gauge, fallback reference      */ \
    X(t_cold_k,           WT_KIND_X, 1)                                              \
    X(pad_per_disc,       WT_KIND_X, WT_AXLES)  /* pad_node: (1 - eta) / eta (eqs 3, 4) */ \
    X(gain_pad,           WT_KIND_GAIN, WT_AXLES)                                    \
    X(g_pad_face,         WT_KIND_X, WT_AXLES)  /* pad to disc face while pressed */ \
    X(g_pad_air,          WT_KIND_X, WT_AXLES)  /* pad to air, through the caliper */ \
    X(gain_surf_rib,      WT_KIND_GAIN, 1)      /* tread_ribs: a third of the surface */ \
    X(g_bulk_surf_rib,    WT_KIND_X, 1)                                              \
    X(g_rib_lat,          WT_KIND_X, 1)         /* between neighbouring ribs      */ \
    X(rib_shift_static,   WT_KIND_X, WT_AXLES)  /* u/3 from static camber, + inboard */ \
    X(rib_shift_per_ay_g, WT_KIND_X, 1)         /* u/3 per a_y/g                   */ \
    X(gain_well,          WT_KIND_GAIN, WT_AXLES) /* well_air: dt / C of the wheel well's air */ \
    X(g_well_out0,        WT_KIND_X, WT_AXLES)  /* well_air: c_p mdot at rest      */ \
    X(g_well_out_per_v,   WT_KIND_X, WT_AXLES * WT_KCONV_NB) /* ... per m/s, per blanking row */ \
    X(rim_well_frac,      WT_KIND_X, 1)         /* well_air: rim's outside area in the well air */ \
    X(disc_cp_slope_per_k, WT_KIND_RATIO, WT_AXLES) /* disc_cp_temperature: c_20 / c(T) = 1 - this (T - 293.15 K) */ \
    X(pad_fade_onset_k,   WT_KIND_X, WT_AXLES)  /* pad_mu_fade: face temperature the fade starts at */ \
    X(pad_fade_per_100k,  WT_KIND_X, WT_AXLES)  /* ... mu / mu_0 lost per 100 K above it */ \
    X(g_side_bead,        WT_KIND_X, 1)         /* sidewall_heating: rim to sidewall bulk, both beads */ \
    X(side_well_frac,     WT_KIND_X, 1)         /* sidewall_heating: the sidewalls' outside in the well air */ \
    X(g_side_gas_per_v,   WT_KIND_X, 1)         /* sidewall_heating: the cavity's forced convection, per m/s */

#ifdef WT_REFERENCE_DOUBLE
typedef double wt_flags_t;  /* so that the reference struct is all doubles */
#else
typedef uint32_t wt_flags_t;
#endif

typedef struct {
#define WT_X_FIELD(name, kind, n) WT_FIELD_TYPE_##kind name[n];
#define WT_FIELD_TYPE_WT_KIND_X     wt_x_t
#define WT_FIELD_TYPE_WT_KIND_GAIN  wt_gain_t
#define WT_FIELD_TYPE_WT_KIND_RATIO wt_ratio_t
#define WT_FIELD_TYPE_WT_KIND_FLAGS wt_flags_t
    WT_PARAM_FIELDS(WT_X_FIELD)
#undef WT_X_FIELD
} wt_params_t;

/* The parameter set the firmware was built with (generated from TOML). */
extern const wt_params_t wt_params_default;

/*
 * The effect set: the table's own (p->effects), or fixed when the image is
 * built.  An ECU image ships one parameter table, so the Cortex-M4 build
 * (tools/arm/arm.mk: WT_EFFECTS_FIXED_TABLE) fixes the effect set at that
 * table's (build/gen/wt_params_effects.h, written by tools/paramgen.py with
 * the table): every wt_params_has() is then a constant, the compiler drops
 * the terms and nodes of the effects that are off, and the tests of those
 * that are on.  Such an image must run on a table of that set only:
 * wt_params_effects_supported() is the port's check of a table's
 * effects field it was given
 * (the STM32F4 port refuses another one as it does a bad CRC), and the
 * generated table asserts at compile time that it is the set's.  The host
 * library and the Linux ECU keep the table's own set.
 */
#if defined(WT_EFFECTS_FIXED_TABLE) && !defined(WT_REFERENCE_DOUBLE)
#include "wt_params_effects.h"
#define WT_EFFECTS_FIXED WT_PARAMS_TABLE_EFFECTS
#endif

#ifdef WT_EFFECTS_FIXED
static inline uint32_t wt_params_effects(const wt_params_t *p) { (void)p; return WT_EFFECTS_FIXED; }
static inline int wt_params_effects_supported(uint32_t effects) { return effects == (uint32_t)WT_EFFECTS_FIXED; }
#else
static inline uint32_t wt_params_effects(const wt_params_t *p) { return (uint32_t)p->effects[0]; }
static inline int wt_params_effects_supported(uint32_t effects) { (void)effects; return 1; }
#endif
static inline int wt_params_has(const wt_params_t *p, uint32_t effect)
{
    return (wt_params_effects(p) & effect) != 0u;
}

#ifdef WT_REFERENCE_DOUBLE
/*
 * Physical parameters: X(section, key, count, default, flags).
 * flags: WT_PHYS_REQUIRED  must appear in a car file
 *        WT_PHYS_INT       integer-valued
 * Effects are booleans in section "effects", listed by WT_EFFECTS.
 */
#define WT_PHYS_REQUIRED 1
#define WT_PHYS_INT      2

#define WT_PHYS_FIELDS(X)                                                           \
    X(vehicle, mass_kg,                1, 1250.0, WT_PHYS_REQUIRED)                  \
    X(vehicle, wheelbase_m,            1, 2.60,   WT_PHYS_REQUIRED)                  \
    X(vehicle, cg_height_m,            1, 0.45,   WT_PHYS_REQUIRED)                  \
    X(vehicle, track_m,                1, 1.55,   WT_PHYS_REQUIRED)                  \
    X(vehicle, front_mass_fraction,    1, 0.55,   WT_PHYS_REQUIRED)                  \
    X(vehicle, tyre_radius_m,          1, 0.31,   WT_PHYS_REQUIRED)                  \
    X(vehicle, driven_axle,            1, 1.0,    WT_PHYS_INT)                       \
    X(vehicle, downforce_n_per_ms2,    1, 0.0,    0)  /* total, N per (m/s)^2 */     \
    X(vehicle, aero_front_fraction,    1, 0.45,   0)                                 \
    X(vehicle, roll_front_fraction,    1, 0.55,   0)                                 \
    X(vehicle, camber_front_deg,       1, -2.5,   0)                                 \
    X(vehicle, camber_rear_deg,        1, -1.5,   0)                                 \
    X(vehicle, cornering_stiffness_per_load, 1, 12.0, 0)  /* C_alpha / Fz, 1/rad */  \
    X(vehicle, accel_filter_tau_s,     1, 0.10,   0)                                 \
    X(tyre, cavity_volume_l,           1, 25.0,   WT_PHYS_REQUIRED)                  \
    X(tyre, cold_pressure_bar,         1, 1.60,   WT_PHYS_REQUIRED)                  \
    X(tyre, cold_temp_c,               1, 20.0,   0)                                 \
    X(tyre, width_m,                   1, 0.20,   0)                                 \
    X(tyre, surf_thickness_m,          1, 0.0015, 0)                                 \
    X(tyre, tread_thickness_m,         1, 0.0060, 0)                                 \
    X(tyre, carcass_thickness_m,       1, 0.0040, 0)                                 \
    X(tyre, tread_density_kg_m3,       1, 1150.0, 0)                                 \
    X(tyre, tread_cp_j_kgk,            1, 2000.0, 0)                                 \
    X(tyre, tread_k_w_mk,              1, 0.25,   0)                                 \
    X(tyre, carcass_density_kg_m3,     1, 1300.0, 0)                                 \
    X(tyre, carcass_cp_j_kgk,          1, 1650.0, 0)                                 \
    X(tyre, carcass_k_w_mk,            1, 0.40,   0)                                 \
    X(tyre, h_out_w_m2k,               1, 5.9,    0)  /* forced convection ...  */   \
    X(tyre, h_out_per_v,               1, 3.7,    0)  /* ... h = a + b * v       */   \
    X(tyre, h_in_w_m2k,                1, 25.0,   0)                                 \
    X(tyre, h_in_per_v,                1, 0.4,    0)                                 \
    X(tyre, road_h_w_m2k,              1, 1500.0, 0)                                 \
    X(tyre, patch_length_m,            1, 0.12,   0)                                 \
    X(tyre, fp_to_tyre,                1, 0.5,    0)                                 \
    X(tyre, sel_coeff,                 1, 0.010,  0)  /* SEL / (Fz * v)           */  \
    X(tyre, sel_p_sens_per_bar,        1, 0.40,   0)                                 \
    X(tyre, sel_camber_sens_per_rad2,  1, 5.0,    0)                                 \
    X(tyre, sel_mu2_coeff,             1, 0.03,   0)  /* sel_force: per (F_t/Fz)^2 */ \
    X(tyre, sel_to_liner,              1, 0.15,   0)                                 \
    X(tyre, sel_to_side,               1, 0.35,   0)  /* used by sidewall_heating */ \
    X(tyre, sidewall_height_m,         1, 0.10,   0)                                 \
    X(tyre, sidewall_thickness_m,      1, 0.008,  0)                                 \
    X(tyre, exhaust_h_w_m2k,           1, 60.0,   0)                                 \
    X(tyre, exhaust_area_m2,           1, 0.06,   0)                                 \
    X(tyre, exhaust_temp_c,            1, 300.0,  0)                                 \
    X(tyre, tpms_tau_s,                1, 15.0,   0)                                 \
    X(tyre, tpms_rim_share,            1, 0.0,    0)  /* tpms_lag: G_rim / G of the body */ \
    X(tyre, gas_cv_j_kgk,              1, 718.0,  0)                                 \
    X(tyre, cavity_growth_per_bar,     1, 0.0,    0)  /* T2: V = V0 (1 + c (p - p_cold)); 0 rigid */ \
    X(tyre, patch_load_exp,            1, 0.8,    0)  /* contact_patch: L ~ Fz^e  */ \
    X(tyre, patch_pressure_exp,        1, 0.6,    0)  /* ... ~ (p / p_nom)^-e     */ \
    X(rim, mass_kg,                    1, 9.0,    0)                                 \
    X(rim, cp_j_kgk,                   1, 900.0,  0)                                 \
    X(rim, area_out_m2,                1, 0.25,   0)                                 \
    X(rim, area_in_m2,                 1, 0.18,   0)                                 \
    X(rim, h_out_w_m2k,                1, 8.0,    0)                                 \
    X(rim, h_out_per_v,                1, 1.5,    0)                                 \
    X(rim, emissivity,                 1, 0.30,   0)                                 \
    X(env, p_atm_kpa,                  1, 101.325, 0)                                \
    X(rim, well_area_frac,             1, 0.5,    0)  /* well_air: share of area_out in the well */ \
    WT_PHYS_BRAKE_FIELDS(X, brake_front, 18.74, 134.0, 7.0)                         \
    WT_PHYS_BRAKE_FIELDS(X, brake_rear,  17.62, 105.0, 4.5)                         \
    X(tyre, rib_shift_per_rad,         1, 4.0,    0)  /* tread_ribs: u per rad of camber */ \
    X(tyre, rib_shift_per_g,           1, 0.3,    0)  /* ... per a_y / g              */ \
    WT_PHYS_BRAKE_FIELDS_2(X, brake_front)                                          \
    WT_PHYS_BRAKE_FIELDS_2(X, brake_rear)                                           \
    X(tyre, bead_g_w_k,                1, 0.0,    0)  /* sidewall_heating: rim to sidewall, per bead (MODEL.md S1) */ \
    X(tyre, sidewall_well_frac,        1, 0.5,    0)  /* ... outside area in the well air (inboard wall) */

/* Brake fields added after the first list (kept at the end of WT_PHYS_FIELDS). */
#define WT_PHYS_BRAKE_FIELDS_2(X, sec)                                               \
    X(sec, disc_cp_700c_j_kgk, 1, 700.0,      0)  /* disc_cp_temperature: c at 700 degC (disc_cp_j_kgk at 20) */ \
    X(sec, pad_fade_onset_c,   1, 650.0,      0)  /* pad_mu_fade: face temperature the fade starts at */ \
    X(sec, pad_fade_per_100k,  1, 0.15,       0)  /* ... mu / mu_0 lost per 100 K above it */

#define WT_PHYS_BRAKE_FIELDS(X, sec, piston_cm2, radius_mm, disc_kg)                 \
    X(sec, piston_area_cm2,    1, piston_cm2, WT_PHYS_REQUIRED)                      \
    X(sec, effective_radius_mm, 1, radius_mm, WT_PHYS_REQUIRED)                      \
    X(sec, pad_mu,             1, 0.45,       WT_PHYS_REQUIRED)                      \
    X(sec, disc_mass_kg,       1, disc_kg,    WT_PHYS_REQUIRED)                      \
    X(sec, disc_cp_j_kgk,      1, 500.0,      0)                                     \
    X(sec, disc_area_m2,       1, 0.30,       0)  /* faces + sides + vanes */        \
    X(sec, disc_k_w_mk,        1, 53.0,       0)                                     \
    X(sec, disc_density_kg_m3, 1, 7200.0,     0)                                     \
    X(sec, disc_rub_area_cm2,  1, 900.0,      0)                                     \
    X(sec, pad_k_w_mk,         1, 1.5,        0)                                     \
    X(sec, pad_density_kg_m3,  1, 2500.0,     0)                                     \
    X(sec, pad_cp_j_kgk,       1, 1000.0,     0)                                     \
    X(sec, pad_area_cm2,       1, 120.0,      0)                                     \
    X(sec, disc_emissivity,    1, 0.60,       0)                                     \
    X(sec, view_factor,        1, 0.35,       0)                                     \
    X(sec, k_cond_w_k,         1, 1.5,        0)  /* disc to rim via bell and hub */ \
    X(sec, kconv_w_m2k,        WT_KCONV_NB * WT_KCONV_NV, 0.0, 0) /* [duct flow lost][v] */ \
    X(sec, duct_vane_area_ratio, 1, 3.0,      0)  /* A_duct / A_vane: blanking -> flow lost */ \
    X(sec, cheek_mm,           1, 12.0,       0)  /* friction ring, face to vanes */ \
    X(sec, surf_layer_mm,      1, 3.0,        0)  /* disc_surface: rubbing layer   */ \
    X(sec, sensor_depth_mm,    1, 0.0,        0)  /* disc_sensor: 0 = on the face  */ \
    X(sec, sensor_tau_s,       1, 0.5,        0)                                     \
    X(sec, rad_ambient_area_m2, 1, 0.08,      0)  /* disc_ambient_radiation: exposed faces */ \
    X(sec, hub_mass_kg,        1, 4.0,        0)  /* hub_conduction: hub + bell    */ \
    X(sec, hub_cp_j_kgk,       1, 470.0,      0)                                     \
    X(sec, hub_g_w_k,          1, 3.0,        0)  /* disc to hub                   */ \
    X(sec, hub_air_w_k,        1, 1.5,        0)  /* hub to air                    */ \
    X(sec, hub_rim_w_k,        1, 2.0,        0)  /* hub to rim (bolted face)      */ \
    X(sec, duct_to_rim_frac,   1, 0.05,       0)  /* duct_air_heating                  */ \
    X(sec, pad_mu_per_100k,    1, 0.04,       0)  /* pad_mu_temperature, face above 20 degC */ \
    X(sec, pad_thickness_mm,   1, 10.0,       0)  /* pad_node: friction material     */ \
    X(sec, pad_backing_kg,     1, 0.5,        0)  /* ... both steel backing plates   */ \
    X(sec, pad_air_w_k,        1, 1.0,        0)  /* ... to air via edges, pistons, caliper */ \
    X(sec, well_flow_area_m2,  1, 0.008,      0)  /* well_air: air through the well, rho A v */ \
    X(sec, well_floor_kg_s,    1, 0.02,       0)  /* well_air: its draught at rest */ \
    X(sec, duct_area_m2,       1, 0.003,      0)  /* well_air: open duct, rho A v phi(b) */ \
    X(sec, well_air_j_k,       1, 200.0,      0)  /* well_air: heat capacity of its air */

typedef struct {
#define WT_X_PHYS(sec, key, n, def, flags) double sec##_##key[n];
    WT_PHYS_FIELDS(WT_X_PHYS)
#undef WT_X_PHYS
    double effects[WT_EFFECT_COUNT];  /* 1.0 enabled, 0.0 disabled */
} wt_phys_t;

/* Fill with the defaults listed above (k_conv tables from the default law). */
void wt_phys_defaults(wt_phys_t *phys);

/*
 * Derive compiled parameters.  Returns 0, or -1 with a message in err when a
 * value is out of what the model (or its fixed-point build) can represent or
 * integrate stably at dt = 10 ms.
 */
int wt_params_compile(const wt_phys_t *phys, wt_params_t *out, char *err, size_t err_len);

/* Schema introspection for the host (ctypes).  Return 0, or -1 past the end. */
int wt_phys_info(int i, const char **section, const char **key, int *count,
                 size_t *offset, int *flags);
#endif /* WT_REFERENCE_DOUBLE */

/* Layout of wt_params_t in this build, and the effect names (both builds:
 * the host quantises a reference parameter set into the fixed layout). */
int wt_param_info(int i, const char **name, int *kind, int *count, size_t *offset);
const char *wt_effect_name(int bit);

#endif /* WT_PARAMS_H */
