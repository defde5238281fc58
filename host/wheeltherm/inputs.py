"""Session channels (CSV units) to the raw DBC integers the core's batch runner
takes, so the host feeds the model exactly what the firmware would decode."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Mapping

import cantools
import numpy as np

from .errors import WheelthermError

REPO = Path(__file__).resolve().parents[2]
DBC_PATH = REPO / "dbc" / "wheeltherm.dbc"
CORNERS = ("FL", "FR", "RL", "RR")
OPTIONAL_ZERO = ("aLong", "aLat", "yawRate", "rThrottle")
TPMS_OK_STATUS = (0, 1)  # OK, LOW_BATTERY


@functools.cache
def dbc() -> cantools.database.Database:
    return cantools.database.load_file(str(DBC_PATH))


@functools.cache
def signal(name: str) -> cantools.database.can.Signal:
    for message in dbc().messages:
        for sig in message.signals:
            if sig.name == name:
                return sig
    raise KeyError(name)


def to_raw(name: str, values: np.ndarray) -> np.ndarray:
    """Physical values of a DBC signal to raw integers (round to nearest);
    NaN becomes 0 (the caller marks validity separately)."""
    sig = signal(name)
    v = np.nan_to_num(np.asarray(values, dtype=np.float64), nan=sig.offset)
    raw = np.rint((v - sig.offset) / sig.scale)
    return np.clip(raw, -(2**31), 2**31 - 1).astype(np.int32)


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
