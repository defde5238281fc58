#!/usr/bin/env python3
"""Generate a sample track session: scenario, truth, sensors.

Scenario (paper 000's test procedure on a small circuit): two warm-up laps,
then per run one out-lap and test laps whose two main straights are held at
90, 130 (brake balance 60, 65, 55 %) and 170 km/h, with a standstill in the
pits between runs where the brake-duct blanking changes (100, 67, 33, 0 %
by default). Runs repeat, cycling the blanking levels, until --duration.

Truth: tools/truth/ (libwheeltherm_truth, an independent simulator that
shares nothing with firmware/core; equations in tools/truth/README.md),
driven through tools/truth/wtruth.py. This file holds no thermal physics: it
plans the driver's speed, accelerations, brake balance and throttle, hands
them to the truth (which finds wheel loads, slips, wheel speeds and the brake
pressure the driver needs), and samples the truth's sensors.

Sensors: TPMS sample-and-hold at ~1 Hz with jitter and 0.25 s radio latency
(1 mbar and 0.1 degC resolution, calibrated-sensor noise and offsets), IR
liner and disc thermocouple at 10 Hz; inputs at 100 Hz rounded to the DBC
resolutions.

    .venv/bin/python tools/gen_session.py --duration 1200 --seed 3 --air-temp 15 \
        --hidden-effect exhaust_heating --out /tmp/x.csv
"""

from __future__ import annotations

import argparse
import logging
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent / "truth"))

import wtruth  # noqa: E402  (tools/truth/wtruth.py)
from wtruth import Params, Truth  # noqa: E402

from wheeltherm.core import C_TO_K  # noqa: E402
from wheeltherm.errors import WheelthermError  # noqa: E402
from wheeltherm.session import CORNERS, Session, write_session  # noqa: E402

log = logging.getLogger("gen_session")

ROOT = Path(__file__).resolve().parents[1]
RATE_HZ = 100.0
DT_S = 1.0 / RATE_HZ
G = 9.80665

# --- vehicle dynamics of the scenario (not thermal physics) ----------------------
POWER_W = 180e3
CDA_M2 = 0.70
RHO_AIR = 1.2
ROLL_RESIST = 0.015
A_TRACTION_MS2 = 5.0
V_FREE_MS = 60.0            # cap where the lap sets no straight speed
DS_M = 1.0
PIT_STOP_S = 20.0
GRID_WAIT_S = 5.0


@dataclass(frozen=True)
class Segment:
    length_m: float
    radius_m: float = 0.0   # 0: straight; > 0 left, < 0 right
    held: bool = False      # a main straight: the test lap holds its speed here


# A 0.94 km club circuit: two main straights, a hairpin, medium and fast bends.
CIRCUIT: tuple[Segment, ...] = (
    Segment(400.0, held=True),
    Segment(50.0, -16.0),       # T1 hairpin right
    Segment(70.0),
    Segment(60.0, 40.0),        # T2 left
    Segment(200.0, held=True),
    Segment(45.0, -22.0),       # T3 right
    Segment(50.0),
    Segment(60.0, 55.0),        # T4 fast left onto the main straight
)


@dataclass(frozen=True)
class Lap:
    label: str
    v_held_ms: float | None     # None: the driver's pace everywhere
    v_cap_ms: float             # cap on every straight
    brake_balance: float        # front share
    a_brake_g: float
    a_lat_g: float


WARMUP = Lap("warm-up", None, 30.0, 0.60, 0.65, 0.75)
OUTLAP = Lap("out-lap", None, 33.0, 0.60, 0.75, 0.85)
TEST_LAPS: tuple[Lap, ...] = (
    Lap("90 km/h BB60", 90 / 3.6, V_FREE_MS, 0.60, 1.15, 1.20),
    Lap("130 km/h BB60", 130 / 3.6, V_FREE_MS, 0.60, 1.15, 1.20),
    Lap("130 km/h BB65", 130 / 3.6, V_FREE_MS, 0.65, 1.15, 1.20),
    Lap("130 km/h BB55", 130 / 3.6, V_FREE_MS, 0.55, 1.15, 1.20),
    Lap("170 km/h BB60", 170 / 3.6, V_FREE_MS, 0.60, 1.20, 1.20),
)


@dataclass(frozen=True)
class Car:
    """What the driver's plan needs of the car (the truth's own numbers)."""
    mass_kg: float
    r_tyre_m: float
    cold_pressure_bar: float


def car_from_truth(par: Params) -> Car:
    return Car(par["vehicle.mass_kg"], par["tyre.radius_free_m"], par["tyre.reference_pressure_bar"])


