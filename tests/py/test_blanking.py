"""The blanking planner against the truth it did not make.

The truth is the independent simulator of tools/truth (through its own
Python side, tools/truth/wtruth.py, as tools/gen_session.py uses it): a test
session of it with two brake duties (the circuit's runs, then a stop-and-go
stint: two_duty_session) is calibrated by ``wheeltherm diagnose`` and the
planner, on that calibration, plans another day (warmer air and track) on a
track profile; the truth is
swept over the same plan and blanking levels, and its own optimum under the
same targets is what the planner's recommendation must come within one step
of.  Plans are short (ten laps of the stop-and-go circuit, about 12 minutes:
long enough for blanking to move the hot pressure) and sweeps coarse (10 %
steps) to keep the run time down.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from wheeltherm import blanking as bk
from wheeltherm import cli
from wheeltherm.core import C_TO_K, Model
from wheeltherm.params import load_phys
from wheeltherm.session import CORNERS, Session, write_session
from gen_module import gen_session as _load_generator

ROOT = Path(__file__).resolve().parents[2]
CAR = ROOT / "data" / "car.toml"
PARAMS = ROOT / "data" / "params.toml"
TRUTH = ROOT / "data" / "truth_params.toml"
CLUB = ROOT / "data" / "tracks" / "club.csv"
STOPGO = ROOT / "data" / "tracks" / "stopgo.csv"
CAL_SECONDS = 600.0
CAL_BLANKING = [100.0, 50.0, 0.0]
STEP = 10.0
PLAN_LAPS = 10
DAY_AIR_C, DAY_TRACK_C = 31.0, 47.0     # the day planned for
CAL_AIR_C, CAL_TRACK_C = 22.5, 31.5     # the calibration session's (gen_session's default day)


gen = _load_generator()
wtruth = sys.modules["wtruth"]     # tools/truth/wtruth.py, as gen_session imports it


# --- the truth on a plan ------------------------------------------------------------

BRAKE_BALANCE = 0.60    # the flying lap of data/tracks/*.csv


class TruthDay:
    """A track profile driven through the independent truth on the day.

    The truth takes the driver's inputs (speed, accelerations, yaw, brake
    balance, throttle) and makes its own wheel speeds and brake pressures;
    those, from its run with the duct open, are the plan the model is given,
    so model and truth drive the same laps."""

    def __init__(self, profile: Path, phys, laps: int, air_c: float, track_c: float) -> None:
        self.truth = wtruth.Truth()
        self.par = self.truth.load_params(TRUTH, car_sheet=CAR)
        shape = bk.plan_from_profile(profile, phys, laps)
        ch = shape.channels
        r = float(phys["vehicle.tyre_radius_m"])
        v = 0.5 * (ch["nWheelFL"] + ch["nWheelFR"]) * r    # the left/right split is symmetric
        n = v.size
        self.inputs = np.zeros((n, wtruth.IN_COUNT))
        self.inputs[:, wtruth.IN_V] = v
        self.inputs[:, wtruth.IN_A_LONG] = ch["aLong"]
        self.inputs[:, wtruth.IN_A_LAT] = ch["aLat"]
        self.inputs[:, wtruth.IN_YAW] = ch["yawRate"]
        self.inputs[:, wtruth.IN_BRAKE_BAL] = BRAKE_BALANCE
        self.inputs[:, wtruth.IN_THROTTLE] = ch["rThrottle"] / 100.0
        self.inputs[:, wtruth.IN_T_AIR] = air_c + C_TO_K
        self.inputs[:, wtruth.IN_T_TRACK] = track_c + C_TO_K
        # tyres cold-set to the car sheet's pressure, soaked at the air (as day_channels)
        self.start = np.array([[air_c + C_TO_K, 100.0 * float(phys["tyre.cold_pressure_bar"])]] * 4)
        self.moving = v > bk.MOVING_MS
        self._traces: dict[float, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        out = self.run(0.0)
        driving: dict[str, np.ndarray] = {"time": ch["time"]}
        for c, corner in enumerate(CORNERS):
            driving[f"nWheel{corner}"] = out[:, c, wtruth.OUT_OMEGA]
        driving["pBrakeF"] = out[:, 0, wtruth.OUT_P_BRAKE]
        driving["pBrakeR"] = out[:, 2, wtruth.OUT_P_BRAKE]
        for name in ("aLong", "aLat", "yawRate", "rThrottle"):
            driving[name] = ch[name]
        self.plan = bk.Plan(driving, shape.lap_starts, f"the truth's driving of {profile.name}")
        self.channels = bk.day_channels(self.plan, phys, air_c, track_c)

    def run(self, pct: float) -> np.ndarray:
        self.inputs[:, wtruth.IN_BLANKING:wtruth.IN_BLANKING + 4] = pct / 100.0
        return self.truth.run(self.par, self.start, self.inputs)

    def traces(self, pct: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The truth's sensors at one level (IR liner and disc thermocouple [°C],
        pressure [bar]), run once per level."""
        if pct not in self._traces:
            out = self.run(pct)
            self._traces[pct] = (out[:, :, wtruth.OUT_LINER_IR] - C_TO_K, out[:, :, wtruth.OUT_P_GAUGE] / 100.0,
                                 out[:, :, wtruth.OUT_DISC_TC] - C_TO_K)
        return self._traces[pct]

    def rows(self, targets: bk.Targets, levels: list[float]) -> dict[str, dict[float, bk.AxleFigures]]:
        """The truth's figures at each level through the planner's arithmetic (axle_figures)."""
        rows: dict[str, dict[float, bk.AxleFigures]] = {a: {} for a in bk.AXLES}
        for pct in levels:
            liner, p, disc = self.traces(pct)
            for axle, cs in bk.AXLE_CORNERS.items():
                idx = list(cs)
                rows[axle][pct] = bk.axle_figures(liner[:, idx], p[:, idx], disc[:, idx], self.moving,
                                                  self.plan.lap_starts, targets)
        return rows


# --- fixtures -------------------------------------------------------------------------


