"""wheeltherm display on vcan: the real firmware's outputs while a log replays.

Runs inside tools/vcan-run (a micro-VM where the kernel has no vcan). The test
steps the ECU (``wheeltherm-ecu --can vcan0 --sync``) one tick per Sync, as
``replay --fast`` does, while the display listens on its own socket; at chosen
ticks it waits until the display has taken every frame on the bus so far and
compares what it shows with the prediction CSV of a stdio replay of the same
log.  A second test takes vcan1 down and up under the display.
"""

from __future__ import annotations

import asyncio
import subprocess
import time
from pathlib import Path

import can
import pytest
from display_frames import DBC, ManualClock, tick
from test_display import CAR, WAIT_S, check_shown
from test_replay import slice_csv

from wheeltherm import backends, cli, replay
from wheeltherm.display import feed as feed_mod
from wheeltherm.display import open_bus
from wheeltherm.display.app import DisplayApp
from wheeltherm.display.config import load_config
from wheeltherm.display.feed import BusFeed
from wheeltherm.display.state import DisplayState
from wheeltherm.session import Session, read_session

pytestmark = pytest.mark.vcan
ROOT = Path(__file__).resolve().parents[2]
IDS = replay.BusIds.of(DBC)
SYNC = can.Message(arbitration_id=replay.SYNC_ID, data=b"", is_extended_id=False)


@pytest.fixture(scope="module", autouse=True)
def can_raw() -> None:
    """Load CAN_RAW before the first socket: module autoload has failed in the micro-VM."""
    subprocess.run(["modprobe", "can_raw"], check=False, capture_output=True)


@pytest.fixture(scope="module")
def sample() -> Session:
    return read_session(ROOT / "data" / "sample_session.csv")


async def _until(pilot, cond) -> None:
    deadline = time.monotonic() + WAIT_S
    while not cond():
        assert time.monotonic() < deadline, "the display did not keep up"
        await pilot.pause(0.01)


def test_display_shows_the_firmware_outputs_of_a_replay(sample: Session, tmp_path: Path) -> None:
    csv = slice_csv(sample, tmp_path, 300.0, 3.0)
    # no plots: they take minutes under TCG and this test needs the predictions only
    assert cli.main(["replay", str(csv), "--no-plots", "--out", str(tmp_path / "stdio")]) == 0
    pred = read_session(tmp_path / "stdio" / "slice.pred.csv")
    src = replay.load_source(csv, DBC)
    by_tick: dict[int, list[can.Message]] = {}
    for f in src.inputs:
        by_tick.setdefault(replay.last_tick(replay.to_us(f.timestamp), src.t0_us) + 1, []).append(f)
    last = replay.last_tick(replay.to_us(src.inputs[-1].timestamp), src.t0_us)
    checkpoints = {50, 173, last}

    clock = ManualClock(0.0)
    state = DisplayState(DBC, load_config(CAR))
    kwargs = {"interface": "socketcan", "channel": "vcan0"}
    feed = BusFeed(state, lambda: open_bus(kwargs), "socketcan:vcan0", clock=clock, bus=open_bus(kwargs))
    app = DisplayApp(state, feed, timer=False)
    checked: list[int] = []

    async def body() -> None:
        async with app.run_test(size=(130, 44)) as pilot:
            with can.Bus(interface="socketcan", channel="vcan0") as bus:
                backends._deep_receive_queue(bus)
                ecu = replay.Ecu("vcan0", sync=True)
                on_bus = 0  # every frame the display should have seen
                try:
                    for k in range(last + 1):
                        clock.t = k * replay.TICK_US / 1e6
                        for f in by_tick.get(k, ()):
                            bus.send(backends._wire(f))
                        bus.send(SYNC)
                        on_bus += len(by_tick.get(k, ())) + 1
                        while True:
                            msg = bus.recv(replay.TICK_TIMEOUT_S)
                            assert msg is not None, f"no SyncAck for tick {k}"
                            on_bus += 1
                            if msg.arbitration_id == IDS.sync_ack:  # the tick's outputs are out
                                break
                        if k in checkpoints:
                            await _until(pilot, lambda: state.counts.frames >= on_bus)
                            check_shown(state, clock.t, pred, clock.t, f"tick {k}")
                            view = app.refresh_view(clock.t)
                            for c, cv in view.corners.items():
                                for fld, cell in cv.cells.items():
                                    assert str(app.query_one(f"#{c}-{fld}").render()) == cell.text
                            checked.append(k)
                finally:
                    ecu.proc.kill()
                    ecu.proc.wait()
            v = app.refresh_view(clock.t)
            assert "CRC errors 0" in v.checks and "counter jumps 0" in v.checks, v.checks
            assert "model RUNNING" in v.status

    asyncio.run(body())
    assert checked == sorted(checkpoints)


def _ip(*args: str) -> None:
    subprocess.run(["ip", "link", "set", "dev", "vcan1", *args], check=True)


def test_display_shows_the_bus_going_away_and_reconnects(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(feed_mod, "REOPEN_S", 0.1)
    clock = ManualClock(100.0)
    state = DisplayState(DBC, load_config(CAR))
    kwargs = {"interface": "socketcan", "channel": "vcan1"}
    feed = BusFeed(state, lambda: open_bus(kwargs), "socketcan:vcan1", clock=clock, bus=open_bus(kwargs))
    app = DisplayApp(state, feed, timer=False)

    async def body() -> None:
        async with app.run_test(size=(130, 44)) as pilot:
            with can.Bus(interface="socketcan", channel="vcan1") as bus:
                for f in tick(0):
                    bus.send(f)
                await _until(pilot, lambda: state.counts.frames >= 9)
                assert app.refresh_view().link_cls == "ok"
            try:
                _ip("down")
                await _until(pilot, lambda: not state.link_up or feed.reopened > 0)
                down = state.view(clock.t)
                assert feed.reopened > 0 or ("BUS DOWN" in down.link and down.link_cls == "down")
            finally:
                _ip("up")
            await _until(pilot, lambda: feed.reopened > 0)
            with can.Bus(interface="socketcan", channel="vcan1") as bus:
                k = 1
                while state.corners["FL"].values["liner"].value != 77.0:
                    # The display's new socket may be bound a moment after the link is up.
                    for f in tick(k, {"FL": {"liner": 77.0}}):
                        bus.send(f)
                    k += 1
                    assert k < WAIT_S / 0.05, "the display never saw a frame after the link came back"
                    await pilot.pause(0.05)
            v = app.refresh_view()
            assert "reconnected" in v.link and v.link_cls == "ok"
            assert str(app.query_one("#FL-liner").render()) == "77.0 °C"

    asyncio.run(body())
