"""Session <-> frames <-> log files through the DBC, with python-can's real readers and writers."""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import can
import numpy as np
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc
from test_session import make_session

from wheeltherm import logio
from wheeltherm.errors import WheelthermError
from wheeltherm.session import Session

from realdata import REALDATA as REAL  # noqa: E402
DBC = logio.load_dbc()
SIGNALS = {s.name: (m, s) for m in DBC.messages for s in m.signals}


@pytest.fixture(scope="module")
def session() -> Session:
    return make_session(5.0)


@pytest.fixture(scope="module")
def frames(session: Session) -> list[can.Message]:
    return logio.session_to_frames(session, DBC)


def _count_by_name(frames: list[can.Message]) -> Counter[str]:
    return Counter(DBC.get_message_by_frame_id(f.arbitration_id).name for f in frames)


def test_messages_go_out_at_their_cycle_time(frames: list[can.Message]) -> None:
    n = _count_by_name(frames)
    assert n["WheelSpeeds"] == n["BrakePressure"] == n["Imu"] == 500  # 100 Hz over 5 s
    assert n["LinerIR"] == n["DiscTC"] == 50  # 10 Hz
    assert n["Environment"] == n["Blanking"] == 5  # 1 Hz
    assert n["PredAFL"] == 50 and n["PredBRR"] == 100  # the ECU's cycle times: 100 and 50 ms
    # The synthetic TPMS changes once a second: one frame per change, no duplicates.
    assert n["TpmsFL"] == 5
    assert "Driver" not in n and "Status" not in n  # no rThrottle column; the ECU's own frame
    ts = [f.timestamp for f in frames]
    assert ts == sorted(ts)


def test_tpms_heartbeat_when_the_reading_does_not_change() -> None:
    s = make_session(3.5)
    for c in ("FL", "FR", "RL", "RR"):
        s.channels[f"pTyre{c}"][:] = 2.0
    frames = logio.session_to_frames(s, DBC, predictions=False)
    t = [f.timestamp for f in frames if f.arbitration_id == 0x110]
    assert t == pytest.approx([0.0, 1.0, 2.0, 3.0])


def test_output_frames_carry_crc_and_counter(frames: list[can.Message]) -> None:
    pred = [f for f in frames if f.arbitration_id == 0x204]
    assert [f.data[1] & 0xF for f in pred[:18]] == [k % 16 for k in range(18)]
    for f in pred[:20]:
        assert f.data[0] == compute_profile2_crc(bytes(f.data), 0x04)


def _check_round_trip(original: Session, back: Session) -> None:
    """Every channel back within half a DBC step at the instants its message was sent."""
    assert back.time[0] == pytest.approx(0.0)
    assert len(back) == len(original)
    for name in original.channels:
        msg, sig = SIGNALS[name]
        step = 100 if msg.cycle_time > 100 else msg.cycle_time // 10  # rows per send
        rows = np.arange(0, len(original), step)
        err = np.abs(back[name][rows] - original[name][rows])
        assert np.nanmax(err) <= sig.scale / 2 + 1e-9, name


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf", ".trc"])
def test_round_trip_through_each_log_format(
    tmp_path: Path, session: Session, frames: list[can.Message], suffix: str
) -> None:
    path = tmp_path / f"s{suffix}"
    assert logio.write_log(frames, path) == len(frames)
    result = logio.read_log(path, DBC)
    assert not result.partial
    assert result.stats.kept == result.stats.read == len(frames)
    stats = logio.DecodeStats()
    back = logio.frames_to_session(result.frames, DBC, stats=stats)
    assert (stats.crc_errors, stats.counter_errors) == (0, 0)
    _check_round_trip(session, back)


def test_epoch_offset_is_removed_on_the_way_back(session: Session) -> None:
    frames = logio.session_to_frames(session, DBC, epoch=1.7e9)
    assert frames[0].timestamp == pytest.approx(1.7e9)
    _check_round_trip(session, logio.frames_to_session(frames, DBC))


def test_clamped_values_are_counted_and_saturate(session: Session) -> None:
    s = Session(session.time.copy(), {k: v.copy() for k, v in session.channels.items()})
    s.channels["nWheelFL"][10:20] = 500.0  # DBC range 0..400
    s.channels["TAir"][:] = -60.0  # DBC range -40..60
    st = logio.EncodeStats()
    back = logio.frames_to_session(logio.session_to_frames(s, DBC, stats=st), DBC)
    assert st.clamped["nWheelFL"] == 10 and st.clamped["TAir"] == 5
    assert back["nWheelFL"][15] == pytest.approx(400.0)
    assert back["TAir"][0] == pytest.approx(-40.0)


