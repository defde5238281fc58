"""The column-wise fast paths against a plain python-can + cantools decoding (issue 10 item 6).

The same recording, made by the real firmware binary, is read twice: once by
wheeltherm's fast path (column-wise candump parser, vectorised CRC, counter
and signal decoding, column-wise CSV and candump writers) and once the plain
way, frame by frame: python-can's CanutilsLogReader, cantools'
``decode_message`` and ``compute_profile2_crc``, a counter loop, python-can's
CanutilsLogWriter and ``f"{v:.10g}"``. Predictions, verdicts and written
bytes must be equal.
"""

from __future__ import annotations

import io
import subprocess
from pathlib import Path

import can
import numpy as np
import pytest
from cantools.autosar.end_to_end import compute_profile2_crc

from wheeltherm import backends, codec, logio, replay
from wheeltherm.session import CHANNELS, Session, _format_column, read_session, write_session

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "data" / "sample_session.csv"
DBC = codec.load_dbc()
TICK_S = 0.01


@pytest.fixture(scope="module")
def source() -> replay.Source:
    full = read_session(SAMPLE)
    m = (full.time >= 240.0) & (full.time < 270.0)
    s = Session(full.time[m] - full.time[m][0], {k: v[m] for k, v in full.channels.items()})
    return replay.Source.from_session(s, Path("slice.csv"), DBC)


@pytest.fixture(scope="module")
def plain_output(source: replay.Source) -> list[can.Message]:
    """The ECU fed line by line from can.Message objects, its stdout read by python-can."""
    lines = "".join(backends.candump_line(m) for m in source.inputs)
    out = subprocess.run([str(replay.ECU_PATH), "--stdio"], input=lines, capture_output=True, text=True,
                         check=True).stdout
    return list(can.CanutilsLogReader(io.StringIO(out)))


@pytest.fixture(scope="module")
def fast_run(source: replay.Source) -> replay.RunResult:
    run = replay.run_stdio(source)
    assert run.stopped is None
    return run


