"""diagnose's fast path against the plain one (issue 10 item 2: results do not
change).

Fast: the core returns only the sample grid's ticks (``wt_hl_run_every``) with
the app's output frames off (``wt_hl_run_quiet``: no packing, no CRC), and
runs the model alone on the app's inputs recorded once per session
(``wt_hl_run_recorded``: tests of their own, the same doubles), the
Jacobian's columns run on two threads, BLAS on one, runs are cached, the
residuals are gathered from a run at once, each candidate fits in its own
process.  Plain: every tick returned and indexed in Python, frames packed and
sent, one evaluation at a time in the calling thread, as before (the
residuals channel by channel: test of its own, the same doubles).  On a
session of the independent truth with brake_radiation removed from the model
both must calibrate the same knobs to the same values, score every candidate
the same and name the same effects.  Stated tolerance: 1e-9 relative (the same
runs in another order; only BLAS's rounding may differ).

The firmware check builds once when the new parameters compile to the
starting table, and again when they do not, then compiling only the table;
the input frames' stdin text is formatted once for both replays.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from threadpoolctl import threadpool_info

from wheeltherm.calibrate import Problem
from wheeltherm.core import Model
from wheeltherm.diagnose import diagnose
from wheeltherm.backends import input_chunks
from wheeltherm.codec import Frames
from wheeltherm.diagnose.firmware import ECU, ECU_OBJECTS, TABLE, TABLE_OBJECT, StdinText, build_firmware
from wheeltherm.logio import load_dbc
from wheeltherm.replay import Source
from wheeltherm.parallel import Evaluations, single_threaded_blas
from wheeltherm.params import load_phys
from wheeltherm.session import Session
from gen_module import gen_session as _load_generator
from test_app_properties import random_session
from wheeltherm.inputs import raw_input_matrix

ROOT = Path(__file__).resolve().parents[2]
CAR = ROOT / "data" / "car.toml"
PARAMS = ROOT / "data" / "params.toml"
TRUTH = ROOT / "data" / "truth_params.toml"
REL = 1e-9


@pytest.fixture(scope="module")
def session() -> Session:
    # one run at 100 % and one at 0 % blanking: about 8 minutes
    return _load_generator().generate(None, 5, [100.0, 0.0], [], CAR, TRUTH)[0]


@pytest.fixture(scope="module")
def start():
    return load_phys(CAR, PARAMS, {"effects.brake_radiation": False})


def test_sampled_run_is_every_tick_run_at_the_grid(session: Session, start) -> None:
    problem = Problem(session, sampled_runs=False)
    model = Model(start, "ref")
    n = 12345  # not a multiple of the grid
    full = model.run_raw(problem.raw[:n])
    for every in (7, 50):
        sampled = model.run_raw(problem.raw[:n], every)
        assert sampled.shape == (-(-n // every),) + full.shape[1:]
        assert np.array_equal(sampled, full[::every])


@pytest.mark.parametrize("kind", ["ref", "fix"])
@pytest.mark.parametrize("wild", [False, True])
def test_quiet_run_is_the_plain_run(kind: str, wild: bool) -> None:
    """Frames off changes no output column of any tick, in either build: on a
    car that drives and on inputs anywhere in their ranges (implausible wheel
    speeds, lost and "not available" inputs, states held at their bounds)."""
    phys = load_phys(CAR, PARAMS)
    model = Model(phys, kind)
    raw = raw_input_matrix(random_session(11, 3.0, wild=wild), model.lib.in_names)
    plain = model.run_raw(raw)
    col = {name: i for i, name in enumerate(model.lib.out_names)}
    if wild:  # the app's paths the frames could touch were taken
        assert plain[-1, 0, col["not_available"]] > 0
        assert plain[:, 0, col["implausible"]].any() and plain[:, 0, col["bounded"]].any()
    for every in (1, 7):
        quiet = model.run_raw(raw, every, frames=False)
        assert quiet.shape == plain[::every].shape
        assert np.array_equal(quiet, plain[::every], equal_nan=True)


def test_residuals_gathered_at_once_are_the_per_channel_ones(session: Session, start) -> None:
    """The same doubles, before and after normalise_by changes the scales, with
    the NaN of corners not started yet (the first ticks) set to 0."""
    problem = Problem(session)
    for normalise in (False, True):
        if normalise:
            problem.normalise_by(start)
        out = problem.run(start, problem.n_fit)
        fast, plain = problem.residuals(out), problem.residuals_by_channel(out)
        assert fast.dtype == plain.dtype and np.array_equal(fast, plain)
        assert np.array_equal(problem.residuals(None), problem.residuals_by_channel(None))
    col = problem.col["started"]
    late = out.copy()
    late[:40, :, col] = 0.0  # corners not started for the first 20 s
    assert np.array_equal(problem.residuals(late), problem.residuals_by_channel(late))
    assert (problem.residuals(late) == 0.0).sum() > (problem.residuals(out) == 0.0).sum()


def test_runs_cached_and_keyed_by_the_parameters(session: Session, start) -> None:
    problem = Problem(session)
    a = problem.run(start, problem.n_fit)
    assert problem.run(start.copy(), problem.n_fit) is a
    other = start.copy()
    other["brake.front.pad_mu"] = float(start["brake.front.pad_mu"]) * 1.1
    b = problem.run(other, problem.n_fit)
    assert b is not a and not np.array_equal(a, b)
    whole = problem.run(start)
    assert whole is not a and whole.shape[0] > a.shape[0]


def test_evaluations_in_order_and_blas_held_to_one_thread() -> None:
    with Evaluations(2) as ev:
        assert ev.map(lambda x: x * x, range(20)) == [x * x for x in range(20)]
    with single_threaded_blas():
        blas = [i for i in threadpool_info() if i["user_api"] == "blas"]
        assert blas and all(i["num_threads"] == 1 for i in blas)


def test_fast_diagnosis_is_the_plain_one(session: Session, start) -> None:
    plain = Problem(session, sampled_runs=False, quiet_runs=False, workers=1)
    fast = Problem(session, workers=2)
    d_plain = diagnose(plain, start, workers=1)
    d_fast = diagnose(fast, start, workers=2)
    assert d_fast.named == d_plain.named
    assert d_fast.baseline.nfev == d_plain.baseline.nfev
    for a, b in ((d_fast.baseline, d_plain.baseline), (d_fast.final, d_plain.final)):
        assert a.knobs.keys() == b.knobs.keys()
        for k in a.knobs:
            assert a.knobs[k] == pytest.approx(b.knobs[k], rel=REL), k
        for ch, v in b.evaluation.rmse_test.items():
            assert a.evaluation.rmse_test[ch] == pytest.approx(v, rel=REL, abs=1e-12), ch
        assert a.undetermined == b.undetermined
    assert len(d_fast.rounds) == len(d_plain.rounds) >= 1
    for rf, rp in zip(d_fast.rounds, d_plain.rounds):
        assert [e for e, _ in rf] == [e for e, _ in rp]
        for (_, sf), (_, sp) in zip(rf, rp):
            assert sf == pytest.approx(sp, rel=1e-6, abs=1e-9)


def test_firmware_built_once_when_the_parameters_compile_the_same(tmp_path: Path) -> None:
    same = tmp_path / "same.toml"
    same.write_text(PARAMS.read_text() + "\n# the same parameters, another file\n")
    first = build_firmware(tmp_path / "before", CAR, PARAMS)
    assert first == tmp_path / "before" / ECU and first.is_file()
    assert build_firmware(tmp_path / "again", CAR, same, same_as=tmp_path / "before") == first
    assert not (tmp_path / "again" / ECU).exists()
    changed = tmp_path / "changed.toml"
    text = PARAMS.read_text()
    assert "[brake.front]" in text
    changed.write_text(text.replace("[brake.front]", "[brake.front]\npad_mu = 0.55", 1))
    second = build_firmware(tmp_path / "after", CAR, changed, same_as=tmp_path / "before")
    assert second == tmp_path / "after" / ECU and second.is_file()
    assert (tmp_path / "after" / TABLE).read_bytes() != (tmp_path / "before" / TABLE).read_bytes()
    # only the table compiled again: every other object is the first build's, untouched
    objects = sorted(p.relative_to(tmp_path / "before") for p in (tmp_path / "before" / ECU_OBJECTS).rglob("*.o"))
    assert len(objects) > 5 and Path(ECU_OBJECTS, "gen", TABLE_OBJECT) in objects
    for rel in objects:
        a, b = tmp_path / "before" / rel, tmp_path / "after" / rel
        if rel.name == TABLE_OBJECT:
            assert a.read_bytes() != b.read_bytes()
        else:
            assert b.stat().st_mtime_ns == a.stat().st_mtime_ns and b.read_bytes() == a.read_bytes(), rel


def test_stdin_text_formatted_once_and_the_same(session: Session) -> None:
    src = Source.from_session(session, Path("s.csv"), load_dbc())
    frames = Frames.from_messages(src.inputs)
    text = StdinText()
    first = list(text(frames))
    assert b"".join(t for t, _ in first) == b"".join(t for t, _ in input_chunks(frames))
    assert sum(n for _, n in first) == len(src.inputs)
    again = list(text(frames))
    assert all(a is b for (a, _), (b, _) in zip(first, again)) and len(again) == len(first)


def test_fit_part_run_taken_from_the_whole_run(session: Session, start) -> None:
    cached = Problem(session)
    whole = cached.run(start)
    part = cached.run(start, cached.n_fit)
    assert np.shares_memory(part, whole)
    fresh = Problem(session).run(start, cached.n_fit)
    assert np.array_equal(part, fresh)


PREDICTION_COLUMNS = ("t_liner_k", "p_gauge_kpa", "t_gas_k", "t_disc_k", "t_rim_k", "t_bulk_k", "t_surf_k",
                      "started")


@pytest.mark.parametrize("kind", ["ref", "fix"])
@pytest.mark.parametrize("wild", [False, True])
def test_recorded_run_is_the_quiet_run(kind: str, wild: bool) -> None:
    """The model alone on the app's recorded inputs (``wt_hl_run_recorded``)
    gives every prediction column and ``started`` of the app's run bit for
    bit, in either build, for parameter sets other than the one recorded
    with (knobs moved, effects switched): on a car that drives and on wild
    inputs (implausible wheel speeds, dropouts, the speed estimator
    restarting, states held at their bounds)."""
    recorded_with = load_phys(CAR, PARAMS)
    model = Model(recorded_with, kind)
    raw = raw_input_matrix(random_session(11, 3.0, wild=wild), model.lib.in_names)
    recording = model.lib.record(model.params, raw)
    other = load_phys(CAR, PARAMS, {"effects.road_conduction": False, "effects.exhaust_heating": True})
    other["brake.front.pad_mu"] = float(other["brake.front.pad_mu"]) * 1.3
    other["tyre.h_in_w_m2k"] = float(other["tyre.h_in_w_m2k"]) * 0.7
    col = [model.lib.out_names.index(name) for name in PREDICTION_COLUMNS]
    for phys in (recorded_with, other):
        m = Model(phys, kind)
        plain = m.run_raw(raw, 1, frames=False)
        if wild and phys is recorded_with:  # the app's paths were taken
            names = m.lib.out_names
            assert plain[:, 0, names.index("implausible")].any() and plain[:, 0, names.index("bounded")].any()
        for every, upto in ((1, None), (7, None), (50, 9001)):
            fast = m.lib.run_recorded(m.params, recording, every, upto)
            want = plain[:upto:every]
            assert fast is not None and fast.shape == want.shape
            assert np.array_equal(fast[:, :, col], want[:, :, col], equal_nan=True), (every, upto)


def test_recording_refused_when_the_app_would_differ(session: Session, start) -> None:
    """A parameter set that changes what the app hands the model (the tyre
    radius of the wheel-speed plausibility check) is run through the app:
    ``run_recorded`` refuses it, ``Problem.run`` falls back, with the same
    outputs as a problem that never records."""
    problem = Problem(session)
    base = problem.run(start, problem.n_fit)
    other = start.copy()
    other["vehicle.tyre_radius_m"] = float(start["vehicle.tyre_radius_m"]) * 1.05
    model = Model(other, "ref")
    assert model.lib.run_recorded(model.params, problem._recording, problem.every) is None
    fell_back = problem.run(other, problem.n_fit)
    plain = Problem(session, recorded_runs=False).run(other, problem.n_fit)
    assert np.array_equal(fell_back, plain) and not np.array_equal(fell_back, base)


def test_app_params_cover_every_parameter_the_app_reads() -> None:
    """``WT_HL_APP_PARAMS`` (wt_hostlib.h): every field of wt_params_t that
    firmware/app reads, so that a recording is never used for a parameter set
    that would have changed the app's inputs to the model."""
    import re

    fields = set(re.findall(r"^\s*X\((\w+),\s*WT_KIND", (ROOT / "firmware/core/wt_params.h").read_text(), re.M))
    assert len(fields) > 20
    app_src = "".join((ROOT / "firmware/app" / f).read_text() for f in ("wt_app.c", "wt_inputs.c"))
    read = {f for f in fields if re.search(rf"->\s*{f}\b", app_src)}
    header = (ROOT / "firmware/ports/hostlib/wt_hostlib.h").read_text()
    listed = set(re.findall(r"X\((\w+)\)", re.search(r"#define WT_HL_APP_PARAMS\(X\)(.*)", header).group(1)))
    assert read and read <= listed, read - listed


