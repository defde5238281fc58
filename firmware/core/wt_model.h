/*
 * wt_model.h - the four-corner brake and tyre thermal model.
 *
 * Contract
 *   - Portable: no platform, no I/O, no allocation.  The caller owns the
 *     wt_model_t (the firmware keeps it static).
 *   - One source, two builds: quantities are wt_num.h types, fixed point
 *     (Q16.16 K, kPa, m/s ...) or double (WT_REFERENCE_DOUBLE).
 *   - wt_model_step() advances every started corner by WT_DT_MS.  Inputs are
 *     expected already validated and clamped to their DBC ranges (see
 *     firmware/app/wt_inputs.h), and every node temperature at the start of
 *     a step inside [0, WT_T_STATE_MAX_K) (the app's bound_states holds them
 *     tighter after each step).  On these ranges the heat-flow network runs
 *     without saturation (tests/c/test_range_proof.c proves it); the load
 *     estimator still saturates.
 *   - A corner is started once, from its first TPMS reading (or a fallback):
 *     its gas temperature and pressure fix the ideal-gas reference
 *     p_abs / T_gas = const (constant cavity volume).
 *
 * Per corner, nodes (temperatures in K):
 *   disc, rim (brake model, papers 000/001 eqs 1-9); with disc_surface the
 *   disc node is the core and the rubbing layer is a node of its own; hub
 *   (hub_conduction); the disc sensor's junction (disc_sensor), an observer,
 *   gas, liner, bulk, surface (mono-node TRT EVO, paper 002 eqs 4-8),
 *   sidewall surface and bulk (paper 002 eqs 9-12; effect sidewall_heating),
 *   TPMS sensor body (effect tpms_lag), the pads (pad_node); the wheel well's air (well_air),
 *   a tyre-side node: it runs between the air and the disc's convection; with
 *   tread_ribs the surface is the centre rib and two nodes are the inboard
 *   and outboard ribs (t_surf_k is then the mean of the three).
 *
 * Sign conventions: a_long > 0 accelerating; a_lat > 0 to the left (left
 * turn), so the right wheels are the outer ones; yaw rate > 0 to the left.
 */
#ifndef WT_MODEL_H
#define WT_MODEL_H

#include <stdint.h>
#include "wt_num.h"
#include "wt_params.h"

enum wt_corner { WT_FL = 0, WT_FR = 1, WT_RL = 2, WT_RR = 3, WT_CORNERS = 4 };

enum wt_node {
    WT_NODE_DISC = 0,
    WT_NODE_RIM,
    WT_NODE_GAS,
    WT_NODE_LINER,
    WT_NODE_BULK,
    WT_NODE_SURF,
    WT_NODE_SIDE_SURF,
    WT_NODE_SIDE_BULK,
    WT_NODE_TPMS,
    WT_NODE_DISC_SURF,      /* rubbing surface layer (effect disc_surface) */
    WT_NODE_HUB,            /* hub and bell (effect hub_conduction) */
    WT_NODE_DISC_SENSOR,    /* disc sensor's junction (effect disc_sensor) */
    WT_NODE_PAD,            /* both pads (effect pad_node) */
    WT_NODE_SURF_IN,        /* inboard tread rib; WT_NODE_SURF is the centre one (effect tread_ribs) */
    WT_NODE_SURF_OUT,       /* outboard tread rib (effect tread_ribs) */
    WT_NODE_WELL_AIR,       /* wheel well's air (effect well_air) */
    WT_NODES
};

/*
 * The nodes on the brake side of the wheel (disc, its layers, its sensor,
 * the hub), which run far hotter than the tyre's: a bit per node, so a
 * caller that bounds temperatures (the app) takes each node's class from the
 * core instead of listing nodes by name.  A new node belongs to one side.
 */
#define WT_NODE_BIT(n) (1u << (unsigned)(n))
#define WT_BRAKE_NODES (WT_NODE_BIT(WT_NODE_DISC) | WT_NODE_BIT(WT_NODE_DISC_SURF) | \
                        WT_NODE_BIT(WT_NODE_HUB) | WT_NODE_BIT(WT_NODE_DISC_SENSOR) | \
                        WT_NODE_BIT(WT_NODE_PAD))

