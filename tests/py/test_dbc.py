"""The CAN contract: dbc/wheeltherm.dbc loads in cantools and in canmatrix and
holds what issue 2 §1 asks for."""

from __future__ import annotations

from pathlib import Path

import canmatrix.formats
import cantools

ROOT = Path(__file__).resolve().parents[2]
DBC = ROOT / "dbc" / "wheeltherm.dbc"
CORNERS = ("FL", "FR", "RL", "RR")


def test_loads_in_cantools_and_canmatrix_alike():
    db = cantools.database.load_file(str(DBC))
    cm = canmatrix.formats.loadp_flat(str(DBC))
    assert {m.frame_id for m in db.messages} == {f.arbitration_id.id for f in cm.frames}
    for frame in cm.frames:
        msg = db.get_message_by_frame_id(frame.arbitration_id.id)
        assert {s.name for s in frame.signals} == {s.name for s in msg.signals}
        for sig in frame.signals:
            ref = msg.get_signal_by_name(sig.name)
            assert (sig.start_bit, sig.size, float(sig.factor), float(sig.offset)) == \
                (ref.start, ref.length, float(ref.scale), float(ref.offset))


def test_inputs_and_rates():
    db = cantools.database.load_file(str(DBC))
    want = {
        "WheelSpeeds": ([f"nWheel{c}" for c in CORNERS], 10),
        "BrakePressure": (["pBrakeF", "pBrakeR"], 10),
        "Imu": (["aLong", "aLat", "yawRate"], 10),
        "Driver": (["rThrottle"], 10),
        "Environment": (["TAir", "TTrack"], 1000),
        "Blanking": ([f"blanking{c}" for c in CORNERS], 1000),
        "LinerIR": ([f"TLiner{c}" for c in CORNERS], 100),
        "DiscTC": ([f"TDisc{c}" for c in CORNERS], 100),
    }
    for c in CORNERS:
        want[f"Tpms{c}"] = ([f"pTyre{c}", f"TTyreGas{c}", f"TpmsStatus{c}"], 1000)
    for name, (signals, cycle_ms) in want.items():
        msg = db.get_message_by_name(name)
        assert [s.name for s in msg.signals] == signals
        assert msg.cycle_time == cycle_ms
        assert "WheelTherm" in msg.receivers or name in ("LinerIR", "DiscTC")


def test_outputs_carry_counter_and_crc():
    db = cantools.database.load_file(str(DBC))
    outputs = [m for m in db.messages if m.senders == ["WheelTherm"]]
    names = {m.name for m in outputs}
    assert names == {f"PredA{c}" for c in CORNERS} | {f"PredB{c}" for c in CORNERS} | {"Status"}
    for m in outputs:
        assert m.length == 8 and m.cycle_time == 10
        crc, counter = m.get_signal_by_name("Crc"), m.get_signal_by_name("AliveCounter")
        assert (crc.start, crc.length) == (0, 8)        # byte 0, AUTOSAR E2E profile 2 layout
        assert (counter.start, counter.length) == (8, 4)  # low nibble of byte 1
    for c in CORNERS:
        preds = {s.name for s in db.get_message_by_name(f"PredA{c}").signals} | \
                {s.name for s in db.get_message_by_name(f"PredB{c}").signals}
        for p in ("TLinerPred", "pTyrePred", "TGasPred", "TDiscPred", "TRimPred", "TBulkPred", "TSurfPred"):
            assert f"{p}{c}" in preds


def test_status_has_a_state_for_every_input():
    db = cantools.database.load_file(str(DBC))
    status = db.get_message_by_name("Status")
    states = [s for s in status.signals if s.name.startswith("st")]
    assert len(states) == 14
    for s in states:
        assert s.length == 2 and s.choices is not None
        assert {str(v) for v in s.choices.values()} == {"OK", "STALE", "CLAMPED", "MISSING"}
    assert {"ModelState", "OverrunCount", "ClampCount"} <= {s.name for s in status.signals}


def test_generated_firmware_code_has_no_floating_point():
    """The CAN code the fixed firmware compiles comes from cantools (tools/can_gen.py)
    and holds no float or double, not even in functions the linker would drop."""
    import re

    gen = ROOT / "build" / "gen"
    for name in ("wheeltherm_can.c", "wheeltherm_can.h"):
        text = (gen / name).read_text()
        assert "cantools" in text  # generated, not hand-written
        assert "_pack(" in text and "_unpack(" in text
        assert not re.search(r"\b(double|float)\b", text), name
