"""Session channels (CSV units) to the raw DBC integers the core's batch runner
takes, so the host feeds the model exactly what the firmware would decode."""

from __future__ import annotations

from typing import Mapping

import numpy as np

from .errors import WheelthermError
from .logio import EncodeStats, signal
from .logio import to_raw as dbc_to_raw

OPTIONAL_ZERO = ("aLong", "aLat", "yawRate", "rThrottle")
TPMS_OK_STATUS = (0, 1)  # OK, LOW_BATTERY


def to_raw(name: str, values: np.ndarray) -> np.ndarray:
    """Physical values of a DBC signal to raw integers as a CAN frame carries
    them (rounded, clamped into the DBC range); NaN becomes 0 (the caller marks
    validity separately)."""
    v = np.asarray(values, dtype=np.float64)
    raw, _ = dbc_to_raw(signal(name), v, EncodeStats())
    raw[~np.isfinite(v)] = 0
    return raw.astype(np.int32)


def _present(channels: Mapping[str, np.ndarray], name: str, n: int) -> np.ndarray:
    if name not in channels:
        return np.zeros(n, dtype=bool)
    return ~np.isnan(np.asarray(channels[name], dtype=np.float64))


def raw_input_matrix(channels: Mapping[str, np.ndarray], in_names: list[str]) -> np.ndarray:
    """One row per 10 ms tick, one column per hostlib input (``in_names``)."""
    n = len(channels["time"])
    m = np.zeros((n, len(in_names)), dtype=np.int32)
    for i, name in enumerate(in_names):
        if name == "imuValid":
            m[:, i] = _present(channels, "aLong", n) & _present(channels, "aLat", n)
        elif name.startswith("tpmsValid"):
            corner = name[-2:]
            ok = _present(channels, f"pTyre{corner}", n) & _present(channels, f"TTyreGas{corner}", n)
            if f"TpmsStatus{corner}" in channels:
                status = np.nan_to_num(np.asarray(channels[f"TpmsStatus{corner}"]), nan=3.0)
                ok &= np.isin(status, TPMS_OK_STATUS)
            m[:, i] = ok
        elif name in channels:
            m[:, i] = to_raw(name, channels[name])
        elif name in OPTIONAL_ZERO:
            m[:, i] = 0
        else:
            raise WheelthermError(None, None, name, "required input channel missing")
    return m