/* The wheel well's air is a node with well_air, and with sidewall_heating,
 * whose inboard wall it washes (MODEL.md S1). */
#define WT_WELL_AIR_NODE_EFFECTS (WT_EFFECT(WELL_AIR) | WT_EFFECT(SIDEWALL_HEATING))

/*
 * The nodes an effect set e (WT_EFFECT() bits) uses: every node but those
 * of the effects that are off (the others keep their start value).  A
 * constant with the effect set fixed (wt_params.h, WT_EFFECTS_FIXED).
 */
#define WT_NODE_IF(e, EFFECTS, n) ((((e) & (EFFECTS)) != 0u) ? WT_NODE_BIT(n) : 0u)
#define WT_NODES_USED(e)                                                                                    \
    (((WT_NODE_BIT(WT_NODES) - 1u) & ~(WT_NODE_BIT(WT_NODE_DISC_SURF) | WT_NODE_BIT(WT_NODE_HUB) |           \
                                      WT_NODE_BIT(WT_NODE_DISC_SENSOR) | WT_NODE_BIT(WT_NODE_SIDE_SURF) |   \
                                      WT_NODE_BIT(WT_NODE_SIDE_BULK) | WT_NODE_BIT(WT_NODE_TPMS) |          \
                                      WT_NODE_BIT(WT_NODE_PAD) | WT_NODE_BIT(WT_NODE_SURF_IN) |             \
                                      WT_NODE_BIT(WT_NODE_SURF_OUT) | WT_NODE_BIT(WT_NODE_WELL_AIR)))       \
     | WT_NODE_IF(e, WT_EFFECT(DISC_SURFACE), WT_NODE_DISC_SURF) | WT_NODE_IF(e, WT_EFFECT(HUB_CONDUCTION), WT_NODE_HUB) \
     | WT_NODE_IF(e, WT_EFFECT(DISC_SENSOR), WT_NODE_DISC_SENSOR)                                           \
     | WT_NODE_IF(e, WT_EFFECT(SIDEWALL_HEATING), WT_NODE_SIDE_SURF)                                        \
     | WT_NODE_IF(e, WT_EFFECT(SIDEWALL_HEATING), WT_NODE_SIDE_BULK)                                        \
     | WT_NODE_IF(e, WT_EFFECT(TPMS_LAG), WT_NODE_TPMS) | WT_NODE_IF(e, WT_EFFECT(PAD_NODE), WT_NODE_PAD)   \
     | WT_NODE_IF(e, WT_EFFECT(TREAD_RIBS), WT_NODE_SURF_IN) | WT_NODE_IF(e, WT_EFFECT(TREAD_RIBS), WT_NODE_SURF_OUT) \
     | WT_NODE_IF(e, WT_WELL_AIR_NODE_EFFECTS, WT_NODE_WELL_AIR))

/*
 * Two rates.  The fast nodes -- the disc, its rubbing layer and sensor, the
 * pads, the tread surface (its ribs) and the wheel well's air, time
 * constants of seconds and less, heated by friction -- are integrated every
 * tick.  The slow nodes -- rim, hub, gas, liner, bulk, sidewalls, TPMS body,
 * time constants of tens of seconds or more (the gas, of a few seconds,
 * follows the liner and rim) -- every WT_SLOW_EVERY ticks, with that many
 * ticks' gain (explicit Euler at the longer step; wt_params_compile checks
 * its stability).  Every term that reaches a slow node is evaluated on its
 * corner's slow tick; its fast node's side is held until the next one.  The
 * four corners' slow ticks are staggered (WT_SLOW_SLOT), so a tick does at
 * most one corner's slow work.
 */
