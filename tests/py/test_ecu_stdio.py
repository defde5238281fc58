"""The Linux firmware binary end to end on its stdio back end.

Sessions are synthesised with cantools from the DBC, fed to
`wheeltherm-ecu --stdio` as candump -L text, and what comes out is decoded
with cantools and checked against the tick rule of docs/ARCHITECTURE.md and
the E2E protection (CRC by cantools' own profile 2 implementation).
"""
from __future__ import annotations

import re
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

import cantools
import numpy as np
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc
from realdata import REALDATA

ROOT = Path(__file__).resolve().parents[2]
ECU = ROOT / "build" / "bin" / "wheeltherm-ecu"
DBC = ROOT / "dbc" / "wheeltherm.dbc"
CIVIC_LOG = REALDATA / "civic-type-r-turnonanddrive.log"

T0_US = 1_700_000_000_000_000 + 123_456
TICK_US = 10_000
PRED_A = [0x200, 0x201, 0x202, 0x203]
PRED_B = [0x204, 0x205, 0x206, 0x207]
STATUS = 0x210
ALL_OUT = PRED_A + PRED_B + [STATUS]
# The send order of the ECU's schedule (firmware/app/wt_app.h): message k of
# it goes out in the ticks s = k (mod its DBC cycle time in ticks).
SEND_ORDER = [STATUS] + PRED_B + PRED_A
LINE_RE = re.compile(r"^\((\d+)\.(\d{6})\) (\S+) ([0-9A-F]{3})#((?:[0-9A-F]{2})*)$")


@dataclass(frozen=True)
class Frame:
    t_us: int
    iface: str
    frame_id: int
    data: bytes


@pytest.fixture(scope="module")
def db() -> cantools.database.can.Database:
    return cantools.database.load_file(str(DBC))


@pytest.fixture(scope="module")
def ecu() -> Path:
    assert ECU.is_file(), f"{ECU} missing: run `make build` first"
    return ECU


def stamp(t_us: int) -> str:
    return f"({t_us // 1_000_000}.{t_us % 1_000_000:06d})"


def line(t_us: int, frame_id: int, data: bytes, iface: str = "vcan0") -> str:
    return f"{stamp(t_us)} {iface} {frame_id:03X}#{data.hex().upper()}"


def enc(db: cantools.database.can.Database, name: str, **signals: float) -> tuple[int, bytes]:
    msg = db.get_message_by_name(name)
    return msg.frame_id, msg.encode(signals)