# --- a test session with two brake duties ----------------------------------------------
#
# The circuit's runs alone (front brakes 10.5 kW on average) do not pin what a
# stop-and-go plan (23 kW) needs: how the gas heat splits between the brakes'
# (through the rim) and the tyre's own, and how much of the tyre's own comes
# from braking and cornering (the SEL of the interaction forces, docs/MODEL.md
# T3).  A team runs both duties in one test session: the circuit runs at three
# tapes, then a stint on the stop-and-go layout at the same three, the tape
# changed in the pits.  The truth drives both; the calibration fits the first
# CAL_FIT_FRACTION of it (the circuit and most of the stint).

STINT_LAPS = 3
STINT_BLANKING = [100.0, 50.0, 0.0]
CAL_FIT_FRACTION = 0.9


def _piece(v: np.ndarray, a_long: np.ndarray, a_lat: np.ndarray, yaw: np.ndarray, throttle: np.ndarray,
           blank_pct: np.ndarray | float, bb: float = BRAKE_BALANCE) -> dict[str, np.ndarray]:
    return {"v": v, "a_long": a_long, "a_lat": a_lat, "yaw": yaw, "throttle": throttle,
            "bb": np.full(v.size, bb), "blank": np.broadcast_to(np.asarray(blank_pct, float), v.shape).copy()}


def _ramp(v_from: float, v_to: float, accel: float, blank_pct: float) -> dict[str, np.ndarray]:
    """A straight-line speed change at accel m/s^2 (the truth brakes for a slowing one)."""
    k = max(int(round(abs(v_to - v_from) / accel * gen.RATE_HZ)), 1)
    a = np.full(k, np.sign(v_to - v_from) * accel)
    z = np.zeros(k)
    return _piece(np.linspace(v_from, v_to, k), a, z, z, np.where(a > 0, 0.6, 0.0), blank_pct)


