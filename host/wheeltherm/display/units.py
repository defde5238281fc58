"""The user's units: metric (degC, bar) or imperial (degF, psi)."""

from __future__ import annotations

import math
from dataclasses import dataclass

PSI_PER_BAR = 14.503773773


@dataclass(frozen=True)
class Units:
    name: str
    temp_unit: str
    pressure_unit: str
    pressure_digits: int

    def temp(self, c: float) -> float:
        return c if self.name == "metric" else c * 9.0 / 5.0 + 32.0

    def temp_delta(self, dc: float) -> float:
        return dc if self.name == "metric" else dc * 9.0 / 5.0

    def pressure(self, bar: float) -> float:
        return bar if self.name == "metric" else bar * PSI_PER_BAR

    def fmt_temp(self, c: float, digits: int = 1) -> str:
        return "---" if not math.isfinite(c) else f"{self.temp(c):.{digits}f}"

    def fmt_pressure(self, bar: float) -> str:
        return "---" if not math.isfinite(bar) else f"{self.pressure(bar):.{self.pressure_digits}f}"


METRIC = Units("metric", "°C", "bar", 3)
IMPERIAL = Units("imperial", "°F", "psi", 2)
UNITS = {u.name: u for u in (METRIC, IMPERIAL)}