def test_fit_leaves_its_last_jacobian_the_same_doubles(session: Session, start) -> None:
    """A fit that stops at max_nfev takes the Jacobian at its solution only when
    it is used (``PendingJacobian``), also back from a worker process (pickled,
    then ``Problem.adopt``): the same doubles as least_squares' own '2-point'
    Jacobian and the same estimates, and the same steps to the same solution."""
    import pickle

    from scipy.optimize import least_squares

    from wheeltherm import effects as fx
    from wheeltherm.calibrate import DIFF_STEP, effective_fraction, estimates
    from wheeltherm.diagnose.search import fit_blanking_levels

    problem = Problem(session, workers=2)
    problem.normalise_by(start)
    knobs = fx.calibration_knobs(start, fit_blanking_levels(problem))
    fit = problem.fit(start, knobs, max_nfev=3)
    assert fit.pending is not None and fit.nfev == 3

    space = fx.KnobSpace(start, knobs)
    with single_threaded_blas(), Evaluations(2) as ev:
        plain = least_squares(lambda th: problem.residuals(problem.run(space.phys(th), problem.n_fit)),
                              space.theta({}), bounds=(space.lo - 1e-12, space.hi + 1e-12), method="trf",
                              diff_step=DIFF_STEP, x_scale=1.0, ftol=1e-4, xtol=1e-4, max_nfev=3, workers=ev.map)
    assert fit.knobs == space.values(plain.x)
    assert np.array_equal(fit.residuals, plain.fun)
    est = estimates(space, plain.x, plain.jac, plain.fun, effective_fraction(problem, plain.fun))

    back = pickle.loads(pickle.dumps(fit))  # as from a worker: without its problem
    with pytest.raises(RuntimeError):
        back.jac
    other = Problem(session, workers=1)
    other.normalise_by(start)
    for f in (fit, other.adopt(back)):
        assert np.array_equal(f.jac, plain.jac)
        assert repr(f.estimates) == repr(est)  # (NaN correlations compare unequal)
        assert f.undetermined == [e.name for e in est.values() if not e.determined]


