"""wheeltherm display: textual's headless pilot on python-can's virtual bus.

Frames are encoded through the DBC (display_frames); the display's clock is a
ManualClock the tests move, so nothing here depends on how fast the machine is:
a test waits until the display has taken the frames it was sent, then looks.
"""

from __future__ import annotations

import argparse
import asyncio
import gc
import itertools
import os
import select
import subprocess
import sys
import time
import types
import urllib.request
from pathlib import Path

import can
import numpy as np
import pytest
from display_frames import CORNERS, DBC, ManualClock, corner_frames, frame, tick, tpms
from test_replay import slice_csv

from wheeltherm import cli
from wheeltherm.display import _serve_command, add_parser, build
from wheeltherm.display import feed as feed_mod
from wheeltherm.display.app import DisplayApp
from wheeltherm.display.config import DisplayConfig, load_config
from wheeltherm.display.feed import BusFeed, Recorder, ReplayFeed
from wheeltherm.display.state import DisplayState
from wheeltherm.display.units import IMPERIAL, METRIC
from wheeltherm.errors import WheelthermError
from wheeltherm.session import Session, read_session

ROOT = Path(__file__).resolve().parents[2]
CAR = ROOT / "data" / "car.toml"
# The colours of the classes, as the app's CSS spells them.
GREEN, BLUE, RED, GREY = "#3FCF5F", "#5FAFFF", "#FF4040", "#6C6C6C"
WAIT_S = 60.0  # a hang guard, not a timing assertion
_channels = itertools.count()


class Rig:
    """The display app on a virtual bus, and a sender on the same channel."""

    def __init__(self, units=METRIC, cfg: DisplayConfig | None = None, record: Path | None = None) -> None:
        self.channel = f"display-test-{next(_channels)}"
        self.clock = ManualClock()
        self.state = DisplayState(DBC, cfg or load_config(CAR), units)
        self.open = lambda: can.Bus(interface="virtual", channel=self.channel)
        self.feed = BusFeed(self.state, self.open, f"virtual:{self.channel}", clock=self.clock,
                            recorder=Recorder(record) if record else None, bus=self.open())
        self.sender = can.Bus(interface="virtual", channel=self.channel)
        self.app = DisplayApp(self.state, self.feed, timer=False)
        self.sent = 0

    async def send(self, pilot, frames: list[can.Message], t: float | None = None) -> None:
        """Send at display time t and wait until the display has taken every frame."""
        if t is not None:
            self.clock.t = t
        for f in frames:
            self.sender.send(f)
        self.sent += len(frames)
        await self.wait(pilot, lambda: self.state.counts.frames >= self.sent)

    async def wait(self, pilot, cond) -> None:
        deadline = time.monotonic() + WAIT_S
        while not cond():
            assert time.monotonic() < deadline, "the display did not take the frames"
            await pilot.pause(0.01)

    def show(self, t: float | None = None):
        if t is not None:
            self.clock.t = t
        return self.app.refresh_view(plots=True)

    def text(self, wid: str) -> str:
        return str(self.app.query_one(f"#{wid}").render())

    def color(self, wid: str) -> str:
        return self.app.query_one(f"#{wid}").styles.color.hex.upper()

    def classes(self, wid: str) -> set[str]:
        return set(self.app.query_one(f"#{wid}").classes)

    def close(self) -> None:
        self.sender.shutdown()


def run(coro):
    return asyncio.run(coro)


async def _with_rig(body, **kw) -> Rig:
    rig = Rig(**kw)
    try:
        async with rig.app.run_test(size=(130, 44)) as pilot:
            await body(rig, pilot)
    finally:
        rig.close()
    return rig


def test_values_and_colours_against_the_windows() -> None:
    async def body(rig: Rig, pilot) -> None:
        corners = {"FL": {"liner": 72.3, "pressure": 1.952, "disc": 450.0},
                   "FR": {"liner": 99.5, "pressure": 2.10, "disc": 750.0},
                   "RL": {"liner": 50.0, "pressure": 1.70, "disc": 150.0},
                   "RR": {"liner": 80.0, "pressure": 1.95, "disc": 400.0}}
        await rig.send(pilot, [tpms(c, 1.948) for c in CORNERS] + tick(0, corners), t=1000.0)
        rig.show(1000.32)
        assert rig.text("FL-liner") == "72.3 °C" and rig.classes("FL-liner") >= {"ok"}
        assert rig.color("FL-liner") == GREEN
        assert rig.text("FL-pressure") == "1.952 bar" and rig.color("FL-pressure") == GREEN
        assert rig.text("FL-tpms_p") == "1.948 bar" and rig.color("FL-tpms_p") == GREEN
        assert rig.text("FL-disc") == "450 °C" and rig.color("FL-disc") == GREEN
        assert rig.text("FL-gas") == "70.0 °C"
        assert rig.text("FR-liner") == "99.5 °C" and rig.color("FR-liner") == RED
        assert rig.color("FR-pressure") == RED and rig.color("FR-disc") == RED  # front disc window 300..700
        assert rig.color("RL-liner") == BLUE and rig.color("RL-pressure") == BLUE
        assert rig.color("RL-disc") == BLUE  # rear disc window 200..600
        assert rig.text("FL-tpms_age") == "0.3 s"
        v = rig.show()
        assert "model RUNNING" in v.status and "inputs OK" in v.status
        assert "CRC errors 0" in v.checks and "counter jumps 0" in v.checks
        # None was inside its window before: nothing is alarmed on the first values.
        assert v.alarm == "" and "on" not in rig.classes("alarm")

    run(_with_rig(body))