def test_not_measured_stays_not_measured(session: Session) -> None:
    s = Session(session.time.copy(), {k: v.copy() for k, v in session.channels.items()})
    s.channels["TLinerRL"][:] = np.nan
    s.channels["TDiscFL"][200:] = np.nan
    del s.channels["TLinerRR"]
    st = logio.EncodeStats()
    back = logio.frames_to_session(logio.session_to_frames(s, DBC, stats=st), DBC)
    assert np.isnan(back["TLinerRL"]).all() and np.isnan(back["TLinerRR"]).all()
    assert np.isfinite(back["TDiscFL"][:200]).all() and np.isnan(back["TDiscFL"][200:]).all()
    assert np.isfinite(back["TLinerFL"]).all()
    assert st.not_available["TLinerRL"] == 50


def test_corrupted_and_lost_output_frames_are_counted(frames: list[can.Message]) -> None:
    broken = list(frames)
    idx = [i for i, f in enumerate(broken) if f.arbitration_id == 0x200]
    f = broken[idx[5]]
    data = bytearray(f.data)
    data[3] ^= 0x01
    broken[idx[5]] = can.Message(timestamp=f.timestamp, arbitration_id=f.arbitration_id,
                                 is_extended_id=False, data=bytes(data))
    del broken[idx[9]]
    stats = logio.DecodeStats()
    logio.frames_to_session(broken, DBC, stats=stats)
    assert (stats.crc_errors, stats.counter_errors) == (1, 1)


def test_missing_required_channel_in_frames(frames: list[can.Message]) -> None:
    no_tpms_rr = [f for f in frames if f.arbitration_id != 0x113]
    with pytest.raises(WheelthermError) as e:
        logio.frames_to_session(no_tpms_rr, DBC, source="x.log")
    assert e.value.field == "pTyreRR"


def test_late_tpms_trims_the_start(frames: list[can.Message]) -> None:
    late = [f for f in frames if not (f.arbitration_id == 0x111 and f.timestamp < 0.5)]
    stats = logio.DecodeStats()
    s = logio.frames_to_session(late, DBC, stats=stats)
    assert s.time[0] == pytest.approx(1.0) and stats.trimmed_s == pytest.approx(1.0)
    assert np.isfinite(s["pTyreFR"]).all()


def test_write_log_refuses_overwrite_and_csv(tmp_path: Path, frames: list[can.Message]) -> None:
    out = tmp_path / "a.log"
    out.write_text("keep")
    with pytest.raises(WheelthermError):
        logio.write_log(frames[:10], out)
    assert out.read_text() == "keep"
    with pytest.raises(WheelthermError) as e:
        logio.write_log(frames[:10], tmp_path / "a.csv")
    assert "not a CAN log format" in e.value.message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.log"]


# --- bad and foreign logs ----------------------------------------------------------


@pytest.fixture(scope="module")
def candump_lines(frames: list[can.Message], tmp_path_factory: pytest.TempPathFactory) -> list[str]:
    path = tmp_path_factory.mktemp("c") / "good.log"
    logio.write_log(frames[:200], path)
    return path.read_text().splitlines(keepends=True)


@pytest.mark.parametrize(
    ("bad", "field"),
    [
        ("garbage here\n", None),
        ("(12.5x) can0 100#00\n", "timestamp"),
        ("(1.000000) can0 10G#00\n", "id"),
        ("(1.000000) can0 100#0\n", "data"),  # odd number of hex digits
        ("(1.000000) can0 100#112233445566778899\n", "data"),  # 9 bytes on classic CAN
    ],
)
def test_garbage_candump_line_names_the_line(
    tmp_path: Path, candump_lines: list[str], bad: str, field: str | None
) -> None:
    path = tmp_path / "bad.log"
    path.write_text("".join(candump_lines[:41] + [bad] + candump_lines[41:]))
    with pytest.raises(WheelthermError) as e:
        logio.read_log(path, DBC)
    assert (e.value.path, e.value.line, e.value.field) == (str(path), 42, field)


def test_garbage_asc_line_names_the_line(tmp_path: Path, frames: list[can.Message]) -> None:
    good = tmp_path / "good.asc"
    logio.write_log(frames[:100], good)
    lines = good.read_text().splitlines(keepends=True)
    lines.insert(20, "   0.015000 1  100             Rx   d 8 zz 00 00 00 00 00 00 00\n")
    bad = tmp_path / "bad.asc"
    bad.write_text("".join(lines))
    with pytest.raises(WheelthermError) as e:
        logio.read_log(bad, DBC)
    assert e.value.line == 21


