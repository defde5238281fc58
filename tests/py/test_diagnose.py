"""The diagnose workflow on sessions of the independent truth (tools/truth: its
own vehicle dynamics, a disc with a through-thickness grid, pad, hub, duct
air, ribs, sensor lags; data/truth_params.toml is a different car from
data/params.toml), so no case is "the model with one flag flipped".

Cases that a tool echoing ``--without`` would fail (issue 13 item 4):
  - the control: nothing removed, nothing hidden: nothing is named, and the
    report says what the model still cannot explain instead;
  - an effect removed from the model while the truth lacks it too: nothing
    may be named;
  - an effect the model never started without, on in the truth (hidden):
    it must be named although no ``--without`` mentions it;
  - the named effect's fitted coefficient within a stated tolerance of the
    truth's value.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from wheeltherm import cli
from wheeltherm.calibrate import Problem
from wheeltherm.diagnose import SCORE_THRESHOLD, Diagnosis, diagnose, firmware_rmse
from wheeltherm.diagnose.localise import UNEXPLAINED_FACTOR, noise_by_quantity
from wheeltherm.diagnose.report import find_gaps
from wheeltherm.effects import KnobSpace
from wheeltherm.logio import load_dbc, session_to_frames, write_log
from wheeltherm.params import load_phys
from wheeltherm.replay import ECU_PATH, Source
from wheeltherm.session import Session, read_session, write_session
from gen_module import gen_session as _load_generator

ROOT = Path(__file__).resolve().parents[2]
CAR = ROOT / "data" / "car.toml"
PARAMS = ROOT / "data" / "params.toml"
TRUTH = ROOT / "data" / "truth_params.toml"
DURATION_S = 1200.0
SEED = 3
BLANKING = [100.0, 67.0, 33.0, 0.0]
QUANTITIES = ("pTyre", "TTyreGas", "TLiner", "TDisc")


gen = _load_generator()


@pytest.fixture(scope="module")
def base() -> Session:
    return gen.generate(DURATION_S, SEED, BLANKING, [], CAR, TRUTH)[0]


@pytest.fixture(scope="module")
def base_csv(base: Session, tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("sessions") / "base.csv"
    write_session(path, base)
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


def _quantity_ratio(rmse_after: dict, rmse_before: dict, quantity: str) -> float:
    names = [n for n in rmse_before if n.startswith(quantity)]
    return math.sqrt(sum(rmse_after[n] ** 2 for n in names) / sum(rmse_before[n] ** 2 for n in names))


def test_control_names_nothing_and_says_what_it_cannot_explain(base: Session) -> None:
    problem, d = _run(base)
    assert d.named == [], d.rounds
    assert d.rounds and all(s < SCORE_THRESHOLD for _, s in d.rounds[0])
    # the calibration: every knob reported with an uncertainty or as undetermined
    est = d.final.estimates
    assert est and set(est) == set(d.final.knobs)
    for e in est.values():
        assert e.lo * (1 - 1e-6) <= e.value <= e.hi * (1 + 1e-6)
        assert e.determined == (not e.at_bound and e.rel_sigma <= 0.5)
    # what is left: the gap is measured against the sensors' own noise, which
    # the estimate finds from the data (tools/gen_session.py adds 1.5 mbar,
    # 0.12 degC on 0.1 degC steps, 0.5 degC IR, 0.5 degC thermocouple)
    noise = noise_by_quantity(base, problem.names)
    for q, truth_noise in (("pTyre", 0.0015), ("TTyreGas", 0.12), ("TLiner", 0.5), ("TDisc", 0.5)):
        assert 0.8 * truth_noise <= noise[q] <= 2.0 * truth_noise, (q, noise[q])
    _, res_a, gaps, _ = find_gaps(base, problem, d)
    assert gaps, "the reduced model explains an independent truth to its sensors' noise: not credible"
    held = base.time >= problem.t_split
    for g in gaps:
        assert g.quantity in QUANTITIES and g.rmse > UNEXPLAINED_FACTOR * g.noise
        if g.where == "all corners":
            names = [n for n in res_a.err if n.startswith(g.quantity)]
            all_err = np.concatenate([res_a.err[n][held] for n in names])
            assert g.rmse == pytest.approx(float(np.sqrt(np.nanmean(all_err ** 2))), rel=1e-9)


@pytest.mark.xfail(strict=True, reason=(
    "known defect, measured 2026-12-15: with rim_to_gas absent from model and truth the calibrated "
    "model leaves the rear tyres short of heat (held-out pTyre 36 mbar) and exhaust_heating stands "
    "in for it (score 2.4); the same with brake_radiation (2.1). Still missed with the search's proper "
    "fits of the best 3 (same day, later), and with the two-start screen and both rankings (19:55: "
    "exhaust_heating 4.66, contact_patch 0.23 next), though strain_energy_loss removed is no longer "
    "stood in for (named, 6.3 / 7.4 on the blind bench). strict: passing again is reported"))
def test_effect_absent_from_model_and_truth_names_nothing(tmp_path: Path) -> None:
    """The truth lacks rim_to_gas as well: a tool that names what --without
    removed fails here.  Input as a recorded BLF log of the car's bus."""
    session = gen.generate(DURATION_S, SEED, BLANKING, [], CAR, TRUTH,
                           overrides={"effects.rim_to_gas": 0.0})[0]
    log_path = tmp_path / "no_rim_to_gas.blf"
    write_log(session_to_frames(session, predictions=False), log_path)
    out_json = tmp_path / "d.json"
    assert cli.main(["diagnose", str(log_path), "--car", str(CAR), "--params", str(PARAMS),
                     "--without", "rim_to_gas", "--report", str(tmp_path / "r"),
                     "--json", str(out_json), "--no-firmware"]) == 0
    res = json.loads(out_json.read_text())
    assert res["named"] == [], res["rounds"]


