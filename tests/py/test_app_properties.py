"""Properties of the firmware's application and core over long random sessions,
through the host library (which runs the app itself):

- every prediction finite and inside its physical bound, in both builds;
- no state wraps: no prediction jumps between two ticks by more than physics
  allows, saturations are counted (``satCount``) and never decrease;
- fixed point within 0.05 degC (liner, gas) and 0.5 mbar of double wherever
  neither saturates nor is held at a bound.
"""

from __future__ import annotations

import numpy as np
import pytest

from wheeltherm.core import CORNERS, Model
from wheeltherm.params import load_phys

from test_core_builds import CAR, PARAMS

R_TYRE_M = 0.33
T_MIN_C, T_DISC_MAX_C, T_TYRE_MAX_C = -50.0, 1500.0, 359.5


def random_session(seed: int, minutes: float, *, wild: bool) -> dict[str, np.ndarray]:
    """A car driving at random within the DBC ranges.  wild: inputs anywhere in
    their ranges, independently (implausible on purpose), dropouts of every
    input; otherwise a car that drives, brakes and corners."""
    rng = np.random.default_rng(seed)
    n = int(minutes * 6000)
    t = np.arange(n) / 100.0
    ch: dict[str, np.ndarray] = {"time": t}
    if wild:
        for c in CORNERS:
            ch[f"nWheel{c}"] = rng.uniform(0, 400, n)
        for a in "FR":
            ch[f"pBrake{a}"] = rng.choice([0.0, 250.0], n) * (rng.uniform(size=n) < 0.5)
        ch["aLong"], ch["aLat"] = rng.uniform(-30, 30, n), rng.uniform(-30, 30, n)
        ch["yawRate"] = rng.uniform(-3, 3, n)
        ch["rThrottle"] = rng.uniform(0, 100, n)
    else:
        v = np.clip(np.cumsum(rng.normal(0, 0.15, n)) + 40, 0, 90)
        # cornering up to 1.5 g: the core's Fy (N, Q16.16) saturates near 3 g
        # at an outer wheel's 11 kN (a limit of the fixed format, counted)
        a_lat = np.clip(np.cumsum(rng.normal(0, 0.05, n)), -15, 15)
        yaw = a_lat / np.maximum(v, 1.0)
        brake = np.clip(np.convolve(rng.uniform(size=n) < 0.0004, np.ones(200), "same") * 50, 0, 100)
        for c in CORNERS:
            side = 1 if c.endswith("R") else -1
            ch[f"nWheel{c}"] = np.clip((v + side * yaw * 0.8) / R_TYRE_M, 0, 400)
        ch["pBrakeF"], ch["pBrakeR"] = brake, brake * 0.6
        ch["aLong"] = np.clip(np.gradient(v, t), -30, 30)
        ch["aLat"] = v * yaw
        ch["yawRate"] = yaw
        ch["rThrottle"] = np.where(brake > 0, 0.0, rng.uniform(0, 100, n))
    ch["TAir"] = np.full(n, rng.uniform(-10, 40))
    ch["TTrack"] = ch["TAir"] + 10
    for c in CORNERS:
        ch[f"blanking{c}"] = np.full(n, rng.choice([0.0, 50.0, 100.0]))
        ch[f"pTyre{c}"] = np.full(n, rng.uniform(1.0, 2.5))
        ch[f"TTyreGas{c}"] = np.full(n, rng.uniform(0, 60))
    drop = rng.uniform(size=n) < (0.01 if wild else 0.0005)
    span = np.convolve(drop, np.ones(150), "same") > 0       # 1.5 s dropouts
    for name in ("nWheelFL", "nWheelFR", "nWheelRL", "nWheelRR", "pBrakeF", "pBrakeR"):
        ch[name] = np.where(span, np.nan, ch[name])
    return ch


@pytest.fixture(scope="module")
def phys():
    return load_phys(CAR, PARAMS)