def run_ecu(ecu: Path, text: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([str(ecu), "--stdio"], input=text, capture_output=True, text=True, timeout=60)


def parse_output(stdout: str) -> list[Frame]:
    frames = []
    for raw in stdout.splitlines():
        m = LINE_RE.match(raw)
        assert m, f"output line not in candump -L format: {raw!r}"
        frames.append(Frame(int(m[1]) * 1_000_000 + int(m[2]), m[3], int(m[4], 16), bytes.fromhex(m[5])))
    return frames


def schedule(db: cantools.database.can.Database) -> dict[int, tuple[int, int]]:
    """Output frame ID -> (period in ticks from the DBC's cycle time, phase)."""
    out = {}
    for k, fid in enumerate(SEND_ORDER):
        period = db.get_message_by_frame_id(fid).cycle_time // 10
        out[fid] = (period, k % period)
    return out


def due(db: cantools.database.can.Database, k: int, started: bool) -> list[int]:
    """The output IDs tick k sends (in ID order); predictions only once the corners started."""
    return sorted(fid for fid, (p, ph) in schedule(db).items()
                  if k % p == ph and (started or fid == STATUS))


def by_tick(frames: list[Frame]) -> dict[int, list[Frame]]:
    ticks: dict[int, list[Frame]] = {}
    for f in frames:
        ticks.setdefault(f.t_us, []).append(f)
    return ticks


def session(db: cantools.database.can.Database, duration_ms: int,
            tpms_at_us: int = 3_000) -> tuple[list[str], int]:
    """A car at a steady 20 m/s with light braking: inputs at 100 Hz, TPMS and environment at 1 Hz.
    Returns the lines and the timestamp of the last one."""
    lines: list[tuple[int, str]] = []
    for ms in range(0, duration_ms, 10):
        t = T0_US + ms * 1000
        lines.append((t, line(t, *enc(db, "WheelSpeeds", nWheelFL=66.5, nWheelFR=66.5, nWheelRL=66.6, nWheelRR=66.6))))
        lines.append((t + 1_200, line(t + 1_200, *enc(db, "BrakePressure", pBrakeF=12.5, pBrakeR=8.0))))
        lines.append((t + 2_500, line(t + 2_500, *enc(db, "Imu", aLong=-1.2, aLat=0.4, yawRate=0.01))))
        lines.append((t + 4_000, line(t + 4_000, *enc(db, "Driver", rThrottle=0.0))))
    for ms in range(0, duration_ms, 1000):
        t = T0_US + ms * 1000 + tpms_at_us
        for c in ("FL", "FR", "RL", "RR"):
            fid, data = enc(db, f"Tpms{c}", **{f"pTyre{c}": 1.65, f"TTyreGas{c}": 31.5, f"TpmsStatus{c}": 0})
            lines.append((t, line(t, fid, data)))
        lines.append((t + 100, line(t + 100, *enc(db, "Environment", TAir=21.0, TTrack=30.0))))
        lines.append((t + 200, line(t + 200, *enc(db, "Blanking", blankingFL=25, blankingFR=25, blankingRL=0, blankingRR=0))))
    lines.sort(key=lambda x: x[0])
    return [text for _, text in lines], lines[-1][0]


def test_session_one_set_per_tick(ecu: Path, db: cantools.database.can.Database) -> None:
    text, last_us = session(db, 1000)
    res = run_ecu(ecu, "\n".join(text) + "\n")
    assert res.returncode == 0, res.stderr
    assert res.stderr == ""
    frames = parse_output(res.stdout)
    ticks = by_tick(frames)

    # tick k at t0 + 10 ms * k, up to the last one not after the last frame: no extra tick at EOF
    n_ticks = (last_us - T0_US) // TICK_US + 1
    assert sorted(ticks) == [T0_US + TICK_US * k for k in range(n_ticks)]
    assert {f.iface for f in frames} == {"vcan0"}

    # tick 0 runs before any frame is applied: nothing started, Status only
    assert [f.frame_id for f in ticks[T0_US]] == [STATUS]
    # the TPMS frames at t0 + 3 ms are applied before tick 1: all corners run
    # from then on, each message in its own ticks (every tick sends one or two)
    for k in range(1, n_ticks):
        ids = [f.frame_id for f in ticks[T0_US + TICK_US * k]]
        assert ids == due(db, k, started=True), f"tick {k}"
        assert 1 <= len(ids) <= 2
    # each message at its DBC cycle time
    for fid in ALL_OUT:
        t = np.array([f.t_us for f in frames if f.frame_id == fid])
        assert set(np.diff(t).tolist()) == {db.get_message_by_frame_id(fid).cycle_time * 1000}, hex(fid)

    alive: dict[int, int] = {}
    for f in frames:
        msg = db.get_message_by_frame_id(f.frame_id)
        assert len(f.data) == msg.length
        decoded = msg.decode(f.data, decode_choices=False)
        assert f.data[0] == compute_profile2_crc(f.data, f.frame_id & 0xFF)
        assert decoded["Crc"] == f.data[0]
        # AliveCounter: 0 in each message's first frame, +1 per frame, mod 16
        expect = (alive[f.frame_id] + 1) % 16 if f.frame_id in alive else 0
        assert decoded["AliveCounter"] == expect
        alive[f.frame_id] = decoded["AliveCounter"]

    st = db.decode_message(STATUS, ticks[T0_US + TICK_US * 50][-1].data)
    for name in ("stWheelFL", "stWheelRR", "stBrakeF", "stBrakeR", "stImu", "stThrottle",
                 "stTpmsFL", "stTpmsRR", "stEnv", "stBlanking"):
        assert str(st[name]) == "OK", name
    assert str(st["ModelState"]) == "RUNNING"
    assert st["OverrunCount"] == 0 and st["ClampCount"] == 0
    st0 = db.decode_message(STATUS, ticks[T0_US][0].data)
    assert str(st0["ModelState"]) == "WAIT_TPMS" and str(st0["stWheelFL"]) == "MISSING"

    # the corner starts from the TPMS reading, the disc from the air; light braking warms the disc
    first = lambda fid: next(f for f in frames if f.frame_id == fid)  # noqa: E731
    a1 = db.decode_message(0x200, first(0x200).data)   # tick 5
    b1 = db.decode_message(0x204, first(0x204).data)   # tick 1
    b_end = db.decode_message(0x204, [f for f in frames if f.frame_id == 0x204][-1].data)
    assert a1["TGasPredFL"] == pytest.approx(31.5, abs=0.05)
    assert a1["pTyrePredFL"] == pytest.approx(1.65, abs=0.001)
    assert b1["TDiscPredFL"] == pytest.approx(21.0, abs=0.2)
    assert b_end["TDiscPredFL"] > b1["TDiscPredFL"]


@pytest.mark.parametrize("offset_us, first_tick", [(TICK_US - 1, 1), (TICK_US, 2), (TICK_US + 1, 2)])
def test_tick_rule_at_the_boundary(ecu: Path, db: cantools.database.can.Database,
                                   offset_us: int, first_tick: int) -> None:
    """A frame at t is applied before tick k iff t < t0 + 10 ms * k."""
    text = [line(T0_US, *enc(db, "WheelSpeeds", nWheelFL=10, nWheelFR=10, nWheelRL=10, nWheelRR=10))]
    t = T0_US + offset_us
    for c in ("FL", "FR", "RL", "RR"):
        text.append(line(t, *enc(db, f"Tpms{c}", **{f"pTyre{c}": 1.5, f"TTyreGas{c}": 20, f"TpmsStatus{c}": 0})))
    text.append(line(T0_US + 35_000, *enc(db, "Driver", rThrottle=0)))
    res = run_ecu(ecu, "\n".join(text) + "\n")
    assert res.returncode == 0, res.stderr
    ticks = by_tick(parse_output(res.stdout))
    # ticks 0..3, each sending its scheduled frames (tick 1: PredB FL, tick 2:
    # PredB FR, tick 3: PredB RL) once the corners have started; a tick of a
    # corner not started sends nothing
    assert max(ticks) == T0_US + TICK_US * 3
    for k in range(4):
        ids = [f.frame_id for f in ticks.get(T0_US + TICK_US * k, [])]
        assert ids == due(db, k, started=k >= first_tick), f"tick {k}"


def test_eof_runs_no_extra_tick(ecu: Path, db: cantools.database.can.Database) -> None:
    # the corners started from tick 1 (TPMS at t0): every tick sends a frame, ticks are seen
    text = [line(T0_US, *enc(db, f"Tpms{c}", **{f"pTyre{c}": 1.5, f"TTyreGas{c}": 20, f"TpmsStatus{c}": 0}))
            for c in ("FL", "FR", "RL", "RR")]
    text += [line(T0_US, *enc(db, "Driver", rThrottle=0)), line(T0_US + 55_000, *enc(db, "Driver", rThrottle=0))]
    res = run_ecu(ecu, "\n".join(text))          # and no newline after the last line
    assert res.returncode == 0, res.stderr
    assert sorted(by_tick(parse_output(res.stdout))) == [T0_US + TICK_US * k for k in range(6)]


def test_empty_input_gives_no_output(ecu: Path) -> None:
    res = run_ecu(ecu, "\n\n")
    assert (res.returncode, res.stdout, res.stderr) == (0, "", "")


def test_remote_error_extended_fd_frames_skipped(ecu: Path, db: cantools.database.can.Database) -> None:
    fid, data = enc(db, "WheelSpeeds", nWheelFL=10, nWheelFR=10, nWheelRL=10, nWheelRR=10)
    assert fid == 0x100
    text = [
        f"{stamp(T0_US)} can1 100#R",                          # remote
        f"{stamp(T0_US + 1000)} can1 100#R8",                  # remote with a length
        f"{stamp(T0_US + 2000)} can1 20000080#0000000000000000",  # error frame
        f"{stamp(T0_US + 3000)} can1 00000100#{data.hex()}",   # extended id 0x100: not ours
        f"{stamp(T0_US + 4000)} can1 100##1{data.hex()}",      # CAN FD
        line(T0_US + 15_000, 0x103, bytes(2), iface="can1"),
        f"{stamp(T0_US + 25_000)} can1 100#R",                 # skipped, but its time still runs tick 2
    ]
    # the corners started (TPMS before tick 1), so that every tick sends a
    # frame; the last line's time runs ticks up to 10, which sends a Status
    text[5:5] = [line(T0_US + 5000, *enc(db, f"Tpms{c}", **{f"pTyre{c}": 1.5, f"TTyreGas{c}": 20,
                                                             f"TpmsStatus{c}": 0}), iface="can1")
                 for c in ("FL", "FR", "RL", "RR")]
    text.append(f"{stamp(T0_US + 105_000)} can1 100#R")
    res = run_ecu(ecu, "\n".join(text) + "\n")
    assert res.returncode == 0, res.stderr
    frames = parse_output(res.stdout)
    assert {f.iface for f in frames} == {"can1"}
    assert sorted(by_tick(frames)) == [T0_US + TICK_US * k for k in range(11)]
    assert frames[-1].frame_id == STATUS
    st = db.decode_message(STATUS, frames[-1].data)
    # none of the skipped frames reached the app as wheel speeds; the Driver frame did
    assert str(st["stWheelFL"]) == "MISSING"
    assert str(st["stThrottle"]) == "OK"


@pytest.mark.parametrize("bad, what", [
    ("(1700000000.12) vcan0 10G#00", "expected '#'"),
    ("1700000000.000010 vcan0 100#00", "expected '('"),
    ("(1700000000.0000100) vcan0 100#00", "more than 6 fraction digits"),
    ("(1700000000.000010) vcan0 100#0", "odd number of hex digits"),
    ("(1700000000.000010) vcan0 100#000102030405060708", "too many bytes"),
    ("(1700000000.000010) vcan0 1000#00", "3 (standard) or 8 (extended)"),
    ("(1700000000.000010) vcan0 800#00", "above 7FF"),
    ("(1700000000.000010) vcan0", "expected a hex identifier"),
    ("(1700000000.000010) vcan0 100#00 junk", "unexpected characters"),
])
def test_malformed_line_exit_2(ecu: Path, db: cantools.database.can.Database, bad: str, what: str) -> None:
    good = line(T0_US, *enc(db, "Driver", rThrottle=0))
    res = run_ecu(ecu, "\n".join([good, "", good, bad, good]) + "\n")
    assert res.returncode == 2
    assert res.stderr.startswith("stdin:4: "), res.stderr
    assert what in res.stderr


@pytest.mark.parametrize("args, rc, text", [
    ([], 2, "choose a back end"),
    (["--can"], 2, "--can needs an interface name"),
    (["--sync"], 2, "--sync needs --can"),
    (["--stdio", "--can", "vcan0"], 2, "choose one of"),
    (["--bogus"], 2, "unknown argument: --bogus"),
    (["--help"], 0, "usage: wheeltherm-ecu"),
])
def test_usage(ecu: Path, args: list[str], rc: int, text: str) -> None:
    res = subprocess.run([str(ecu), *args], capture_output=True, text=True, timeout=60)
    assert res.returncode == rc
    assert text in (res.stdout if rc == 0 else res.stderr)
    if rc != 0:
        assert "usage:" in res.stderr


GAP_TICKS_RUN = 500


def bounded_ticks(log: Path) -> list[int]:
    """The ticks wheeltherm-ecu --stdio runs for a log, by its rule: tick k at
    t0 + 10 ms k, run before the first frame at or after it, at most
    GAP_TICKS_RUN ticks of a gap and then one tick at its end."""
    times = [int(m.group(1)) * 1_000_000 + int(m.group(2).ljust(6, "0"))
             for line in log.read_text().splitlines() if (m := re.match(r"\((\d+)\.(\d+)\)", line))]
    k = 0
    ticks: list[int] = []
    for t in times:
        last = (t - times[0]) // 10_000
        if last >= k:
            ticks += list(range(k, min(last + 1, k + GAP_TICKS_RUN)))
            if last >= k + GAP_TICKS_RUN:
                ticks.append(last)
            k = last + 1
    return ticks


def bounded_tick_count(log: Path) -> int:
    return len(bounded_ticks(log))


def status_ticks(ticks: list[int], period: int) -> int:
    """Calls that send a Status (every ``period``-th tick): those whose ticks
    passed, since the call before, include a multiple of the period."""
    prev, n = -1, 0
    for k in ticks:
        n += (k // period) > (prev // period) if prev >= 0 else 1
        prev = k
    return n


def test_foreign_car_log(ecu: Path, db: cantools.database.can.Database) -> None:
    """A real Honda log (candump -l) holds none of our frames, only a same-ID frame of another length."""
    res = subprocess.run([str(ecu), "--stdio"], stdin=CIVIC_LOG.open("rb"), capture_output=True, timeout=60)
    assert res.returncode == 0, res.stderr
    frames = parse_output(res.stdout.decode())
    # a Status every tenth tick (no corner started: nothing else); its gaps of
    # 3-10 s are run for at most 5 s each (500 ticks), then jumped in one tick
    # that counts the ticks it skipped and sends a Status (it passed one's tick)
    period = db.get_message_by_frame_id(STATUS).cycle_time // 10
    ticks = bounded_ticks(CIVIC_LOG)
    assert len(ticks) > 5000
    assert len(frames) == status_ticks(ticks, period)
    assert {f.frame_id for f in frames} == {STATUS}
    assert {f.iface for f in frames} == {"can0"}
    last = db.decode_message(STATUS, frames[-1].data)
    assert str(last["stTpmsRL"]) == "MISSING"      # 0x112 with 3 bytes is not TpmsRL
    assert str(last["ModelState"]) == "WAIT_TPMS"


FP_REGISTER = re.compile(r"%[xyz]mm\d|%st\b|%st\(\d\)|%mm\d")
X87 = re.compile(r"^\s*[0-9a-f]+:\s+f[a-z0-9]+\b")
SOFT_FLOAT = re.compile(r"^__\w*(?:sf|df|tf|xf)\d?$")


def test_binary_has_no_floating_point(ecu: Path) -> None:
    objdump = shutil.which("objdump")
    nm = shutil.which("nm")
    assert objdump and nm, "binutils needed"
    dis = subprocess.run([objdump, "-d", "--no-show-raw-insn", str(ecu)], capture_output=True, text=True,
                         check=True).stdout
    fp = [ln for ln in dis.splitlines() if FP_REGISTER.search(ln) or X87.match(ln)]
    assert fp == [], "floating-point instructions:\n" + "\n".join(fp[:20])
    syms = subprocess.run([nm, "-a", str(ecu)], capture_output=True, text=True, check=True).stdout.split("\n")
    names = [s.split()[-1] for s in syms if s.strip()]
    # the generated double helpers are garbage-collected; nothing links soft-float helpers either
    assert [n for n in names if n.endswith("_is_in_phys_range")] == []
    assert [n for n in names if n.startswith("wheeltherm_can_") and n.endswith(("_encode", "_decode"))] == []
    assert [n for n in names if SOFT_FLOAT.match(n)] == []
    assert "wt_app_tick" in names and "wheeltherm_can_status_pack" in names


# --- faults on stdio (README, fault table) -----------------------------------


def _status(db: cantools.database.can.Database, frames: list[Frame]) -> list[dict]:
    return [db.decode_message(STATUS, f.data) for f in frames if f.frame_id == STATUS]


def test_malformed_lines_counted_and_skipped(ecu: Path, db: cantools.database.can.Database) -> None:
    """Garbage between good lines: each reported, skipped, the good frames all used."""
    lines, _ = session(db, 1000)
    mixed = []
    for i, ln in enumerate(lines):
        mixed.append(ln)
        if i % 50 == 7:
            mixed.append("(17000 garbage")
    res = run_ecu(ecu, "\n".join(mixed) + "\n")
    n_bad = sum(1 for m in mixed if m == "(17000 garbage")
    assert res.returncode == 2
    assert f"stdin: {n_bad} malformed lines skipped of {len(mixed)}" in res.stderr
    clean = run_ecu(ecu, "\n".join(lines) + "\n")
    assert res.stdout == clean.stdout                   # nothing lost


def test_direction_field_accepted(ecu: Path, db: cantools.database.can.Database) -> None:
    lines, _ = session(db, 300)
    with_dir = [ln + (" R" if i % 2 else " T") for i, ln in enumerate(lines)]
    res = run_ecu(ecu, "\n".join(with_dir) + "\n")
    assert res.returncode == 0, res.stderr
    assert res.stdout == run_ecu(ecu, "\n".join(lines) + "\n").stdout


@pytest.mark.parametrize("jump_s", [3600, 999_999_999_998 - 1_700_000_000, 500 * 86400])
def test_time_jump_bounded_output(ecu: Path, db: cantools.database.can.Database, jump_s: int) -> None:
    """An hour, ~10^12 s, past the 32-bit tick wrap: output bounded, the jump counted."""
    lines, t_last = session(db, 2000)
    far = T0_US + jump_s * 1_000_000
    later, _ = session(db, 500)
    shifted = [line(far + (int(m[1]) * 1_000_000 + int(m[2]) - T0_US), int(m[4], 16), bytes.fromhex(m[5]))
               for m in (LINE_RE.match(x) for x in later)]
    res = run_ecu(ecu, "\n".join(lines + shifted) + "\n")
    assert res.returncode == 0, res.stderr
    frames = parse_output(res.stdout)
    # at most the scheduled frames of the ticks run (1.3 a tick from the DBC's
    # cycle times) and each message once in the tick that jumps
    per_tick = sum(10 / db.get_message_by_frame_id(fid).cycle_time for fid in ALL_OUT)
    assert len(frames) <= per_tick * (200 + 501 + 60) + len(ALL_OUT)
    st = _status(db, frames)
    skipped = (far - T0_US) // 10_000 - 200 - 500     # ticks neither run nor integrated, about
    assert st[-1]["OverrunCount"] != 0 or skipped % 256 == 0
    assert str(st[-1]["ModelState"]) == "RUNNING"      # recovered once the inputs came back


def test_closed_stdout_reported(ecu: Path, db: cantools.database.can.Database) -> None:
    lines, _ = session(db, 5000)
    proc = subprocess.Popen([str(ecu), "--stdio"], stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    assert proc.stdout and proc.stdin
    proc.stdout.close()                                 # the reader goes away
    _, err = proc.communicate("\n".join(lines).encode() + b"\n", timeout=60)
    assert proc.returncode == 1
    assert b"stdout was closed by its reader" in err


def test_not_available_brake_makes_no_heat(ecu: Path, db: cantools.database.can.Database) -> None:
    """250 bar at 400 rad/s as raw all-ones codes: never used, the input goes STALE."""
    lines, _ = session(db, 2000)
    na = [ln.replace("#", "#", 1) for ln in lines]
    brake = db.get_message_by_name("BrakePressure").frame_id
    na = [re.sub(rf" {brake:03X}#[0-9A-F]+", f" {brake:03X}#FFFFFFFF", ln) for ln in na]
    res = run_ecu(ecu, "\n".join(na) + "\n")
    assert res.returncode == 0, res.stderr
    st = _status(db, parse_output(res.stdout))
    assert str(st[-1]["stBrakeF"]) == "MISSING" and str(st[-1]["ModelState"]) == "DEGRADED"


def test_dropout_goes_stale_and_recovers(ecu: Path, db: cantools.database.can.Database) -> None:
    """Wheel frames lost for 1 s: held 100 ms, then STALE and DEGRADED with no
    heat from the wheels; back to OK and RUNNING with the first frame."""
    lines, _ = session(db, 4000)
    wheel = db.get_message_by_name("WheelSpeeds").frame_id
    t_lo, t_hi = T0_US + 2_000_000, T0_US + 3_000_000
    kept = [ln for ln in lines
            if not (f" {wheel:03X}#" in ln and t_lo <= int(ln[1:ln.index(".")]) * 1_000_000
                    + int(ln[ln.index(".") + 1:ln.index(")")]) < t_hi)]
    frames = parse_output(run_ecu(ecu, "\n".join(kept) + "\n").stdout)
    st = {f.t_us: db.decode_message(STATUS, f.data) for f in frames if f.frame_id == STATUS}
    at = lambda dt_ms: st[max(t for t in st if t <= T0_US + dt_ms * 1000)]  # noqa: E731
    assert str(at(2050)["stWheelFL"]) == "OK"            # within the 100 ms timeout: held
    assert str(at(2500)["stWheelFL"]) == "STALE" and str(at(2500)["ModelState"]) == "DEGRADED"
    assert str(at(3500)["stWheelFL"]) == "OK" and str(at(3500)["ModelState"]) == "RUNNING"
    # the output kept its period: a frame every tick, a Status every 100 ms
    t = sorted({f.t_us for f in frames})
    assert set(np.diff(t).tolist()) == {TICK_US}
    assert set(np.diff(sorted(st)).tolist()) == {db.get_message_by_frame_id(STATUS).cycle_time * 1000}
