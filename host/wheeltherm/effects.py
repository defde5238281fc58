"""What diagnose may change in a parameter set: calibration knobs and the
coefficient that comes with each effect of the catalogue.

A knob is one number the fit moves.  ``value`` knobs set one schema field;
``scale`` knobs multiply a group of fields (both axles, a whole table) and
start at 1.  The brake convection table ``kconv_w_m2k`` is shaped by two
knobs at once, so it is rebuilt from the starting table every time:
    k = s * (k_open + d * (k_b - k_open))
with s = ``brake.front.kconv_scale`` or ``brake.rear.kconv_scale`` (the
axle's whole table) and d =
``brake.blanking_depth`` (how much of the tabled blanking loss is real;
row 0, the open duct, is left alone).

The effects and their names come from the core (``WT_EFFECTS`` through the
reference library); ``EFFECT_COEFFICIENT`` only says which knob each one
brings.  An effect the project adds without an entry here is still tried, as
a plain switch with nothing fitted.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .core import library
from .params import Phys

AXLES = ("front", "rear")
KCONV_FIELDS = tuple(f"brake.{a}.kconv_w_m2k" for a in AXLES)
KCONV_SCALES = tuple(f"brake.{a}.kconv_scale" for a in AXLES)
BLANKING_DEPTH = "brake.blanking_depth"
DUCT_VANE_RATIO = "brake.duct_vane_area_ratio"
KCONV_ROWS = 5  # WT_KCONV_NB: blanking 0, 25, ... 100 %; row 0 is the open duct
# Bounds of a knob, as factors on its starting value.
FACTOR_LO, FACTOR_HI = 0.2, 5.0


@dataclass(frozen=True)
class Knob:
    name: str                 # label in reports and JSON
    fields: tuple[str, ...]   # schema fields it moves
    scale: bool               # True: multiplies the fields, starts at 1
    hi_abs: float | None = None  # physical upper bound of the value
    lo_abs: float | None = None  # physical lower bound of the value
    start_if_zero: float | None = None  # a value knob's start where the parameter set has it at 0 (off)


# Physical bounds (notes/physics-parameters.md): cavity convection 10-60
# W/m2K (widened to 5-100), outside forced convection 5.9 + 3.7 v within a
# factor of two, pads 0.25-0.7, cast-iron race discs 3-12 kg, SEL / (Fz v)
# of a road/semi-slick tyre 0.003-0.04.
KNOBS: dict[str, Knob] = {k.name: k for k in (
    Knob("tyre.h_in_w_m2k", ("tyre.h_in_w_m2k",), False, 100.0, 5.0),
    Knob("tyre.h_out_per_v", ("tyre.h_out_per_v",), False, 7.5, 1.8),
    # the whole law h = a + b v, inside (cavity) and outside
    Knob("tyre.h_in_scale", ("tyre.h_in_w_m2k", "tyre.h_in_per_v"), True, 4.0, 0.25),
    Knob("tyre.h_out_scale", ("tyre.h_out_w_m2k", "tyre.h_out_per_v"), True, 2.5, 0.4),
    Knob("brake.front.pad_mu", ("brake.front.pad_mu",), False, 0.7, 0.25),
    Knob("brake.rear.pad_mu", ("brake.rear.pad_mu",), False, 0.7, 0.25),
    Knob("brake.front.disc_mass_kg", ("brake.front.disc_mass_kg",), False, 12.0, 3.0),
    Knob("brake.rear.disc_mass_kg", ("brake.rear.disc_mass_kg",), False, 12.0, 2.0),
    Knob("brake.surf_layer_scale", ("brake.front.surf_layer_mm", "brake.rear.surf_layer_mm"), True, 2.5, 0.3),
    Knob("brake.hub_scale", ("brake.front.hub_g_w_k", "brake.rear.hub_g_w_k",
                             "brake.front.hub_rim_w_k", "brake.rear.hub_rim_w_k"), True),
    Knob("brake.rad_ambient_scale", ("brake.front.rad_ambient_area_m2", "brake.rear.rad_ambient_area_m2"), True),
    Knob("brake.duct_to_rim_frac", ("brake.front.duct_to_rim_frac", "brake.rear.duct_to_rim_frac"), False, 0.5),
    Knob("tyre.patch_load_exp", ("tyre.patch_load_exp",), False, 2.0),
    Knob("brake.pad_mu_temp_scale", ("brake.front.pad_mu_per_100k", "brake.rear.pad_mu_per_100k"), True, 6.0, 0.1),
    Knob(KCONV_SCALES[0], KCONV_FIELDS[:1], True, 4.0, 0.25),
    Knob(KCONV_SCALES[1], KCONV_FIELDS[1:], True, 4.0, 0.25),
    Knob(BLANKING_DEPTH, KCONV_FIELDS, True),
    # A_duct / A_vane, the shape of the duct flow against blanking (docs/MODEL.md D6):
    # 0.3 is close to linear, 12 keeps the flow until the tape covers ~90 %
    Knob(DUCT_VANE_RATIO, tuple(f"brake.{a}.duct_vane_area_ratio" for a in AXLES), False, 12.0, 0.3),
    Knob("brake.view_factor_scale", ("brake.front.view_factor", "brake.rear.view_factor"), True),
    Knob("brake.k_cond_scale", ("brake.front.k_cond_w_k", "brake.rear.k_cond_w_k"), True),
    Knob("rim.area_in_m2", ("rim.area_in_m2",), False),
    Knob("tyre.fp_to_tyre", ("tyre.fp_to_tyre",), False, 1.0),
    Knob("tyre.sel_coeff", ("tyre.sel_coeff",), False, 0.04, 0.003),
    # SEL of the interaction forces per (F_t/Fz)^2 (MODEL.md T3): braking and cornering
    # phases against rolling pin it apart from sel_coeff
    Knob("tyre.sel_mu2_coeff", ("tyre.sel_mu2_coeff",), False, 0.45, 0.001),
    Knob("tyre.road_h_w_m2k", ("tyre.road_h_w_m2k",), False),
    Knob("tyre.exhaust_h_w_m2k", ("tyre.exhaust_h_w_m2k",), False),
    Knob("tyre.sel_to_side", ("tyre.sel_to_side",), False, 1.0),
    # sidewall_heating (MODEL.md S1): the beads' conductance between rim and sidewall, per bead
    # (0 in the schema: a second rim-to-gas path, it displaces rim_to_gas; 1.5 W/K est. where a
    # car's data call for it), and the share of the sidewalls' outside the wheel well's air washes
    Knob("tyre.bead_g_w_k", ("tyre.bead_g_w_k",), False, 20.0, 0.1, 1.5),
    Knob("tyre.sidewall_well_frac", ("tyre.sidewall_well_frac",), False, 1.0, 0.05),
    Knob("tyre.tpms_tau_s", ("tyre.tpms_tau_s",), False),
    # the carcass's growth with pressure (MODEL.md T2): TPMS pressure against TPMS temperature pins it
    # (0 in data/params.toml, the papers' rigid cavity; fitted from ~1 %/bar, est.)
    Knob("tyre.cavity_growth_per_bar", ("tyre.cavity_growth_per_bar",), False, 0.05, 0.001, 0.01),
    # pad_node (MODEL.md P2): the pads' cooling through edges, pistons and caliper, 1 W/K (est.)
    Knob("brake.pad_cooling_scale", ("brake.front.pad_air_w_k", "brake.rear.pad_air_w_k"), True),
    # tread_ribs (MODEL.md T4): load moved to the inboard rib per rad of camber, 4 (est.)
    Knob("tyre.rib_shift_per_rad", ("tyre.rib_shift_per_rad",), False, 20.0, 0.5),
    # the air through the wheel well (MODEL.md W1): how much of the disc's convected heat stays
    # in the well air the rim and hub see (a smaller flow, a hotter well), and the duct's share
    # of that flow (a larger share, a well that heats up more as the tape closes the duct);
    # 2.5x both default areas is the fixed build's conductance limit at top speed
    # (wt_params_compile)
    Knob("brake.well_flow_scale", tuple(f"brake.{a}.{k}" for a in AXLES
                                        for k in ("well_flow_area_m2", "well_floor_kg_s")), True, 2.5, 0.2),
    Knob("brake.well_duct_scale", tuple(f"brake.{a}.duct_area_m2" for a in AXLES), True, 2.5, 0.2),
    # pad_mu_fade (MODEL.md P3): mu / mu_0 lost per 100 K above the fade onset, 0.15 (est.);
    # 3x is wt_params_compile's bound 0.45
    Knob("brake.pad_fade_scale", tuple(f"brake.{a}.pad_fade_per_100k" for a in AXLES), True, 3.0, 0.1),
)}

EFFECT_COEFFICIENT: dict[str, str | None] = {
    "brake_radiation": "brake.view_factor_scale",
    "brake_conduction": "brake.k_cond_scale",
    "blanking_cooling": BLANKING_DEPTH,
    "rim_to_gas": "rim.area_in_m2",
    "friction_power": "tyre.fp_to_tyre",
    "strain_energy_loss": "tyre.sel_coeff",
    "road_conduction": "tyre.road_h_w_m2k",
    "exhaust_heating": "tyre.exhaust_h_w_m2k",
    "sidewall_heating": "tyre.sel_to_side",
    "tpms_lag": "tyre.tpms_tau_s",
    "disc_surface": "brake.surf_layer_scale",
    "disc_sensor": None,
    "disc_ambient_radiation": "brake.rad_ambient_scale",
    "hub_conduction": "brake.hub_scale",
    "duct_air_heating": "brake.duct_to_rim_frac",
    "contact_patch": "tyre.patch_load_exp",
    "pad_mu_temperature": "brake.pad_mu_temp_scale",
    "sel_force": "tyre.sel_mu2_coeff",
    "pad_node": "brake.pad_cooling_scale",
    "tread_ribs": "tyre.rib_shift_per_rad",
    "well_air": "brake.well_flow_scale",
    # disc_cp_temperature (MODEL.md D7): c(T) is the iron's, from its data sheet (c at 20 and
    # at 700 degC); a session's temperatures would trade its slope against the disc mass
    "disc_cp_temperature": None,
    "pad_mu_fade": "brake.pad_fade_scale",
}

# Effects diagnose's search does not switch on by itself: each is used when a
# parameter set turns it on, and then its coefficient is calibrated.
# sel_force (MODEL.md T3): on the truth's 10-minute circuit session it scores
# 2.3 and is named, but it outranks a hidden exhaust_heating and on the
# held-out half of fidelity seed 3 it raises the pressure RMSE 4.4 -> 11.8 mbar.
# tread_ribs (MODEL.md T4): the ribs' mean follows the mono-node balance, so
# liner, gas and pressure move by < 0.01 degC / 0.01 mbar: nothing a session's
# CAN signals could name, only a candidate's fit to pay for.
# well_air (MODEL.md W1): another path from the disc to the rim, so it competes with the
# removed brake_radiation / rim_to_gas blind cases, and on the held-out halves of fidelity
# seeds 3 and 8 it does not pay (pressure 4.4 -> 8.2 and 5.0 -> 9.1 mbar).
# disc_cp_temperature and pad_mu_fade (MODEL.md D7, P3): calibrated with them on, knobs
# sit on their bounds, with or without the well air over the inboard sidewall (S1; the
# figures above tests/py/test_blanking.py's accuracy test); searched, they change what
# every session names (on the two-duty session of test_blanking.py,
# with pad_mu_fade on, diagnose names disc_cp_temperature and duct_air_heating).
NOT_SEARCHED: tuple[str, ...] = ("sel_force", "tread_ribs", "well_air", "disc_cp_temperature", "pad_mu_fade")

# Effects whose term does not vanish with their coefficient: at its lower bound each still
# adds what the calibration lacks (sidewall_heating: the walls' nodes, their heat capacity
# and their exchange with gas, rim and air; contact_patch: the patch's pressure term,
# ``tyre.patch_pressure_exp``, beside its coefficient's load term), so barely on it does not
# contain the calibration, and a fit that ends above the calibration's cost has not
# thereby failed to converge (``diagnose.search._try_candidate``).  Stepped on regardless,
# sidewall_heating's screen reaches the proper fits with tpms_lag hidden on fidelity seed 3,
# and its proper fit outscores tpms_lag's there (held-out 2.46 against 1.36, fit part +0.22
# against +1.52): the walls' heat capacity between gas and rim stands in for the sensor's lag.
NOT_NESTED: tuple[str, ...] = ("sidewall_heating", "contact_patch")

# Effects whose term works through another's: hub_conduction (MODEL.md D3) is the hub's heat
# capacity in brake_conduction's path (the disc's conduction into the wheel, as the truth's one
# switch has it), and without that path the hub conducts to nothing.  A candidate brings the
# effect it works through (``diagnose.search._candidate_phys``).
WORKS_THROUGH: dict[str, tuple[str, ...]] = {"hub_conduction": ("brake_conduction",)}

# Always calibrated: the convection coefficients and pad friction, which every
# car file guesses and every session pins down.
BASE_KNOBS: tuple[str, ...] = ("brake.front.pad_mu", "brake.rear.pad_mu", *KCONV_SCALES)

# Effects whose coefficient the calibration fits whenever they are on: the
# disc's own structure, which no car sheet gives.
CALIBRATED_EFFECTS: tuple[str, ...] = ("disc_surface", "hub_conduction", "disc_ambient_radiation", "well_air",
                                       "pad_mu_fade")

# Knobs an effect brings beyond its coefficient, fitted with it.
EFFECT_MORE_KNOBS: dict[str, tuple[str, ...]] = {"well_air": ("brake.well_duct_scale",)}

# What a team calibrates on a car (issue 7 item 2): disc heat capacity, pad
# mu and brake cooling per axle, the heat paths to the rim (radiation view
# factor and bell/hub conduction), the tyre's inner and outer heat transfer,
# the SEL scale.  Effect coefficients join when their effect is on.
CALIBRATION_KNOBS: tuple[str, ...] = (
    "brake.front.disc_mass_kg", "brake.rear.disc_mass_kg",
    "brake.front.pad_mu", "brake.rear.pad_mu", *KCONV_SCALES,
    "brake.view_factor_scale", "brake.k_cond_scale",
    "tyre.h_in_scale", "tyre.h_out_scale", "tyre.sel_coeff", "tyre.cavity_growth_per_bar",
    "tyre.sel_mu2_coeff",
)


def calibration_knobs(phys: Phys, blanking_pct: Iterable[float] = ()) -> list[str]:
    """CALIBRATION_KNOBS a parameter set can use, plus the coefficients of its
    effects that are on: a knob whose effect is off moves nothing (it would
    only show as undetermined) and stays out.  A session whose fit part runs
    the duct at two or more blanking levels (``blanking_pct``), one of them
    part-blanked, also fits the shape of the duct's flow against blanking:
    the end levels pin the convection scale, the level between the area
    ratio."""
    effect_of = {k: e for e, k in EFFECT_COEFFICIENT.items() if k}
    on = phys.effects()
    names = [k for k in CALIBRATION_KNOBS if on.get(effect_of.get(k, ""), True)]
    levels = set(blanking_pct)
    if len(levels) >= 2 and any(0.0 < b < 100.0 for b in levels) and on.get("blanking_cooling", True):
        names.append(DUCT_VANE_RATIO)
    for e in CALIBRATED_EFFECTS:
        for k in (EFFECT_COEFFICIENT.get(e), *EFFECT_MORE_KNOBS.get(e, ())):
            if on.get(e) and k and k not in names:
                names.append(k)
    return names


def effect_names() -> list[str]:
    return list(library("ref").effect_names)


def coefficient_of(effect: str) -> str | None:
    return EFFECT_COEFFICIENT.get(effect)


class KnobSpace:
    """Knob values <-> parameter sets, relative to a starting parameter set.

    The fit works on theta = log(value / start): positive values, steps of
    comparable size for every knob, bounds as factors.  ``held``: knobs set
    to these values (relative to ``start`` as every knob is) and not moved:
    a fit of some knobs with the others where an earlier fit left them.
    """

    def __init__(self, start: Phys, names: list[str], held: dict[str, float] | None = None) -> None:
        self.start = start
        self.names = list(names)
        self.held = {k: v for k, v in (held or {}).items() if k not in self.names}
        self.x0 = np.array([1.0 if KNOBS[n].scale else self._start_value(start, KNOBS[n])
                            for n in self.names])
        lo = np.full(len(self.names), math.log(FACTOR_LO))
        hi = np.full(len(self.names), math.log(FACTOR_HI))
        for i, n in enumerate(self.names):
            knob = KNOBS[n]
            top = self._hi_abs(knob)
            if top is not None:
                hi[i] = min(hi[i], math.log(top / self.x0[i]))
            if knob.lo_abs is not None:
                lo[i] = max(lo[i], math.log(knob.lo_abs / self.x0[i]))
            if lo[i] > 0.0 or hi[i] < 0.0:
                # the start lies outside the physical range: the range wins
                # but keeps the start's side reachable
                lo[i], hi[i] = min(lo[i], 0.0), max(hi[i], 0.0)
        self.lo, self.hi = lo, hi

    @staticmethod
    def _start_value(start: Phys, knob: Knob) -> float:
        v = float(start[knob.fields[0]])
        return knob.start_if_zero if v == 0.0 and knob.start_if_zero is not None else v

    def _hi_abs(self, knob: Knob) -> float | None:
        if knob.name == "tyre.sel_to_side":
            return 1.0 - float(self.start["tyre.sel_to_liner"])
        if knob.name == "brake.view_factor_scale":
            return 1.0 / max(float(self.start[f]) for f in knob.fields)
        if knob.name == "brake.surf_layer_scale":
            # the layer stays thinner than the cheek (wt_params_compile)
            room = 0.9 * min(float(self.start[f"brake.{a}.cheek_mm"]) / float(self.start[f"brake.{a}.surf_layer_mm"])
                             for a in AXLES)
            return min(room, knob.hi_abs) if knob.hi_abs is not None else room
        if knob.name == BLANKING_DEPTH:
            return 1.5
        return knob.hi_abs

    def values(self, theta: np.ndarray) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, self.x0 * np.exp(theta))}

    def theta(self, values: dict[str, float]) -> np.ndarray:
        t = np.array([math.log(values[n] / x0) if n in values else 0.0
                      for n, x0 in zip(self.names, self.x0)])
        return np.clip(t, self.lo, self.hi)

    def all_values(self, theta: np.ndarray) -> dict[str, float]:
        """The held knobs' values and the moved ones' (``values``)."""
        return {**self.held, **self.values(theta)}

    def phys(self, theta: np.ndarray) -> Phys:
        # every knob at once: the k_conv table is shaped by two knobs (module docstring)
        return apply(self.start, self.all_values(theta))


def apply(start: Phys, values: dict[str, float]) -> Phys:
    """A copy of start with the knobs set (unlisted knobs keep their start)."""
    phys = start.copy()
    for name, v in values.items():
        knob = KNOBS[name]
        if knob.fields[0] in KCONV_FIELDS:
            continue
        for f in knob.fields:
            phys[f] = start[f] * v if knob.scale else v
    d = values.get(BLANKING_DEPTH, 1.0)
    for f, scale in zip(KCONV_FIELDS, KCONV_SCALES):
        s = values.get(scale, 1.0)
        if s != 1.0 or d != 1.0:
            table = np.asarray(start[f]).reshape(KCONV_ROWS, -1)
            open_row = table[0:1, :]
            phys[f] = (s * (open_row + d * (table - open_row))).reshape(-1)
    return phys