@pytest.fixture(scope="module")
def hidden_run() -> tuple[Problem, Diagnosis]:
    """exhaust_heating on in the truth, off in the model's defaults, and no
    --without anywhere, once for the tests below."""
    session = gen.generate(DURATION_S, SEED, BLANKING, ["exhaust_heating"], CAR, TRUTH)[0]
    return _run(session)


def test_hidden_effect_is_named_without_being_passed(hidden_run) -> None:
    """diagnose must find exhaust_heating among every effect that is off."""
    _, d = hidden_run
    assert d.named[:1] == ["exhaust_heating"], d.rounds
    step = d.steps[0]
    assert _quantity_ratio(step.rmse_after, step.rmse_before, "TLiner") <= 0.7
    assert step.coefficient == "tyre.exhaust_h_w_m2k"


def test_hidden_rear_effect_leaves_the_front_calibrated_and_reports_it(hidden_run, tmp_path: Path) -> None:
    """exhaust_heating acts on the rear treads only: the new calibration moves
    the rear's knobs and the jet's, holds every other where the base
    calibration had it (the front's predictions are the baseline's to the
    bit), lists every knob with an uncertainty, and the report says which
    were held."""
    import argparse

    from wheeltherm.diagnose.report import result_json, write_report

    problem, d = hidden_run
    moved = [k for k in d.final.knobs if k not in d.final.held]
    assert sorted(moved) == sorted(["brake.rear.disc_mass_kg", "brake.rear.pad_mu", "brake.rear.kconv_scale",
                                    "tyre.exhaust_h_w_m2k"])
    assert all(d.final.knobs[k] == d.baseline.knobs[k] for k in d.final.held)
    for ch in problem.channels:
        if ch.corner < 2:
            assert np.array_equal(d.final.evaluation.pred[ch.name], d.baseline.evaluation.pred[ch.name],
                                  equal_nan=True), ch.name
    assert list(result_json(problem, d)["calibration"]) == list(d.final.knobs)
    args = argparse.Namespace(session="hidden.csv", car=str(CAR), params=None, without=[])
    write_report(tmp_path, problem.session, problem, d, args, None, overwrite=False)
    md = (tmp_path / "report.md").read_text()
    assert "Not refitted with `exhaust_heating`" in md and "`tyre.h_in_scale`" in md.split("Not refitted")[1]


