"""wheeltherm replay on the stdio back end: the real firmware binary, real python-can writers."""

from __future__ import annotations

import os
import signal
from collections.abc import Iterator
from pathlib import Path

import can
import numpy as np
import pytest

from realdata import REALDATA
from wheeltherm import backends, cli, replay
from wheeltherm.codec import Frames
from wheeltherm.logio import is_e2e, is_input, load_dbc, read_log, session_to_frames, write_log
from wheeltherm.session import Session, read_session, write_session

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "data" / "sample_session.csv"
DBC = load_dbc()


@pytest.fixture(scope="session")
def sample() -> Session:
    return read_session(SAMPLE)


def slice_csv(sample: Session, tmp: Path, t_from: float, seconds: float, name: str = "slice") -> Path:
    """A stretch of the bundled session as its own CSV (time starting at 0)."""
    m = (sample.time >= t_from) & (sample.time < t_from + seconds)
    s = Session(sample.time[m] - sample.time[m][0], {k: v[m] for k, v in sample.channels.items()})
    path = tmp / f"{name}.csv"
    write_session(path, s)
    return path


def as_log(csv: Path, suffix: str) -> Path:
    """The session as a log written by python-can's writer for the suffix (inputs and sensors)."""
    path = csv.with_suffix(suffix)
    write_log(session_to_frames(read_session(csv), DBC, predictions=False), path)
    return path


def wire(outputs: list[replay.Output]) -> list[tuple[int, int, bytes]]:
    return [(o.tick, o.frame.arbitration_id, bytes(o.frame.data)) for o in outputs]


def ecu_children() -> list[int]:
    me = os.getpid()
    pids = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            exe = os.readlink(f"/proc/{pid}/exe")
            ppid = int(Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[1])
        except OSError:
            continue
        if ppid == me and Path(exe) == replay.ECU_PATH.resolve():
            pids.append(int(pid))
    return pids


class KillEcuAt(Frames):
    """Input frames that SIGKILL the running wheeltherm-ecu as frame n is taken
    (by the stdio back end's feeder, or by a bus back end's iteration)."""

    def __init__(self, frames: Frames, n: int) -> None:
        super().__init__(frames.t, frames.ids, frames.dlc, frames.data, frames.ext, frames.channel,
                         frames.channels)
        self.n = n
        self.killed: list[int] = []

    def _kill(self) -> None:
        self.killed = ecu_children()
        for pid in self.killed:
            os.kill(pid, signal.SIGKILL)

    def stdin_chunks(self, frames: Frames) -> Iterator[tuple[bytes, int]]:
        done = 0
        for text, n in backends.input_chunks(frames):
            if done <= self.n < done + n:
                self._kill()
            done += n
            yield text, n

    def __iter__(self) -> Iterator[can.Message]:
        for i in range(len(self)):
            if i == self.n:
                self._kill()
            yield self.message(i)


def kill_ecu_during(monkeypatch: pytest.MonkeyPatch, n: int) -> list[KillEcuAt]:
    made: list[KillEcuAt] = []
    real = replay.load_source

    def load(*a, **kw):  # type: ignore[no-untyped-def]
        src = real(*a, **kw)
        src.inputs = KillEcuAt(src.inputs, n)
        made.append(src.inputs)
        return src

    monkeypatch.setattr(replay, "load_source", load)
    return made