def _check_bounded_and_no_wrap(out: dict[str, np.ndarray]) -> None:
    for c in CORNERS:
        for ch, hi, step in (("TDiscPred", T_DISC_MAX_C, 60.0), ("TRimPred", T_TYRE_MAX_C, 5.0),
                             ("TLinerPred", T_TYRE_MAX_C, 5.0), ("TBulkPred", T_TYRE_MAX_C, 5.0),
                             ("TSurfPred", T_TYRE_MAX_C, 20.0), ("TGasPred", T_TYRE_MAX_C, 5.0)):
            v = out[ch + c]
            live = ~np.isnan(v)
            assert live.mean() > 0.9
            assert np.isfinite(v[live]).all()
            assert v[live].min() >= T_MIN_C - 1e-6 and v[live].max() <= hi + 1e-6, (ch + c, v[live].min(), v[live].max())
            # a wrap would be a jump of hundreds of K in one tick (catch-up ticks excepted: none here)
            assert np.abs(np.diff(v[live])).max() < step, (ch + c, np.abs(np.diff(v[live])).max())
    assert (np.diff(out["satCount"]) >= 0).all()


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_driving_fixed_matches_double_where_nothing_saturates(phys, seed: int) -> None:
    ses = random_session(seed, 15.0, wild=False)
    ref = Model(phys, "ref").run(ses)
    fix = Model(phys, "fix").run(ses)
    _check_bounded_and_no_wrap(ref)
    _check_bounded_and_no_wrap(fix)
    clean = (np.diff(fix["satCount"], prepend=0) == 0) & (fix["Bounded"] == 0) & (ref["Bounded"] == 0)
    clean = np.cumprod(clean).astype(bool)   # up to the first saturation or bound
    assert clean.mean() > 0.5, f"saturated early: {fix['satCount'][-1]} saturations"
    for c in CORNERS:
        ok = clean & ~np.isnan(ref[f"TLinerPred{c}"])
        d_liner = np.abs(fix[f"TLinerPred{c}"] - ref[f"TLinerPred{c}"])[ok].max()
        d_gas = np.abs(fix[f"TGasPred{c}"] - ref[f"TGasPred{c}"])[ok].max()
        d_p = 1000.0 * np.abs(fix[f"pTyrePred{c}"] - ref[f"pTyrePred{c}"])[ok].max()
        assert d_liner <= 0.05 and d_gas <= 0.05 and d_p <= 0.5, (c, d_liner, d_gas, d_p)
        # the session does heat the tyres: not two flat lines
        assert np.nanmax(ref[f"TDiscPred{c}"]) - np.nanmin(ref[f"TDiscPred{c}"]) > 20.0


@pytest.mark.parametrize("seed", [11, 12])
def test_wild_inputs_stay_bounded_and_counted(phys, seed: int) -> None:
    """Every input anywhere in its DBC range, independently: implausible wheel
    speeds, full brake at full speed, dropouts.  Both builds stay finite and
    bounded; the app flags it (DEGRADED, Implausible) instead of predicting."""
    ses = random_session(seed, 5.0, wild=True)
    for kind in ("ref", "fix"):
        out = Model(phys, kind).run(ses)
        _check_bounded_and_no_wrap(out)
        running = out["ModelState"] == 1
        assert (out["Implausible"] > 0).mean() > 0.05   # checked only while not braking
        assert not (running & (out["Implausible"] > 0)).any()
        assert not (running & (out["Bounded"] > 0)).any()


def test_boot_in_a_moving_car_no_saturation(phys) -> None:
    """The ECU starts while the car runs at 400 rad/s: the first wheel frame is a
    step from nothing.  The estimator restarts on it: no saturation, and fixed
    stays with double (the old app saturated 150 times, 1 K and 2.6 mbar apart)."""
    n = 6000
    ses = random_session(5, n / 6000, wild=False)
    for c in CORNERS:
        ses[f"nWheel{c}"] = np.full(n, 400.0)
    ses["pBrakeF"], ses["pBrakeR"] = np.zeros(n), np.zeros(n)
    for name in ("aLong", "aLat", "yawRate"):
        del ses[name]                                   # no IMU: a_x comes from d v / dt
    ref = Model(phys, "ref").run(ses)
    fix = Model(phys, "fix").run(ses)
    assert fix["satCount"][-1] == 0
    assert np.abs(fix["vVehicle"][1:] - fix["vVehicle"][-1]).max() < 0.01
    for c in CORNERS:
        assert np.nanmax(np.abs(fix[f"TLinerPred{c}"] - ref[f"TLinerPred{c}"])) <= 0.05
        assert 1000 * np.nanmax(np.abs(fix[f"pTyrePred{c}"] - ref[f"pTyrePred{c}"])) <= 0.5
