"""The host's side-by-side paths give what the plain ones give: the ECU's
output read in a forked child, the corner plots drawn two processes at a
time, the session CSV read through its column table (issue 10)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wheeltherm import backends, plots
from wheeltherm.codec import Frames
from wheeltherm.logio import load_dbc
from wheeltherm.session import Session, _read_rows, read_session, write_session
from wheeltherm.source import load_source

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "data" / "sample_session.csv"
DBC = load_dbc()


@pytest.fixture(scope="module")
def stretch(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The first 40 s of the bundled session as its own CSV."""
    sample = read_session(SAMPLE)
    m = sample.time < sample.time[0] + 40.0
    path = tmp_path_factory.mktemp("stretch") / "stretch.csv"
    write_session(path, Session(sample.time[m], {k: v[m] for k, v in sample.channels.items()}))
    return path


def _columns(f: Frames) -> list[bytes]:
    return [np.ascontiguousarray(getattr(f, c)).tobytes() for c in ("t", "ids", "dlc", "data", "ext", "channel")]


def test_forked_output_reader_gives_what_reading_here_gives(stretch: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    src = load_source(stretch, DBC)
    forked = backends.run_stdio(src)
    monkeypatch.setattr(backends.ForkedOutputReader, "start", classmethod(lambda cls, *a: None))
    here = backends.run_stdio(src)
    assert forked.stopped is None and here.stopped is None
    assert len(forked.outputs) > 1000
    assert _columns(forked.outputs) == _columns(here.outputs)
    assert forked.outputs.tick.tobytes() == here.outputs.tick.tobytes()
    assert forked.outputs.channels == here.outputs.channels
    assert _columns(forked.record) == _columns(here.record)
    assert (forked.sent, forked.ticks) == (here.sent, here.ticks)


def test_forked_output_reader_with_every_third_frame(stretch: Path) -> None:
    """every=3: every third frame of each output message, counted from its
    first (the messages have their own cycle times and phases: thinning by
    tick would drop some of them whole)."""
    src = load_source(stretch, DBC)
    all_frames = backends.run_stdio(src)
    third = backends.run_stdio(src, every=3)
    ids = all_frames.outputs.ids
    keep = np.zeros(len(ids), dtype=bool)
    for fid in np.unique(ids):
        keep[np.flatnonzero(ids == fid)[::3]] = True
    assert third.outputs.every == 3
    assert len(np.unique(third.outputs.ids)) == 9
    assert _columns(third.outputs) == _columns(all_frames.outputs.take(keep))


def test_plots_two_at_a_time_are_the_same_files(stretch: Path, tmp_path: Path) -> None:
    s = read_session(stretch)
    (tmp_path / "one").mkdir()
    (tmp_path / "two").mkdir()
    one = plots.plot_corners(s, s, tmp_path / "one", "x", workers=1)
    two = plots.plot_corners(s, s, tmp_path / "two", "x", workers=2)
    assert [p.name for p in one] == [p.name for p in two] == [f"x_{c}.png" for c in ("FL", "FR", "RL", "RR")]
    for a, b in zip(one, two):
        assert a.read_bytes() == b.read_bytes(), a.name


def test_a_plot_failing_in_the_forked_copy_is_raised_here(stretch: Path, tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    s = read_session(stretch)
    drawn = plots.plot_corner

    def fails_on_fr(pred: Session, meas: Session, corner: str, path: Path, **kw: object) -> Path:
        if corner == "FR":  # drawn by the forked copy (every other corner)
            raise ValueError("no FR today")
        return drawn(pred, meas, corner, path, **kw)

    monkeypatch.setattr(plots, "plot_corner", fails_on_fr)
    with pytest.raises(ValueError, match="no FR today"):
        plots.plot_corners(s, s, tmp_path, "x", workers=2)
    assert (tmp_path / "x_FL.png").exists()


def test_column_table_reads_what_the_row_reader_reads(tmp_path: Path) -> None:
    """Empty optional cells, a blank line, no newline at the end, blocks of
    several sizes: the fast reader's channels equal the row reader's."""
    sample = read_session(SAMPLE)
    n = 5000
    chans = {k: v[:n].copy() for k, v in sample.channels.items()}
    chans["TLinerFL"][::7] = np.nan
    chans["TDiscRR"][-1] = np.nan
    path = tmp_path / "s.csv"
    write_session(path, Session(sample.time[:n], chans))
    text = path.read_bytes()
    cut = text.index(b"\n", len(text) // 2) + 1
    path.write_bytes(text[:cut] + b"\n" + text[cut:].rstrip(b"\n"))
    rows = _read_rows(str(path), path.read_text())
    for block in (1 << 12, 1 << 16, 8 << 20):
        with pytest.MonkeyPatch.context() as mp:
            mp.setattr("wheeltherm.session.FAST_CHUNK_BYTES", block)
            mp.setattr("wheeltherm.session._read_rows", lambda *a: pytest.fail("the row reader was used"))
            fast = read_session(path)
        assert fast.time.tobytes() == rows.time.tobytes()
        assert fast.names == rows.names
        for name in rows.channels:
            assert fast[name].tobytes() == rows[name].tobytes(), (block, name)


def _report_figures(tmp: Path) -> dict:
    from wheeltherm.diagnose.report import phases_figure
    from wheeltherm.metrics import PHASES

    loc_b = {"phase": {p: {"pTyre": 0.004 + 0.001 * i, "TDisc": 9.0 + i} for i, p in enumerate(PHASES)}}
    loc_a = {"phase": {p: {"pTyre": 0.003 + 0.0005 * i, "TDisc": 7.0 + 0.5 * i} for i, p in enumerate(PHASES)}}
    return {tmp / f"phases_{i}.png": (phases_figure, (loc_b, loc_a)) for i in range(3)}


def test_report_figures_drawn_beside_the_caller_are_the_ones_drawn_here(tmp_path: Path) -> None:
    """diagnose's report starts its figures in forked processes and makes its
    text meanwhile (``report.start_figures``): the PNGs are those drawn in
    this process, written only when waited for."""
    from wheeltherm.diagnose.report import start_figures

    here, there = tmp_path / "here", tmp_path / "there"
    here.mkdir()
    there.mkdir()
    start_figures(_report_figures(here), False, 1)()
    finish = start_figures(_report_figures(there), False, 2)
    assert not any(there.iterdir())  # drawing: nothing written before the wait
    finish()
    names = sorted(p.name for p in here.iterdir())
    assert names == sorted(p.name for p in there.iterdir()) and len(names) == 3
    for name in names:
        assert (here / name).read_bytes() == (there / name).read_bytes(), name


def test_report_figure_failing_in_its_process_is_raised_when_waited_for(tmp_path: Path) -> None:
    from wheeltherm.diagnose.report import start_figures

    def broken(*_args: object) -> None:
        raise ValueError("no axes")

    figures = _report_figures(tmp_path)
    figures[tmp_path / "broken.png"] = (broken, ())
    finish = start_figures(figures, False, 2)
    with pytest.raises(ValueError, match="no axes"):
        finish()


class _Stream:
    def __init__(self, tty: bool) -> None:
        self.tty, self.text = tty, ""

    def isatty(self) -> bool:
        return self.tty

    def write(self, s: str) -> int:
        self.text += s
        return len(s)

    def flush(self) -> None:
        pass


@pytest.mark.parametrize("tty", [False, True])
def test_diagnose_progress_bar_only_on_a_terminal(tty: bool, monkeypatch: pytest.MonkeyPatch) -> None:
    """issue 10 item 4: the search's bar over a round's candidates is drawn on
    a terminal and writes nothing to a log or a pipe."""
    from wheeltherm.diagnose.search import progress

    stream = _Stream(tty)
    monkeypatch.setattr("sys.stderr", stream)
    bar = progress(3, "round 1")
    for _ in range(3):
        bar.update()
    bar.close()
    assert ("round 1" in stream.text) == tty
    if not tty:
        assert stream.text == ""
