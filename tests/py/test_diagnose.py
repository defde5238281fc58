"""The diagnose workflow on sessions whose truth hides an effect from the model.

Sessions come from tools/gen_session.py: its truth (tools/truth/wt_truth.c)
has a disc surface layer, pad mu(T), a distributed carcass, tread ribs and
sensor lags the model lacks, and data/truth_params.toml differs from
data/params.toml, so none of this is the model with one flag flipped.
"""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wheeltherm import cli
from wheeltherm.calibrate import Problem
from wheeltherm.diagnose import AFFECTS, Diagnosis, diagnose, firmware_rmse
from wheeltherm.logio import load_dbc, session_to_frames, write_log
from wheeltherm.params import load_phys
from wheeltherm.replay import ECU_PATH, Source
from wheeltherm.session import Session, read_session, write_session

ROOT = Path(__file__).resolve().parents[2]
CAR = ROOT / "data" / "car.toml"
PARAMS = ROOT / "data" / "params.toml"
TRUTH = ROOT / "data" / "truth_params.toml"
DURATION_S = 900.0
SEED = 5
BLANKING = [100.0, 67.0, 33.0, 0.0]


def _load_generator():
    spec = importlib.util.spec_from_file_location("gen_session", ROOT / "tools" / "gen_session.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules["gen_session"] = mod
    spec.loader.exec_module(mod)
    return mod


gen = _load_generator()


@pytest.fixture(scope="module")
def base() -> Session:
    return gen.generate(DURATION_S, SEED, BLANKING, [], CAR, TRUTH)[0]


@pytest.fixture(scope="module")
def sidewall() -> Session:
    return gen.generate(DURATION_S, SEED, BLANKING, ["sidewall_heating"], CAR, TRUTH)[0]


@pytest.fixture(scope="module")
def sidewall_csv(sidewall: Session, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sessions") / "sidewall.csv"
    write_session(path, sidewall)
    return path


@pytest.fixture(scope="module")
def short_csv(base: Session, tmp_path_factory: pytest.TempPathFactory) -> Path:
    n = 12000
    s = Session(base.time[:n], {k: v[:n] for k, v in base.channels.items()})
    path = tmp_path_factory.mktemp("sessions") / "short.csv"
    write_session(path, s)
    return path


def _run(session: Session, without: tuple[str, ...] = ()) -> tuple[Problem, Diagnosis]:
    start = load_phys(CAR, PARAMS, {f"effects.{e}": False for e in without})
    problem = Problem(session)
    return problem, diagnose(problem, start)


def _affected_ratio(problem: Problem, d: Diagnosis, effect: str) -> float:
    """Held-out RMS of the affected channels (each normalised by its scale), after / before."""
    chans = [ch for ch in problem.channels if ch.quantity in AFFECTS[effect]]
    before = [(d.baseline.evaluation.rmse_test[ch.name] / ch.scale) ** 2 for ch in chans]
    after = [(d.final.evaluation.rmse_test[ch.name] / ch.scale) ** 2 for ch in chans]
    return math.sqrt(sum(after) / sum(before))


@pytest.mark.parametrize("effect", ["brake_conduction", "brake_radiation", "rim_to_gas",
                                    "friction_power", "strain_energy_loss", "road_conduction"])
def test_names_an_effect_the_model_starts_without(base: Session, effect: str) -> None:
    problem, d = _run(base, (effect,))
    assert d.named == [effect], d.rounds
    assert _affected_ratio(problem, d, effect) <= 0.7


def test_names_a_hidden_effect(sidewall: Session) -> None:
    problem, d = _run(sidewall)
    assert d.named == ["sidewall_heating"], d.rounds
    assert _affected_ratio(problem, d, "sidewall_heating") <= 0.7
    assert d.steps[0].value is not None and 0.0 < d.steps[0].value < 1.0


def test_control_session_names_nothing(base: Session) -> None:
    _, d = _run(base)
    assert d.named == [], d.rounds
    assert d.rounds and all(s < 1.0 for _, s in d.rounds[0])


def test_two_missing_effects_are_both_named(base: Session) -> None:
    problem, d = _run(base, ("strain_energy_loss", "brake_radiation"))
    assert sorted(d.named) == ["brake_radiation", "strain_energy_loss"], d.rounds
    total_before = sum(d.baseline.evaluation.rmse_test[n] / ch.scale
                       for n, ch in zip(problem.names, problem.channels))
    total_after = sum(d.final.evaluation.rmse_test[n] / ch.scale
                      for n, ch in zip(problem.names, problem.channels))
    assert total_after < 0.5 * total_before


def test_cli_end_to_end_with_firmware(sidewall_csv: Path, tmp_path: Path, capsys) -> None:
    report, out_json = tmp_path / "report", tmp_path / "d.json"
    rc = cli.main(["diagnose", str(sidewall_csv), "--car", str(CAR), "--params", str(PARAMS),
                   "--report", str(report), "--json", str(out_json)])
    assert rc == 0
    res = json.loads(out_json.read_text())
    assert res["named"] == ["sidewall_heating"]
    assert [s["effect"] for s in res["steps"]] == ["sidewall_heating"]
    step = res["steps"][0]
    assert step["score"] >= res["threshold"]
    assert set(res["baseline_rmse"]) == set(res["final_rmse"]) == set(step["rmse_after"])
    assert {"pTyreFL", "TTyreGasRR", "TLinerRL", "TDiscFR"} <= set(res["final_rmse"])
    # the new parameters load and drive the fixed firmware: its error shrinks like the model's
    new = load_phys(CAR, report / "params.toml")
    assert new.effects()["sidewall_heating"]
    fw = res["firmware_rmse"]
    for ch in ("pTyreRL", "TTyreGasRR", "TLinerRL"):
        assert fw["after"][ch] < 0.5 * fw["before"][ch]
        assert fw["after"][ch] == pytest.approx(res["final_rmse"][ch], rel=0.1, abs=0.002)
    gen_c = tmp_path / "table.c"
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "paramgen.py"), "--car", str(CAR),
                        "--params", str(report / "params.toml"), "-o", str(gen_c)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    md = (report / "report.md").read_text()
    assert "sidewall_heating" in md and "by phase" in md and "braking" in md
    for png in ("phases.png", "residuals_pTyre.png", "residuals_TDisc.png"):
        assert (report / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    out = capsys.readouterr().out
    assert "fw-diagn." in out and "pTyreRR" in out
    # nothing is overwritten without --force
    before = out_json.read_bytes()
    assert cli.main(["diagnose", str(sidewall_csv), "--car", str(CAR), "--report", str(report),
                     "--json", str(out_json), "--no-firmware"]) == 2
    assert out_json.read_bytes() == before
    assert "not overwritten" in capsys.readouterr().err


def test_can_log_input(sidewall: Session, tmp_path: Path) -> None:
    """The same session as a recorded BLF log of the car's bus: decoded through the DBC,
    diagnosed alike."""
    log_path = tmp_path / "sidewall.blf"
    write_log(session_to_frames(sidewall, predictions=False), log_path)
    out_json = tmp_path / "d.json"
    assert cli.main(["diagnose", str(log_path), "--car", str(CAR), "--report", str(tmp_path / "r"),
                     "--json", str(out_json), "--no-firmware"]) == 0
    res = json.loads(out_json.read_text())
    assert res["named"] == ["sidewall_heating"]
    assert res["final_rmse"]["pTyreRL"] < 0.5 * res["baseline_rmse"]["pTyreRL"]


def _diag(tmp_path: Path, session: Path, *extra: str, car: Path = CAR) -> int:
    return cli.main(["diagnose", str(session), "--car", str(car), "--report", str(tmp_path / "r"),
                     "--json", str(tmp_path / "d.json"), "--no-firmware", *extra])


def test_unknown_effect(short_csv: Path, tmp_path: Path, capsys) -> None:
    assert _diag(tmp_path, short_csv, "--without", "brake_magic") == 2
    err = capsys.readouterr().err
    assert "--without" in err and "brake_magic" in err and "brake_radiation" in err
    assert not (tmp_path / "d.json").exists()


def test_session_without_measured_channels(base: Session, tmp_path: Path, capsys) -> None:
    n = 6000
    chans = {k: v[:n] for k, v in base.channels.items() if not k.startswith(("TLiner", "TDisc"))}
    for c in ("FL", "FR", "RL", "RR"):
        chans[f"TpmsStatus{c}"] = np.full(n, 3.0)  # sensor fault: no valid reading
    path = tmp_path / "blind.csv"
    write_session(path, Session(base.time[:n], chans))
    assert _diag(tmp_path, path) == 2
    err = capsys.readouterr().err
    assert "blind.csv" in err and "no measured channel" in err
    assert not (tmp_path / "d.json").exists()


@pytest.mark.parametrize("edit, field", [
    (("tyre_radius_m = 0.300", "tyre_radius_m = 0.400"), "vehicle.tyre_radius_m"),
    (("tyre_radius_m = 0.300", "tyre_radius_m = 2.0"), "vehicle.tyre_radius_m"),
    (("cold_pressure_bar = 1.60", "cold_pressure_bar = 2.60"), "tyre.cold_pressure_bar"),
])
def test_car_that_does_not_match_the_session(short_csv: Path, tmp_path: Path, capsys,
                                             edit: tuple[str, str], field: str) -> None:
    text = CAR.read_text()
    assert edit[0] in text
    car = tmp_path / "other_car.toml"
    car.write_text(text.replace(edit[0], edit[1]))
    assert _diag(tmp_path, short_csv, car=car) == 2
    err = capsys.readouterr().err
    assert "other_car.toml:" in err and field in err
    assert not (tmp_path / "d.json").exists()


SAMPLE = ROOT / "data" / "sample_session.csv"


def _stretch(t_from: float, seconds: float, zero: bool) -> Session:
    s = read_session(SAMPLE)
    m = (s.time >= t_from) & (s.time < t_from + seconds)
    return Session(s.time[m] - (s.time[m][0] if zero else 0.0), {k: v[m] for k, v in s.channels.items()})


def test_truncated_log_is_bad_input(tmp_path: Path, capsys) -> None:
    blf = tmp_path / "cut.blf"
    write_log(session_to_frames(_stretch(100.0, 30.0, zero=True), predictions=False), blf)
    data = blf.read_bytes()
    blf.write_bytes(data[: len(data) // 2])
    assert _diag(tmp_path, blf) == 2
    err = capsys.readouterr().err
    assert f"{blf}: " in err and ("truncated" in err or "broken at byte" in err)
    assert not (tmp_path / "d.json").exists()


def test_firmware_rmse_of_a_session_that_does_not_start_at_zero() -> None:
    """The firmware's predictions and the measurement on one time base, wherever the session starts."""
    dbc = load_dbc()
    late = Source.from_session(_stretch(200.0, 30.0, zero=False), SAMPLE, dbc)
    zero = Source.from_session(_stretch(200.0, 30.0, zero=True), SAMPLE, dbc)
    assert late.t0_us == 200_000_000 and zero.t0_us == 0
    got = firmware_rmse(late, ECU_PATH, 10.0, every=10)
    ref = firmware_rmse(zero, ECU_PATH, 10.0, every=10)
    assert {"pTyreFL", "TTyreGasRR"} <= set(got)
    assert all(math.isfinite(got[n]) for n in ("pTyreFL", "TTyreGasRR"))
    assert got == ref
    assert 0 < got["TTyreGasRR"] < 5.0