def test_imperial_units() -> None:
    async def body(rig: Rig, pilot) -> None:
        await rig.send(pilot, [tpms("FL", 1.948)] + tick(0, {"FL": {"liner": 72.3, "pressure": 1.952}}),
                       t=1000.0)
        rig.show()
        assert rig.text("FL-liner") == "162.1 °F"  # 72.3 * 9/5 + 32
        assert rig.text("FL-pressure") == "28.31 psi"  # 1.952 bar
        assert rig.text("FL-tpms_p") == "28.25 psi"
        assert rig.color("FL-liner") == GREEN  # the windows stay in the car file's units

    run(_with_rig(body, units=IMPERIAL))


def test_alarm_banner_with_hysteresis_and_acknowledge() -> None:
    async def body(rig: Rig, pilot) -> None:
        steps = [(80.0, False), (96.0, True), (94.0, True), (93.5, True), (92.9, False), (95.5, True)]
        for k, (liner, expect) in enumerate(steps):
            await rig.send(pilot, tick(k, {"FL": {"liner": liner}}), t=1000.0 + k * 0.01)
            v = rig.show()
            assert ("FL liner HIGH" in v.alarm) is expect, (liner, v.alarm)
            assert ("on" in rig.classes("alarm")) is expect
            assert ("alarm" in rig.classes("corner-FL")) is expect
            assert "FR" not in v.alarm
        assert "FL liner HIGH 96 °C > 95" in rig.text("alarm") and "(a: acknowledge)" in rig.text("alarm")
        await pilot.press("a")
        assert "acknowledged" in rig.classes("alarm") and "[acknowledged]" in rig.text("alarm")
        # A new alarm elsewhere is not acknowledged.
        await rig.send(pilot, tick(6, {"RR": {"pressure": 1.95}}), t=1000.06)
        await rig.send(pilot, tick(7, {"FL": {"liner": 95.5}, "RR": {"pressure": 2.2}}), t=1000.07)
        v = rig.show()
        assert "RR pressure HIGH 2.200 bar > 2.050" in v.alarm and not v.alarm_acknowledged
        assert "acknowledged" not in rig.classes("alarm")

    run(_with_rig(body))


def test_stale_values_are_greyed_not_shown_as_fresh() -> None:
    async def body(rig: Rig, pilot) -> None:
        await rig.send(pilot, [tpms(c) for c in CORNERS] + tick(0), t=1000.0)
        rig.show(1000.2)
        assert rig.color("FL-liner") == GREEN and "stale" not in rig.classes("FL-liner")
        v = rig.show(1001.0)  # 1 s without a prediction frame: stale after 0.5 s
        for c in CORNERS:
            assert "stale" in rig.classes(f"{c}-liner") and rig.color(f"{c}-liner") == GREY
            assert "stale" in rig.classes(f"{c}-disc")
        assert rig.text("FL-liner") == "80.0 °C"  # the last value, greyed
        assert "Status STALE (1.0 s old)" in v.status and v.status_cls == "stale"
        assert "SILENT" in v.checks and "PredAFL" in v.checks
        assert "stale" not in rig.classes("FL-tpms_p")  # TPMS is stale after 5 s
        # Fresh predictions again, but TPMS 6 s old.
        await rig.send(pilot, tick(1), t=1006.0)
        rig.show(1006.0)
        assert "stale" not in rig.classes("FL-liner")
        assert "stale" in rig.classes("FL-tpms_p") and rig.color("FL-tpms_p") == GREY
        assert rig.text("FL-tpms_age") == "6.0 s"

    run(_with_rig(body))