def _axle_knobs(phys) -> dict[str, int]:
    """The calibration's knobs and the candidates' coefficients whose change
    compiles into one axle's part of the per-axle fields only, with that axle."""
    from wheeltherm import effects as fx
    from wheeltherm.effects import KnobSpace

    lib = Model(phys, "ref").lib
    axles = lib.param_axles()
    centre = np.frombuffer(bytes(Model(phys, "ref").compiled), dtype=np.uint64)
    names = fx.calibration_knobs(phys, {0.0, 50.0, 100.0}) + [
        c for e in fx.effect_names() if (c := fx.coefficient_of(e))]
    found = {}
    for name in dict.fromkeys(names):
        space = KnobSpace(phys, [name])
        moved = np.frombuffer(bytes(Model(space.phys(space.theta({}) + 0.05), "ref").compiled), dtype=np.uint64)
        changed = np.unique(axles[moved != centre])
        if changed.size == 1 and changed[0] >= 0:
            found[name] = int(changed[0])
    return found


@pytest.mark.parametrize("every_effect", [False, True])
def test_one_axles_column_is_the_whole_run(session: Session, start, every_effect: bool) -> None:
    """A Jacobian column of a knob that only one axle's parameters take
    (``Problem._axle_base``) runs that axle's corners alone
    (``wt_hl_run_recorded_corners``) and takes the other axle's from the
    centre's run: every output column the same doubles as the run of all four
    corners, with the default effects and with every effect on (the disc's
    layers, hub, pads, ribs, well air and sidewalls too)."""
    from wheeltherm import effects as fx
    from wheeltherm.effects import KnobSpace

    phys = start.copy()
    if every_effect:
        for e in fx.effect_names():
            phys[f"effects.{e}"] = True
    knobs = _axle_knobs(phys)
    # the disc's mass, the pads' mu and the ducts' k_conv of either axle at least
    acting = {"brake.front.pad_mu": 0, "brake.rear.pad_mu": 1,
              "brake.front.disc_mass_kg": 0, "brake.rear.kconv_scale": 1}
    assert acting.items() <= knobs.items()
    problem = Problem(session)
    centre = problem.run(phys, problem.n_fit)
    for name, axle in knobs.items():
        space = KnobSpace(phys, [name])
        for step in (0.3, -0.3):
            moved = space.phys(space.theta({}) + step)
            model = Model(moved, "ref")
            key = (bytes(model.compiled), problem.n_fit)
            with problem._runs_lock:
                base = problem._axle_base(key)
            assert base is not None and base[0] == axle  # the centre, or a column before on this axle
            fast = problem.run(moved, problem.n_fit)
            whole = model.lib.run_recorded(model.params, problem._recording, problem.every, problem.n_fit)
            assert fast.tobytes() == whole.tobytes(), (name, step)
            other = [c for c in range(4) if c // 2 != axle]
            if name in acting:  # (an effect's coefficient with the effect off moves nothing)
                assert not np.array_equal(fast[:, [2 * axle, 2 * axle + 1]], centre[:, [2 * axle, 2 * axle + 1]])
            assert np.array_equal(fast[:, other], centre[:, other])


def test_run_of_some_corners_is_the_run_of_all(session: Session, start) -> None:
    """``wt_hl_run_recorded_corners``: every mask's corners the same doubles
    as the run of all four, the others as a corner that never started; all
    four is ``wt_hl_run_recorded``; a bit above the corners is refused."""
    problem = Problem(session)
    problem.run(start, problem.n_fit)
    model = Model(start, "ref")
    rec = problem._recording
    whole = model.lib.run_recorded(model.params, rec, 7, 20000)
    assert whole[:, :, problem.col["started"]].max() > 0
    for mask in (0b0001, 0b0011, 0b1100, 0b1010, 0b1111, 0):
        part = model.lib.run_recorded(model.params, rec, 7, 20000, mask)
        for c in range(4):
            if (mask >> c) & 1:
                assert part[:, c].tobytes() == whole[:, c].tobytes(), (mask, c)
            else:
                assert not part[:, c].any(), (mask, c)
    with pytest.raises(RuntimeError):
        model.lib.run_recorded(model.params, rec, 7, 20000, 0b10000)


def test_report_residuals_from_the_quiet_run_are_the_framed_runs(session: Session, start,
                                                                  monkeypatch: pytest.MonkeyPatch) -> None:
    """``localise.residuals_of`` runs the app with its output frames off: every
    residual, the phases and the speed are those of the run that sends them."""
    from wheeltherm.diagnose.localise import residuals_of

    quiet = residuals_of(session, start)
    plain_run = Model.run_raw
    monkeypatch.setattr(Model, "run_raw", lambda self, raw, every=1, frames=True: plain_run(self, raw, every, True))
    framed = residuals_of(session, start)
    assert list(quiet.err) == list(framed.err) and quiet.err
    for name in quiet.err:
        assert np.array_equal(quiet.err[name], framed.err[name], equal_nan=True), name
    assert np.array_equal(quiet.phase, framed.phase)
    assert np.array_equal(quiet.speed_ms, framed.speed_ms, equal_nan=True)