# --- scenario ----------------------------------------------------------------------

def run_plan(i: int, blanking_levels: list[float]) -> tuple[float, list[Lap]]:
    """Run i (from 0): its blanking level and laps. The first run starts the
    session with two warm-up laps, later runs leave the pits with an out-lap."""
    laps = ([WARMUP, WARMUP] if i == 0 else [OUTLAP]) + list(TEST_LAPS)
    return blanking_levels[i % len(blanking_levels)], laps


def _circuit_grid() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per metre of one lap: curvature (1/m, + left), held-straight mask, straight mask."""
    kappa, held, straight = [], [], []
    for seg in CIRCUIT:
        n = int(round(seg.length_m / DS_M))
        kappa.append(np.full(n, 0.0 if seg.radius_m == 0 else 1.0 / seg.radius_m))
        held.append(np.full(n, seg.held))
        straight.append(np.full(n, seg.radius_m == 0))
    k = np.concatenate(kappa)
    # clothoid-like entries: curvature ramps over ~20 m
    w = int(20 / DS_M)
    k_wrapped = np.concatenate([k[-w:], k, k[:w]])
    k_smooth = np.convolve(k_wrapped, np.ones(w) / w, mode="same")[w:-w]
    return k_smooth, np.concatenate(held), np.concatenate(straight)


def _run_profile(car: Car, laps: list[Lap], rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Speed over distance for one run from standstill to standstill, then over time at 100 Hz."""
    kappa1, held1, straight1 = _circuit_grid()
    n1 = kappa1.size
    v_lim, a_brk, bb, kappa = [], [], [], []
    for lap in laps:
        a_lat = lap.a_lat_g * G * (1.0 + 0.02 * rng.standard_normal())
        vl = np.sqrt(a_lat / np.maximum(np.abs(kappa1), 1e-6))
        vl = np.where(straight1, np.minimum(vl, lap.v_cap_ms), vl)
        if lap.v_held_ms is not None:
            # the driver holds the speed within ~1 km/h, with a slow wander
            s = np.arange(n1) * DS_M
            wander = 0.25 * np.sin(2 * np.pi * s / 170.0 + rng.uniform(0, 2 * np.pi))
            vl = np.where(held1, np.minimum(vl, lap.v_held_ms + wander), vl)
        v_lim.append(np.minimum(vl, V_FREE_MS))
        a_brk.append(np.full(n1, lap.a_brake_g * G * (1.0 + 0.03 * rng.standard_normal())))
        bb.append(np.full(n1, lap.brake_balance))
        kappa.append(kappa1)
    vlim = np.concatenate(v_lim)
    ab = np.concatenate(a_brk)
    vlim[0] = 0.0
    vlim[-1] = 0.0
    v = vlim.copy()
    for i in range(1, v.size):
        acc = min(A_TRACTION_MS2, POWER_W / (car.mass_kg * max(v[i - 1], 1.0)))
        acc -= (0.5 * RHO_AIR * CDA_M2 * v[i - 1] ** 2) / car.mass_kg + ROLL_RESIST * G
        v[i] = min(v[i], np.sqrt(max(v[i - 1] ** 2 + 2.0 * acc * DS_M, 0.0)))
    for i in range(v.size - 2, -1, -1):
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2.0 * ab[i] * DS_M))
    v_mid = np.maximum(0.5 * (v[1:] + v[:-1]), 0.05)
    t_s = np.concatenate([[0.0], np.cumsum(DS_M / v_mid)])
    s_m = np.arange(v.size) * DS_M
    t = np.arange(0.0, t_s[-1], DT_S)
    s_t = np.interp(t, t_s, s_m)
    idx = np.minimum((s_t / DS_M).astype(int), v.size - 1)
    return {
        "t": t,
        "v": np.interp(t, t_s, v),
        "kappa": np.concatenate(kappa)[idx],
        "bb": np.concatenate(bb)[idx],
    }