def test_hidden_effect_coefficient_near_the_truths(hidden_run) -> None:
    # (a known defect until the exhaust was adopted with the rear's knobs alone,
    # search._adopted_fit: fitted with every knob, h A was 12.25 W/K, 2.66 x, the
    # shared tyre knobs' refit leaving more of the rear's missing heat to the jet;
    # before pad_node 11.53 W/K, 2.51 x; with pad_node and the old screen 10.95 W/K)
    # fitted coefficient against the truth's: the truth's jet (95 W/m2K on a
    # 0.9 rad sector of the tread and sidewall, about 4.6 W/K at full throttle,
    # its temperature rising as sqrt(throttle)) against the model's linear
    # h A throttle (A = 0.06 m2): within a factor of 2.5 of the truth's h A
    _, d = hidden_run
    h_a = 0.06 * d.steps[0].value
    assert 4.6 / 2.5 <= h_a <= 4.6 * 2.5, h_a


@pytest.fixture(scope="module")
def removed_run(base_csv: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[dict, Path, Path, str]:
    """``wheeltherm diagnose --without brake_radiation`` with the firmware step, once."""
    tmp = tmp_path_factory.mktemp("removed")
    report, out_json = tmp / "report", tmp / "d.json"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        rc = cli.main(["diagnose", str(base_csv), "--car", str(CAR), "--params", str(PARAMS),
                       "--without", "brake_radiation", "--report", str(report), "--json", str(out_json)])
    assert rc == 0
    return json.loads(out_json.read_text()), report, out_json, out.getvalue()


def test_removed_effect_cli_end_to_end_with_firmware(removed_run, base_csv: Path, capsys) -> None:
    res, report, out_json, out = removed_run
    assert res["named"] == ["brake_radiation"], res["rounds"]
    step = res["steps"][0]
    assert step["score"] >= res["threshold"]
    assert step["coefficient"] == "brake.view_factor_scale"
    assert set(res["baseline_rmse"]) == set(res["final_rmse"]) == set(step["rmse_after"])
    assert {"pTyreFL", "TTyreGasRR", "TLinerRL", "TDiscFR"} <= set(res["final_rmse"])
    # the disc radiation heats the rim, the gas and so the pressure: it comes back
    assert _quantity_ratio(res["final_rmse"], res["baseline_rmse"], "pTyre") <= 0.7
    # calibration with uncertainty and what the session cannot determine
    assert set(res["calibration"]) == set(res["calibrated"])
    for name, e in res["calibration"].items():
        assert e["bounds"][0] * (1 - 1e-5) <= e["value"] <= e["bounds"][1] * (1 + 1e-5), name
        assert (name in res["undetermined"]) == (not e["determined"])
    for g in res["unexplained"]:
        assert set(g) == {"quantity", "where", "rmse", "noise"}
        assert g["rmse"] > UNEXPLAINED_FACTOR * g["noise"] > 0
    # the new parameters load and drive the fixed firmware: its error shrinks like the model's
    new = load_phys(CAR, report / "params.toml")
    assert new.effects()["brake_radiation"]
    fw = res["firmware_rmse"]
    for ch in ("pTyreFL", "pTyreRR"):
        assert fw["after"][ch] < 0.7 * fw["before"][ch]
        assert fw["after"][ch] == pytest.approx(res["final_rmse"][ch], rel=0.1, abs=0.002)
    gen_c = report.parent / "table.c"
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "paramgen.py"), "--car", str(CAR),
                        "--params", str(report / "params.toml"), "-o", str(gen_c)],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 0, r.stderr
    md = (report / "report.md").read_text()
    assert "brake_radiation" in md and "by phase" in md and "## Calibration" in md
    assert "## What the model cannot explain" in md
    pngs = ["phases.png", "residuals_pTyre.png", "residuals_TDisc.png"]
    pngs += [f"unexplained_{q}.png" for q in dict.fromkeys(g["quantity"] for g in res["unexplained"])]
    for png in pngs:
        assert (report / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "fw-diagn." in out and "pTyreRR" in out and "unexplained:" in out
    # nothing is overwritten without --force
    before = out_json.read_bytes()
    assert cli.main(["diagnose", str(base_csv), "--car", str(CAR), "--report", str(report),
                     "--json", str(out_json), "--no-firmware"]) == 2
    assert out_json.read_bytes() == before
    assert "not overwritten" in capsys.readouterr().err


@pytest.mark.xfail(strict=True, reason=(
    "known defect, measured 2026-12-15: brake_radiation is named but its view factor is fitted onto "
    "the lower bound (0.07): the face node's radiation and the other heat paths to the rim trade off"))
def test_removed_effect_coefficient_near_the_truths(removed_run) -> None:
    """The truth's view factor disc-rim is 0.42 (tools/truth defaults), the
    model's start 0.35; the model's k_geom takes the car sheet's areas and
    emissivities, so the fitted view factor absorbs their difference too:
    within +-60 % of the truth's."""
    res = removed_run[0]
    step = res["steps"][0]
    view = 0.35 * step["value"]
    assert 0.4 * 0.42 <= view <= 1.6 * 0.42, view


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


def test_candidate_screen_takes_the_jacobian_afresh(base: Session) -> None:
    """The screen's Jacobian is the candidate's own: road_conduction on changes
    how the tyre knobs act, and the columns ``Problem.extend(fresh=True)`` uses
    match central differences of the candidate's residuals (to the forward
    step's error), not the calibration's columns without the effect."""
    n = 30000
    session = Session(base.time[:n], {k: v[:n] for k, v in base.channels.items()})
    start = load_phys(CAR, PARAMS, {"effects.road_conduction": False})
    problem = Problem(session, workers=1)
    problem.normalise_by(start)
    knobs = ["tyre.h_in_scale", "tyre.h_out_scale"]
    current = problem.fit(start, knobs, max_nfev=2, with_uncertainty=False)
    cand = start.copy()
    cand["effects.road_conduction"] = True
    ext = problem.extend(cand, current, knobs, "tyre.road_h_w_m2k", iterations=0, fresh=True)
    space = KnobSpace(cand, knobs + ["tyre.road_h_w_m2k"])
    theta = space.theta(current.knobs)
    fresh_err = stale_err = 0.0
    for i in range(len(knobs)):
        th_hi, th_lo = theta.copy(), theta.copy()
        th_hi[i] += 0.005
        th_lo[i] -= 0.005
        central = (problem.residuals(problem.run(space.phys(th_hi), problem.n_fit))
                   - problem.residuals(problem.run(space.phys(th_lo), problem.n_fit))) / 0.01
        scale = float(np.linalg.norm(central))
        assert scale > 0
        assert np.linalg.norm(ext.jac[:, i] - central) <= 0.1 * scale, knobs[i]
        fresh_err += float(np.linalg.norm(ext.jac[:, i] - central)) / scale
        stale_err += float(np.linalg.norm(current.jac[:, i] - central)) / scale
    # the calibration's columns, taken without road conduction, are further off
    assert fresh_err < 0.5 * stale_err, (fresh_err, stale_err)


def _toy(preds: dict[str, dict[str, np.ndarray]], meas: np.ndarray, n_fit: int):
    """A problem of two channels sampled every tick, and fits whose held-out
    predictions are given (no model run: what the naming rule does with them)."""
    from types import SimpleNamespace

    from wheeltherm.calibrate import Channel, Evaluation, FitResult

    n = meas.size
    idx = np.arange(n)
    chans = [Channel(name, name[:-2], c, idx, meas, idx < n_fit, 1.0)
             for c, name in enumerate(("TLinerFL", "TDiscFL"))]
    problem = SimpleNamespace(channels=chans, n_fit=n_fit, n=n)
    fits = {k: FitResult({}, None, Evaluation(p, {}, {}, 0.0), 0) for k, p in preds.items()}  # type: ignore[arg-type]
    return problem, fits


def test_lead_noise_tells_a_steady_lead_from_one_block() -> None:
    """The jackknife of the score difference: a candidate better by the same
    ratio everywhere leads with little noise; one better in a single held-out
    block leads by as much with noise of the lead's order (within noise: the
    two cannot be told apart)."""
    from wheeltherm.diagnose.search import lead_noise

    rng = np.random.default_rng(1)
    n, n_fit = 8000, 4000
    meas = np.zeros(n)
    err = rng.normal(0.0, 1.0, n)
    local = err.copy()
    local[n_fit:n_fit + 500] *= 1e-3  # perfect in one of the 8 held-out blocks only
    ratio = (np.mean(err[n_fit:] ** 2) / np.mean(local[n_fit:] ** 2)) ** 0.5
    steady = err / ratio  # the same held-out RMS, spread evenly
    problem, f = _toy({k: {"TLinerFL": v, "TDiscFL": v} for k, v in
                       (("base", err), ("steady", steady), ("local", local), ("twin", err.copy()))},
                      meas, n_fit)
    lead = 2 * math.log(ratio)
    assert lead_noise(problem, f["base"], f["twin"]) == 0.0
    steady_noise = lead_noise(problem, f["steady"], f["base"])
    local_noise = lead_noise(problem, f["local"], f["base"])
    assert steady_noise < 0.01 * lead, (steady_noise, lead)
    assert local_noise > 0.3 * lead, (local_noise, lead)


def test_part_lead_reads_the_part_it_is_asked_for() -> None:
    """The fit-part tie-break's figures: a candidate better by the same ratio
    over the fit part only leads there, with little noise, and not at all on
    the held-out part (and the held-out lead is ``lead_noise``'s)."""
    from wheeltherm.diagnose.search import lead_noise, part_lead

    rng = np.random.default_rng(2)
    n, n_fit = 8000, 4000
    meas = np.zeros(n)
    err = rng.normal(0.0, 1.0, n)
    better = err.copy()
    better[:n_fit] *= 0.5
    problem, f = _toy({k: {"TLinerFL": v, "TDiscFL": v} for k, v in (("base", err), ("better", better))},
                      meas, n_fit)
    fit_lead, fit_noise = part_lead(problem, f["better"], f["base"], fit_part=True)
    held_lead, held_noise = part_lead(problem, f["better"], f["base"])
    assert fit_lead == pytest.approx(2 * math.log(2.0), rel=1e-9)  # two quantities, each halved
    assert fit_noise < 1e-9
    assert held_lead == 0.0 and held_noise == 0.0
    assert lead_noise(problem, f["better"], f["base"]) == held_noise


def test_an_effect_on_the_rear_is_scored_where_it_acts() -> None:
    """exhaust_heating heats the rear treads only: a candidate fit that halves
    the front's errors and leaves the rear's scores nothing where it acts (and
    is not named, ``diagnose``); one that halves the rear's scores ln 2 on
    each of its quantities.  An effect on every corner has no such score."""
    from types import SimpleNamespace

    from wheeltherm.calibrate import Channel
    from wheeltherm.core import CORNERS
    from wheeltherm.diagnose.search import AFFECTS, score_where_it_acts

    chans = [Channel(q + c, q, i, np.arange(2), np.zeros(2), np.array([True, False]), 1.0)
             for q in QUANTITIES for i, c in enumerate(CORNERS)]
    problem = SimpleNamespace(channels=chans)
    before = {ch.name: 1.0 for ch in chans}
    front = {ch.name: 0.5 if ch.corner < 2 else 1.0 for ch in chans}
    rear = {ch.name: 0.5 if ch.corner >= 2 else 1.0 for ch in chans}
    assert score_where_it_acts(problem, "exhaust_heating", before, front) == pytest.approx(0.0, abs=1e-12)
    assert score_where_it_acts(problem, "exhaust_heating", before, rear) == pytest.approx(
        len(AFFECTS["exhaust_heating"]) * math.log(2.0))
    assert score_where_it_acts(problem, "rim_to_gas", before, rear) is None


def test_signature_similarity_of_two_candidates() -> None:
    from wheeltherm.diagnose.search import signature_similarity

    n, n_fit = 2000, 1000
    t = np.linspace(0.0, 20.0, n)
    meas = np.sin(t)
    problem, f = _toy({"now": {"TLinerFL": np.zeros(n), "TDiscFL": np.zeros(n)},
                       "a": {"TLinerFL": np.sin(t), "TDiscFL": np.zeros(n)},
                       "b": {"TLinerFL": 0.5 * np.sin(t), "TDiscFL": np.zeros(n)},
                       "c": {"TLinerFL": np.zeros(n), "TDiscFL": np.cos(t)}}, meas, n_fit)
    assert signature_similarity(problem, f["now"], f["a"], f["b"]) == pytest.approx(1.0)
    assert abs(signature_similarity(problem, f["now"], f["a"], f["c"])) < 1e-9


def test_a_candidate_brings_the_effect_it_works_through() -> None:
    """hub_conduction is the hub's heat capacity in brake_conduction's path
    (MODEL.md D3): with the path removed as well, its candidate switches the
    path on and fits the path's coefficient beside its own; with the path on,
    it is fitted as before; any other candidate changes only its own switch."""
    from wheeltherm.calibrate import FitResult
    from wheeltherm.diagnose.search import _candidate_knobs, _candidate_phys

    knobs = ["brake.front.pad_mu"]
    for path_on in (False, True):
        start = load_phys(CAR, PARAMS, {"effects.brake_conduction": path_on, "effects.hub_conduction": False})
        current = FitResult({}, start, None, 0)  # type: ignore[arg-type]
        on = _candidate_phys(start, current, "hub_conduction").effects()
        assert on["hub_conduction"] and on["brake_conduction"]
        assert _candidate_knobs(knobs, current, "hub_conduction") == (
            knobs if path_on else knobs + ["brake.k_cond_scale"])
        other = _candidate_phys(start, current, "tpms_lag").effects()
        assert other["tpms_lag"] and other["brake_conduction"] == path_on and not other["hub_conduction"]
        assert _candidate_knobs(knobs, current, "tpms_lag") == knobs


def test_held_knobs_shape_the_kconv_table_with_the_moved_ones() -> None:
    """A knob held (``KnobSpace``'s ``held``) is set as if it were moved to
    that value: the k_conv table, shaped by an axle's scale and the blanking
    depth at once, comes out as from both knobs together."""
    from wheeltherm import effects as fx

    start = load_phys(CAR, PARAMS)
    held = {fx.BLANKING_DEPTH: 0.7, "brake.front.kconv_scale": 1.3, "tyre.h_in_scale": 0.5}
    space = KnobSpace(start, ["brake.rear.kconv_scale"], held)
    theta = np.array([math.log(0.6)])
    together = fx.apply(start, {**held, "brake.rear.kconv_scale": 0.6})
    got = space.phys(theta)
    for f in (*fx.KCONV_FIELDS, "tyre.h_in_w_m2k", "tyre.h_in_per_v"):
        assert np.array_equal(np.asarray(got[f]), np.asarray(together[f])), f
    assert space.all_values(theta) == pytest.approx({**held, "brake.rear.kconv_scale": 0.6})
    assert space.values(theta) == pytest.approx({"brake.rear.kconv_scale": 0.6})


def test_an_effect_on_the_rear_is_fitted_with_the_rears_knobs_alone(base: Session) -> None:
    """exhaust_heating heats the rear treads only (ACTS_ON): its candidate is
    fitted with the knobs whose compiled parameters are the rear axle's
    (``Problem.knob_axles``) and its coefficient, every other knob held where
    the calibration has it, so the front's predictions are the calibration's
    to the bit; fitted with every knob, the front moves."""
    from wheeltherm.calibrate import FitResult
    from wheeltherm.diagnose.search import _candidate_knobs, _candidate_phys, _held

    n = 30000
    session = Session(base.time[:n], {k: v[:n] for k, v in base.channels.items()})
    start = load_phys(CAR, PARAMS)
    problem = Problem(session, workers=1)
    problem.normalise_by(start)
    knobs = ["brake.front.pad_mu", "brake.rear.pad_mu", "tyre.h_in_scale", "tyre.sel_coeff"]
    reach = problem.knob_axles(start, knobs + ["tyre.exhaust_h_w_m2k"])
    assert reach == {"brake.front.pad_mu": {0}, "brake.rear.pad_mu": {1}, "tyre.h_in_scale": {-1},
                     "tyre.sel_coeff": {0, 1}, "tyre.exhaust_h_w_m2k": {1}}
    current = problem.fit(start, knobs, max_nfev=2, with_uncertainty=False)
    assert _candidate_knobs(knobs, current, "exhaust_heating", reach) == ["brake.rear.pad_mu"]
    assert _candidate_knobs(knobs, current, "road_conduction", reach) == knobs  # every corner
    phys = _candidate_phys(start, current, "exhaust_heating")
    names = ["brake.rear.pad_mu", "tyre.exhaust_h_w_m2k"]
    held = _held(current, names)
    assert held == {k: current.knobs[k] for k in ("brake.front.pad_mu", "tyre.h_in_scale", "tyre.sel_coeff")}

    def front_moved(fit: FitResult) -> bool:
        return any(not np.array_equal(fit.evaluation.pred[ch.name], current.evaluation.pred[ch.name],
                                      equal_nan=True) for ch in problem.channels if ch.corner < 2)

    rear = problem.fit(phys, names, max_nfev=2, with_uncertainty=False, held=held)
    assert rear.held == tuple(held) and {k: rear.knobs[k] for k in held} == held
    assert rear.knobs["tyre.exhaust_h_w_m2k"] > 0.0
    assert not front_moved(rear)
    screen = problem.extend(phys, current, ["brake.rear.pad_mu"], "tyre.exhaust_h_w_m2k", iterations=1,
                            fresh=True, held=held)
    assert not front_moved(screen)
    every = problem.fit(phys, knobs + ["tyre.exhaust_h_w_m2k"], init=current.knobs, max_nfev=2,
                        with_uncertainty=False)
    assert front_moved(every)


def test_an_effect_on_the_rear_becomes_the_calibration_fitted_on_the_rears_knobs(monkeypatch) -> None:
    """The named exhaust_heating (ACTS_ON) is adopted as its screen and proper
    fit on the rear's knobs (``_adopted_fit``), its coefficient's estimate its
    own and the held knobs' the calibration's; an effect on every corner, or a
    rear-only fit that does not clear the threshold, keeps the proper fit it
    was named on."""
    from types import SimpleNamespace

    from wheeltherm.calibrate import Estimate, FitResult
    from wheeltherm.diagnose import search

    def est(name: str) -> Estimate:
        return Estimate(name, 1.0, 1.0, 0.2, 5.0, 0.1, False, True, None, math.nan)

    start = load_phys(CAR, PARAMS)
    knobs = ["brake.front.pad_mu", "brake.rear.pad_mu"]
    current = FitResult({"brake.front.pad_mu": 0.4, "brake.rear.pad_mu": 0.5}, start, None, 0,  # type: ignore[arg-type]
                        {k: est(k) for k in knobs})
    named = FitResult({}, start, None, 0)  # type: ignore[arg-type]
    problem = SimpleNamespace(knob_axles=lambda phys, names: {"brake.front.pad_mu": frozenset({0}),
                                                             "brake.rear.pad_mu": frozenset({1}),
                                                             "tyre.exhaust_h_w_m2k": frozenset({1})})
    calls: list[tuple[list[str], bool, dict | None]] = []

    def run(problem_, start_, current_, knobs_, effects, workers, desc, full=False, screened=None, reach=None):
        calls.append((effects, full, reach))
        names = search._candidate_knobs(knobs_, current_, effects[0], reach) + ["tyre.exhaust_h_w_m2k"]
        fit = FitResult({**current_.knobs, "tyre.exhaust_h_w_m2k": 100.0}, start_, None, 0,  # type: ignore[arg-type]
                        {k: est(k) for k in names}, held=tuple(search._held(current_, names)))
        return [search.Candidate(effects[0], "tyre.exhaust_h_w_m2k", own_score, fit, full=full)]

    monkeypatch.setattr(search, "_run_candidates", run)
    for own_score in (1.5, 0.1):
        calls.clear()
        best = search.Candidate("exhaust_heating", "tyre.exhaust_h_w_m2k", 0.9, named, full=True)
        got = search._adopted_fit(problem, start, current, knobs, best)  # type: ignore[arg-type]
        assert [(e, f) for e, f, _ in calls] == [(["exhaust_heating"], False), (["exhaust_heating"], True)]
        assert all(r is not None for _, _, r in calls)
        if own_score >= SCORE_THRESHOLD:
            assert got.held == ("brake.front.pad_mu",)
            assert list(got.estimates or {}) == [*knobs, "tyre.exhaust_h_w_m2k"]
            assert (got.estimates or {})["brake.front.pad_mu"] is (current.estimates or {})["brake.front.pad_mu"]
        else:
            assert got is named
    calls.clear()
    best = search.Candidate("road_conduction", "tyre.road_h_w_m2k", 0.9, named, full=True)
    assert search._adopted_fit(problem, start, current, knobs, best) is named  # type: ignore[arg-type]
    assert calls == []


def test_a_coefficient_that_trades_off_with_a_calibrated_knob_is_indistinguishable() -> None:
    from wheeltherm.calibrate import Estimate, FitResult
    from wheeltherm.diagnose.search import Candidate, trades_off_with

    def cand(corr: float, score: float) -> Candidate:
        est = {"brake.k_cond_scale": Estimate("brake.k_cond_scale", 1.0, 1.0, 0.2, 5.0, 0.16, False,
                                              True, "brake.hub_scale", corr)}
        return Candidate("brake_conduction", "brake.k_cond_scale", score,
                         FitResult({}, None, None, 0, est), full=True)  # type: ignore[arg-type]

    hub = ["brake.hub_scale"]
    assert trades_off_with(cand(-0.95, -0.32), hub, 0.30) == ("brake.hub_scale", -0.95)
    assert trades_off_with(cand(-0.95, 0.9), hub, 0.30) is None  # it explains something after all
    assert trades_off_with(cand(-0.80, -0.32), hub, 0.30) is None  # the data tell them apart
    assert trades_off_with(cand(-0.95, -0.32), ["tyre.h_in_scale"], 0.30) is None  # not calibrated


def test_a_screen_left_above_the_calibration_steps_on_from_a_fresh_jacobian() -> None:
    """A candidate's screen that ends with a fit-part cost above the
    calibration's (road_conduction removed, seed 8: e^0.78 above, held-out
    -1.4; its proper fit +0.54) takes CANDIDATE_STEPS more Gauss-Newton steps
    from a Jacobian taken afresh where it ended, and is ranked from there (its
    proper fit still goes on from the screen's own end); a
    screen below the calibration's cost is ranked as it ended, and so is one of
    an effect whose term stays as its coefficient goes to zero (NOT_NESTED)."""
    from types import SimpleNamespace

    from wheeltherm.calibrate import Evaluation, FitResult
    from wheeltherm.diagnose import search
    from wheeltherm.effects import coefficient_of as fx_coef

    start = load_phys(CAR, PARAMS, {"effects.road_conduction": False})

    def fit(cost: float, knobs: dict[str, float]) -> FitResult:
        return FitResult(knobs, start, Evaluation({}, {}, {"TLinerFL": cost}, cost), 0)

    current = fit(1.0, {"tyre.h_out_scale": 1.0})
    for effect, first, steps_on in (("road_conduction", 2.0, True), ("road_conduction", 0.5, False),
                                    ("sidewall_heating", 2.0, False)):  # NOT_NESTED: the walls stay
        calls: list[tuple[dict[str, float], bool, int]] = []

        def extend(phys, at, knobs, new, iterations, fresh, with_uncertainty, held=None, first=first):
            calls.append((dict(at.knobs), fresh, iterations))
            return fit(first if len(calls) <= 2 else 0.8, {**at.knobs, new: 100.0 * len(calls)})

        problem = SimpleNamespace(extend=extend, channels=[SimpleNamespace(name="TLinerFL", quantity="TLiner",
                                                                           scale=1.0)])
        search._WORK.update(problem=problem, start=start, current=current, knobs=["tyre.h_out_scale"])
        try:
            cand = search._try_candidate(effect)
        finally:
            search._WORK.clear()
        assert len(calls) == (3 if steps_on else 2)  # the screen's two starts, then on if above
        if steps_on:
            # on from the better start's end (both ended at 2.0: the first), a fresh Jacobian
            assert calls[2] == ({"tyre.h_out_scale": 1.0, fx_coef(effect): 100.0}, True,
                                search.CANDIDATE_STEPS)
            assert cand.screen_fit == pytest.approx(math.log(1.0 / 0.8))
            # ranked from there, but its proper fit goes on from the screen's own end
            assert cand.fit.knobs[fx_coef(effect)] == 300.0
            assert cand.fit_start is not None and cand.fit_start.knobs[fx_coef(effect)] == 100.0
        else:
            assert cand.screen_fit == pytest.approx(math.log(1.0 / first))
