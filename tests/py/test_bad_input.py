"""Bad input and bad output paths, by property (hypothesis) and by the cases of issue 8.

Every reader (session CSV, candump/ASC logs, car and parameter TOML) either
reads or raises one WheelthermError naming the file; every verb checks its
output paths before any work and answers a bad one with one line, exit 2,
no traceback and nothing overwritten.
"""

from __future__ import annotations

import io
import os
import string
from pathlib import Path

import can
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from test_session import make_session

from wheeltherm import cli, codec, convert, logio, replay
from wheeltherm.errors import WheelthermError
from wheeltherm.params import Phys, apply_toml
from wheeltherm.session import Session, _read_rows, format_g10, read_session, write_session

ROOT = Path(__file__).resolve().parents[2]
DBC = codec.load_dbc()
CAR = ROOT / "data" / "car.toml"
SETTINGS = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@pytest.fixture(scope="module")
def small_csv(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("csv") / "s.csv"
    write_session(path, make_session(0.3))
    return path.read_bytes()


@pytest.fixture(scope="module")
def small_log(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    path = tmp_path_factory.mktemp("log") / "s.log"
    logio.write_log(codec.session_to_frames(make_session(0.3), DBC), path)
    return path.read_bytes()


def _mutate(data: bytes, edits: list[tuple[int, bytes]]) -> bytes:
    for pos, text in edits:
        p = pos % (len(data) + 1)
        data = data[:p] + text + data[p + 1:]
    return data


EDITS = st.lists(st.tuples(st.integers(0, 10**6),
                           st.binary(min_size=0, max_size=4) | st.sampled_from(
                               [b",", b"\n", b"", b"nan", b"1e999", b"-", b".", b"\xff", b"#", b" ", b")"])),
                 min_size=1, max_size=4)


# --- readers ------------------------------------------------------------------------


@SETTINGS
@given(edits=EDITS)
def test_csv_reader_reads_or_names_the_file(tmp_path: Path, small_csv: bytes, edits: list) -> None:
    path = tmp_path / "m.csv"
    path.write_bytes(_mutate(small_csv, edits))
    try:
        fast = read_session(path)
    except WheelthermError as exc:
        assert exc.path == str(path)
        assert "\n" not in str(exc)
        return
    # what the column-wise reader accepts, the row reader reads the same
    slow = _read_rows(str(path), path.read_bytes().decode("utf-8-sig"))
    assert fast.names == slow.names
    for name in fast.names:
        np.testing.assert_array_equal(fast[name], slow[name])


@SETTINGS
@given(values=st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=50))
def test_csv_number_format_is_python_g10(values: list[float]) -> None:
    pieces = format_g10(np.array(values))
    chars = np.concatenate([c for c, _ in pieces], axis=1)
    keep = np.concatenate([k for _, k in pieces], axis=1)
    got = [bytes(chars[i][keep[i]]).decode() for i in range(len(values))]
    assert got == ["" if not np.isfinite(v) else f"{v:.10g}" for v in values]


@SETTINGS
@given(edits=EDITS)
def test_candump_reader_reads_or_names_the_line(tmp_path: Path, small_log: bytes, edits: list) -> None:
    path = tmp_path / "m.log"
    path.write_bytes(_mutate(small_log, edits))
    try:
        got = logio.read_log(path, DBC, require_inputs=False)
    except WheelthermError as exc:
        assert exc.path == str(path)
        return
    # the column-wise parser and python-can's reader (through the strict checker) agree
    fast = got.frames
    text = path.read_text(encoding="utf-8", errors="replace")
    ref = [m for m in can.CanutilsLogReader(io.StringIO(text)) if not m.is_error_frame and not m.is_remote_frame]
    kept = codec.Frames.from_messages(ref)
    mask = np.zeros(len(kept), dtype=bool)
    for (fid, ext), role in codec.roles(DBC).items():
        mask |= (kept.ids == fid) & (kept.ext == ext) & (kept.dlc >= role.length)
    kept = kept.take(mask)
    assert [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in fast] == \
        [(m.timestamp, m.arbitration_id, bytes(m.data)) for m in kept]


@SETTINGS
@given(frames=st.lists(st.tuples(st.integers(0, 10**10), st.integers(0, 0x7FF), st.binary(max_size=8)),
                       min_size=1, max_size=40))
def test_candump_text_round_trip(frames: list[tuple[int, int, bytes]]) -> None:
    frames.sort()
    us = np.array([f[0] for f in frames], dtype=np.int64)
    words = np.array([int.from_bytes(f[2].ljust(8, b"\0"), "little") for f in frames], dtype="<u8")
    table = codec.Frames(us / 1e6, [f[1] for f in frames], [len(f[2]) for f in frames], words)
    text = logio.candump_text(table, ["can0"], us=us)
    back, back_us = logio.parse_candump(text)
    assert back_us.tolist() == us.tolist()
    assert [(m.arbitration_id, bytes(m.data)) for m in back] == [(f[1], f[2]) for f in frames]


@SETTINGS
@given(data=st.binary(max_size=200) | st.text(alphabet=string.printable + "é[]=\"", max_size=200).map(str.encode))
def test_toml_reader_reads_or_names_the_file(tmp_path: Path, data: bytes) -> None:
    path = tmp_path / "p.toml"
    path.write_bytes(data)
    try:
        apply_toml(Phys(), path)
    except WheelthermError as exc:
        assert exc.path == str(path)


@SETTINGS
@given(edits=EDITS)
def test_car_file_reader_reads_or_names_the_file(tmp_path: Path, edits: list) -> None:
    path = tmp_path / "car.toml"
    path.write_bytes(_mutate(CAR.read_bytes(), edits))
    try:
        apply_toml(Phys(), path, required=True)
    except WheelthermError as exc:
        assert exc.path == str(path)


def test_non_utf8_toml_names_the_line(tmp_path: Path) -> None:
    path = tmp_path / "p.toml"
    path.write_bytes(b"[tyre]\n# caf\xe9\n")
    with pytest.raises(WheelthermError) as e:
        apply_toml(Phys(), path)
    assert (e.value.path, e.value.line) == (str(path), 2) and "UTF-8" in e.value.message


# --- time: far-off timestamps and gaps ----------------------------------------------


def _with_time(session: Session, time: np.ndarray) -> Session:
    return Session(time, session.channels, source=session.source)


@pytest.mark.parametrize("jump", [3600.0, 1e12])
def test_gap_in_a_csv_is_named_not_filled(tmp_path: Path, jump: float,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    s = make_session(2.0)
    t = s.time.copy()
    t[-1] = t[-2] + jump
    path = tmp_path / "gap.csv"
    write_session(path, _with_time(s, t))
    out = tmp_path / "o.log"
    assert cli.main(["csv2log", str(path), str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "a gap of" in err[0] and "--max-gap" in err[0] and str(path) in err[0]
    assert not out.exists()
    assert cli.main(["replay", str(path), "--out", str(tmp_path / "r")]) == 2
    assert "a gap of" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


def test_an_accepted_gap_is_encoded(tmp_path: Path) -> None:
    s = make_session(2.0)
    t = s.time.copy()
    t[100:] += 120.0
    path = tmp_path / "gap.csv"
    write_session(path, _with_time(s, t))
    assert cli.main(["csv2log", str(path), str(tmp_path / "o.log"), "--max-gap", "200"]) == 0


def test_far_off_timestamp_in_a_log_is_named(tmp_path: Path, small_log: bytes,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    lines = small_log.decode().splitlines(keepends=True)
    last = lines[-1]
    lines[-1] = "(999999999999.000000)" + last[last.index(")") + 1:]
    path = tmp_path / "far.log"
    path.write_text("".join(lines))
    assert cli.main(["log2csv", str(path), str(tmp_path / "o.csv")]) == 2
    err = capsys.readouterr().err
    assert "a gap of" in err and str(path) in err
    assert cli.main(["replay", str(path), "--out", str(tmp_path / "r")]) == 2
    assert "a gap of" in capsys.readouterr().err


def test_garbage_line_inside_an_asc_file_is_named(tmp_path: Path) -> None:
    good = tmp_path / "good.asc"
    logio.write_log(codec.session_to_frames(make_session(0.5), DBC), good)
    lines = good.read_text().splitlines(keepends=True)
    lines.insert(12, "this is not an ASC line\n")
    bad = tmp_path / "bad.asc"
    bad.write_text("".join(lines))
    with pytest.raises(WheelthermError) as e:
        logio.read_log(bad, DBC)
    assert (e.value.path, e.value.line) == (str(bad), 13)
    assert logio.read_log(good, DBC).stats.kept > 0


# --- outputs ---------------------------------------------------------------------


def test_outputs_get_the_mode_open_would_give(tmp_path: Path) -> None:
    mask = os.umask(0o022)
    try:
        write_session(tmp_path / "a.csv", make_session(0.2))
        logio.write_log(codec.session_to_frames(make_session(0.2), DBC), tmp_path / "a.log")
        logio.write_log(codec.session_to_frames(make_session(0.2), DBC), tmp_path / "a.blf")
    finally:
        os.umask(mask)
    for name in ("a.csv", "a.log", "a.blf"):
        assert (tmp_path / name).stat().st_mode & 0o777 == 0o644, name


def _bad_output(kind: str, tmp: Path, name: str) -> tuple[Path, bytes | None]:
    """An output path of the given kind of bad; the bytes that must survive, if a file is there."""
    if kind == "exists":
        p = tmp / name
        p.write_bytes(b"keep me")
        return p, b"keep me"
    if kind == "parent-is-a-file":
        (tmp / "afile").write_bytes(b"x")
        return tmp / "afile" / name, None
    if kind == "unwritable":
        return Path("/sys") / f"wheeltherm-{os.getpid()}" / name, None
    if kind == "is-a-directory":
        (tmp / name).mkdir()
        return tmp / name, None
    assert kind == "missing-parent"
    return tmp / "no" / "such" / name, None


def _forbid_work(monkeypatch: pytest.MonkeyPatch) -> None:
    def never(*a: object, **kw: object) -> None:
        raise AssertionError("work started although an output path is bad")

    monkeypatch.setattr(convert, "read_session", never)
    monkeypatch.setattr(convert, "read_log", never)
    monkeypatch.setattr(replay, "run_stdio", never)
    monkeypatch.setattr(replay, "load_source", never)


KINDS = ["exists", "parent-is-a-file", "unwritable", "is-a-directory", "missing-parent"]


@SETTINGS
@given(kind=st.sampled_from(KINDS), verb=st.sampled_from(["csv2log", "log2csv", "replay", "replay-record"]))
def test_every_verb_checks_its_outputs_first(tmp_path_factory: pytest.TempPathFactory,
                                             monkeypatch: pytest.MonkeyPatch,
                                             capfd: pytest.CaptureFixture[str], kind: str, verb: str) -> None:
    tmp = tmp_path_factory.mktemp("out")
    csv = tmp / "in.csv"
    write_session(csv, make_session(0.2))
    log = tmp / "in.log"
    logio.write_log(codec.session_to_frames(make_session(0.2), DBC), log)
    if verb == "csv2log":
        out, keep = _bad_output(kind, tmp, "o.log")
        argv = ["csv2log", str(csv), str(out)]
    elif verb == "log2csv":
        out, keep = _bad_output(kind, tmp, "o.csv")
        argv = ["log2csv", str(log), str(out)]
    elif verb == "replay":
        # an existing --out directory is where the files go; a missing one is made
        assume(kind not in ("is-a-directory", "missing-parent"))
        if kind == "exists":
            (tmp / "r").mkdir()
            out, keep = _bad_output(kind, tmp / "r", "in.pred.csv")
            argv = ["replay", str(csv), "--out", str(tmp / "r")]
        else:
            out, keep = _bad_output(kind, tmp, "r")
            argv = ["replay", str(csv), "--out", str(out)]
    else:
        assume(kind != "missing-parent")  # made, as --out is
        out, keep = _bad_output(kind, tmp, "rec.log")
        argv = ["replay", str(csv), "--out", str(tmp / "r2"), "--record", str(out)]
    before = sorted(p.relative_to(tmp) for p in tmp.rglob("*"))
    with monkeypatch.context() as m:
        _forbid_work(m)
        capfd.readouterr()
        assert cli.main(argv) == 2
    err = capfd.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("wheeltherm: ") and "Traceback" not in err, err
    if keep is not None:
        assert out.read_bytes() == keep
    assert sorted(p.relative_to(tmp) for p in tmp.rglob("*")) == before


def test_replay_into_an_existing_file_fails_before_the_run(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                          capsys: pytest.CaptureFixture[str]) -> None:
    csv = tmp_path / "s.csv"
    write_session(csv, make_session(0.5))
    (tmp_path / "out").write_text("a file, not a directory")
    monkeypatch.setattr(replay, "run_stdio", lambda *a, **k: pytest.fail("ran"))
    assert cli.main(["replay", str(csv), "--out", str(tmp_path / "out")]) == 2
    assert "not a directory" in capsys.readouterr().err
    assert (tmp_path / "out").read_text() == "a file, not a directory"
