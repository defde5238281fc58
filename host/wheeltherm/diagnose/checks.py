"""diagnose, input: the session on the model's 100 Hz grid, and the checks
that refuse a car file or an effect name that cannot belong to it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .. import effects as fx
from ..core import CORNERS
from ..errors import WheelthermError
from ..logio import LOG_SUFFIXES, frames_to_session, read_log
from ..params import Phys, _line_of
from ..session import Session, read_session, resample

RADIUS_RATIO_TOL = 0.15
TOP_SPEED_MS = 110.0
COLD_PRESSURE_TOL_BAR = 0.6


def load_session(path: Path) -> Session:
    """A session CSV or a CAN log, on the 100 Hz grid the model steps on."""
    if path.suffix.lower() in LOG_SUFFIXES:
        result = read_log(path)
        if result.partial:
            raise WheelthermError(path, None, None, f"{result.partial_reason}: diagnose needs the whole log")
        session = frames_to_session(result.frames, source=str(path))
    else:
        session = read_session(path)
    if len(session) < 2:
        raise WheelthermError(path, None, "time", "fewer than two instants")
    if not np.allclose(np.diff(session.time), 0.01, atol=1e-6):
        session = resample(session, 100.0)
    return session


def check_car(session: Session, phys: Phys, car_path: Path, session_path: Path) -> None:
    """Refuse a car file that cannot be the car of this session."""
    text = car_path.read_text()
    r = float(phys["vehicle.tyre_radius_m"])
    n = np.mean([session[f"nWheel{c}"] for c in CORNERS], axis=0)
    v_wheel = n * r
    radius_line = _line_of(text, "vehicle", "tyre_radius_m")
    if np.nanmax(v_wheel) > TOP_SPEED_MS:
        raise WheelthermError(car_path, radius_line, "vehicle.tyre_radius_m",
                              f"wheel speeds of {session_path} reach {np.nanmax(v_wheel):.0f} m/s "
                              f"with this radius ({r} m): not the car of this session")
    if "aLat" in session and "yawRate" in session:
        a, w = session["aLat"], session["yawRate"]
        corner = (np.abs(w) > 0.15) & (np.abs(a) > 3.0) & (v_wheel > 5.0)
        if corner.sum() > 200:
            ratio = float(np.median(v_wheel[corner] / (a[corner] / w[corner])))
            if abs(ratio - 1.0) > RADIUS_RATIO_TOL:
                raise WheelthermError(
                    car_path, radius_line, "vehicle.tyre_radius_m",
                    f"wheel speed x radius is {ratio:.2f} x the speed aLat/yawRate of "
                    f"{session_path} gives in corners: the radius ({r} m) does not fit this session")
    p_cold = float(phys["tyre.cold_pressure_bar"])
    for c in CORNERS:
        p = session[f"pTyre{c}"]
        first = p[np.isfinite(p)][:100]
        if first.size and abs(float(np.median(first)) - p_cold) > COLD_PRESSURE_TOL_BAR:
            raise WheelthermError(
                car_path, _line_of(text, "tyre", "cold_pressure_bar"), "tyre.cold_pressure_bar",
                f"{p_cold} bar, but pTyre{c} of {session_path} starts at "
                f"{float(np.median(first)):.2f} bar: not the tyres of this session")


def check_effects(names: list[str]) -> None:
    known = fx.effect_names()
    for name in names:
        if name not in known:
            raise WheelthermError(None, None, "--without",
                                  f"unknown effect {name!r}; known: {', '.join(known)}")
