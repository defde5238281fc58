"""Snapshot tests of the display (pytest-textual-snapshot): what the screen looks like.

A known frame set (DBC-encoded, E2E CRC and alive counter) is written to a
candump log and replayed through the display's own ReplayFeed with no clock
(``feed_until``), so the state, the log time the view is drawn at and the
terminal size are all fixed: the SVG depends on nothing but the code.  The
accepted SVGs are in ``__snapshots__/test_display_snapshots/``; after a
deliberate change of the layout, look at them and update with
``pytest tests/py/test_display_snapshots.py --snapshot-update``.
"""

from __future__ import annotations

from pathlib import Path

import can
from display_frames import CORNERS, DBC, tick, tpms

from wheeltherm.display.app import DisplayApp
from wheeltherm.display.config import load_config
from wheeltherm.display.feed import ReplayFeed
from wheeltherm.display.state import DisplayState
from wheeltherm.display.units import IMPERIAL, METRIC, Units

ROOT = Path(__file__).resolve().parents[2]
CAR = ROOT / "data" / "car.toml"
SIZE = (130, 44)
T0 = 1000.0
RATE_HZ = 10  # the frame set's tick rate (the ECU's is 100 Hz; 10 keeps the log small)
SPAN_S = 120.0


def _corner_values(k: int, alarm_rr: bool) -> dict[str, dict[str, float]]:
    """Values that move over the run: FL enters its pressure window, FR is above and RL
    below every window from the start (coloured, never alarmed: they were never inside),
    RR inside until, with ``alarm_rr``, its liner leaves the window."""
    x = k / (SPAN_S * RATE_HZ)  # 0..1
    y = x ** 0.5  # the pressures rise on another curve than the liners, so the trends do not overlay
    rr_liner = 70.0 + 15.0 * x if not alarm_rr or x < 0.9 else 99.0  # leaves its window at the end
    return {
        "FL": {"liner": 62.0 + 20.0 * x, "pressure": 1.80 + 0.15 * y, "gas": 55.0 + 15.0 * x, "disc": 350.0 + 150.0 * x},
        "FR": {"liner": 97.0 + 2.0 * x, "pressure": 2.10 + 0.05 * y, "gas": 80.0 + 5.0 * x, "disc": 710.0 + 30.0 * x},
        "RL": {"liner": 50.0 + 5.0 * x, "pressure": 1.70 + 0.05 * y, "gas": 45.0 + 5.0 * x, "disc": 150.0 + 40.0 * x},
        "RR": {"liner": rr_liner, "pressure": 1.90 + 0.05 * y, "gas": 60.0 + 10.0 * x, "disc": 300.0 + 100.0 * x},
    }


def _write_log(path: Path, alarm_rr: bool = False) -> Path:
    writer = can.CanutilsLogWriter(str(path))
    n = int(SPAN_S * RATE_HZ)
    for k in range(n + 1):
        t = T0 + k / RATE_HZ
        frames = tick(k, _corner_values(k, alarm_rr))
        if k % RATE_HZ == 0:  # TPMS once a second, a little below the prediction
            frames += [tpms(c, p=1.78 + 0.15 * k / n, gas=54.0 + 15.0 * k / n) for c in CORNERS]
        for f in frames:
            f.timestamp = t
            f.channel = "can0"
            writer.on_message_received(f)
    writer.stop()
    return path


def _app(log: Path, at_s: float, units: Units = METRIC) -> tuple[DisplayApp, ReplayFeed]:
    state = DisplayState(DBC, load_config(CAR), units)
    feed = ReplayFeed(state, log, DBC)
    assert not feed.with_firmware  # a log of the ECU's outputs: shown as it is
    feed.feed_until(T0 + at_s)
    # The link line names the log; a fixed name keeps the snapshot free of tmp paths.
    state.set_link(True, "replay session.log x1", T0)
    return DisplayApp(state, feed, start_feed=False, timer=False), feed


def test_layout_on_a_known_frame_set(snap_compare, tmp_path: Path) -> None:
    """FL FR over RL RR; each value coloured against its window (FR high, RL low);
    trends of the last two minutes; Status and frame checks all OK."""
    app, feed = _app(_write_log(tmp_path / "session.log"), SPAN_S)
    try:
        assert snap_compare(app, terminal_size=SIZE)
        v = app.last_view
        assert v is not None and v.alarm == "" and v.checks_cls == "ok" and v.status_cls == "ok"
    finally:
        feed.stop()


def test_stale_values_are_greyed(snap_compare, tmp_path: Path) -> None:
    """2 s after the last frame: every prediction and the Status greyed, frames SILENT."""
    log = _write_log(tmp_path / "session.log")
    app, feed = _app(log, SPAN_S)
    feed.feed_until(T0 + SPAN_S + 2.0)  # the log has ended: only the time moves on
    try:
        assert snap_compare(app, terminal_size=SIZE)
        v = app.last_view
        assert v is not None and "STALE" in v.status and "SILENT" in v.checks
        assert all(cell.cls == "stale" for cv in v.corners.values()
                   for f, cell in cv.cells.items() if f in ("liner", "pressure", "gas", "disc"))
    finally:
        feed.stop()


def test_alarm_banner(snap_compare, tmp_path: Path) -> None:
    """RR's liner leaves its window after having been in it: banner and a heavy red border."""
    app, feed = _app(_write_log(tmp_path / "session.log", alarm_rr=True), SPAN_S)
    try:
        assert snap_compare(app, terminal_size=SIZE)
        v = app.last_view
        assert v is not None and v.alarm.startswith("ALARM RR liner HIGH 99 °C > 95")
        assert v.corners["RR"].alarms == ("liner",) and not v.corners["FL"].alarms
    finally:
        feed.stop()


def test_alarm_acknowledged_in_imperial_units(snap_compare, tmp_path: Path) -> None:
    """``a`` acknowledges the alarm (darker banner), in °F and psi."""
    app, feed = _app(_write_log(tmp_path / "session.log", alarm_rr=True), SPAN_S, IMPERIAL)
    try:
        assert snap_compare(app, press=["a"], terminal_size=SIZE)
        v = app.last_view
        assert v is not None and v.alarm_acknowledged and "210 °F > 203" in v.alarm
    finally:
        feed.stop()