@pytest.mark.parametrize("bad", ["garbage x y", "     31      15.000 DT  1     0100"])
def test_garbage_trc_line_names_the_line(
    tmp_path: Path, frames: list[can.Message], bad: str
) -> None:
    good = tmp_path / "good.trc"
    logio.write_log(frames[:100], good)
    lines = good.read_text().splitlines(keepends=True)
    lines.insert(30, bad + "\n")
    bad = tmp_path / "bad.trc"
    bad.write_text("".join(lines))
    with pytest.raises(WheelthermError) as e:
        logio.read_log(bad, DBC)
    assert e.value.line == 31


def test_truncated_blf_keeps_what_was_read(tmp_path: Path, frames: list[can.Message]) -> None:
    full = tmp_path / "full.blf"
    logio.write_log(frames, full)
    data = full.read_bytes()
    cut = tmp_path / "cut.blf"
    cut.write_bytes(data[: len(data) // 2])
    result = logio.read_log(cut, DBC)
    assert result.partial and "truncated" in (result.partial_reason or "")
    assert 0 < len(result.frames) < len(frames)
    assert [f.data for f in result.frames] == [f.data for f in frames[: len(result.frames)]]


def test_truncated_asc_keeps_what_was_read(tmp_path: Path, frames: list[can.Message]) -> None:
    full = tmp_path / "full.asc"
    logio.write_log(frames, full)
    text = full.read_text()
    mid = len(text) // 2
    line_len = max(len(line) for line in text[mid:].splitlines()[:3]) + 1
    # cut at every place of two whole lines: in the time, the ID, the bytes, at the newline
    for at in range(mid, mid + 2 * line_len):
        cut = tmp_path / f"cut{at}.asc"
        cut.write_text(text[:at])
        result = logio.read_log(cut, DBC)
        assert result.partial and "line" in (result.partial_reason or ""), at
        n = len(result.frames)
        assert 0 < n < len(frames), at
        assert [bytes(f.data) for f in result.frames] == [bytes(f.data) for f in frames[:n]], at


def test_foreign_car_log_has_no_input_frames() -> None:
    path = REAL / "civic-type-r-turnonanddrive.log"
    with pytest.raises(WheelthermError) as e:
        logio.read_log(path, DBC)
    assert e.value.message.startswith("no input frames for dbc/wheeltherm.dbc")
    assert (e.value.line, e.value.field) == (None, None)
    # Some Honda IDs collide with ours; only the ID and the length tell them apart.
    result = logio.read_log(path, DBC, require_inputs=False)
    st = result.stats
    assert st.read == 28835 and st.inputs == 0
    assert st.kept + st.unknown_ids + st.wrong_length == st.read


@pytest.mark.parametrize(
    ("name", "read", "errors", "remote"),
    [
        ("logfile.asc", 20, 4, 4),
        ("logfile_errorframes.asc", 12, 3, 2),
        ("issue_1905.blf", 22, 0, 0),
        ("test_CanMessage.blf", 2, 0, 0),
        ("test_CanMessage.trc", 2, 0, 0),
        ("test_CanMessage_V1_1.trc", 11, 0, 1),
    ],
)
def test_python_can_samples_read_and_count(name: str, read: int, errors: int, remote: int) -> None:
    path = REAL / "python-can" / name
    result = logio.read_log(path, DBC, require_inputs=False)
    st = result.stats
    assert (st.read, st.error_frames, st.remote_frames) == (read, errors, remote)
    assert st.inputs == 0 and not result.partial
    with pytest.raises(WheelthermError, match="no input frames"):
        logio.read_log(path, DBC)


def test_extended_id_is_not_our_standard_id() -> None:
    frames = [can.Message(timestamp=0.0, arbitration_id=0x100, is_extended_id=True, data=bytes(8))]
    with pytest.raises(WheelthermError, match="no frames of"):
        logio.frames_to_session(frames, DBC)


def test_short_frames_and_out_of_range_values_are_counted_and_logged(
        frames: list[can.Message], caplog: pytest.LogCaptureFixture) -> None:
    msg, sig = SIGNALS["pBrakeF"]
    marker = logio.not_available_raw(sig)
    assert marker is not None
    raw = marker - 1 if marker == logio._raw_limits(sig)[1] else marker + 1
    assert not sig.minimum <= float(logio._phys(sig, raw)) <= sig.maximum
    edited = list(frames)
    idx = [i for i, f in enumerate(edited) if f.arbitration_id == msg.frame_id]
    values = msg.decode(edited[idx[3]].data, decode_choices=False, scaling=False)
    values[sig.name] = raw
    edited[idx[3]] = can.Message(timestamp=edited[idx[3]].timestamp, arbitration_id=msg.frame_id,
                                 is_extended_id=False, data=msg.encode(values, scaling=False, strict=False))
    short = edited[idx[4]]
    edited[idx[4]] = can.Message(timestamp=short.timestamp, arbitration_id=msg.frame_id,
                                 is_extended_id=False, data=bytes(short.data[:2]))
    stats = logio.DecodeStats()
    logio.frames_to_session(edited, DBC, source="x.log", stats=stats)
    assert stats.bad_length == 1 and stats.out_of_range["pBrakeF"] == 1
    assert "1 frames shorter than their message, 1 values outside the DBC range" in stats.summary()
    text = caplog.text
    assert "x.log: 1 frames shorter than their DBC message" in text
    assert "x.log: pBrakeF: 1 values outside the DBC range" in text


def test_input_frames_keeps_only_what_the_firmware_consumes(frames: list[can.Message]) -> None:
    kept = logio.input_frames(frames + [can.Message(arbitration_id=0x7FF, data=b"\0" * 8)], DBC)
    names = {DBC.get_message_by_frame_id(f.arbitration_id).name for f in kept}
    assert kept and all(logio.is_input(DBC.get_message_by_name(n)) for n in names)
    assert not any(logio.is_e2e(DBC.get_message_by_name(n)) for n in names)
    assert len(kept) == sum(logio.is_input(DBC.get_message_by_frame_id(f.arbitration_id)) for f in frames)


# --- candump text column-wise: the fast path must take every plain form -------------
# (a form it refuses still reads, through python-can's reader, only slower: these
# tests call parse_candump itself so that a refusal fails)

PLAIN_CANDUMP = (
    b"(1.000000) vcan0 123#DEADBEEF R\n"
    b"\n"                                               # a blank line is skipped
    b"(1700000000.123459) can1 1ABCDEF0#0011223344556677 T\n"
    b"(0.999999) 0 7FF#\n"                              # no bytes, a numeric channel, no direction
    b"(12.000090) vcan0 100#0A r\n"                     # lowercase direction
    b"(12.990000) my_bus-2.x 00000100#FF t\n"           # an extended ID below 0x800
    b"(13.000001) vcan0 010#a1b2c3"                     # lowercase hex, no final newline
)


def _python_can_read(text: bytes) -> list[can.Message]:
    import io
    return list(can.CanutilsLogReader(io.StringIO(text.decode())))


def test_candump_fast_path_takes_every_plain_form() -> None:
    frames, us = logio.parse_candump(PLAIN_CANDUMP)
    want = _python_can_read(PLAIN_CANDUMP)
    assert len(frames) == len(want) == 6
    assert us.dtype == np.int64
    assert us.tolist() == [round(m.timestamp * 1e6) for m in want]
    for i, m in enumerate(want):
        got = frames.message(i)
        assert (got.arbitration_id, got.is_extended_id, bytes(got.data)) == \
            (m.arbitration_id, m.is_extended_id, bytes(m.data))
        assert frames.channels[int(frames.channel[i])] == m.channel
    assert frames.dlc.tolist() == [4, 8, 0, 1, 1, 3]


def test_candump_fast_path_empty_text() -> None:
    frames, us = logio.parse_candump(b"")
    assert len(frames) == 0 and us.shape == (0,) and us.dtype == np.int64


@pytest.mark.parametrize("line", [
    b"(1.00000x) vcan0 123#00",      # a letter among the microseconds
    b"(1.000000)\tvcan0 123#00",     # a tab
    b"(1.000000) vcan0 123#00\r",    # CR LF
    b"(1.000000) vc@n0 123#00",      # a channel name python-can does not write
    b"(1.000000) vcan0 123#00 X",    # not a direction
    b"(1.000000) vcan0 12#00",       # a 2-digit ID
    b"(1.000000) vcan0 123#000",     # an odd number of hex digits
    b"(1.000000) vcan0 12G#00",      # not hex
    b"(1.000000) vcan0 123#00 R R",  # two directions
    b"(1.000000) vcan0 20000123#00", # the error-frame flag
    b"(1.0) vcan0 123#00",           # not candump's six microsecond digits
])
def test_candump_fast_path_refuses_what_is_not_plain(line: bytes) -> None:
    with pytest.raises(logio._NotSimple):
        logio.parse_candump(b"(0.500000) vcan0 100#00\n" + line + b"\n")


def test_candump_text_matches_python_can_at_half_microseconds(tmp_path: Path) -> None:
    """Times next to a half microsecond are redone one by one: with the direction too."""
    t = np.array([1.0000005, 2.25, 3.0000015, 4.0])
    msgs = [can.Message(timestamp=float(x), arbitration_id=0x100 + i, data=bytes([i]), channel="vcan0",
                        is_extended_id=False) for i, x in enumerate(t)]
    path = tmp_path / "pc.log"
    w = can.CanutilsLogWriter(str(path))
    for m in msgs:
        w.on_message_received(m)
    w.stop()
    assert logio.candump_text(logio.Frames.from_messages(msgs), ["vcan0"]) == path.read_bytes()


def test_channel_names_as_python_can_writes_them(tmp_path: Path) -> None:
    for channel in (0, 1, "2", "vcan0", "can_a"):
        path = tmp_path / f"{channel}.log"
        w = can.CanutilsLogWriter(str(path))
        w.on_message_received(can.Message(timestamp=1.0, arbitration_id=0x100, data=b"\0", channel=channel))
        w.stop()
        assert path.read_text().split()[1] == logio.channel_name(channel)
    assert logio.channel_name(None) == "vcan0"


def test_write_candump_across_chunks_as_python_can(tmp_path: Path) -> None:
    """One chunk and one frame more (the last chunk holds a single frame):
    written as CanutilsLogWriter writes the same frames."""
    n = logio.CHUNK_FRAMES + 1
    t = np.arange(n) * 1e-3 + 1.0
    msgs = [can.Message(timestamp=float(x), arbitration_id=0x100 + i % 3, data=bytes([i % 256]), channel="vcan0")
            for i, x in enumerate(t)]
    ours = tmp_path / "ours.log"
    assert logio.write_log(logio.Frames.from_messages(msgs), ours) == n
    theirs = tmp_path / "theirs.log"
    w = can.CanutilsLogWriter(str(theirs))
    for m in msgs:
        w.on_message_received(m)
    w.stop()
    assert ours.read_bytes() == theirs.read_bytes()


# --- what bad input says, not only where ----------------------------------------------


@pytest.mark.parametrize(("suffix", "opener"), [(".log", "rb"), (".asc", "r")])
def test_unreadable_file_names_the_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                        frames: list[can.Message], suffix: str, opener: str) -> None:
    path = tmp_path / f"x{suffix}"
    logio.write_log(frames[:20], path)
    real_open = open

    def denied(file, mode="r", *args, **kwargs):  # noqa: ANN001, ANN002, ANN003
        if str(file) == str(path) and mode == opener:
            raise PermissionError(13, "Permission denied", str(file))
        return real_open(file, mode, *args, **kwargs)

    monkeypatch.setattr(logio, "open", denied, raising=False)
    with pytest.raises(WheelthermError) as e:
        logio.read_log(path, DBC)
    assert (e.value.path, e.value.line, e.value.field) == (str(path), None, None)
    assert e.value.message == "cannot read: Permission denied"


@pytest.mark.parametrize(("suffix", "bad", "message"), [
    (".log", "(12.5x) can0 100#00\n", "not a candump timestamp: '(12.5x)'"),
    (".asc", "garbage here\n", "not an ASC line: 'garbage here'"),
    (".trc", "garbage x y\n", "not a TRC record: 'garbage x y'"),
    (".trc", "     31      15.000 DT  1     0100\n", "unreadable TRC line: '31      15.000 DT  1     0100'"),
])
def test_bad_line_says_what_is_wrong(tmp_path: Path, frames: list[can.Message], suffix: str, bad: str,
                                     message: str) -> None:
    good = tmp_path / f"good{suffix}"
    logio.write_log(frames[:100], good)
    lines = good.read_text().splitlines(keepends=True)
    lines.insert(30, bad)
    path = tmp_path / f"bad{suffix}"
    path.write_text("".join(lines))
    with pytest.raises(WheelthermError) as e:
        logio.read_log(path, DBC)
    assert (e.value.path, e.value.line) == (str(path), 31)
    assert e.value.message == message


def test_read_log_logs_the_file_and_what_it_kept(tmp_path: Path, frames: list[can.Message],
                                                 caplog: pytest.LogCaptureFixture) -> None:
    full = tmp_path / "full.asc"
    logio.write_log(frames, full)
    cut = tmp_path / "cut.asc"
    cut.write_text(full.read_text()[: len(full.read_text()) // 2 + 7])
    with caplog.at_level("INFO", logger="wheeltherm"):
        result = logio.read_log(cut, DBC)
    text = caplog.text
    assert f"{cut}: {result.stats.summary()}" in text
    assert f"{cut}: {result.partial_reason}; keeping the {result.stats.read} frames before it" in text
