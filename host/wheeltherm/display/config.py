"""Target windows of the display, from the ``[display]`` section of the car file.

Every key is optional; a car file without the section gets the defaults
below (a semi-slick road-racing tyre on cast-iron discs, see
/work/shared/notes/physics-parameters.md: liner window, the hot-pressure rise
from 1.6 bar cold, race discs up to about 700 degC).  Temperatures in degC,
pressures in bar gauge, times in s.  Alarms use the hysteresis values: a corner
that left its window comes back only once it is that far inside again.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

from ..codec import DBC_NAME, is_e2e, load_dbc
from ..errors import WheelthermError
from ..params import _line_of

SECTION = "display"


@dataclass(frozen=True)
class Window:
    lo: float
    hi: float
    hysteresis: float

    def where(self, value: float) -> str:
        """'low', 'ok' or 'high' ('' when there is no value)."""
        if not math.isfinite(value):
            return ""
        if value < self.lo:
            return "low"
        if value > self.hi:
            return "high"
        return "ok"

    def back_inside(self, value: float) -> bool:
        return self.lo + self.hysteresis <= value <= self.hi - self.hysteresis


@dataclass(frozen=True)
class DisplayConfig:
    liner_window_c: tuple[float, float] = (60.0, 95.0)
    liner_hysteresis_c: float = 2.0
    hot_pressure_target_bar: float = 1.95
    hot_pressure_band_bar: float = 0.10
    pressure_hysteresis_bar: float = 0.02
    disc_window_front_c: tuple[float, float] = (300.0, 700.0)
    disc_window_rear_c: tuple[float, float] = (200.0, 600.0)
    disc_hysteresis_c: float = 15.0
    # a prediction or Status older than this is greyed: five cycles of the
    # ECU's slowest output (PredA and Status, 100 ms in the DBC); load_config
    # refuses one not above twice that (values would grey between two frames)
    stale_after_s: float = 0.5
    tpms_stale_after_s: float = 5.0  # the firmware's own TPMS fallback time
    trend_s: float = 180.0  # the trend plots span the last trend_s seconds
    trend_step_s: float = 0.5  # one trend point per step (bounded memory)

    def liner(self) -> Window:
        return Window(*self.liner_window_c, self.liner_hysteresis_c)

    def pressure(self) -> Window:
        t, b = self.hot_pressure_target_bar, self.hot_pressure_band_bar
        return Window(t - b, t + b, self.pressure_hysteresis_bar)

    def disc(self, corner: str) -> Window:
        lo_hi = self.disc_window_front_c if corner.startswith("F") else self.disc_window_rear_c
        return Window(*lo_hi, self.disc_hysteresis_c)


def _number(path: Path, text: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise WheelthermError(path, _line_of(text, SECTION, key), f"{SECTION}.{key}",
                              f"expected a number, got {value!r}")
    return float(value)


def slowest_output_cycle_s() -> float:
    """The longest GenMsgCycleTime of the ECU's output frames (the E2E ones), s."""
    return max(m.cycle_time for m in load_dbc().messages if is_e2e(m) and m.cycle_time) / 1000.0


def load_config(car: Path | None) -> DisplayConfig:
    """The ``[display]`` section of ``car`` over the defaults (None: defaults)."""
    if car is None:
        return DisplayConfig()
    try:
        text = car.read_text()
    except OSError as exc:
        raise WheelthermError(car, None, None, f"cannot read: {exc.strerror}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise WheelthermError(car, None, None, f"not valid TOML: {exc}") from None
    table = doc.get(SECTION, {})
    if not isinstance(table, dict):
        raise WheelthermError(car, None, SECTION, "expected a [display] table")
    known = {f.name: f for f in fields(DisplayConfig)}
    values: dict[str, Any] = {}
    for key, value in table.items():
        where = (car, _line_of(text, SECTION, key), f"{SECTION}.{key}")
        if key not in known:
            raise WheelthermError(*where, f"unknown key (known: {', '.join(known)})")
        if isinstance(getattr(DisplayConfig, key), tuple):
            if not isinstance(value, list) or len(value) != 2:
                raise WheelthermError(*where, f"expected [low, high], got {value!r}")
            lo, hi = (_number(car, text, key, v) for v in value)
            if not lo < hi:
                raise WheelthermError(*where, f"low {lo:g} is not below high {hi:g}")
            values[key] = (lo, hi)
        else:
            v = _number(car, text, key, value)
            if v < 0 or (v == 0 and key.endswith(("_s", "band_bar"))):
                raise WheelthermError(*where, f"must be > 0, got {v:g}")
            values[key] = v
    cfg = DisplayConfig(**values)
    slowest = slowest_output_cycle_s()
    if cfg.stale_after_s <= 2 * slowest:
        raise WheelthermError(car, _line_of(text, SECTION, "stale_after_s"), f"{SECTION}.stale_after_s",
                              f"{cfg.stale_after_s:g} s is not above twice the ECU's slowest output cycle "
                              f"({slowest:g} s, {DBC_NAME}): values would go grey between two frames")
    for name, w in (("liner", cfg.liner()), ("pressure", cfg.pressure()), ("disc front", cfg.disc("FL")),
                    ("disc rear", cfg.disc("RL"))):
        if 2 * w.hysteresis >= w.hi - w.lo:
            raise WheelthermError(car, _line_of(text, SECTION, None), SECTION,
                                  f"{name} hysteresis {w.hysteresis:g} is not below half its window")
    return cfg
