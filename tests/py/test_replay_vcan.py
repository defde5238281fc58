"""wheeltherm replay on vcan0: the firmware's SocketCAN back end against its stdio one.

Short slices of the bundled session: where the kernel has no vcan these run in
a micro-VM under TCG, where everything is some ten times slower.  The verb runs
with --no-plots here: drawing four PNGs takes about two minutes a replay under
TCG, and the plots do not depend on the bus (test_replay.py checks them, and
that --no-plots leaves the record and predictions byte for byte the same).
"""

from __future__ import annotations

import logging
from pathlib import Path

import can
import pytest
from test_replay import as_log, kill_ecu_during, slice_csv, wire

from realdata import REALDATA
from wheeltherm import cli, replay
from wheeltherm.logio import load_dbc
from wheeltherm.session import Session, read_session

pytestmark = pytest.mark.vcan
DBC = load_dbc()
IDS = replay.BusIds.of(DBC)
log = logging.getLogger(__name__)


@pytest.fixture(scope="module")
def sample() -> Session:
    return read_session(Path(__file__).resolve().parents[2] / "data" / "sample_session.csv")


def on_bus(src: replay.Source, fast: bool) -> replay.RunResult:
    with can.Bus(interface="socketcan", channel="vcan0", receive_own_messages=True) as bus:
        ecu = replay.Ecu("vcan0", sync=fast)
        return (replay.run_bus_fast if fast else replay.run_bus_realtime)(src, bus, ecu, IDS)


def test_fast_vcan_replay_matches_stdio_frame_for_frame(sample: Session, tmp_path: Path,
                                                        capsys: pytest.CaptureFixture[str]) -> None:
    csv = slice_csv(sample, tmp_path, 120.0, 8.0)
    src = replay.load_source(csv, DBC)
    ref = replay.run_stdio(src)
    got = on_bus(src, fast=True)
    assert ref.stopped is None and got.stopped is None
    assert got.sent == len(src.inputs)
    # 800 ticks, each output message at its DBC cycle time (1.3 frames a tick)
    per_tick = sum(10 / DBC.get_message_by_frame_id(i).cycle_time for i in IDS.outputs)
    assert len(ref.outputs) > 800 * per_tick - 20
    assert wire(got.outputs) == wire(ref.outputs)
    # And end to end through the verb, against the stdio predictions as golden.
    assert cli.main(["replay", str(csv), "--no-plots", "--out", str(tmp_path / "stdio")]) == 0
    assert cli.main(["replay", str(csv), "--no-plots", "--can", "vcan0", "--fast", "--out", str(tmp_path / "bus"),
                     "--expect", str(tmp_path / "stdio" / "slice.pred.csv"), "--tol", "0"]) == 0
    assert "0 CRC errors, 0 alive-counter jumps" in capsys.readouterr().out


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf", ".trc"])
def test_every_log_format_replays_on_vcan_to_the_same_outputs(sample: Session, tmp_path: Path,
                                                              suffix: str) -> None:
    csv = slice_csv(sample, tmp_path, 400.0, 2.0)
    ref = replay.run_stdio(replay.load_source(csv, DBC))
    got = on_bus(replay.load_source(as_log(csv, suffix), DBC), fast=True)
    assert got.stopped is None
    assert wire(got.outputs) == wire(ref.outputs)


def test_real_time_replay_keeps_the_100hz_period(sample: Session, tmp_path: Path) -> None:
    src = replay.load_source(slice_csv(sample, tmp_path, 600.0, 5.0), DBC)
    run = on_bus(src, fast=False)
    assert run.stopped is None
    assert run.timing is not None
    t = run.timing.summary()
    log.warning("real-time replay on vcan0: %s", t)
    # Loose bounds: under TCG emulation the host is far from real time; the figures go to `make bench`.
    # the periods are between Status frames: its DBC cycle time (100 ms)
    cycle_ms = DBC.get_message_by_name("Status").cycle_time
    assert len(run.timing.periods_s) > 5000 / cycle_ms / 4
    assert 0.9 * cycle_ms < t["period_mean_ms"] < 4 * cycle_ms
    assert t["latency_mean_ms"] < 50.0
    assert t["latency_max_ms"] < 1000.0


def test_firmware_killed_on_the_bus_is_reported(sample: Session, tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    csv = slice_csv(sample, tmp_path, 0.0, 6.0)
    made = kill_ecu_during(monkeypatch, 1000)
    assert cli.main(["replay", str(csv), "--no-plots", "--can", "vcan0", "--out", str(tmp_path / "out")]) == 1
    assert made and made[0].killed
    text = capsys.readouterr().out
    assert "firmware stopped" in text and "killed by signal 9" in text


def test_foreign_log_on_vcan(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log_path = REALDATA / "civic-type-r-turnonanddrive.log"
    assert cli.main(["replay", str(log_path), "--can", "vcan0", "--fast", "--out", str(tmp_path / "o")]) == 2
    assert "no input frames for dbc/wheeltherm.dbc" in capsys.readouterr().err
