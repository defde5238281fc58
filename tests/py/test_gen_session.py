"""The sample-data generator (tools/gen_session.py) and its truth library."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wheeltherm.session import CHANNELS, CORNERS, Kind, read_session

ROOT = Path(__file__).resolve().parents[2]
SCRIPT = ROOT / "tools" / "gen_session.py"
CAR = ROOT / "data" / "car.toml"
TRUTH_PARAMS = ROOT / "data" / "truth_params.toml"


def _load_generator():
    spec = importlib.util.spec_from_file_location("gen_session", SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["gen_session"] = mod    # dataclasses look their module up there
    spec.loader.exec_module(mod)
    return mod


gen = _load_generator()


def _cli(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, str(SCRIPT), *args], capture_output=True, text=True,
                          cwd=ROOT, timeout=120)


@pytest.fixture(scope="module")
def base():
    return gen.generate(600.0, 3, [100.0, 67.0, 33.0, 0.0], [], CAR, TRUTH_PARAMS)


@pytest.fixture(scope="module")
def exhaust():
    return gen.generate(600.0, 3, [100.0, 67.0, 33.0, 0.0], ["exhaust_heating"], CAR, TRUTH_PARAMS)


def test_cli_is_deterministic_for_a_seed(tmp_path: Path) -> None:
    a, b, c = tmp_path / "a.csv", tmp_path / "b.csv", tmp_path / "c.csv"
    for out, seed in ((a, "3"), (b, "3"), (c, "4")):
        r = _cli("--duration", "120", "--seed", seed, "--hidden-effect", "exhaust_heating",
                 "--out", str(out))
        assert r.returncode == 0, r.stderr
    assert a.read_bytes() == b.read_bytes()
    assert a.read_bytes() != c.read_bytes()
    s = read_session(a)
    assert len(s) == 12000
    assert np.allclose(np.diff(s.time), 0.01)


def test_channel_set_is_the_contract(base) -> None:
    s, _ = base
    want = {n for n, ch in CHANNELS.items()
            if ch.kind in (Kind.INPUT, Kind.TPMS, Kind.MEASURED) and not n.startswith("TpmsStatus")}
    assert set(s.names) == want
    for name in s.names:
        assert np.all(np.isfinite(s[name])), name


def test_values_are_in_the_contract_units(base) -> None:
    s, _ = base
    # rad/s: the 170 km/h straight at R = 0.3 m is ~157 rad/s (not rpm, not km/h)
    v_top = max(float(np.max(s[f"nWheel{c}"])) for c in CORNERS)
    assert 140.0 < v_top < 175.0
    # bar: a ~1.2 g stop needs about 100 bar at the front
    assert 60.0 < float(np.max(s["pBrakeF"])) < 250.0 and float(np.min(s["pBrakeF"])) >= 0.0
    # m/s^2 (not g): corners at ~1.2 g, braking at ~1.15 g
    assert 9.0 < float(np.max(np.abs(s["aLat"]))) < 16.0
    assert -16.0 < float(np.min(s["aLong"])) < -9.0
    assert 0.0 <= float(np.min(s["rThrottle"])) and 50.0 < float(np.max(s["rThrottle"])) <= 100.0
    assert 20.0 <= float(np.min(s["TAir"])) and float(np.max(s["TAir"])) <= 25.0
    assert np.all(s["TTrack"] > s["TAir"])
    for c in CORNERS:
        assert set(np.unique(s[f"blanking{c}"])) <= {100.0, 67.0, 33.0, 0.0}
        # bar gauge: cold fill ~1.6 bar, hot under ~2.6 bar (not kPa, not absolute)
        assert 1.5 < float(np.min(s[f"pTyre{c}"])) and float(np.max(s[f"pTyre{c}"])) < 2.6
        assert 15.0 < float(np.min(s[f"TTyreGas{c}"])) and float(np.max(s[f"TTyreGas{c}"])) < 150.0
        assert 15.0 < float(np.min(s[f"TLiner{c}"])) and float(np.max(s[f"TLiner{c}"])) < 150.0
        assert 100.0 < float(np.max(s[f"TDisc{c}"])) < 1000.0
    # the tyres warm up over the session: hot pressure above cold
    assert float(np.mean(s["pTyreFL"][-1000:])) > float(np.mean(s["pTyreFL"][:100])) + 0.15


def test_test_procedure_blanking_runs_with_pit_stops(base) -> None:
    s, _ = base
    b = s["blankingFL"]
    changes = np.flatnonzero(np.diff(b))
    assert list(b[np.concatenate([[0], changes + 1])]) == [100.0, 67.0, 33.0][: changes.size + 1]
    for i in changes:
        # a team changes blanking in the pits: the car stands still around the change
        assert np.all(s["nWheelFL"][i - 100:i + 100] == 0.0)


def _change_ticks(x: np.ndarray) -> np.ndarray:
    return np.flatnonzero(np.diff(x) != 0.0) + 1


def test_tpms_is_sample_and_hold_at_about_1_hz(base) -> None:
    s, _ = base
    for c in CORNERS:
        updates = np.union1d(_change_ticks(s[f"pTyre{c}"]), _change_ticks(s[f"TTyreGas{c}"]))
        gaps_s = np.diff(updates) / 100.0
        assert gaps_s.min() >= 0.84            # never faster than the sensor
        assert 0.9 < float(np.median(gaps_s)) < 1.2
        assert 0.001 - 1e-9 <= np.min(np.abs(np.diff(s[f"pTyre{c}"])[np.diff(s[f"pTyre{c}"]) != 0]))
        # quantised to the sensor resolution: 1 mbar and 0.1 degC
        assert np.allclose(s[f"pTyre{c}"] * 1000.0, np.round(s[f"pTyre{c}"] * 1000.0), atol=1e-6)
        assert np.allclose(s[f"TTyreGas{c}"] * 10.0, np.round(s[f"TTyreGas{c}"] * 10.0), atol=1e-6)


def test_ir_liner_and_disc_thermocouple_at_10_hz(base) -> None:
    s, _ = base
    n = len(s)
    for c in CORNERS:
        for name in (f"TLiner{c}", f"TDisc{c}"):
            ticks = _change_ticks(s[name])
            assert np.unique(ticks % 10).size == 1, name   # a fixed 10-tick phase
            assert ticks.size > 0.6 * n / 10, name          # nearly every sample is new (noise)


def test_exhaust_heating_raises_the_rear_liners_only(base, exhaust) -> None:
    s0, _ = base
    s1, _ = exhaust
    late = slice(len(s0) // 2, None)
    for c in ("RL", "RR"):
        assert float(np.mean(s1[f"TLiner{c}"][late] - s0[f"TLiner{c}"][late])) > 1.0
        assert float(np.mean(s1[f"TTyreGas{c}"][late] - s0[f"TTyreGas{c}"][late])) > 0.5
    for c in ("FL", "FR"):
        assert np.array_equal(s1[f"TLiner{c}"], s0[f"TLiner{c}"])
    # the driver does the same; the wheels roll a hair differently on hotter, harder tyres
    for name in ("rThrottle", "aLat", "aLong", "yawRate"):
        assert np.array_equal(s1[name], s0[name])
    for name in ("nWheelRL", "pBrakeR"):
        assert float(np.max(np.abs(s1[name] - s0[name]))) < 0.01 * float(np.max(s0[name]))


@pytest.mark.parametrize("effect, channel", [("tpms_lag", "TTyreGas"), ("sidewall_heating", "TLiner")])
def test_other_hidden_effects_change_their_channel(base, effect: str, channel: str) -> None:
    s0, _ = base
    s1, _ = gen.generate(600.0, 3, [100.0, 67.0, 33.0, 0.0], [effect], CAR, TRUTH_PARAMS)
    for c in CORNERS:
        rms = float(np.sqrt(np.mean((s1[f"{channel}{c}"] - s0[f"{channel}{c}"]) ** 2)))
        assert rms > 0.5, (effect, c, rms)


def test_truth_has_structure_the_reduced_model_lacks(base) -> None:
    _, out = base
    w = gen.wtruth
    fl = out[:, 0, :]
    # the thermocouple sits near the rubbing face, far hotter than the disc's mean when braking
    assert float(np.max(fl[:, w.OUT_DISC_TC] - fl[:, w.OUT_DISC_MEAN])) > 50.0
    # pad mu follows the face temperature, so the pressure per deceleration changes
    assert float(np.ptp(fl[:, w.OUT_MU_PAD])) > 0.02
    # camber-weighted friction power: the inner rib runs hotter than the outer one on average
    ribs = fl[:, w.OUT_RIB0:w.OUT_RIB0 + 3]
    assert float(np.mean(ribs[:, 0] - ribs[:, 2])) > 0.5
    # the wheel speed is the truth's: slip and a loaded radius, not v / R of the car sheet
    s, _ = base
    moving = s["nWheelFL"] > 50.0
    assert float(np.ptp(fl[moving, w.OUT_SLIP_RATIO])) > 0.02


def test_test_procedure_options(tmp_path: Path) -> None:
    """A fidelity session: colder air, another blanking set, a truth parameter set from the CLI."""
    out = tmp_path / "cold.csv"
    r = _cli("--duration", "200", "--seed", "9", "--air-temp", "12", "--track-above-air", "4",
             "--blanking", "50", "--set", "brake.front.disc_mass_kg=8.4", "--out", str(out))
    assert r.returncode == 0, r.stderr
    s = read_session(out)
    assert 9.5 <= float(np.min(s["TAir"])) and float(np.max(s["TAir"])) <= 14.5
    assert float(np.mean(s["TTrack"] - s["TAir"])) < 7.0
    assert set(np.unique(s["blankingFL"])) == {50.0}
    r = _cli("--duration", "10", "--set", "brake.front.warp=1", "--out", str(tmp_path / "x.csv"))
    assert r.returncode != 0 and "brake.front.warp" in r.stderr


def test_bad_arguments_fail_clearly_and_overwrite_nothing(tmp_path: Path) -> None:
    out = tmp_path / "x.csv"
    r = _cli("--duration", "10", "--hidden-effect", "warp_drive", "--out", str(out))
    assert r.returncode != 0 and "warp_drive" in r.stderr and "exhaust_heating" in r.stderr
    assert not out.exists()
    out.write_text("keep me\n")
    r = _cli("--duration", "10", "--out", str(out))
    assert r.returncode != 0 and "exists" in r.stderr
    assert out.read_text() == "keep me\n"
    r = _cli("--duration", "10", "--blanking", "120", "--out", str(tmp_path / "y.csv"))
    assert r.returncode != 0 and "blanking" in r.stderr