#define WT_SLOW_NODES (WT_NODE_BIT(WT_NODE_RIM) | WT_NODE_BIT(WT_NODE_GAS) | WT_NODE_BIT(WT_NODE_LINER) | \
                       WT_NODE_BIT(WT_NODE_BULK) | WT_NODE_BIT(WT_NODE_SIDE_SURF) |                     \
                       WT_NODE_BIT(WT_NODE_SIDE_BULK) | WT_NODE_BIT(WT_NODE_TPMS) | WT_NODE_BIT(WT_NODE_HUB))
/* The phase (wt_model_t.slow_phase) at which corner c takes its slow tick. */
#define WT_SLOW_SLOT(c) ((unsigned)(c) * WT_SLOW_EVERY / WT_CORNERS)

/* The lateral acceleration the loads use is held within 3 g: no car on this
 * model's tyres corners harder, and beyond it the estimate is an artefact (the
 * free axle's wheels slipping under braking read as yaw).  It also keeps
 * Fy = a_y / g * Fz inside Q16.16 at any wheel load the DBC allows, so the
 * fixed build does not saturate where the double one does not, and bounds
 * the lateral terms (tests/c/test_range_proof.c). */
#define WT_A_LAT_MAX_MS2 WT_X_RATIO(29420, 1000)

/* The longitudinal acceleration the loads use is held within 3 g as well:
 * the bundled car (data/car.toml: a 1250 kg track car on Toyo R888R
 * semi-slicks, no downforce to speak of) brakes and accelerates at well
 * under 1.5 g, the IMU's own signal (DBC ALong) spans +-30 m/s^2, and beyond
 * it the derived estimate (d v_x / dt of the wheels) is an artefact: a
 * locking or spinning wheel, a speed step after a gap.  Like the lateral
 * bound it keeps every load, force and friction power made of a_x inside
 * its type unsaturated (tests/c/test_range_proof.c, test_long_chain_fits).
 * Held as a_y is: silently, per tick, the filter state too (so a spike
 * does not linger in it). */
#define WT_A_LONG_MAX_MS2 WT_A_LAT_MAX_MS2

/* Inputs of one tick, in model units. */
typedef struct {
    wt_x_t omega_rad_s[WT_CORNERS];
    wt_x_t p_brake_bar[WT_AXLES];
    wt_x_t a_long_ms2;          /* used when imu_valid */
    wt_x_t a_lat_ms2;           /* used when imu_valid */
    wt_x_t yaw_rate_rad_s;      /* used when imu_valid */
    uint8_t imu_valid;
    wt_x_t throttle_frac;       /* 0..1 */
    wt_x_t t_air_k;
    wt_x_t t_track_k;
    wt_x_t blanking_frac[WT_CORNERS];  /* 0 open .. 1 closed */
} wt_model_inputs_t;

/* Kinematic and load estimate of one corner (paper 000, Figure 3). */
typedef struct {
    wt_x_t v_wheel_ms;      /* omega * R */
    wt_x_t fz_n;
    wt_x_t fx_n;            /* < 0 braking */
    wt_x_t fy_n;
    wt_x_t v_slide_long_ms; /* omega * R - ground speed of this wheel */
    wt_x_t v_slide_lat_ms;  /* v_x * |alpha| */
    wt_w_t q_brake_w;       /* friction power into the disc, eq 6 */
    wt_w_t q_fp_w;          /* friction power into the tread */
    wt_w_t q_sel_w;         /* strain energy loss */
    wt_x_t patch_factor;    /* contact-patch length / nominal (contact_patch), 1 without */
    wt_w_t q_pad_w;         /* friction power into the pads, 1 - eta of eq 6 (pad_node) */
    wt_x_t rib_shift;       /* u/3: load share moved to the inboard rib (tread_ribs) */
} wt_corner_loads_t;

/* The k_conv table's blanking interpolation, kept while the blanking share
 * and the air-speed segment stay: k_conv A at the segment's two speeds.
 * iv < 0 (a corner just started): none kept. */
typedef struct {
    wt_x_t blanking_frac;
    int32_t iv;
    wt_x_t g_lo, g_hi;
} wt_kconv_cache_t;

