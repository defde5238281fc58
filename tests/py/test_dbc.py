"""The CAN contract: dbc/wheeltherm.dbc loads in cantools and in canmatrix and
holds what issue 2 §1 asks for."""

from __future__ import annotations

from pathlib import Path

import canmatrix.formats
import cantools
import pytest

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
    # the output frames (SyncAck, the --sync handshake, carries nothing)
    outputs = [m for m in db.messages if m.senders == ["WheelTherm"] and m.name != "SyncAck"]
    names = {m.name for m in outputs}
    assert names == {f"PredA{c}" for c in CORNERS} | {f"PredB{c}" for c in CORNERS} | {"Status"}
    for m in outputs:
        assert m.length == 8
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


def test_output_cycle_times_fit_the_schedule():
    """The ECU sends each output at its GenMsgCycleTime (firmware/app/wt_app.h,
    send schedule): PredB (the disc, the fastest quantity) at 50 ms, PredA and
    Status at 100 ms; whole multiples of the 10 ms tick dividing Status's
    (the schedule's cycle; the firmware's _Static_assert says the same)."""
    db = cantools.database.load_file(str(DBC))
    for c in CORNERS:
        assert db.get_message_by_name(f"PredA{c}").cycle_time == 100
        assert db.get_message_by_name(f"PredB{c}").cycle_time == 50
    status = db.get_message_by_name("Status").cycle_time
    assert status == 100
    for m in db.messages:
        if m.senders == ["WheelTherm"] and m.name != "SyncAck":
            assert m.cycle_time % 10 == 0 and status % m.cycle_time == 0, m.name


def test_bus_load_from_the_dbc():
    """Worst-case stuffed frame lengths (Bosch CAN 2.0 A): an 8-byte standard
    frame is 111 bits unstuffed, 135 at worst; the ECU's 9 outputs at their
    cycle times are 130 frames/s, 3.5 % of 500 kbit/s (it was 900 frames/s,
    24.3 %, with every output at 10 ms)."""
    from wheeltherm import busload
    assert busload.worst_case_bits(8) == 135
    assert busload.worst_case_bits(0) == 47 + (34 - 1) // 4
    assert busload.worst_case_bits(8, extended=True) == 54 + 64 + 13 + (54 + 64 - 1) // 4
    db = cantools.database.load_file(str(DBC))
    ecu = busload.bus_load(db, "WheelTherm")
    assert ecu.frames_per_s == pytest.approx(4 * 10 + 4 * 20 + 10)
    assert ecu.bits_per_s == pytest.approx(130 * 135)
    assert 100 * ecu.share(500_000) == pytest.approx(3.51)
    every_tick = 9 * 100 * busload.worst_case_bits(8)
    assert 100 * every_tick / 500_000 == pytest.approx(24.3)
    assert busload.bus_load(db).bits_per_s > ecu.bits_per_s
    # SyncAck (--sync only) has no cycle time: no load on a car's bus
    assert busload.message_load(db.get_message_by_name("SyncAck")).bits_per_s == 0


def test_sync_ack_is_the_ecus_empty_frame():
    db = cantools.database.load_file(str(DBC))
    ack = db.get_message_by_name("SyncAck")
    assert (ack.frame_id, ack.length, ack.senders, ack.signals) == (0x081, 0, ["WheelTherm"], [])
    assert not ack.cycle_time