def test_stdio_replay_writes_record_predictions_plots(sample: Session, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    csv = slice_csv(sample, tmp_path, 100.0, 20.0)
    out = tmp_path / "out"
    assert cli.main(["replay", str(csv), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "0 CRC errors, 0 alive-counter jumps" in text
    for name in ("pTyrePredFL", "TGasPredRR", "TLinerPredRL", "TDiscPredFR"):
        assert name in text  # the summary table
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert pngs == ["slice_FL.png", "slice_FR.png", "slice_RL.png", "slice_RR.png"]
    assert all((out / p).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in pngs)

    rec = read_log(out / "slice.replay.log", DBC, require_inputs=False)
    status = [f for f in rec.frames if f.arbitration_id == 0x210]
    inputs = [f for f in rec.frames if is_input(DBC.get_message_by_frame_id(f.arbitration_id))]
    src = replay.load_source(csv, DBC)
    # Ticks 0 .. floor((t_last - t0) / 10 ms); a Status every tenth (its 100 ms cycle).
    n_ticks = (replay.to_us(src.inputs[-1].timestamp) - src.t0_us) // replay.TICK_US + 1
    status_ticks = DBC.get_message_by_name("Status").cycle_time * 1000 // replay.TICK_US
    assert len(status) == -(-n_ticks // status_ticks)
    assert len(inputs) == len(src.inputs)
    # Every output message at its DBC cycle time, staggered: decoded with
    # cantools, each message's frames exactly its cycle time apart once its
    # corner started, never more than two output frames in one tick.
    outputs = [f for f in rec.frames if is_e2e(DBC.get_message_by_frame_id(f.arbitration_id))]
    per_tick: dict[int, int] = {}
    by_msg: dict[str, list[int]] = {}
    for f in outputs:
        msg = DBC.get_message_by_frame_id(f.arbitration_id)
        msg.decode(bytes(f.data))                          # a whole, valid frame of its message
        t_us = replay.to_us(f.timestamp) - src.t0_us
        per_tick[t_us // replay.TICK_US] = per_tick.get(t_us // replay.TICK_US, 0) + 1
        by_msg.setdefault(msg.name, []).append(t_us)
    assert len(by_msg) == 9
    for name, ts in by_msg.items():
        assert set(np.diff(ts).tolist()) == {DBC.get_message_by_name(name).cycle_time * 1000}, name
    assert max(per_tick.values()) == 2
    assert len(outputs) <= 1.3 * n_ticks + 1

    pred = read_session(out / "slice.pred.csv")
    meas = read_session(csv)
    # Compared with the measurement, not with itself: a cold-started model tracks the
    # gas temperature within a few degrees over 20 s.
    gas_err = np.nanmax(np.abs(pred["TGasPredFL"][200:] - meas["TTyreGasFL"][200: len(pred)]))
    assert 0 < gas_err < 5.0


def test_no_plots_replay_writes_the_same_record_and_predictions(sample: Session, tmp_path: Path,
                                                               capsys: pytest.CaptureFixture[str]) -> None:
    csv = slice_csv(sample, tmp_path, 100.0, 3.0)
    assert cli.main(["replay", str(csv), "--out", str(tmp_path / "plots")]) == 0
    with_plots = capsys.readouterr().out
    assert cli.main(["replay", str(csv), "--no-plots", "--out", str(tmp_path / "bare")]) == 0
    bare = capsys.readouterr().out
    assert sorted(p.name for p in (tmp_path / "bare").iterdir()) == ["slice.pred.csv", "slice.replay.log"]
    assert len(list((tmp_path / "plots").glob("*.png"))) == 4
    for name in ("slice.pred.csv", "slice.replay.log"):
        assert (tmp_path / "bare" / name).read_bytes() == (tmp_path / "plots" / name).read_bytes()
    # the same summary, but for the run's own wall time and output folder
    def table(text: str) -> list[str]:
        return [ln for ln in text.splitlines() if not ln.startswith(("replay ", "recorded "))]
    assert table(bare) == table(with_plots) and "0 CRC errors" in bare


def test_replay_never_overwrites(sample: Session, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    csv = slice_csv(sample, tmp_path, 0.0, 2.0)
    out = tmp_path / "out"
    assert cli.main(["replay", str(csv), "--out", str(out)]) == 0
    before = {p: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    assert cli.main(["replay", str(csv), "--out", str(out)]) == 2
    assert "exists; not overwritten" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf", ".trc"])
def test_every_log_format_replays_to_the_same_outputs(sample: Session, tmp_path: Path, suffix: str) -> None:
    csv = slice_csv(sample, tmp_path, 300.0, 5.0)
    ref = replay.run_stdio(replay.load_source(csv, DBC))
    got = replay.run_stdio(replay.load_source(as_log(csv, suffix), DBC))
    assert ref.stopped is None and got.stopped is None
    assert len(ref.outputs) > 500
    assert wire(got.outputs) == wire(ref.outputs)


def test_expect_passes_on_itself_and_catches_a_change(sample: Session, tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    csv = slice_csv(sample, tmp_path, 200.0, 5.0)
    assert cli.main(["replay", str(csv), "--out", str(tmp_path / "a")]) == 0
    golden = tmp_path / "a" / "slice.pred.csv"
    assert cli.main(["replay", str(csv), "--out", str(tmp_path / "b"), "--expect", str(golden),
                     "--tol", "0"]) == 0
    g = read_session(golden)
    g.channels["TLinerPredFL"] = g["TLinerPredFL"] + 0.5
    shifted = tmp_path / "shifted.csv"
    write_session(shifted, g)
    capsys.readouterr()
    assert cli.main(["replay", str(csv), "--out", str(tmp_path / "c"), "--expect", str(shifted)]) == 1
    assert "tolerance exceeded: TLinerPredFL" in capsys.readouterr().out
    assert cli.main(["replay", str(csv), "--out", str(tmp_path / "d"), "--expect", str(shifted),
                     "--tol", "TLinerPred=0.6"]) == 0


def test_bad_tolerance_is_bad_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["replay", str(tmp_path / "x.csv"), "--tol", "TWhat=1"]) == 2
    assert "--tol" in capsys.readouterr().err


def test_foreign_log_has_no_input_frames(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert cli.main(["replay", str(REALDATA / "civic-type-r-turnonanddrive.log"), "--out", str(out)]) == 2
    assert "no input frames for dbc/wheeltherm.dbc" in capsys.readouterr().err
    assert not out.exists()


def test_corrupt_candump_line_is_named_and_what_came_before_is_kept(
        sample: Session, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = as_log(slice_csv(sample, tmp_path, 50.0, 5.0), ".log")
    lines = log.read_text().splitlines(keepends=True)
    lines[999] = "(12.5) vcan0 1ZZ#0011\n"
    log.write_text("".join(lines))
    out = tmp_path / "out"
    assert cli.main(["replay", str(log), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert f"{log}:1000:" in err
    before = [ln.split()[2].split("#")[0] for ln in lines[:999]]
    n_inputs = sum(is_input(DBC.get_message_by_frame_id(int(i, 16))) for i in before)
    rec = read_log(out / "slice.replay.log", DBC, require_inputs=False).frames
    assert sum(is_input(DBC.get_message_by_frame_id(f.arbitration_id)) for f in rec) == n_inputs
    assert any(f.arbitration_id == 0x210 for f in rec)


def test_truncated_blf_reports_the_offset_and_keeps_the_replay(
        sample: Session, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blf = as_log(slice_csv(sample, tmp_path, 50.0, 20.0), ".blf")
    data = blf.read_bytes()
    blf.write_bytes(data[: len(data) * 2 // 3])
    out = tmp_path / "out"
    assert cli.main(["replay", str(blf), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert str(blf) in err and ("truncated" in err or "broken at byte" in err)
    assert any(ch.isdigit() for ch in err.split(str(blf), 1)[1])
    rec = read_log(out / "slice.replay.log", DBC, require_inputs=False).frames
    assert len([f for f in rec if f.arbitration_id == 0x210]) > 100


def test_firmware_killed_mid_replay_is_reported(sample: Session, tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    csv = slice_csv(sample, tmp_path, 0.0, 60.0)
    made = kill_ecu_during(monkeypatch, 5000)
    assert cli.main(["replay", str(csv), "--out", str(tmp_path / "out")]) == 1
    assert made and made[0].killed, "the test did not find the ECU to kill"
    text = capsys.readouterr().out
    assert "firmware stopped" in text and "killed by signal 9" in text
    assert (tmp_path / "out" / "slice.replay.log").exists()


def test_session_csv_whose_time_does_not_start_at_zero(sample: Session, tmp_path: Path,
                                                       capsys: pytest.CaptureFixture[str]) -> None:
    """Measured and predicted on one time base: the table compares, the .pred.csv reads back."""
    m = (sample.time >= 100.0) & (sample.time < 110.0)
    late = tmp_path / "late.csv"
    write_session(late, Session(sample.time[m], {k: v[m] for k, v in sample.channels.items()}))
    assert read_session(late).time[0] == pytest.approx(100.0)
    assert cli.main(["replay", str(late), "--out", str(tmp_path / "a")]) == 0
    table = capsys.readouterr().out
    rows = [ln.split() for ln in table.splitlines() if ln.startswith(("FL ", "RR "))]
    assert rows and all(int(r[4]) > 900 for r in rows if r[1] in ("pTyreFL", "TTyreGasRR")), table
    # the same stretch starting at 0 gives the same predictions on the same times
    assert cli.main(["replay", str(slice_csv(sample, tmp_path, 100.0, 10.0)), "--out", str(tmp_path / "z")]) == 0
    late_pred, zero_pred = read_session(tmp_path / "a" / "late.pred.csv"), read_session(tmp_path / "z" / "slice.pred.csv")
    np.testing.assert_array_equal(late_pred.time, zero_pred.time)
    np.testing.assert_array_equal(late_pred["TLinerPredFL"], zero_pred["TLinerPredFL"])
    capsys.readouterr()
    assert cli.main(["replay", str(late), "--out", str(tmp_path / "b"),
                     "--expect", str(tmp_path / "a" / "late.pred.csv"), "--tol", "0"]) == 0
    assert "EXCEEDED" not in capsys.readouterr().out


def test_no_overlap_with_the_measurement_fails(sample: Session, tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    real = replay.load_source

    def shifted(*a, **kw):  # type: ignore[no-untyped-def]
        src = real(*a, **kw)
        m = src.measured
        src.measured = Session(m.time + 1000.0, m.channels, source=m.source)
        return src

    monkeypatch.setattr(replay, "load_source", shifted)
    assert cli.main(["replay", str(slice_csv(sample, tmp_path, 0.0, 3.0)), "--out", str(tmp_path / "o")]) == 1
    assert "FAIL: no prediction overlaps a measured value" in capsys.readouterr().out


def test_record_suffix_is_checked_before_the_replay(sample: Session, tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch,
                                                    capsys: pytest.CaptureFixture[str]) -> None:
    def never(*a, **kw):  # type: ignore[no-untyped-def]
        raise AssertionError("replayed although the record path is bad")

    monkeypatch.setattr(replay, "run_stdio", never)
    csv = slice_csv(sample, tmp_path, 0.0, 2.0)
    assert cli.main(["replay", str(csv), "--out", str(tmp_path / "o"), "--record", str(tmp_path / "x.csv")]) == 2
    assert f"{tmp_path / 'x.csv'}: not a CAN log format" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_no_predictions_says_why(sample: Session, tmp_path: Path) -> None:
    src = replay.load_source(slice_csv(sample, tmp_path, 0.0, 2.0), DBC)
    run = replay.run_stdio(src)
    foreign = [replay.Output(o.tick, can.Message(arbitration_id=0x7FF, data=o.frame.data,
                                                 is_extended_id=False, timestamp=o.frame.timestamp))
               for o in run.outputs]
    with pytest.raises(replay.NoPredictions, match="no frames of dbc/wheeltherm.dbc"):
        replay.predictions(src, replay.RunResult(foreign, [], 0, 0, 0.0), DBC, replay.DecodeStats())
    with pytest.raises(replay.NoPredictions, match="no output frames"):
        replay.predictions(src, replay.RunResult([], [], 0, 0, 0.0), DBC, replay.DecodeStats())


def test_ecu_dying_mid_line_is_reported_not_raised(sample: Session, tmp_path: Path) -> None:
    """The flake of issue 8: an ECU killed while writing a line. A stand-in
    that writes one whole frame and half of the next, then dies by SIGKILL."""
    fake = tmp_path / "dying-ecu"
    fake.write_text("#!/bin/sh\ncat > /dev/null &\n"
                    "printf '(0.000000) wt0 210#54F0FFFFFF000000\\n(0.010000) wt0 20'\n"
                    "kill -9 $$\n")
    fake.chmod(0o755)
    src = replay.load_source(slice_csv(sample, tmp_path, 0.0, 1.0), DBC)
    run = replay.run_stdio(src, fake)
    assert run.stopped is not None
    assert "killed by signal 9" in run.stopped and "ended mid-line" in run.stopped
    assert [(o.tick, o.frame.arbitration_id) for o in run.outputs] == [(0, 0x210)]


def test_output_parser_keeps_a_partial_line_for_the_next_block() -> None:
    parser = backends.OutputParser(t0_us=0)
    parser.feed(b"(0.000000) wt0 210#54F0FFFFFF000000\n(0.010000) wt0 2")
    parser.feed(b"00#9F009640E9039600\n")
    out = parser.result()
    assert parser.pending == b""
    assert [(o.tick, o.frame.arbitration_id, bytes(o.frame.data).hex()) for o in out] == \
        [(0, 0x210, "54f0ffffff000000"), (1, 0x200, "9f009640e9039600")]


class _ShortWritePipe:
    """A raw pipe that takes at most five bytes a write, as one does when a signal lands mid-write."""

    def __init__(self) -> None:
        self.got = bytearray()

    def write(self, data: memoryview) -> int:
        part = bytes(data[:5])
        self.got += part
        return len(part)


def test_stdin_feed_survives_short_writes() -> None:
    from wheeltherm.backends import write_all
    pipe = _ShortWritePipe()
    text = b"".join(b"(%d.000000) vcan0 123#%016X\n" % (i, i) for i in range(50))
    write_all(pipe, text)
    assert bytes(pipe.got) == text
