"""Session channels (CSV units) to the frames the car sends, as rows for the
host library, which hands them to the firmware's own application.

Only the bus is modelled here: which input frame arrives in which 10 ms tick
and the raw values it carries, by the same schedule and encoding as
:func:`wheeltherm.logio.session_to_frames` (the frames a replay plays to the
ECU).  What the application makes of them - timeouts, fallbacks, validity,
"not available" codes, plausibility, bounds - is decided in C
(``firmware/app``), not here.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from . import codec
from .logio import EncodeStats, load_dbc
from .session import CHANNELS, Kind, grid, hold

# TPMS sensor states whose reading is valid (DBC VAL_ of TpmsStatus*: OK,
# LOW_BATTERY): for choosing which measurements to fit, not for the model.
TPMS_OK_STATUS = (0, 1)
TICK_S = 0.01


def _rows_of(times: np.ndarray, t0: float, n: int) -> np.ndarray:
    """The row (10 ms tick interval from t0) each instant falls in."""
    rows = np.floor((np.asarray(times) - t0) / TICK_S + 1e-6).astype(np.int64)
    return np.clip(rows, 0, n - 1)


def raw_input_matrix(channels: Mapping[str, np.ndarray], in_names: list[str]) -> np.ndarray:
    """One row per 10 ms tick, one column per hostlib input (``in_names``):
    ``rx<Message>`` 1 where a frame of that message arrives, and the raw
    values of its signals there."""
    time = np.asarray(channels["time"], dtype=np.float64)
    n = len(time)
    col = {name: i for i, name in enumerate(in_names)}
    m = np.zeros((n, len(in_names)), dtype=np.int32)
    if n == 0:
        return m
    stats = EncodeStats()
    for msg in load_dbc().messages:
        rx = f"rx{msg.name}"
        if rx not in col or not msg.cycle_time:
            continue
        sigs = [s for s in msg.signals if s.name in col]
        present = [s for s in sigs if s.name in channels]
        if not present:
            continue  # never sent: the application sees the input MISSING
        tpms = CHANNELS[present[0].name].kind is Kind.TPMS
        if tpms:
            t = time
            cols = {s.name: np.asarray(channels[s.name], dtype=np.float64) for s in present}
        else:
            t = grid(float(time[0]), float(time[-1]), 1000.0 / msg.cycle_time)
            cols = {s.name: hold(time, np.asarray(channels[s.name], dtype=np.float64), t) for s in present}
        raws: dict[str, np.ndarray] = {}
        bad = np.zeros(len(t), dtype=bool)
        for s in sigs:
            if s.name in cols:
                values = cols[s.name]
            elif s.name in codec._ABSENT_AS_ZERO:
                values = np.zeros(len(t))
            else:
                values = np.full(len(t), np.nan)
            raws[s.name], unsendable = codec.to_raw(s, values, stats)
            bad |= unsendable
        sent = codec._tpms_rows(list(raws.values()), t) if tpms else np.arange(len(t))
        sent = sent[~bad[sent]]
        rows = _rows_of(t[sent], float(time[0]), n)
        m[rows, col[rx]] = 1
        for s in sigs:
            m[rows, col[s.name]] = raws[s.name][sent].astype(np.int32)
    return m
