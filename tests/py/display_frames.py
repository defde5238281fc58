"""Frames for the display tests, encoded through the DBC (E2E CRC by cantools'
AUTOSAR profile 2), and a clock the tests move by hand."""

from __future__ import annotations

from typing import Any

import can
from cantools.autosar.end_to_end import compute_profile2_crc

from wheeltherm.logio import is_e2e, load_dbc

DBC = load_dbc()
CORNERS = ("FL", "FR", "RL", "RR")


class ManualClock:
    def __init__(self, t: float = 1000.0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def frame(name: str, values: dict[str, Any], counter: int = 0, corrupt: bool = False) -> can.Message:
    msg = DBC.get_message_by_name(name)
    full: dict[str, Any] = {s.name: (s.minimum if s.minimum is not None and s.minimum > 0 else 0)
                            for s in msg.signals}
    full.update(values)
    if is_e2e(msg):
        full["Crc"], full["AliveCounter"] = 0, counter % 16
    data = bytearray(msg.encode(full, padding=False))
    if is_e2e(msg):
        crc = compute_profile2_crc(bytes(data), msg.frame_id & 0xFF)
        assert crc is not None
        data[0] = crc ^ (0x5A if corrupt else 0)
    return can.Message(arbitration_id=msg.frame_id, data=bytes(data), is_extended_id=False)


def corner_frames(c: str, counter: int, liner: float = 80.0, pressure: float = 1.95, gas: float = 70.0,
                  disc: float = 450.0) -> list[can.Message]:
    return [
        frame(f"PredA{c}", {f"TLinerPred{c}": liner, f"pTyrePred{c}": pressure, f"TGasPred{c}": gas}, counter),
        frame(f"PredB{c}", {f"TDiscPred{c}": disc, f"TRimPred{c}": 60.0, f"TBulkPred{c}": 80.0,
                            f"TSurfPred{c}": 85.0}, counter),
    ]


def status(counter: int, **values: Any) -> can.Message:
    base = {"ModelState": 1}
    base.update(values)
    return frame("Status", base, counter)


def tpms(c: str, p: float = 1.94, gas: float = 69.0, st: int = 0) -> can.Message:
    return frame(f"Tpms{c}", {f"pTyre{c}": p, f"TTyreGas{c}": gas, f"TpmsStatus{c}": st})


def tick(counter: int, corners: dict[str, dict[str, float]] | None = None, **st: Any) -> list[can.Message]:
    """One 10 ms tick of ECU output: both prediction frames of every corner, then Status."""
    out: list[can.Message] = []
    for c in CORNERS:
        out += corner_frames(c, counter, **(corners or {}).get(c, {}))
    out.append(status(counter, **st))
    return out