def test_status_frame_decoded_through_the_dbc() -> None:
    async def body(rig: Rig, pilot) -> None:
        await rig.send(pilot, [tpms(c) for c in CORNERS] + tick(0, stWheelFL=1, stImu=2, stTpmsRR=3, ModelState=2,
                                                                OverrunCount=3, ClampCount=7), t=1000.0)
        v = rig.show()
        assert "model DEGRADED" in v.status
        assert "stale WheelFL" in v.status and "clamped Imu" in v.status and "missing TpmsRR" in v.status
        assert "overruns 3" in v.status and "clamps 7" in v.status and v.status_cls == "warn"
        assert "stale" in rig.classes("RR-tpms_p") and "stale" not in rig.classes("FL-tpms_p")
        # Waiting for TPMS: the predictions are not valid yet and are greyed.
        await rig.send(pilot, tick(1, ModelState=0), t=1000.01)
        v = rig.show()
        assert "model WAIT_TPMS" in v.status and "stale" in rig.classes("FL-liner")
        # A TPMS sensor that says it has a fault is greyed, with what it said.
        await rig.send(pilot, [tpms("FR", st=2)] + tick(2), t=1000.02)
        rig.show()
        assert "stale" in rig.classes("FR-tpms_p") and "SENSOR_FAULT" in rig.text("FR-tpms_age")

    run(_with_rig(body))


def test_crc_and_alive_counter_complaints() -> None:
    async def body(rig: Rig, pilot) -> None:
        await rig.send(pilot, tick(0, {"FL": {"liner": 80.0}}), t=1000.0)
        bad = corner_frames("FL", 1, liner=120.0)
        bad[0] = frame("PredAFL", {"TLinerPredFL": 120.0}, 1, corrupt=True)
        await rig.send(pilot, bad, t=1000.01)
        v = rig.show()
        assert "CRC errors 1" in v.checks and "CORRUPT PredAFL" in v.checks and v.checks_cls == "warn"
        assert rig.text("FL-liner") == "80.0 °C"  # the corrupt value is not shown
        # Counter 1 of PredAFL was lost (corrupt): 0 -> 4 misses three frames.
        await rig.send(pilot, corner_frames("FL", 4, liner=81.0), t=1000.04)
        v = rig.show()
        assert "counter jumps 2 (5 frames missing)" in v.checks  # PredAFL 0->4 (3), PredBFL 1->4 (2)
        assert rig.text("FL-liner") == "81.0 °C"
        await rig.send(pilot, corner_frames("FL", 4, liner=82.0), t=1000.05)
        assert "counter repeated 2" in rig.show().checks

    run(_with_rig(body))


def test_frames_that_do_not_decode_are_counted_not_fatal() -> None:
    async def body(rig: Rig, pilot) -> None:
        short = frame("PredAFL", {"TLinerPredFL": 70.0})
        junk = [can.Message(arbitration_id=0x7FF, data=b"\x01\x02", is_extended_id=False),
                can.Message(arbitration_id=short.arbitration_id, data=short.data[:4], is_extended_id=False),
                can.Message(arbitration_id=0x200, data=bytes(8), is_extended_id=True),
                can.Message(is_error_frame=True)]
        await rig.send(pilot, junk + tick(0), t=1000.0)
        v = rig.show()
        assert "not in DBC 2" in v.checks and "DBC mismatch (too short) 1" in v.checks
        assert "error frames 1" in v.checks
        assert rig.text("FL-liner") == "80.0 °C"
        # A value outside its DBC range (the not-available code) shows as ---.
        msg = DBC.get_message_by_name("TpmsFL")
        raw = bytearray(msg.encode({"pTyreFL": 0, "TTyreGasFL": 0, "TpmsStatusFL": 0}))
        raw[0:2] = b"\xff\xff"
        await rig.send(pilot, [can.Message(arbitration_id=msg.frame_id, data=bytes(raw), is_extended_id=False)])
        v = rig.show()
        assert rig.text("FL-tpms_p") == "--- bar" and "na" in rig.classes("FL-tpms_p")
        assert "n/a values 1" in v.checks

    run(_with_rig(body))