def test_output_frames_equal_python_can_reading(fast_run: replay.RunResult, plain_output: list[can.Message],
                                                source: replay.Source) -> None:
    assert len(plain_output) == len(fast_run.outputs) > 2000
    t0 = source.t0_us
    plain = [((replay.to_us(m.timestamp) - t0) // replay.TICK_US, m.arbitration_id, bytes(m.data), m.channel)
             for m in plain_output]
    fast = [(o.tick, o.frame.arbitration_id, bytes(o.frame.data), o.frame.channel) for o in fast_run.outputs]
    assert fast == plain


def _plain_predictions(frames: list[can.Message], t0: float) -> dict[str, list[tuple[float, float]]]:
    series: dict[str, list[tuple[float, float]]] = {}
    for m in frames:
        msg = DBC.get_message_by_frame_id(m.arbitration_id)
        for name, value in DBC.decode_message(m.arbitration_id, m.data, decode_choices=False).items():
            if name in CHANNELS:
                series.setdefault(name, []).append((m.timestamp - t0, float(value)))
        del msg
    return series


def test_predictions_equal_cantools_decoding(fast_run: replay.RunResult, plain_output: list[can.Message],
                                             source: replay.Source) -> None:
    stats = codec.DecodeStats()
    pred = replay.predictions(source, fast_run, DBC, stats)
    t0 = source.t0_us / 1e6
    # python-can stamps each output with its tick's time; cantools decodes it
    plain = _plain_predictions(plain_output, t0)
    assert set(plain) == set(pred.channels)
    for name, points in plain.items():
        times = np.array([t for t, _ in points])
        values = np.array([v for _, v in points])
        # every grid instant holds the last decoded value at or before it
        idx = np.searchsorted(times, pred.time + 1e-5, side="right") - 1
        expect = np.where(idx >= 0, values[np.maximum(idx, 0)], np.nan)
        np.testing.assert_array_equal(pred[name], expect, err_msg=name)


def _plain_verdicts(frames: list[can.Message]) -> tuple[int, int]:
    crc_errors = counter_errors = 0
    last: dict[int, int] = {}
    for m in frames:
        msg = DBC.get_message_by_frame_id(m.arbitration_id)
        if not any(s.name == "Crc" for s in msg.signals):
            continue
        data = bytes(m.data[: msg.length])
        if compute_profile2_crc(data, msg.frame_id & 0xFF) != data[0]:
            crc_errors += 1
        counter = data[1] & 0x0F
        if m.arbitration_id in last and counter != (last[m.arbitration_id] + 1) % 16:
            counter_errors += 1
        last[m.arbitration_id] = counter
    return crc_errors, counter_errors


def test_crc_and_counter_verdicts_equal_the_plain_check(plain_output: list[can.Message]) -> None:
    rng = np.random.default_rng(7)
    frames = list(plain_output)
    for i in rng.choice(len(frames), 40, replace=False).tolist():  # flipped bits
        data = bytearray(frames[i].data)
        data[int(rng.integers(0, len(data)))] ^= 1 << int(rng.integers(0, 8))
        frames[i] = can.Message(timestamp=frames[i].timestamp, arbitration_id=frames[i].arbitration_id,
                                is_extended_id=False, data=bytes(data), channel=frames[i].channel)
    for i in sorted(rng.choice(len(frames), 25, replace=False).tolist(), reverse=True):  # lost frames
        del frames[i]
    crc, counter = _plain_verdicts(frames)
    assert crc > 0 and counter > 0
    stats = codec.DecodeStats()
    codec.frames_to_session(codec.Frames.from_messages(frames), DBC, require_inputs=False, stats=stats)
    assert (stats.crc_errors, stats.counter_errors) == (crc, counter)


def test_profile2_crc_equals_cantools_on_random_payloads() -> None:
    rng = np.random.default_rng(3)
    payloads = rng.integers(0, 256, size=(2000, 8), dtype=np.uint8)
    words = payloads.view("<u8").reshape(-1)
    for length, data_id in ((8, 0x04), (5, 0x10), (2, 0xFF)):
        fast = codec.profile2_crc(words, length, data_id)
        plain = [compute_profile2_crc(bytes(p[:length]), data_id) for p in payloads]
        assert fast.tolist() == plain


def test_record_bytes_equal_python_can_writer(fast_run: replay.RunResult, tmp_path: Path) -> None:
    fast = tmp_path / "fast.log"
    logio.write_log(fast_run.record, fast)
    plain = tmp_path / "plain.log"
    writer = can.CanutilsLogWriter(str(plain))
    for m in fast_run.record:  # as can.Message, frame by frame
        writer.on_message_received(m)
    writer.stop()
    assert fast.read_bytes() == plain.read_bytes()
    # and it reads back (fast parser) to what python-can's reader makes of it
    back = logio.read_log(fast, DBC, require_inputs=False).frames
    ref = list(can.CanutilsLogReader(str(plain)))
    assert [(m.timestamp, m.arbitration_id, bytes(m.data), m.channel) for m in back] == \
        [(m.timestamp, m.arbitration_id, bytes(m.data), m.channel) for m in ref]


def test_prediction_csv_bytes_equal_plain_formatting(fast_run: replay.RunResult, source: replay.Source,
                                                     tmp_path: Path) -> None:
    pred = replay.with_inputs(replay.predictions(source, fast_run, DBC, codec.DecodeStats()), source.measured)
    path = tmp_path / "p.csv"
    write_session(path, pred)
    columns = [_format_column(pred[n]) for n in pred.names]
    plain = ",".join(pred.names) + "\n" + "".join(",".join(r) + "\n" for r in zip(*columns))
    assert path.read_bytes() == plain.encode()


def test_encoded_frames_equal_cantools_encoding(source: replay.Source) -> None:
    """The column-wise packer against cantools' encode of the decoded values."""
    for f in list(source.inputs)[:3000]:
        msg = DBC.get_message_by_frame_id(f.arbitration_id)
        raw = msg.decode(f.data, decode_choices=False, scaling=False)
        assert bytes(msg.encode(raw, scaling=False, padding=False, strict=False)) == bytes(f.data)


def test_decode_one_frame_equals_cantools(plain_output: list[can.Message]) -> None:
    """The one-frame API a live display uses."""
    for m in plain_output[:400]:
        got = codec.decode_frame(m, DBC)
        assert got is not None
        ref = DBC.decode_message(m.arbitration_id, m.data, decode_choices=False)
        assert got.name == DBC.get_message_by_frame_id(m.arbitration_id).name
        for name, value in got.values.items():
            assert value == float(ref[name]) or (np.isnan(value) and codec.not_available_raw(
                codec.signal(name, DBC)) is not None), name
        assert got.crc_ok is True and got.counter == m.data[1] & 0x0F
    broken = can.Message(arbitration_id=plain_output[0].arbitration_id, is_extended_id=False,
                         data=bytes([plain_output[0].data[0] ^ 1]) + bytes(plain_output[0].data[1:]))
    assert codec.decode_frame(broken, DBC).crc_ok is False
    assert codec.decode_frame(can.Message(arbitration_id=0x7FF, data=b"\0" * 8, is_extended_id=False), DBC) is None
