"""Error metrics, the table printer, driving phases and the corner plots."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from test_session import make_session

from wheeltherm.core import Model
from wheeltherm.errors import WheelthermError
from wheeltherm.params import load_phys
from wheeltherm.metrics import (
    BRAKING,
    CORNER,
    STANDSTILL,
    STRAIGHT,
    compare,
    format_table,
    phases,
)
from wheeltherm.plots import braking_spans, plot_corner, plot_corners
from wheeltherm.session import Session

ROOT = Path(__file__).resolve().parents[2]


def _pair(n: int = 100) -> tuple[Session, Session]:
    t = np.arange(n) / 100.0
    meas = np.full(n, 40.0)
    meas[::2] = np.nan  # measured at 50 Hz only
    meas[1::2] += np.arange(n // 2) % 2  # 40, 41, 40, 41 ...
    pred = np.full(n, 40.5)
    pred[-1] = 45.0
    return Session(t, {"TLinerPredFL": pred}), Session(t, {"TLinerFL": meas})


def test_errors_only_where_measured() -> None:
    pred, meas = _pair()
    [row] = compare(pred, meas)
    assert (row.corner, row.measured, row.predicted) == ("FL", "TLinerFL", "TLinerPredFL")
    assert row.unit == "degC"
    assert row.n == 50
    # 49 samples off by +-0.5, the last one by 45 - 41 = 4.
    errs = np.array([0.5, -0.5] * 25)
    errs[-1] = 4.0
    assert row.rmse == pytest.approx(np.sqrt(np.mean(errs**2)))
    assert row.max_abs == pytest.approx(4.0)
    assert row.bias == pytest.approx(np.mean(errs))


def test_alignment_on_time_when_grids_differ() -> None:
    t_pred = np.arange(0, 10, 0.01)
    pred = Session(t_pred, {"TDiscPredRR": 100 + t_pred})
    t_meas = np.array([-1.0, 0.5, 2.005, 5.0, 11.0])
    meas = Session(t_meas, {"TDiscRR": np.array([0.0, 100.5, 102.0, 106.0, 0.0])})
    [row] = compare(pred, meas)
    assert row.n == 3  # -1 and 11 are outside the prediction
    assert row.max_abs == pytest.approx(1.0)  # at t=5: 105 vs 106
    assert row.bias == pytest.approx(-1.0 / 3)


def test_no_overlap_gives_zero_samples_and_no_numbers() -> None:
    pred, meas = _pair()
    meas.channels["TLinerFL"][:] = np.nan
    [row] = compare(pred, meas)
    assert row.n == 0 and np.isnan(row.rmse)
    assert "-" in format_table([row]).splitlines()[2]


def test_table_is_aligned_and_shows_mbar() -> None:
    s = make_session(2.0)
    pred = Session(s.time, {k: v.copy() for k, v in s.channels.items()})
    pred.channels["pTyrePredFL"] = s["pTyreFL"] + 0.012
    rows = compare(pred, s)
    assert {r.measured for r in rows} >= {"pTyreFL", "TTyreGasRR", "TLinerRL", "TDiscFR"}
    text = format_table(rows)
    lines = text.splitlines()
    assert len({len(line) for line in lines[:2]}) == 1  # header as wide as the rule
    fl = next(line for line in lines if "pTyreFL" in line)
    assert "mbar" in fl and "12.0" in fl
    # numbers right-aligned: every body line ends at the same column
    assert len({len(line) for line in lines[2:]}) == 1


def test_phases_from_brake_speed_and_lateral_acceleration() -> None:
    t = np.arange(6) / 100.0
    ch = {f"nWheel{c}": np.array([0.0, 100, 100, 100, 100, 100]) for c in ("FL", "FR", "RL", "RR")}
    ch["pBrakeF"] = np.array([0.0, 0, 30, 0, 0, 0])
    ch["pBrakeR"] = np.zeros(6)
    s = Session(t, ch)
    speed = np.array([0.0, 30, 30, 30, 30, 30])
    a_lat = np.array([0.0, 0, 8, 8, 2.9, -3.5])
    got = phases(s, speed, a_lat)
    assert list(got) == [STANDSTILL, STRAIGHT, BRAKING, CORNER, STRAIGHT, CORNER]


def test_phases_use_the_core_estimator_without_imu() -> None:
    """No IMU: the core derives a_y = v x yaw rate from the free axle's wheel speeds,
    and the phases come from that, not from a second estimator in Python."""
    car = ROOT / "data" / "car.toml"
    phys = load_phys(car, ROOT / "data" / "params.toml")
    r, track = phys["vehicle.tyre_radius_m"], phys["vehicle.track_m"]
    n = 300
    t = np.arange(n) / 100.0
    # left turn: the right wheels are faster; the front axle rolls freely on this car
    ch = {"nWheelFL": np.full(n, 99.0), "nWheelRL": np.full(n, 99.0),
          "nWheelFR": np.full(n, 101.0), "nWheelRR": np.full(n, 101.0),
          "pBrakeF": np.zeros(n), "pBrakeR": np.zeros(n), "TAir": np.full(n, 20.0),
          "TTrack": np.full(n, 30.0)}
    for c in ("FL", "FR", "RL", "RR"):
        ch[f"blanking{c}"] = np.zeros(n)
        ch[f"pTyre{c}"] = np.full(n, 1.6)
        ch[f"TTyreGas{c}"] = np.full(n, 20.0)
    s = Session(t, ch)
    out = Model(phys, "ref").run(s)
    v = 100.0 * r
    yaw = 2.0 * r / track
    assert out["vVehicle"][-1] == pytest.approx(v, rel=1e-6)
    assert out["aLatVehicle"][-1] == pytest.approx(v * yaw, rel=1e-6)
    assert list(phases(s, out["vVehicle"], out["aLatVehicle"])[1:]) == [CORNER] * (n - 1)


def test_braking_spans() -> None:
    t = np.arange(8.0)
    p = np.array([0, 5, 5, 0, 0, 9, 9, 9])
    assert braking_spans(t, p, 2.0) == [(1.0, 2.0), (5.0, 7.0)]


def test_corner_plots_are_pngs(tmp_path: Path) -> None:
    s = make_session(3.0)
    paths = plot_corners(s, s, tmp_path, stem="run")
    assert [p.name for p in paths] == ["run_FL.png", "run_FR.png", "run_RL.png", "run_RR.png"]
    for p in paths:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and p.stat().st_size > 10_000
    with pytest.raises(WheelthermError):
        plot_corner(s, s, "FL", paths[0])