def test_bus_going_away_is_shown_and_the_display_reconnects(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(feed_mod, "REOPEN_S", 0.05)

    async def body(rig: Rig, pilot) -> None:
        await rig.send(pilot, tick(0), t=1000.0)
        assert rig.show().link_cls == "ok"
        gone = rig.feed.bus
        assert gone is not None
        rig.clock.t = 1001.0
        gone.shutdown()  # the bus under the display closes: recv raises
        await rig.wait(pilot, lambda: not rig.state.link_up or rig.feed.reopened > 0)
        rig.clock.t = 1002.0
        await rig.wait(pilot, lambda: rig.feed.reopened > 0)
        v = rig.show()
        assert "reconnected 1x" in v.link and v.link_cls == "ok"
        await rig.send(pilot, tick(1, {"FL": {"liner": 77.0}}), t=1002.5)
        assert rig.show().link_cls == "ok" and rig.text("FL-liner") == "77.0 °C"

    rig = run(_with_rig(body))
    assert rig.feed.reopened == 1


def test_bus_down_text() -> None:
    state = DisplayState(DBC, DisplayConfig())
    state.set_link(False, "virtual:x: Network is down; reconnecting", 10.0)
    v = state.view(12.5)
    assert v.link == "BUS DOWN for 2.5 s: virtual:x: Network is down; reconnecting" and v.link_cls == "down"


def test_record_while_displaying(tmp_path: Path) -> None:
    out = tmp_path / "rec.blf"

    async def body(rig: Rig, pilot) -> None:
        for k in range(5):
            await rig.send(pilot, tick(k), t=1000.0 + k / 100)

    rig = run(_with_rig(body, record=out))
    assert rig.feed.recorder is not None and rig.feed.recorder.frames == 5 * 9
    back = list(can.LogReader(str(out)))
    assert len(back) == 45 and back[-1].arbitration_id == DBC.get_message_by_name("Status").frame_id
    with pytest.raises(WheelthermError, match="exists"):
        Recorder(out)


def test_memory_is_bounded() -> None:
    cfg = DisplayConfig(trend_s=5.0, trend_step_s=0.5)
    state = DisplayState(DBC, cfg)
    frames = tick(0)
    for k in range(3000):  # 30 s at 100 Hz
        state.ingest_many([(f, 1000.0 + k / 100) for f in frames])
    for corner in state.corners.values():
        assert len(corner.trend) == corner.trend.maxlen == 11
    v = state.view(1030.0)
    assert len(v.corners["FL"].trend_t) == 11 and v.corners["FL"].trend_t[0] >= -5.5


def _reachable(*roots: object) -> int:
    """How many objects hang off the roots (types, modules, functions and textual's
    widgets not followed: they are code, or the library's, not our per-frame data)."""
    from textual.dom import DOMNode

    stop = (type, types.ModuleType, types.FunctionType, types.BuiltinFunctionType, types.CodeType, DOMNode)
    seen = {id(r) for r in roots}
    todo = list(roots)
    n = 0
    while todo:
        n += 1
        for ref in gc.get_referents(todo.pop()):
            if id(ref) not in seen and not isinstance(ref, stop):
                seen.add(id(ref))
                todo.append(ref)
    return n


def _varied_traffic(k0: int, ticks: int) -> list[can.Message]:
    """ECU output whose values, counters and faults all move: every value new, and every
    kind of bad frame (IDs the DBC does not know, each a new one, short, corrupt, error
    and remote frames, counter jumps) among them."""
    out: list[can.Message] = []
    for k in range(k0, k0 + ticks):
        x = (k % 997) / 997.0
        corners = {c: {"liner": 60 + 40 * x + i, "pressure": 1.7 + 0.4 * x, "gas": 50 + 30 * x,
                       "disc": 200 + 500 * x} for i, c in enumerate(CORNERS)}
        out += tick(k + k // 97, corners, OverrunCount=k % 50)  # + k // 97: a counter jump now and then
        if k % 100 == 0:
            out += [tpms(c, 1.8 + 0.2 * x, 60 + 10 * x, st=k // 100 % 3) for c in CORNERS]
        if k % 25 == 0:
            out += [can.Message(arbitration_id=0x400 + k // 25 % 0x300, data=bytes(8), is_extended_id=False),
                    can.Message(arbitration_id=0x1000 + k, data=bytes(8), is_extended_id=True),
                    can.Message(arbitration_id=0x200, data=bytes(2), is_extended_id=False),
                    frame("PredAFL", {"TLinerPredFL": 70.0}, k, corrupt=True),
                    can.Message(is_error_frame=True),
                    can.Message(arbitration_id=0x201, is_remote_frame=True, dlc=8, is_extended_id=False)]
    return out


def test_per_frame_memory_is_bounded(tmp_path: Path) -> None:
    """The state holds what it held after 16 s of 100 Hz output once 16 s more (every
    value, counter and fault new) have gone through: what it kept per frame, per value or
    per bad ID would grow by thousands of objects.  The recorder holds no more than its
    file's text buffer (a few hundred lines) however many frames it has written."""
    cfg = DisplayConfig(trend_s=5.0, trend_step_s=0.5)
    state = DisplayState(DBC, cfg)
    recorder = Recorder(tmp_path / "bus.log")
    ticks, sizes = 1600, []
    for phase in range(2):
        for f in _varied_traffic(phase * ticks, ticks):
            state.ingest(f, 1000.0 + state.counts.frames / 1000.0)
            recorder(f)
        view = state.view(1000.0 + state.counts.frames / 1000.0)
        sizes.append((_reachable(state), _reachable(view), _reachable(recorder)))
        assert state.counts.unknown_id > 0 and sum(state.counts.crc_errors.values()) > 0
        assert state.counts.counter_jumps["PredAFL"] > 0 and state.counts.error_frames > 0
    recorder.close()
    assert recorder.frames == state.counts.frames > 2 * ticks * 9
    (state_1, view_1, rec_1), (state_2, view_2, rec_2) = sizes
    assert abs(state_2 - state_1) <= 16 and abs(view_2 - view_1) <= 16, sizes
    assert max(rec_1, rec_2) < 500, sizes


def test_the_apps_containers_stay_bounded_through_many_refreshes() -> None:
    """The app's own data (what it last showed, its widget handles, the last view) is as
    big after 300 refreshes with new values as after 150."""
    cfg = DisplayConfig(trend_s=5.0, trend_step_s=0.5)

    async def body(rig: Rig, pilot) -> None:
        sizes = []
        traffic = _varied_traffic(0, 3000)
        per_refresh = len(traffic) // 300
        for phase in range(2):
            for r in range(150):
                k = (phase * 150 + r) * per_refresh
                rig.state.ingest_many([(f, 1000.0 + (k + j) / 1000.0) for j, f in enumerate(traffic[k:k + per_refresh])])
                rig.show(1000.0 + (k + per_refresh) / 1000.0)
                await pilot.pause()
            sizes.append(_reachable(rig.app._shown, rig.app._widgets, rig.app._plots, rig.app.last_view))
        assert sizes[1] - sizes[0] <= 50, sizes
        for c in CORNERS:
            monitor = rig.app._plots[c].plt.monitor
            assert len(monitor.x) == 2 and all(0 < len(x) <= 11 for x in monitor.x)

    run(_with_rig(body, cfg=cfg))


def test_cli_interface_that_cannot_open(capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["display", "--interface", "socketcan", "--channel", "nosuchcan0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "cannot open socketcan channel nosuchcan0" in err[0]
    assert cli.main(["display", "--interface", "nosuchinterface", "--channel", "x"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nosuchinterface" in err[0]


def test_cli_bad_car_and_replay_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    car = tmp_path / "car.toml"
    car.write_text(CAR.read_text().replace("hot_pressure_band_bar = 0.10", "hot_pressure_bandwidth = 0.10"))
    assert cli.main(["display", "--replay", str(tmp_path / "none.log"), "--car", str(car)]) == 2
    err = capsys.readouterr().err
    line = next(n for n, s in enumerate(car.read_text().splitlines(), 1) if s.startswith("hot_pressure_bandwidth"))
    assert f"car.toml:{line}: display.hot_pressure_bandwidth: unknown key" in err
    assert cli.main(["display", "--replay", str(tmp_path / "none.log")]) == 2
    assert "none.log: no such file" in capsys.readouterr().err
    car.write_text("[display]\nliner_window_c = [90.0, 80.0]\n")
    with pytest.raises(WheelthermError, match="not below high"):
        load_config(car)
    # PredA and Status come every 100 ms (DBC): 0.2 s would grey a value between two frames
    car.write_text("[display]\nstale_after_s = 0.2\n")
    with pytest.raises(WheelthermError, match=r"car.toml:2: display.stale_after_s: 0.2 s is not above twice"):
        load_config(car)
    car.write_text("[display]\nstale_after_s = 0.25\n")
    assert load_config(car).stale_after_s == 0.25


def test_serve_command_runs_the_display_without_serve() -> None:
    import argparse

    p = argparse.ArgumentParser()
    add_parser(p.add_subparsers())
    args = p.parse_args(["display", "--interface", "socketcan", "--channel", "can0", "--bitrate", "500000",
                         "--units", "imperial", "--serve", "--port", "8123"])
    cmd = _serve_command(args)
    assert "--serve" not in cmd and "--port" not in cmd
    assert cmd.endswith("-m wheeltherm.cli display --interface socketcan --channel can0 --bitrate 500000 "
                        "--units imperial")


def test_serve_gives_a_browser_page(tmp_path: Path) -> None:
    """textual-serve answers HTTP with the page that runs the display in the browser."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "wheeltherm.cli", "display", "--interface", "virtual",
                             "--serve", "--host", "127.0.0.1", "--port", str(port)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + WAIT_S
        while True:
            try:
                page = urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=5).read().decode()
                break
            except OSError:
                assert proc.poll() is None, proc.stderr.read().decode() if proc.stderr else ""
                assert time.monotonic() < deadline
                time.sleep(0.2)
        assert "wheeltherm display" in page and f"ws://127.0.0.1:{port}/ws" in page
    finally:
        proc.terminate()
        proc.wait()


# --- replay ------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def sample() -> Session:
    return read_session(ROOT / "data" / "sample_session.csv")


FIELDS = {"liner": ("TLinerPred", 0.05), "pressure": ("pTyrePred", 0.0005), "gas": ("TGasPred", 0.05),
          "disc": ("TDiscPred", 0.5)}  # channel, half the last digit shown


def check_shown(state: DisplayState, t_log: float, pred: Session, t: float, where: str) -> None:
    """What the display shows at t_log is the prediction CSV's row at t, to the digits shown;
    the value it holds is the CSV's to 1e-6."""
    v = state.view(t_log)
    i = int(np.searchsorted(pred.time, t + 1e-6, side="right")) - 1
    assert abs(pred.time[i] - t) < 1e-6
    for c in CORNERS:
        for fld, (prefix, half) in FIELDS.items():
            want = float(pred[f"{prefix}{c}"][i])
            shown = float(v.corners[c].cells[fld].text.split()[0])
            held = state.corners[c].values[fld].value
            assert abs(shown - want) <= half + 1e-9 and abs(held - want) < 1e-6, (where, t, c, fld, shown, want)


def test_replay_of_inputs_runs_the_firmware_and_shows_its_predictions(sample: Session, tmp_path: Path) -> None:
    csv = slice_csv(sample, tmp_path, 300.0, 6.0)
    assert cli.main(["replay", str(csv), "--out", str(tmp_path / "r")]) == 0
    pred = read_session(tmp_path / "r" / "slice.pred.csv")
    blf = tmp_path / "inputs.blf"  # a CAN log of the car's inputs only, as a logger writes it
    assert cli.main(["csv2log", str(csv), str(blf)]) == 0
    for path in (csv, blf, tmp_path / "r" / "slice.replay.log"):  # inputs only (2); inputs and outputs
        state = DisplayState(DBC, load_config(CAR))
        feed = ReplayFeed(state, path, DBC, speed=4.0)
        assert feed.with_firmware is (path.suffix != ".log")
        try:
            for t in (0.5, 2.37, 5.0):
                feed.feed_until(feed.t_start + t)
                check_shown(state, feed.t_start + t, pred, t, path.name)
                tpms_p = state.view(feed.t_start + t).corners["FL"].cells["tpms_p"]
                assert tpms_p.text.endswith(" bar") and tpms_p.cls != "na"
            v = state.view(feed.t_start + 5.0)
            assert "CRC errors 0" in v.checks and "counter jumps 0" in v.checks and "model RUNNING" in v.status
        finally:
            feed.stop()


def test_replay_app_paced_by_a_clock(sample: Session, tmp_path: Path) -> None:
    """The replay thread feeds what the (manual) clock says is due, at --speed."""
    csv = slice_csv(sample, tmp_path, 300.0, 3.0)
    clock = ManualClock(0.0)
    state = DisplayState(DBC, load_config(CAR))
    feed = ReplayFeed(state, csv, DBC, speed=4.0, clock=clock)

    async def body() -> None:
        app = DisplayApp(state, feed, timer=False)
        async with app.run_test(size=(130, 44)) as pilot:
            clock.t = 0.25  # 1 s of log at x4
            deadline = time.monotonic() + WAIT_S
            while state.status_t < feed.t_start + 0.99:
                assert time.monotonic() < deadline
                await pilot.pause(0.01)
            assert state.status_t <= feed.t_start + 1.0 + 1e-9
            v = app.refresh_view()
            assert "through wheeltherm-ecu --stdio x4" in v.link
            assert str(app.query_one("#FL-liner").render()).endswith("°C")

    run(body())


def test_a_dbc_without_the_predictions_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    dbc = tmp_path / "other.dbc"
    dbc.write_text((ROOT / "dbc" / "wheeltherm.dbc").read_text().replace("TLinerPredFL", "TLinerPredictFL"))
    assert cli.main(["display", "--interface", "virtual", "--channel", "x", "--dbc", str(dbc)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not the wheeltherm DBC: no TLinerPredFL" in err[0]


def _parse(argv: list[str]) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    add_parser(parser.add_subparsers())
    return parser.parse_args(["display", *argv])


async def _show_from(state, feed, send, n: int) -> DisplayApp:
    """The CLI's state and feed in the headless app; ``send`` puts n frames on the bus."""
    app = DisplayApp(state, feed, timer=False)
    async with app.run_test(size=(130, 44)) as pilot:
        send()
        deadline = time.monotonic() + WAIT_S
        while state.counts.frames < n:
            assert time.monotonic() < deadline, f"took {state.counts.frames} of {n} frames"
            await pilot.pause(0.01)
        app.refresh_view(plots=True)
        assert str(app.query_one("#FL-liner").render()) == "71.5 °C"
        assert str(app.query_one("#RR-pressure").render()) == "1.962 bar"
    return app


FRAMES = [tpms(c) for c in CORNERS] + tick(0, {"FL": {"liner": 71.5}, "RR": {"pressure": 1.962}})


def test_display_on_udp_multicast() -> None:
    """python-can's udp_multicast interface (msgpack, python-can[multicast]), through the CLI's options."""
    port = 43000 + next(_channels) % 1000
    args = _parse(["--interface", "udp_multicast", "--channel", "239.74.163.9", "--bus-option", f"port={port}",
                   "--car", str(CAR)])
    state, feed = build(args)
    sender = can.Bus(interface="udp_multicast", channel="239.74.163.9", port=port)
    try:
        run(_show_from(state, feed, lambda: [sender.send(f) for f in FRAMES], len(FRAMES)))
    finally:
        sender.shutdown()
    assert state.counts.crc_errors.total() == 0 and state.counts.unknown_id == 0


def test_display_on_slcan_with_its_bitrate() -> None:
    """The slcan interface (pyserial) on a pseudo-terminal: --bitrate reaches the adapter as S6
    (500 kbit/s) and the frames the 'adapter' writes in the slcan ASCII protocol are shown."""
    master, slave = os.openpty()
    args = _parse(["--interface", "slcan", "--channel", os.ttyname(slave), "--bitrate", "500000", "--car", str(CAR)])
    state, feed = build(args)
    try:
        # python-can writes C, S6 and O one by one and the pty hands them on from a kernel
        # worker, so read until the channel is opened (or the deadline), not once.
        setup = b""
        deadline = time.monotonic() + WAIT_S
        while b"O\r" not in setup and time.monotonic() < deadline:
            if select.select([master], [], [], 0.1)[0]:
                setup += os.read(master, 256)
        assert b"S6\r" in setup and b"O\r" in setup, setup  # bit rate set, channel opened
        lines = b"".join(b"t%03X%d%s\r" % (f.arbitration_id, len(f.data), f.data.hex().upper().encode())
                         for f in FRAMES)
        run(_show_from(state, feed, lambda: os.write(master, lines), len(FRAMES)))
    finally:
        feed.stop()  # shuts the bus while its pty is still there
        os.close(master)
        os.close(slave)


@pytest.mark.parametrize("interface", ["pcan", "kvaser", "vector"])
def test_vendor_interface_without_its_library_is_one_line(interface: str) -> None:
    """A vendor interface whose library is not installed: one line on stderr, exit 2
    (python-can's own import-time warnings held back), in a fresh process."""
    proc = subprocess.run([sys.executable, "-m", "wheeltherm.cli", "display", "--interface", interface,
                           "--channel", "0"], capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and f"cannot open {interface} channel 0" in lines[0], lines


def test_a_foreign_cars_real_bus_is_counted_and_shown_not_fatal(capsys: pytest.CaptureFixture[str]) -> None:
    """A real candump of another car's bus (shared/realdata: IDs not in our DBC, two of ours
    with other lengths) played onto the display's bus: every frame taken, the mismatches
    counted and shown, nothing shown as a value; --replay of it is refused in one line."""
    from realdata import REALDATA

    log = REALDATA / "civic-type-r-turnonanddrive.log"
    frames = list(can.LogReader(str(log)))
    ids = {(d.frame_id, d.length) for d in DBC.messages}
    short = sum(1 for f in frames if any(f.arbitration_id == i and len(f.data) < n for i, n in ids))
    foreign = sum(1 for f in frames if f.arbitration_id not in {i for i, _ in ids})
    assert short > 0 and foreign > 0

    async def body(rig: Rig, pilot) -> None:
        for k in range(0, len(frames), 2000):
            await rig.send(pilot, frames[k:k + 2000], t=1000.0 + k / 1000)
        v = rig.show()
        assert f"frames {len(frames)}" in v.checks and v.checks_cls == "warn"
        assert f"not in DBC {foreign}" in rig.text("checks") and f"DBC mismatch (too short) {short}" in v.checks
        assert rig.text("FL-liner") == "--- °C" and "na" in rig.classes("FL-liner")
        assert "Status: none received" in rig.text("status")

    run(_with_rig(body))
    assert cli.main(["display", "--replay", str(log)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "neither input nor output frames of the DBC" in err[0]


def test_a_moving_alarm_does_not_relayout_the_screen(monkeypatch: pytest.MonkeyPatch) -> None:
    """While an alarm is on its text moves with the value every refresh; that is a repaint
    of one line, not a layout of the whole screen (which re-rendered every widget)."""
    async def body(rig: Rig, pilot) -> None:
        await rig.send(pilot, tick(0, {"FL": {"liner": 80.0}}), t=1000.0)
        await rig.send(pilot, tick(1, {"FL": {"liner": 96.0}}), t=1000.01)
        rig.show()
        await pilot.pause()
        assert "on" in rig.classes("alarm")
        layouts = []
        screen = rig.app.screen
        original = screen._refresh_layout
        monkeypatch.setattr(screen, "_refresh_layout", lambda *a, **k: (layouts.append(a), original(*a, **k)))
        for k in range(2, 8):
            await rig.send(pilot, tick(k, {"FL": {"liner": 96.0 + k}}), t=1000.0 + k / 100)
            rig.show()
            await pilot.pause()
            assert f"FL liner HIGH {96 + k} °C > 95" in rig.text("alarm")
        assert layouts == []

    run(_with_rig(body))


def test_the_plots_hold_two_series_of_at_most_the_trend_window() -> None:
    """Redrawing the trends replaces their data: after many redraws each plot holds the
    liner and the pressure series, no longer than the trend deque; the app's own caches
    hold one entry per widget."""
    cfg = DisplayConfig(trend_s=5.0, trend_step_s=0.5)

    async def body(rig: Rig, pilot) -> None:
        for k in range(0, 3000, 50):  # 30 s at 100 Hz, straight into the state
            rig.state.ingest_many([(f, 1000.0 + j / 100) for j in range(k, k + 50) for f in tick(j)])
            rig.show(1000.0 + (k + 50) / 100)
        await pilot.pause()
        for c in CORNERS:
            monitor = rig.app.query_one(f"#{c}-trend").plt.monitor
            assert len(monitor.x) == 2 and all(0 < len(x) <= 11 for x in monitor.x), [len(x) for x in monitor.x]
        n_widgets = len(list(rig.app.query("Static")))
        assert len(rig.app._shown) <= n_widgets and len(rig.app._widgets) <= n_widgets

    run(_with_rig(body, cfg=cfg))


@pytest.mark.parametrize("suffix", [".asc", ".blf", ".log", ".csv", ".trc", ".db"])
def test_record_in_every_python_can_format(tmp_path: Path, suffix: str) -> None:
    out = tmp_path / f"rec{suffix}"

    async def body(rig: Rig, pilot) -> None:
        for k in range(3):
            await rig.send(pilot, [tpms("FL")] + tick(k), t=1000.0 + k / 100)

    run(_with_rig(body, record=out))
    back = list(can.LogReader(str(out)))
    assert len(back) == 30 and {m.arbitration_id for m in back} == {f.arbitration_id for f in [tpms("FL")] + tick(0)}
    assert bytes(back[-1].data) == bytes(tick(2)[-1].data)


def test_record_format_without_its_package_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """.mf4 needs asammdf (python-can[mf4], not installed): one line, exit 2, no file, and an
    existing file is never overwritten."""
    argv = ["display", "--interface", "virtual", "--channel", f"rec-{next(_channels)}", "--record"]
    assert cli.main([*argv, str(tmp_path / "r.mf4")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "r.mf4: --record:" in err[0] and "asammdf" in err[0]
    assert not (tmp_path / "r.mf4").exists()
    (tmp_path / "old.blf").write_bytes(b"keep")
    assert cli.main([*argv, str(tmp_path / "old.blf")]) == 2
    assert "old.blf: --record: exists" in capsys.readouterr().err
    assert (tmp_path / "old.blf").read_bytes() == b"keep"


def test_u_switches_the_units_and_back() -> None:
    async def body(rig: Rig, pilot) -> None:
        await rig.send(pilot, [tpms("FL", 1.948)] + tick(0, {"FL": {"liner": 72.3, "pressure": 1.952}}),
                       t=1000.0)
        rig.show()
        assert rig.text("FL-liner") == "72.3 °C" and rig.text("FL-tpms_p") == "1.948 bar"
        await pilot.press("u")
        assert rig.state.units is IMPERIAL
        assert rig.text("FL-liner") == "162.1 °F" and rig.text("FL-pressure") == "28.31 psi"
        assert rig.text("FL-tpms_p") == "28.25 psi" and rig.color("FL-liner") == GREEN
        monitor = rig.app.query_one("#FL-trend").plt.monitor
        assert monitor.y[0][-1] == pytest.approx(72.3 * 9 / 5 + 32, abs=0.06)  # the trend too
        await pilot.press("u")
        assert rig.state.units is METRIC and rig.text("FL-liner") == "72.3 °C"

    run(_with_rig(body))
