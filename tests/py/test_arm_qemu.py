"""The core and application built for Cortex-M4, run under QEMU's
mps2-an386 with semihosting, against the host build of the same sources.

The bundled session's input frames (what `wheeltherm replay` feeds the
firmware) go to build/bin/wheeltherm-ecu --stdio on the host and to the
mps2 replay image (firmware/ports/mps2) under qemu-system-arm; every output
frame of every tick must be the same, bit for bit.  The whole session runs
(98,349 ticks, about half a minute under TCG).
"""
from __future__ import annotations

import sys
from pathlib import Path

import can
import pytest

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "tools" / "arm"))

import mps2_replay  # noqa: E402
from wheeltherm.logio import is_e2e, load_dbc  # noqa: E402
from wheeltherm.replay import Source, load_source  # noqa: E402
from wheeltherm.codec import Frames  # noqa: E402

SESSION = ROOT / "data" / "sample_session.csv"


@pytest.fixture(scope="module")
def session() -> Source:
    assert mps2_replay.MPS2_ELF.is_file(), "run `make arm-test-images` first"
    return load_source(SESSION, load_dbc())


def test_whole_session_bit_identical_to_host_fixed_build(session: Source) -> None:
    host = mps2_replay.run_host(session)
    target, _ = mps2_replay.run_target(session)
    assert mps2_replay.first_difference(host, target) is None
    ticks = {o.tick for o in target}
    assert len(ticks) == max(ticks) + 1 > 98_000          # every tick of the 16-minute session
    # PredA/PredB of four corners and Status, each at its DBC cycle time (1.3 frames a tick)
    per_tick = sum(10 / m.cycle_time for m in load_dbc().messages if is_e2e(m))
    assert abs(len(target) - per_tick * len(ticks)) < 10


def test_comparison_sees_a_single_changed_input_frame(session: Source) -> None:
    """The same comparison, with one brake-pressure frame changed on the
    target side only: it must find the difference (so it is not vacuous)."""
    src = mps2_replay.truncated(session, 30.0)
    brake_id = load_dbc().get_message_by_name("BrakePressure").frame_id
    idx = next(i for i, f in enumerate(src.inputs) if f.arbitration_id == brake_id and f.timestamp > 20.0
               and any(f.data))
    changed = list(src.inputs)
    f = changed[idx]
    changed[idx] = can.Message(timestamp=f.timestamp, arbitration_id=f.arbitration_id, is_extended_id=False,
                               data=bytes([f.data[0] ^ 0x40]) + bytes(f.data[1:]))
    host = mps2_replay.run_host(src)
    target_same, _ = mps2_replay.run_target(src)
    target_changed, _ = mps2_replay.run_target(Source(src.path, Frames.from_messages(changed), src.measured, src.t0_us))
    assert mps2_replay.first_difference(host, target_same) is None
    diff = mps2_replay.first_difference(host, target_changed)
    assert diff is not None
    first_tick = int(diff.split("host tick ")[1].split()[0])
    assert first_tick > (f.timestamp * 1e6 - src.t0_us) // 10_000   # not before the frame


def test_instruction_counter_plugin(session: Source) -> None:
    """tools/arm/wt_icount.c counts every call: one wt_model_step per tick,
    and a function whose path does not depend on data (the CRC of 8-byte
    frames) costs the same count on every call."""
    src = mps2_replay.truncated(session, 10.0)
    assert (ROOT / "build" / "arm" / "wt_icount.so").is_file()
    syms = {}
    import subprocess
    for line in subprocess.run(["arm-none-eabi-nm", str(mps2_replay.MPS2_ELF)], capture_output=True, text=True,
                               check=True).stdout.splitlines():
        p = line.split()
        if len(p) == 3:
            syms[p[2]] = int(p[0], 16)
    plugin = [str(ROOT / "build" / "arm" / "wt_icount.so"), f"fn=0x{syms['wt_model_step']:x}:model",
              f"fn=0x{syms['wt_crc8_e2e_8']:x}:crc", f"fn=0x{syms['wt_app_tick']:x}:tick", "skip=0"]
    out, log = mps2_replay.run_target(src, plugin=plugin)
    stats = {}
    for line in log.splitlines():
        if line.startswith("icount "):
            name, *fields = line.split()[1:]
            stats[name] = {k: int(v) for k, v in (f.split("=") for f in fields)}
    ticks = len({o.tick for o in out})
    assert stats["tick"]["calls"] == ticks and stats["tick"]["untracked"] == 0
    assert stats["model"]["calls"] == ticks
    assert stats["crc"]["calls"] == len(out)
    assert stats["crc"]["min"] == stats["crc"]["max"] > 0
    # callees count towards their caller: the tick contains the model and the CRCs
    assert stats["tick"]["insns"] > stats["model"]["insns"] + stats["crc"]["insns"]