def _pit(blank_before: float, blank_after: float) -> dict[str, np.ndarray]:
    k = int(round(gen.PIT_STOP_S * gen.RATE_HZ))
    z = np.zeros(k)
    return _piece(z, z, z, z, z, np.where(np.arange(k) < k // 2, blank_before, blank_after))


def _stint(phys, blank_pct: float) -> dict[str, np.ndarray]:
    ch = bk.plan_from_profile(STOPGO, phys, STINT_LAPS).channels
    v = 0.5 * (ch["nWheelFL"] + ch["nWheelFR"]) * float(phys["vehicle.tyre_radius_m"])
    return _piece(v, ch["aLong"], ch["aLat"], ch["yawRate"], ch["rThrottle"] / 100.0, blank_pct)


def two_duty_session(seed: int) -> Session:
    """The circuit runs of gen_session (CAL_SECONDS, CAL_BLANKING), then the
    stop-and-go stint at STINT_BLANKING, in one drive of the truth, with
    gen_session's sensors."""
    truth = wtruth.Truth()
    par = truth.load_params(TRUTH, car_sheet=CAR)
    car = gen.car_from_truth(par)
    rng = np.random.default_rng(seed)
    sc = gen.build_scenario(car, CAL_SECONDS, CAL_BLANKING, rng)
    dyn = gen.driver(car, sc)
    pieces = [_piece(sc["v"], dyn["a_long"], dyn["a_lat"], dyn["yaw"], dyn["throttle"], sc["blank"])]
    pieces[0]["bb"] = sc["bb"]
    phys = load_phys(CAR, PARAMS)
    last = float(sc["blank"][-1])
    for pct in STINT_BLANKING:
        pieces.append(_ramp(float(pieces[-1]["v"][-1]), 0.0, 8.0, last))
        pieces.append(_pit(last, pct))
        stint = _stint(phys, pct)
        pieces.append(_ramp(0.0, float(stint["v"][0]), 4.0, pct))
        pieces.append(stint)
        last = pct
    pieces.append(_ramp(float(pieces[-1]["v"][-1]), 0.0, 8.0, last))
    drive = {k: np.concatenate([p[k] for p in pieces]) for k in pieces[0]}
    n = drive["v"].size
    t = np.arange(n) * gen.DT_S
    t_air, t_track = gen.environment(t, rng)
    scenario = {"t": t, "v": drive["v"], "bb": drive["bb"], "blank": drive["blank"]}
    dyn = {k: drive[k] for k in ("a_long", "a_lat", "yaw", "throttle")}
    # soaked a little above the air and set to the cold pressure, as gen_session's
    start = np.stack([t_air[0] + C_TO_K + 2.0 + rng.normal(0, 0.3, 4),
                      100.0 * (car.cold_pressure_bar + rng.normal(0, 0.01, 4))], axis=1)
    out = truth.run(par, start, gen.truth_inputs(scenario, dyn, t_air, t_track))
    ch: dict[str, np.ndarray] = {}
    for c, name in enumerate(CORNERS):
        omega = out[:, c, wtruth.OUT_OMEGA]
        ch[f"nWheel{name}"] = gen._quant(omega + np.where(omega > 0.5, rng.normal(0, 0.02, n), 0.0),
                                         0.01).clip(0, 400)
        ch[f"blanking{name}"] = gen._quant(scenario["blank"], 0.5)
    noise = rng.standard_normal((n, 2))
    for a, name in enumerate(("pBrakeF", "pBrakeR")):
        p = out[:, 2 * a, wtruth.OUT_P_BRAKE]
        ch[name] = gen._quant(np.clip(p + np.where(p > 0.5, 0.3 * noise[:, a], 0.0), 0.0, 250.0), 0.01)
    ch["aLong"] = gen._quant(dyn["a_long"] + rng.normal(0, 0.08, n), 0.001)
    ch["aLat"] = gen._quant(dyn["a_lat"] + rng.normal(0, 0.08, n), 0.001)
    ch["yawRate"] = gen._quant(dyn["yaw"] + rng.normal(0, 0.003, n), 0.0001)
    ch["rThrottle"] = gen._quant(100.0 * dyn["throttle"], 0.01)
    ch["TAir"] = gen._quant(t_air, 0.1)
    ch["TTrack"] = gen._quant(t_track, 0.1)
    ch.update(gen.sensors(out, rng))
    return Session(np.round(t, 2), ch, source=f"two-duty test session, seed {seed}")


# --- fixtures -------------------------------------------------------------------------


@pytest.fixture(scope="module")
def calibration_session(tmp_path_factory) -> Path:
    """The circuit runs alone (10 minutes, 100/50/0 %): what the planner reads laps from."""
    session = gen.generate(CAL_SECONDS, 11, CAL_BLANKING, [], CAR, TRUTH)[0]
    path = tmp_path_factory.mktemp("cal") / "cal.csv"
    write_session(path, session)
    return path


@pytest.fixture(scope="module")
def two_duty_calibration_session(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("cal2") / "two_duty.csv"
    write_session(path, two_duty_session(11))
    return path


def test_rear_rubbing_ring_from_the_car_sheets_radius() -> None:
    """data/car.toml gives the rear disc its own rubbing ring: the rear brake
    (paper 001's system 3) rubs at 105 mm against the front's 134, and the same
    pads (the same ring height) sweep 2 x 2 pi r_eff h, so its ring is smaller
    by r_eff,rear / r_eff,front (705 cm^2, not the schema's 900, the front's)."""
    phys = load_phys(CAR, PARAMS)
    ratio = float(phys["brake.rear.effective_radius_mm"]) / float(phys["brake.front.effective_radius_mm"])
    assert float(phys["brake.rear.disc_rub_area_cm2"]) == pytest.approx(
        float(phys["brake.front.disc_rub_area_cm2"]) * ratio, abs=0.1)


@pytest.fixture(scope="module")
def calibrated(two_duty_calibration_session: Path, tmp_path_factory) -> Path:
    """diagnose on the two-duty session, from data/params.toml with sel_force on
    (the SEL of the interaction forces, which the second duty pins)."""
    out = tmp_path_factory.mktemp("diag")
    start = out / "start.toml"
    text = PARAMS.read_text()
    assert "\nsel_force = false\n" in text
    text = text.replace("\nsel_force = false\n", "\nsel_force = true\n")
    start.write_text(text)
    rc = cli.main(["diagnose", str(two_duty_calibration_session), "--car", str(CAR), "--params", str(start),
                   "--report", str(out / "report"), "--json", str(out / "diag.json"),
                   "--params-out", str(out / "params.toml"), "--fit-fraction", str(CAL_FIT_FRACTION),
                   "--no-firmware"])
    assert rc == 0
    return out / "params.toml"


@pytest.fixture(scope="module")
def pressure_bias(calibrated: Path, two_duty_calibration_session: Path) -> dict[str, float]:
    """The calibrated model's mean pressure error on the held-out part of its
    own calibration session (the planner's --pressure-bias)."""
    from wheeltherm.diagnose import load_session
    _, unc = bk.load_parameters(CAR, calibrated, calibrated.parent / "diag.json")
    bias = bk.held_out_pressure_bias(load_session(two_duty_calibration_session), Model(load_phys(CAR, calibrated)),
                                     unc.held_out_from_s)
    for axle in bk.AXLES:    # a mean is no larger than its RMS
        assert abs(bias[axle]) <= unc.model_error[axle]["pressure_bar"] + 1e-9
    return bias


@pytest.fixture(scope="module")
def truth_day(calibrated: Path) -> TruthDay:
    return TruthDay(STOPGO, load_phys(CAR, calibrated), PLAN_LAPS, DAY_AIR_C, DAY_TRACK_C)


@pytest.fixture(scope="module")
def day(calibrated: Path, truth_day: TruthDay):
    return load_phys(CAR, calibrated), truth_day.plan, truth_day.channels


# --- against the truth ------------------------------------------------------------------


def _targets(truth: dict[str, dict[float, bk.AxleFigures]], axle: str, at: float, bound: str) -> bk.Targets:
    """Targets a team would set, placed so that the truth's own optimum is ``at``.

    pressure: hot pressure and liner aimed at the truth's at ``at``, the disc
    window wide open.  disc: the pressure aimed at the truth's fully blanked,
    so more blanking is always better, and the disc limit half-way between the
    truth's peaks at ``at`` and one step more."""
    rows = truth[axle]
    f = rows[at]
    liner = (f.mean_liner_c - 15.0, f.mean_liner_c + 15.0)
    if bound == "pressure":
        return bk.Targets(f.hot_pressure_bar, 0.05, liner, (200.0, 2000.0), 2)
    p_top = rows[100.0].hot_pressure_bar
    hi = 0.5 * (rows[at].peak_disc_c + rows[at + STEP].peak_disc_c)
    return bk.Targets(p_top, p_top - rows[0.0].hot_pressure_bar, (0.0, 200.0), (200.0, hi), 2)


# Measured on this plan with the model calibrated as the fixtures do
# (diagnose on two_duty_session, sel_force on, data/car.toml's rear rubbing
# ring): diagnose names pad_mu_temperature (0.74; its coefficient on its lower
# bound, 0.2 of the set's slope); held-out RMSE on the session's last tenth
# pressure 14 / 12 mbar front / rear, disc 9 / 10 degC, liner 2.4 / 2.6 degC.
# The rear peak disc runs 545 -> 682 degC against the truth's 551 -> 726 (-6
# at 0 %, -20 at 60 %, -23 at 70 %), the front 815 -> 956 against 814 -> 1022.
# The rear disc case: the limit (641 degC, half-way between the truth's 631 at
# 60 % and 651 at 70 %) binds; the model meets it at 70 % (627) and misses it
# at 80 % by 3 degC (644): 70 %, within one step, with 3 degC to spare.
# The other cases: front disc 60 % (truth 50) and 30 (30), front pressure 50
# (40), rear pressure 60 (50), with --pressure-bias's -13.7 / -11.4 mbar; the
# other day's hot-pressure change is 3.4-4.2 mbar more negative in the model
# than in the truth (5 allowed), its disc within 2.8 degC, liner 0.6 degC.
#
# The rear disc was the strict xfail here (planner 80 %, truth 60 %) while
# the model gave both axles the schema's 900 cm^2 rubbing ring, the front
# disc's (data/car.toml now gives each its own).  The rear disc ran 23 degC
# cold at 0 % and 29-34 at 50-70 %: at 60 % its per-stop rise in the last lap
# was 82 degC against the truth's 113, while its temperature between stops
# matched (518 against 518), and the front's rise matched (161 against 151).
# So the miss was the rear face's heat per area, not its cooling or the duct:
# the rear ring was 21 % larger than the truth's (744 cm^2, which the model
# cannot know; the car sheet's radius gives 705) and the shared
# brake.surf_layer_scale fitted the front.  With the ring from the car
# sheet's effective radius (test_rear_rubbing_ring_from_the_car_sheets_radius)
# the rear per-stop rise in the last lap at 60 % is 97 degC, the rear disc
# held-out RMSE 14 -> 10 degC.  Controls, each calibrated the same way:
# pad_mu_temperature on from the start with the 900 cm^2 rear ring, 4 of 5
# (rear 80 %, 29 degC cold at 60 %); the ring with disc c(T) (D7), 3 of 5
# (the pressure cases: 18 / 11 mbar low at the optimum against held-out
# biases of 6 / 9); with c(T) and the pad fade (P3), 4 of 5 and the other
# day's change 6-7 mbar off.
#
# What is left (both axles): the model's disc saturates over the ten laps
# where the truth's still climbs when blanked (rear 60 %: last laps +10 against
# +19 degC), so its peak rises 137 degC from open to closed against 175 at the
# rear, 141 against 208 at the front; the calibration puts the ambient
# radiation at 4.1 x its area (0.33 m^2 at emissivity 0.6, 12-15 times the
# truth's emitting area), a T^4 loss standing in for what the model lacks at 600-1000 degC.
# The knobs' uncertainty from diagnose's Jacobian (1-5 % each) alone gives the
# rear case 70-80 %; with the held-out error as well every case reaches the
# truth's optimum within one step (test_uncertainty_range_covers_...), and the
# levels that meet the targets in every case are 60-70 % (the truth's 60).
# Before the ring (the 900 cm^2 rear), the Jacobian alone gave 80-80 %, two
# steps off: a structural miss that no knob's sigma covers.
#
# Tried before the ring (each with the effects on in the start parameters,
# calibrated the same way; cases within one step of 5):
# - D7 and P3: 5 of 5, but the outside convection on its bound (x2.5), and
#   the other day's front hot pressure moves -5.9 mbar where the truth's
#   moves +0.6 (5 allowed).
# - S1 (sidewall_heating; diagnose's search scores it -2.3 here) on from the
#   start, its coefficient not fitted (effects.CALIBRATED_EFFECTS): 3 of 5
#   (both pressure cases), the cavity and outside convection on their lower
#   bounds; with well_air, or D7 and P3, the same; with all three 4 of 5.
# - S1 with sel_to_side fitted: no knob on a bound, 14 of 16 held-out
#   channels better, but 3 of 5 and the other day 5.3 mbar off; with
#   sidewall_well_frac fitted as well 4 of 5 (rear pressure 80 %).
# - the road's contact conductance fitted: the other day's change overshoots
#   (+4.1 against +0.6 mbar), h_out on its lower bound; rear disc 80 %.


@pytest.mark.parametrize("axle,at,bound", [
    ("front", 50.0, "disc"),
    ("rear", 60.0, "disc"),
    ("front", 30.0, "disc"),
    ("front", 40.0, "pressure"),
    ("rear", 50.0, "pressure"),
])
def test_recommendation_within_one_step_of_the_truths_optimum(day, truth_day: TruthDay, pressure_bias: dict[str, float],
                                                             axle: str, at: float, bound: str) -> None:
    """The planner with --pressure-bias: its pressure corrected by the
    calibrated model's held-out mean error on the calibration session."""
    phys, plan, channels = day
    levels = bk.levels(STEP)
    truth = truth_day.rows(bk.Targets(), levels)
    targets = _targets(truth, axle, at, bound)
    truth = truth_day.rows(targets, levels)
    truth_rec = bk.recommend(axle, truth[axle], targets)
    assert truth_rec.blanking_pct == at, truth_rec.reason

    runner = bk.Runner(plan, channels, [Model(phys)], targets, pressure_bias)
    result = bk.plan_blanking(runner, targets, step_pct=STEP, refine=False, workers=2)
    rec = result.recommendations[axle]
    assert rec.blanking_pct is not None, rec.reason
    model, true = result.rows[axle], truth[axle]
    assert abs(rec.blanking_pct - at) <= STEP, (
        f"planner {rec.blanking_pct} %, truth {at} % ({targets.describe()}): hot pressure "
        f"model {[round(f.hot_pressure_bar, 3) for f in model.values()]}, "
        f"truth {[round(f.hot_pressure_bar, 3) for f in true.values()]}; peak disc "
        f"model {[round(f.peak_disc_c) for f in model.values()]}, "
        f"truth {[round(f.peak_disc_c) for f in true.values()]}")


ACCURACY_CASES = [("front", 50.0, "disc"), ("rear", 60.0, "disc"), ("front", 30.0, "disc"),
                  ("front", 40.0, "pressure"), ("rear", 50.0, "pressure")]


@pytest.mark.parametrize("axle,at,bound", ACCURACY_CASES)
def test_uncertainty_range_covers_the_truths_optimum(day, calibrated: Path, truth_day: TruthDay, axle: str,
                                                     at: float, bound: str) -> None:
    """What the planner says it is unsure of covers the truth.  The range of
    recommendations, with the calibrated model off by its own held-out error
    (diagnose's final_rmse on the calibration session, never the planned day's
    truth) on each quantity in turn, reaches to within one step of the truth's
    optimum, in every case of the accuracy test: the model's
    13-17 mbar low hot pressure here is about one held-out sigma (front 14,
    rear 12 mbar), its rear disc 20 degC cold at 60 % two (10 degC)."""
    phys, plan, channels = day
    _, unc = bk.load_parameters(CAR, calibrated, calibrated.parent / "diag.json")
    for a in bk.AXLES:    # a held-out error of a few mbar, °C: it measures the model, not the sensors
        assert 0.003 < unc.model_error[a]["pressure_bar"] < 0.05
        assert 1.0 < unc.model_error[a]["disc_c"] < 40.0
    levels = bk.levels(STEP)
    truth = truth_day.rows(bk.Targets(), levels)
    targets = _targets(truth, axle, at, bound)
    runner = bk.Runner(plan, channels, [Model(phys)], targets)
    result = bk.plan_blanking(runner, targets, step_pct=STEP, refine=False, workers=2,
                              model_error=unc.model_error)
    u = result.uncertainty[axle]
    assert len(u["cases"]) == 6      # pressure, liner, disc at -1 and +1 sigma
    lo, hi = u["recommended_range_pct"]
    assert lo - STEP <= at <= hi + STEP, (f"range {lo:g}-{hi:g} %, truth {at:g} %", u["cases"])


def test_pressure_gap_is_the_gas_temperature_gap(day, truth_day: TruthDay) -> None:
    """Where the calibrated model's hot pressure misses the truth's, it is the
    gas temperature that misses: the model's gas law (ideal gas, the carcass
    growing with pressure, cold-set at the day's air) turns the truth's gas
    temperature into the truth's pressure within 3.5 mbar, and the pressure gap
    is the gas gap times the model's own kPa per K (the gas runs 1-2 K low
    here: the heat that reaches it, see the figures above the accuracy test)."""
    phys, plan, channels = day
    runner = bk.Runner(plan, channels, [Model(phys)], bk.Targets())
    out = runner.outputs(0, 40.0, 40.0)
    t = truth_day.run(40.0)
    hot = slice(int(plan.lap_starts[2]), int(plan.lap_starts[-1]))
    p_atm = float(phys["env.p_atm_kpa"])
    growth = float(phys["tyre.cavity_growth_per_bar"]) / 100.0
    p_cold = 100.0 * float(phys["tyre.cold_pressure_bar"]) + p_atm
    t_cold = DAY_AIR_C + C_TO_K
    for c in range(4):
        gas_m = out[hot, c, runner.col["t_gas_k"]]
        gas_t = t[hot, c, wtruth.OUT_GAS]
        p_m = out[hot, c, runner.col["p_gauge_kpa"]] + p_atm
        p_t = t[hot, c, wtruth.OUT_P_GAUGE] + p_atm
        # the model's law, p (1 + c (p - p_cold)) = p_cold T / T_cold, at the truth's gas temperature
        rhs = p_cold * gas_t / t_cold
        p_law = (-(1.0 - growth * p_cold) + np.sqrt((1.0 - growth * p_cold) ** 2 + 4.0 * growth * rhs)) / (2 * growth)
        k = np.mean(p_m / gas_m)            # the model's own kPa per K here
        assert np.mean(p_law - p_t) == pytest.approx(0.0, abs=0.35), CORNERS[c]    # 2.1-2.5 mbar measured
        assert np.mean(p_m - p_t) == pytest.approx(k * np.mean(gas_m - gas_t), abs=0.2), CORNERS[c]


def test_the_other_day_moves_model_and_truth_alike(day, truth_day: TruthDay) -> None:
    """What the planner carries over to the other day (air +8.5 K, track +15.5 K),
    the calibrated model carries as the truth does: on the same laps, each
    figure's change from the calibration session's day to the planned day is
    the truth's, at every level.  (The track alone moves the hot pressure by
    ~10 mbar: a model blind to the track, or to the cold set at the day's
    air, misses it.)"""
    phys = day[0]
    levels = [0.0, 50.0, 100.0]
    cal_day = TruthDay(STOPGO, phys, PLAN_LAPS, CAL_AIR_C, CAL_TRACK_C)
    targets = bk.Targets()
    change: dict[str, dict[str, dict[float, bk.AxleFigures]]] = {}
    for source in ("model", "truth"):
        rows = []
        for td in (cal_day, truth_day):
            if source == "truth":
                rows.append(td.rows(targets, levels))
            else:
                runner = bk.Runner(td.plan, td.channels, [Model(phys)], targets)
                rows.append(bk._axle_rows(levels, bk.run_jobs(runner, [(0, p, p) for p in levels], 2)))
        change[source] = {axle: {p: (rows[0][axle][p], rows[1][axle][p]) for p in levels} for axle in bk.AXLES}
    for axle in bk.AXLES:
        for p in levels:
            (m0, m1), (t0, t1) = change["model"][axle][p], change["truth"][axle][p]
            what = f"{axle} {p:g} %"
            assert m1.hot_pressure_bar - m0.hot_pressure_bar == pytest.approx(
                t1.hot_pressure_bar - t0.hot_pressure_bar, abs=0.005), what
            assert m1.peak_disc_c - m0.peak_disc_c == pytest.approx(t1.peak_disc_c - t0.peak_disc_c, abs=5.0), what
            assert m1.mean_liner_c - m0.mean_liner_c == pytest.approx(t1.mean_liner_c - t0.mean_liner_c,
                                                                      abs=2.0), what


def test_more_blanking_never_cools_the_disc(day, truth_day: TruthDay) -> None:
    phys, plan, channels = day
    targets = bk.Targets()
    runner = bk.Runner(plan, channels, [Model(phys)], targets)
    levels = bk.levels(STEP)
    rows = bk._axle_rows(levels, bk.run_jobs(runner, [(0, p, p) for p in levels], 2))
    truth = truth_day.rows(targets, levels)
    for source, table in (("model", rows), ("truth", truth)):
        for axle in bk.AXLES:
            peaks = [f.peak_disc_c for f in table[axle].values()]
            medians = [f.lap_peak_disc_median_c for f in table[axle].values()]
            assert np.all(np.diff(peaks) > 0), (source, axle, peaks)
            assert np.all(np.diff(medians) > 0), (source, axle, medians)
        # the closed duct heats the disc by tens of degrees: the sweep is not flat
        assert table["front"][100.0].peak_disc_c - table["front"][0.0].peak_disc_c > 50.0


def test_axles_are_independent_in_the_model(day) -> None:
    """One run answers both axles: the front's figures do not depend on the rear's blanking."""
    phys, plan, channels = day
    runner = bk.Runner(plan, channels, [Model(phys)], bk.Targets())
    a, b, c = bk.sweep_pairs(runner, [(50.0, 0.0), (50.0, 100.0), (0.0, 100.0)], workers=1)
    assert a["front"] == b["front"]
    assert b["rear"] == c["rear"]
    assert a["rear"].peak_disc_c < b["rear"].peak_disc_c


def test_parallel_sweep_equals_serial(day) -> None:
    phys, plan, channels = day
    runner = bk.Runner(plan, channels, [Model(phys)], bk.Targets())
    pairs = [(p, 100.0 - p) for p in (0.0, 25.0, 50.0, 75.0, 100.0)]
    assert bk.sweep_pairs(runner, pairs, workers=2) == bk.sweep_pairs(runner, pairs, workers=1)


# --- impossible targets -------------------------------------------------------------------


def _plan_rows(day, targets: bk.Targets) -> bk.PlanResult:
    phys, plan, channels = day
    runner = bk.Runner(plan, channels, [Model(phys)], targets)
    return bk.plan_blanking(runner, targets, step_pct=STEP, workers=2)


def test_unreachable_pressure_is_no_blanking_can(day) -> None:
    targets = bk.Targets(pressure_bar=2.60, band_bar=0.05, liner_c=(0.0, 200.0), disc_c=(0.0, 2000.0))
    result = _plan_rows(day, targets)
    for axle in bk.AXLES:
        rec = result.recommendations[axle]
        assert rec.blanking_pct is None
        assert rec.binding == ["pressure"]
        assert rec.reason.startswith("no blanking can: hot pressure in band at no level")


def test_disc_limit_against_pressure_names_both(day) -> None:
    """Pressure needs the duct nearly closed, the disc limit needs it open: two
    constraints met separately, never together."""
    phys, plan, channels = day
    runner = bk.Runner(plan, channels, [Model(phys)], bk.Targets())
    levels = bk.levels(STEP)
    rows = bk._axle_rows(levels, bk.run_jobs(runner, [(0, p, p) for p in levels], 2))["front"]
    p_hi = rows[100.0].hot_pressure_bar
    targets = bk.Targets(pressure_bar=p_hi, band_bar=0.5 * (p_hi - rows[80.0].hot_pressure_bar),
                         liner_c=(0.0, 200.0),
                         disc_c=(0.0, 0.5 * (rows[20.0].peak_disc_c + rows[30.0].peak_disc_c)))
    rec = bk.recommend("front", {p: rows[p] for p in levels}, targets)
    assert rec.blanking_pct is None
    assert rec.binding == ["pressure", "disc_max"]
    ok_p = [p for p in levels if rows[p].meets(targets)["pressure"]]
    ok_disc = [p for p in levels if rows[p].meets(targets)["disc_max"]]
    assert ok_disc == [0.0, 10.0, 20.0] and ok_p[-1] == 100.0
    assert rec.reason == (f"no blanking can: hot pressure in band needs {bk._spans(ok_p, levels)}, "
                          f"disc below its limit needs 0-20 %")


def test_cli_plan_writes_table_json_plot(day, tmp_path: Path, capsys) -> None:
    out = tmp_path / "plan"
    rc = cli.main(["blanking", str(STOPGO), "--car", str(CAR), "--params", str(PARAMS), "--air", "25",
                   "--track", "35", "--laps", "4", "--warmup-laps", "1", "--target-pressure", "1.70",
                   "--band", "0.1", "--liner", "20-90", "--disc", "300-700", "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    doc = json.loads((out / "blanking.json").read_text())
    assert (out / "blanking.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert doc["plan"]["laps"] == 4
    for axle in bk.AXLES:
        rec = doc["recommendation"][axle]
        levels = [r["blanking_pct"] for r in doc["sweep"][axle]]
        assert levels[0] == 0.0 and levels[-1] == 100.0
        if rec["blanking_pct"] is not None:
            b = rec["blanking_pct"]
            # refined around the choice in 1 % steps
            assert sum(1 for x in levels if abs(x - b) < bk.STEP_PCT) >= 5
            assert f"{axle}: {b:g} %" in text
        else:
            assert f"{axle}: no blanking can" in text
    assert "peak disc °C" in text and "laps to window" in text


def test_cli_impossible_target_says_so(tmp_path: Path, capsys) -> None:
    rc = cli.main(["blanking", str(CLUB), "--car", str(CAR), "--air", "25", "--track", "35", "--laps", "3",
                   "--warmup-laps", "1", "--target-pressure", "3.5", "--step", "25", "--out", str(tmp_path / "o")])
    assert rc == 0
    text = capsys.readouterr().out
    assert "front: no blanking can: hot pressure in band at no level" in text
    assert "rear: no blanking can: hot pressure in band at no level" in text
    doc = json.loads((tmp_path / "o" / "blanking.json").read_text())
    assert doc["recommendation"]["front"]["blanking_pct"] is None
    assert "pressure" in doc["recommendation"]["front"]["binding"]


# --- uncertainty -----------------------------------------------------------------------------


def test_uncertainty_gives_a_range(day, calibrated: Path, tmp_path: Path) -> None:
    phys, plan, channels = day
    levels = bk.levels(STEP)
    runner = bk.Runner(plan, channels, [Model(phys)], bk.Targets())
    rows = bk._axle_rows(levels, bk.run_jobs(runner, [(0, p, p) for p in levels], 2))["front"]
    f = rows[50.0]
    targets = bk.Targets(round(f.hot_pressure_bar, 3), 0.05, (f.mean_liner_c - 10, f.mean_liner_c + 10),
                         (200.0, 0.5 * (rows[50.0].peak_disc_c + rows[60.0].peak_disc_c)), 2)
    params = tmp_path / "params.toml"
    params.write_text(calibrated.read_text() + '\n[uncertainty]\n"brake.front.pad_mu" = 0.03\n'
                      '"brake.front.kconv_scale" = 0.10\n')
    phys_u, unc = bk.load_parameters(CAR, params)
    pad_mu = float(phys["brake.front.pad_mu"])
    assert unc.rel_sigma == pytest.approx({"brake.front.pad_mu": 0.03 / pad_mu, "brake.front.kconv_scale": 0.10})
    assert np.array_equal(phys_u.values, phys.values)
    models, labels = bk._models(phys_u, unc)
    assert len(models) == 5
    runner = bk.Runner(plan, channels, models, targets)
    result = bk.plan_blanking(runner, targets, step_pct=STEP, refine=False, workers=2, labels=labels)
    assert result.recommendations["front"].blanking_pct == 50.0
    u = result.uncertainty["front"]
    lo, hi = u["recommended_range_pct"]
    assert lo < 50.0 < hi                    # more pad mu or less cooling: less blanking, and back
    assert set(u["cases"]) == set(labels)
    assert set(u["meets_in_every_case_pct"]) <= set(result.recommendations["front"].feasible_pct)


def test_bad_uncertainty_names_file_line_field(tmp_path: Path, capsys) -> None:
    params = tmp_path / "p.toml"
    params.write_text(PARAMS.read_text() + "\n[uncertainty]\n\"brake.front.pad_mu\" = -0.1\n")
    line = len(params.read_text().splitlines())
    out = tmp_path / "o"
    rc = cli.main(["blanking", str(CLUB), "--car", str(CAR), "--params", str(params), "--air", "25",
                   "--track", "35", "--laps", "3", "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"wheeltherm: {params}:{line}: uncertainty.brake.front.pad_mu: expected a sigma >= 0, got -0.1"]
    assert not out.exists()


# --- recorded sessions, what-if ------------------------------------------------------------------


def test_plan_from_session_finds_its_laps(calibration_session: Path) -> None:
    from wheeltherm.diagnose import load_session
    phys = load_phys(CAR, PARAMS)
    plan = bk.plan_from_session(load_session(calibration_session), calibration_session, Model(phys), None)
    lap_m = sum(s.length_m for s in gen.CIRCUIT)
    assert plan.lap_length_m == pytest.approx(lap_m, rel=0.02)
    assert plan.n_laps >= 12


def test_what_if_changes_only_the_axle_set(calibration_session: Path, tmp_path: Path, capsys) -> None:
    out = tmp_path / "wi"
    rc = cli.main(["blanking", "--what-if", str(calibration_session), "--set", "front=100", "--car", str(CAR),
                   "--params", str(PARAMS), "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    doc = json.loads((out / "whatif.json").read_text())
    front, rear = doc["summary"]["front"], doc["summary"]["rear"]
    # logged 100, 50, 0 %: closing the duct throughout heats the front disc
    assert front["peak disc °C"]["what_if"] >= front["peak disc °C"]["logged"]
    assert front["peak disc °C"]["max_change"] > 50.0
    assert front["mean pressure bar"]["what_if"] > front["mean pressure bar"]["logged"]
    assert all(v["max_change"] == 0.0 for v in rear.values())
    assert doc["logged_blanking"]["front"] == "0-100 %"
    assert "front axle: blanking 0-100 % -> 100 %" in text
    assert (out / "whatif.png").read_bytes()[:4] == b"\x89PNG"


# --- bad input --------------------------------------------------------------------------------------


def test_bad_profile_cell_names_file_line_field(tmp_path: Path, capsys) -> None:
    lines = CLUB.read_text().splitlines()
    cells = lines[10].split(",")
    cells[3] = "lots"
    lines[10] = ",".join(cells)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "o"
    rc = cli.main(["blanking", str(bad), "--car", str(CAR), "--air", "25", "--track", "35", "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"wheeltherm: {bad}:11: pBrakeF: not a number: 'lots'"]
    assert not out.exists()


def test_existing_outputs_are_kept(tmp_path: Path, capsys) -> None:
    out = tmp_path / "o"
    out.mkdir()
    (out / "blanking.json").write_text("keep me\n")
    rc = cli.main(["blanking", str(CLUB), "--car", str(CAR), "--air", "25", "--track", "35", "--laps", "3",
                   "--out", str(out)])
    assert rc == 2
    assert "blanking.json: exists; not overwritten" in capsys.readouterr().err
    assert (out / "blanking.json").read_text() == "keep me\n"
    assert sorted(p.name for p in out.iterdir()) == ["blanking.json"]


@pytest.mark.parametrize("args,field", [
    (["--liner", "100-80"], "--liner"),
    (["--disc", "hot"], "--disc"),
    (["--step", "0"], "--step"),
    (["--warmup-laps", "5", "--laps", "3"], "--warmup-laps"),
])
def test_bad_options_name_the_option(tmp_path: Path, capsys, args: list[str], field: str) -> None:
    rc = cli.main(["blanking", str(CLUB), "--car", str(CAR), "--air", "25", "--track", "35",
                   "--out", str(tmp_path / "o"), *args])
    assert rc == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f": {field}: " in err[0], err
    assert not (tmp_path / "o").exists()


def test_what_if_bad_set(tmp_path: Path, capsys) -> None:
    rc = cli.main(["blanking", "--what-if", str(ROOT / "data" / "sample_session.csv"), "--set", "middle=40",
                   "--car", str(CAR), "--out", str(tmp_path / "o")])
    assert rc == 2
    assert "--set: expected front=PCT or rear=PCT" in capsys.readouterr().err


def test_uncertainty_from_diagnose_json(tmp_path: Path, capsys) -> None:
    """diagnose's calibration table: determined knobs are propagated, the rest named."""
    diag = tmp_path / "diag.json"
    diag.write_text(json.dumps({"calibration": {
        "brake.front.pad_mu": {"value": 0.45, "rel_sigma": 0.04, "determined": True, "at_bound": False},
        "brake.rear.kconv_scale": {"value": 0.7, "rel_sigma": 0.08, "determined": True, "at_bound": False},
        "tyre.h_in_w_m2k": {"value": 5.0, "rel_sigma": None, "determined": False, "at_bound": True}},
        "final_rmse": {"pTyreFL": 0.012, "pTyreFR": 0.016, "TDiscFL": 9.0, "TDiscFR": 11.0, "TLinerRL": 2.0}}))
    phys, unc = bk.load_parameters(CAR, PARAMS, diag)
    assert unc.rel_sigma == {"brake.front.pad_mu": 0.04, "brake.rear.kconv_scale": 0.08}
    assert unc.undetermined == ["tyre.h_in_w_m2k"]
    # per axle, the RMS over its corners; a quantity no corner of the axle has is left out
    assert unc.model_error == {"front": {"pressure_bar": pytest.approx(0.01414, abs=1e-5),
                                         "disc_c": pytest.approx(10.05, abs=0.01)},
                               "rear": {"liner_c": 2.0}}
    cases = dict(bk.perturbed(phys, unc))
    assert cases["brake.front.pad_mu +1σ"]["brake.front.pad_mu"] == pytest.approx(1.04 * phys["brake.front.pad_mu"])
    assert np.allclose(cases["brake.rear.kconv_scale -1σ"]["brake.rear.kconv_w_m2k"],
                       0.92 * phys["brake.rear.kconv_w_m2k"])
    out = tmp_path / "o"
    rc = cli.main(["blanking", str(CLUB), "--car", str(CAR), "--params", str(PARAMS), "--uncertainty", str(diag),
                   "--air", "25", "--track", "35", "--laps", "4", "--warmup-laps", "1", "--step", "25",
                   "--target-pressure", "1.75", "--band", "0.1", "--liner", "20-90", "--disc", "200-900",
                   "--out", str(out)])
    assert rc == 0
    text = capsys.readouterr().out
    assert "not propagated (the calibration did not determine them): tyre.h_in_w_m2k" in text
    doc = json.loads((out / "blanking.json").read_text())
    assert doc["uncertainty"]["undetermined"] == ["tyre.h_in_w_m2k"]
    assert len(doc["uncertainty"]["front"]["cases"]) == 4 + 4      # knobs; pressure and disc error at ±1σ
    assert len(doc["uncertainty"]["rear"]["cases"]) == 4 + 2        # knobs; liner error
    assert "model error pressure +1σ (14 mbar)" in doc["uncertainty"]["front"]["cases"]
    assert doc["uncertainty"]["model_error"]["rear"] == {"liner_c": 2.0}
    assert "and the model's held-out error (±1σ per quantity)" in text
    bad = tmp_path / "bad.json"
    bad.write_text('{"calibration": {"brake.front.pad_mu": {"rel_sigma": "big"}}}')
    rc = cli.main(["blanking", str(CLUB), "--car", str(CAR), "--uncertainty", str(bad), "--air", "25",
                   "--track", "35", "--out", str(tmp_path / "o2")])
    assert rc == 2
    assert capsys.readouterr().err.strip() == (
        f"wheeltherm: {bad}: calibration.brake.front.pad_mu.rel_sigma: expected >= 0, got 'big'")
    bad.write_text('{"calibration": {}, "final_rmse": {"pTyreRR": -0.01}}')
    rc = cli.main(["blanking", str(CLUB), "--car", str(CAR), "--uncertainty", str(bad), "--air", "25",
                   "--track", "35", "--out", str(tmp_path / "o3")])
    assert rc == 2
    assert capsys.readouterr().err.strip() == f"wheeltherm: {bad}: final_rmse.pTyreRR: expected >= 0, got -0.01"
    assert not (tmp_path / "o3").exists()


def test_cli_pressure_bias(calibration_session: Path, tmp_path: Path, capsys) -> None:
    """--pressure-bias: the model's mean pressure error on the session's held-out
    part (diagnose's held_out_from_s) is taken off the plan's hot pressures."""
    diag = tmp_path / "diag.json"
    diag.write_text(json.dumps({"calibration": {}, "held_out_from_s": 300.0}))
    args = ["blanking", str(CLUB), "--car", str(CAR), "--params", str(PARAMS), "--air", "25", "--track", "35",
            "--laps", "3", "--warmup-laps", "1", "--step", "50"]
    assert cli.main(args + ["--out", str(tmp_path / "plain")]) == 0
    assert cli.main(args + ["--uncertainty", str(diag), "--pressure-bias", str(calibration_session),
                            "--out", str(tmp_path / "biased")]) == 0
    text = capsys.readouterr().out
    plain = json.loads((tmp_path / "plain" / "blanking.json").read_text())
    biased = json.loads((tmp_path / "biased" / "blanking.json").read_text())
    from wheeltherm.diagnose import load_session
    want = bk.held_out_pressure_bias(load_session(calibration_session), Model(load_phys(CAR, PARAMS)), 300.0)
    assert plain["pressure_bias_bar"] is None
    for axle in bk.AXLES:
        assert biased["pressure_bias_bar"][axle] == pytest.approx(want[axle], abs=1e-5)
        assert want[axle] != 0.0
        for a, b in zip(plain["sweep"][axle], biased["sweep"][axle]):
            assert b["hot_pressure_bar"] - a["hot_pressure_bar"] == pytest.approx(-want[axle], abs=2e-4)
            assert b["peak_disc_c"] == a["peak_disc_c"]
    assert "hot pressure corrected by the calibrated model's held-out mean error on cal.csv" in text
    rc = cli.main(args + ["--pressure-bias", str(calibration_session), "--out", str(tmp_path / "o")])
    assert rc == 2
    assert "--pressure-bias: needs --uncertainty DIAG.json" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_plan_from_a_can_log(calibration_session: Path, tmp_path: Path, capsys) -> None:
    """A recorded CAN log is a plan too, read as diagnose reads it."""
    from wheeltherm.logio import session_to_frames, write_log
    from wheeltherm.session import read_session
    s = read_session(calibration_session)
    keep = s.time < 300.0
    short = Session(s.time[keep], {k: v[keep] for k, v in s.channels.items()}, source=s.source)
    log_path = tmp_path / "short.blf"
    write_log(session_to_frames(short, predictions=False), log_path)
    lap_m = sum(seg.length_m for seg in gen.CIRCUIT)
    rc = cli.main(["blanking", str(log_path), "--car", str(CAR), "--params", str(PARAMS), "--air", "28",
                   "--track", "40", "--lap-length", str(lap_m), "--warmup-laps", "2", "--step", "50",
                   "--out", str(tmp_path / "o")])
    assert rc == 0
    doc = json.loads((tmp_path / "o" / "blanking.json").read_text())
    assert doc["plan"]["lap_length_m"] == lap_m
    assert doc["plan"]["laps"] >= 5
    assert doc["day"] == {"air_c": 28.0, "track_c": 40.0}
    assert [r["blanking_pct"] for r in doc["sweep"]["front"]][:1] == [0.0]