typedef struct {
    wt_tk_t t_node[WT_NODES];
    wt_w_t q_held[WT_NODES];    /* the slow terms' flow into each fast node, since the last slow tick
                                 * (a slow node's entry: its network sum on that tick, for its step) */
    wt_x_t p_gauge_kpa;         /* at the last slow tick (the gas changes only then) */
    wt_ratio_t p_abs_per_k;     /* ideal-gas reference, kPa/K */
    wt_corner_loads_t loads;
    wt_kconv_cache_t kconv;
    uint8_t started;
} wt_corner_state_t;

/* Outputs of one corner. */
typedef struct {
    wt_x_t t_liner_k;
    wt_x_t p_gauge_kpa;
    wt_x_t t_gas_k;         /* as the TPMS reads it: lagged with tpms_lag */
    wt_x_t t_disc_k;        /* as the disc sensor reads it (disc_surface, disc_sensor) */
    wt_x_t t_rim_k;
    wt_x_t t_bulk_k;
    wt_x_t t_surf_k;        /* with tread_ribs the mean of the three ribs */
} wt_corner_out_t;

/* The parameters' conductances of the fast terms, prepared for wt_flux
 * (wt_num.h wt_cond) at init: one shift fewer a flux, every tick. */
typedef struct {
    wt_cond_t disc_surf_core[WT_AXLES], pad_face[WT_AXLES], pad_air[WT_AXLES];
    wt_cond_t road, disc_sensor;
} wt_model_conds_t;

typedef struct {
    const wt_params_t *params;
    wt_gain_t gain[WT_AXLES][WT_NODES];  /* dt/C per node, gathered from params at init; 0 for nodes not used */
    uint8_t node[WT_NODES];     /* the nodes the effect set uses (the others hold their start value) */
    uint8_t n_nodes;
    wt_share_t conv_face_share[WT_AXLES];    /* conv_face_frac and sensor_core_weight, prepared (wt_num.h wt_share) */
    wt_share_t sensor_core_share[WT_AXLES];
    wt_model_conds_t cond;
    wt_corner_state_t corner[WT_CORNERS];
    wt_x_t v_x_ms;          /* vehicle speed estimate */
    wt_x_t a_x_ms2;         /* used longitudinal acceleration */
    wt_x_t a_y_ms2;         /* used lateral acceleration */
    wt_x_t dv_side_ms;      /* yaw rate * track / 2: right wheels' excess speed */
    wt_x_t v_x_prev_ms;
    uint8_t have_prev;
    uint8_t slow_phase;     /* 0 .. WT_SLOW_EVERY - 1: the next tick's; corner c's slow tick at WT_SLOW_SLOT(c) */
    uint8_t slow_corner;    /* the corner the last step took its slow tick, WT_CORNERS if none */
} wt_model_t;

void wt_model_init(wt_model_t *m, const wt_params_t *params);

/* Start a corner at a soaked state: all tyre and rim nodes at t_gas_k, the
 * disc at t_air_k; p_gauge_kpa and t_gas_k fix the gas law reference. */
void wt_model_start_corner(wt_model_t *m, int corner, wt_x_t t_gas_k,
                           wt_x_t p_gauge_kpa, wt_x_t t_air_k);

void wt_model_step(wt_model_t *m, const wt_model_inputs_t *in);

/* A caller that changed a corner's node temperatures itself (the app's
 * bound on them) tells the model so: what it derives from them between
 * slow ticks (the gas pressure) is derived again. */
void wt_model_corner_changed(wt_model_t *m, int corner);

void wt_model_output(const wt_model_t *m, int corner, wt_corner_out_t *out);

#ifdef WT_REFERENCE_DOUBLE
/* Heat stored in a corner relative to 0 K, J: sum of C_i * T_i over the
 * nodes of the corner (C_i = dt / gain_i), not the TPMS and disc sensors,
 * which only observe; the disc surface layer and the hub count only with
 * their effects on (otherwise they hold no heat of the corner); and the heat
 * in transit between the rates (held flows the fast nodes are still to
 * take).  For the energy-conservation tests. */
double wt_model_corner_heat_j(const wt_model_t *m, int corner);
#endif

#endif /* WT_MODEL_H */