def _smooth(x: np.ndarray, n: int) -> np.ndarray:
    return np.convolve(np.pad(x, (n // 2, n - 1 - n // 2), mode="edge"), np.ones(n) / n, mode="valid")


def build_scenario(car: Car, duration_s: float | None, blanking_levels: list[float],
                   rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Vehicle speed, curvature, brake balance and blanking over 100 Hz ticks.

    Without a duration: one run per blanking level, ending in the pits."""
    n_total = int(round(duration_s * RATE_HZ)) if duration_s is not None else None
    pieces: list[dict[str, np.ndarray]] = []
    n = 0

    def standstill(seconds: float, blank_before: float, blank_after: float) -> None:
        """In the pits; the mechanics change the blanking half-way."""
        nonlocal n
        k = int(round(seconds * RATE_HZ))
        blank = np.where(np.arange(k) < k // 2, blank_before, blank_after)
        pieces.append({"v": np.zeros(k), "kappa": np.zeros(k), "bb": np.full(k, 0.6),
                       "blank": blank})
        n += k

    run = 0
    standstill(GRID_WAIT_S, blanking_levels[0], blanking_levels[0])
    while (n < n_total) if n_total is not None else (run < len(blanking_levels)):
        blank, laps = run_plan(run, blanking_levels)
        if run > 0:
            standstill(PIT_STOP_S, float(pieces[-1]["blank"][-1]), blank)
        prof = _run_profile(car, laps, rng)
        k = prof["t"].size
        pieces.append({"v": prof["v"], "kappa": prof["kappa"], "bb": prof["bb"],
                       "blank": np.full(k, blank)})
        n += k
        log.info("run %d: blanking %.0f %%, %.0f s: %s", run + 1, blank, k * DT_S,
                 ", ".join(lap.label for lap in laps))
        run += 1
    sc = {key: np.concatenate([p[key] for p in pieces])[:n_total] for key in pieces[0]}
    sc["t"] = np.arange(sc["v"].size) * DT_S
    return sc


def driver(car: Car, sc: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Accelerations, yaw rate and throttle from the speed profile. Wheel speeds
    and brake pressures are the truth's: they follow from its loads, slips and pads."""
    v = sc["v"]
    a_long = _smooth(np.gradient(v, DT_S), 15)
    a_lat = v ** 2 * sc["kappa"]
    yaw = v * sc["kappa"]
    resist = 0.5 * RHO_AIR * CDA_M2 * v ** 2 + np.where(v > 0.1, ROLL_RESIST * car.mass_kg * G, 0.0)
    drive = np.where(v > 0.1, np.maximum(car.mass_kg * a_long + resist, 0.0), 0.0)
    throttle = np.clip(drive * np.maximum(v, 8.0) / POWER_W, 0.0, 1.0)
    return {"a_long": a_long, "a_lat": a_lat, "yaw": yaw, "throttle": throttle}


def environment(t: np.ndarray, rng: np.random.Generator, air_c: float = 22.5,
                track_above_air_c: float = 9.0) -> tuple[np.ndarray, np.ndarray]:
    """Air within 2.5 degC of air_c and a warmer track, both drifting slowly."""
    knots_s = np.arange(0.0, t[-1] + 240.0, 120.0)
    drift = np.interp(t, knots_s, rng.normal(0.0, 0.4, knots_s.size))
    phase = rng.uniform(0.0, 2 * np.pi)
    t_air = air_c + 1.2 * np.sin(2 * np.pi * t / 7200.0 + phase) + drift
    t_track = t_air + track_above_air_c + 2.0 * np.sin(2 * np.pi * t / 5400.0 + phase + 1.0)
    return np.clip(t_air, air_c - 2.5, air_c + 2.5), t_track


# --- sensors ------------------------------------------------------------------------

TPMS_PERIOD_S, TPMS_JITTER_S = 1.0, 0.15
TPMS_LATENCY_TICKS = 25     # a reading goes on air ~0.25 s after the sensor took it
TPMS_P_NOISE_BAR, TPMS_P_OFFSET_BAR = 0.0015, 0.002
TPMS_T_NOISE_C, TPMS_T_OFFSET_C = 0.12, 0.3
IR_NOISE_C = 0.5
TC_NOISE_C = 0.5


def _quant(x: np.ndarray, step: float) -> np.ndarray:
    return np.round(x / step) * step


def _hold_at(n: int, ticks: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Sample-and-hold over n ticks of values taken at the given (increasing) ticks."""
    idx = np.searchsorted(ticks, np.arange(n), side="right") - 1
    return values[np.maximum(idx, 0)]


def tpms_ticks(n: int, rng: np.random.Generator) -> np.ndarray:
    """Update instants of one TPMS sensor: at the start, then every ~1 s with jitter."""
    count = int(n * DT_S / (TPMS_PERIOD_S - TPMS_JITTER_S)) + 2
    gaps = TPMS_PERIOD_S + rng.uniform(-TPMS_JITTER_S, TPMS_JITTER_S, count)
    gaps[0] = rng.uniform(0.05, TPMS_PERIOD_S)
    ticks = np.concatenate([[0], np.round(np.cumsum(gaps) * RATE_HZ).astype(int)])
    return ticks[ticks < n]


def sensors(truth_out: np.ndarray, rng: np.random.Generator) -> dict[str, np.ndarray]:
    n = truth_out.shape[0]
    ch: dict[str, np.ndarray] = {}
    for c, name in enumerate(CORNERS):
        tk = tpms_ticks(n, rng)
        taken = np.maximum(tk - TPMS_LATENCY_TICKS, 0)
        p_bar = truth_out[taken, c, wtruth.OUT_P_GAUGE] / 100.0
        p_bar = p_bar + rng.normal(0, TPMS_P_OFFSET_BAR) + rng.normal(0, TPMS_P_NOISE_BAR, tk.size)
        t_c = truth_out[taken, c, wtruth.OUT_TPMS] - C_TO_K
        t_c = t_c + rng.normal(0, TPMS_T_OFFSET_C) + rng.normal(0, TPMS_T_NOISE_C, tk.size)
        ch[f"pTyre{name}"] = _hold_at(n, tk, _quant(p_bar, 0.001))
        ch[f"TTyreGas{name}"] = _hold_at(n, tk, _quant(t_c, 0.1))
        for chan, col, noise in ((f"TLiner{name}", wtruth.OUT_LINER_IR, IR_NOISE_C),
                                 (f"TDisc{name}", wtruth.OUT_DISC_TC, TC_NOISE_C)):
            ticks = np.arange(int(rng.integers(0, 10)), n, 10)
            vals = truth_out[ticks, c, col] - C_TO_K + rng.normal(0, noise, ticks.size)
            ch[chan] = _hold_at(n, ticks, _quant(vals, 0.1))
    return ch


# --- the session --------------------------------------------------------------------

def truth_inputs(sc: dict[str, np.ndarray], dyn: dict[str, np.ndarray], t_air: np.ndarray,
                 t_track: np.ndarray) -> np.ndarray:
    """The truth's input matrix [n][wtruth.IN_COUNT] (SI units, K)."""
    n = sc["t"].size
    inputs = np.zeros((n, wtruth.IN_COUNT))
    inputs[:, wtruth.IN_V] = sc["v"]
    inputs[:, wtruth.IN_A_LONG] = dyn["a_long"]
    inputs[:, wtruth.IN_A_LAT] = dyn["a_lat"]
    inputs[:, wtruth.IN_YAW] = dyn["yaw"]
    inputs[:, wtruth.IN_BRAKE_BAL] = sc["bb"]
    inputs[:, wtruth.IN_THROTTLE] = dyn["throttle"]
    inputs[:, wtruth.IN_T_AIR] = t_air + C_TO_K
    inputs[:, wtruth.IN_T_TRACK] = t_track + C_TO_K
    inputs[:, wtruth.IN_BLANKING:wtruth.IN_BLANKING + 4] = (sc["blank"] / 100.0)[:, None]
    return inputs


def generate(duration_s: float | None, seed: int, blanking_levels: list[float],
             hidden_effects: list[str], car_path: Path | None, params_path: Path | None,
             truth: Truth | None = None, air_c: float = 22.5, track_above_air_c: float = 9.0,
             overrides: dict[str, float] | None = None) -> tuple[Session, np.ndarray]:
    """The session and the raw truth output [n][corner][wtruth.OUT_*].

    hidden_effects are switched on in the truth (the catalogue is the truth's:
    Truth().effect_names); car_path is the model's car sheet, whose hardware
    keys (wheelbase, track, pistons, disc radii) the truth takes unless
    params_path gives its own; overrides set truth parameters by full key."""
    truth = truth or Truth()
    as_given = truth.load_params(params_path, car_sheet=car_path).effects()
    for name in hidden_effects:
        if as_given.get(name):
            log.warning("effect %s is already on in the truth (%s)", name, params_path)
    par = truth.load_params(params_path, car_sheet=car_path, hidden=hidden_effects, overrides=overrides)
    car = car_from_truth(par)
    rng = np.random.default_rng(seed)

    sc = build_scenario(car, duration_s, blanking_levels, rng)
    dyn = driver(car, sc)
    t = sc["t"]
    t_air, t_track = environment(t, rng, air_c, track_above_air_c)
    n = t.size

    # tyres soaked in the garage a little above the air, set to the cold pressure there
    t_soak_k = t_air[0] + C_TO_K + 2.0 + rng.normal(0, 0.3, 4)
    p_set_kpa = 100.0 * (car.cold_pressure_bar + rng.normal(0, 0.01, 4))
    start = np.stack([t_soak_k, p_set_kpa], axis=1)
    out = truth.run(par, start, truth_inputs(sc, dyn, t_air, t_track))

    ch: dict[str, np.ndarray] = {}
    for c, name in enumerate(CORNERS):
        omega = out[:, c, wtruth.OUT_OMEGA]
        ch[f"nWheel{name}"] = _quant(omega + np.where(omega > 0.5, rng.normal(0, 0.02, n), 0.0),
                                     0.01).clip(0, 400)
        ch[f"blanking{name}"] = _quant(sc["blank"], 0.5)
    noise = rng.standard_normal((n, 2))
    for a, name in enumerate(("pBrakeF", "pBrakeR")):
        p = out[:, 2 * a, wtruth.OUT_P_BRAKE]
        ch[name] = _quant(np.clip(p + np.where(p > 0.5, 0.3 * noise[:, a], 0.0), 0.0, 250.0), 0.01)
    ch["aLong"] = _quant(dyn["a_long"] + rng.normal(0, 0.08, n), 0.001)
    ch["aLat"] = _quant(dyn["a_lat"] + rng.normal(0, 0.08, n), 0.001)
    ch["yawRate"] = _quant(dyn["yaw"] + rng.normal(0, 0.003, n), 0.0001)
    ch["rThrottle"] = _quant(100.0 * dyn["throttle"], 0.01)
    ch["TAir"] = _quant(t_air, 0.1)
    ch["TTrack"] = _quant(t_track, 0.1)
    ch.update(sensors(out, rng))
    return Session(np.round(t, 2), ch, source=f"gen_session seed {seed}"), out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float,
                    help="seconds; runs repeat, cycling the blanking levels (default: one run per level)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--blanking", type=float, nargs="+", default=[100.0, 67.0, 33.0, 0.0],
                    help="blanking per run, %% (0 open, 100 closed), cycled")
    ap.add_argument("--hidden-effect", action="append", default=[], metavar="NAME",
                    help="switch this catalogued effect on in the truth (repeatable)")
    ap.add_argument("--without-effect", action="append", default=[], metavar="NAME",
                    help="switch this effect off in the truth (repeatable)")
    ap.add_argument("--air-temp", type=float, default=22.5, help="mean air temperature, degC")
    ap.add_argument("--track-above-air", type=float, default=9.0, help="track minus air, degC")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="set a truth parameter, e.g. brake.front.disc_mass_kg=8.2 (repeatable)")
    ap.add_argument("--car", type=Path, default=ROOT / "data" / "car.toml",
                    help="the model's car sheet: hardware keys the truth file does not give")
    ap.add_argument("--truth-params", type=Path, default=ROOT / "data" / "truth_params.toml")
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--force", action="store_true", help="overwrite --out")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(name)s: %(message)s")
    try:
        if args.duration is not None and args.duration <= 0:
            raise ValueError("--duration must be > 0")
        if any(not 0.0 <= b <= 100.0 for b in args.blanking):
            raise ValueError("--blanking levels must be within 0..100 %")
        if not -30.0 <= args.air_temp <= 50.0:
            raise ValueError("--air-temp must be within -30..50 degC")
        overrides: dict[str, float] = {}
        for item in args.set:
            key, sep, value = item.partition("=")
            try:
                overrides[key.strip()] = float(value)
            except ValueError:
                raise ValueError(f"--set {item!r}: want KEY=NUMBER") from None
            if not sep:
                raise ValueError(f"--set {item!r}: want KEY=NUMBER")
        truth = Truth()
        for name in args.without_effect:
            if name not in truth.effect_names:
                raise ValueError(f"unknown effect {name!r}; known: {', '.join(truth.effect_names)}")
            overrides[f"effects.{name}"] = 0.0
        if args.out.exists() and not args.force:
            raise ValueError(f"{args.out}: exists; not overwritten (use --force)")
        t0 = time.perf_counter()
        session, _ = generate(args.duration, args.seed, args.blanking, args.hidden_effect,
                              args.car, args.truth_params, truth, args.air_temp, args.track_above_air,
                              overrides)
        t1 = time.perf_counter()
        write_session(args.out, session, overwrite=args.force)
        log.info("generated %.0f s in %.1f s, written in %.1f s", session.time[-1], t1 - t0,
                 time.perf_counter() - t1)
    except (WheelthermError, ValueError, OSError) as e:
        log.error("%s", e)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
