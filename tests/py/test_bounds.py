"""Accuracy bounds that a model doing nothing fails.

The firmware binary (stdio back end) replays the first five minutes of the
bundled session from a cold start; its gas temperature, pressure, liner and
disc predictions are compared with the measurements.  Each bound is about 3x
the error measured on this stretch, and each is checked against a model that
does nothing: the prediction held at its first value must break it.  (The
20-second bound of test_replay.py, 5 K on the gas, is met by such a model:
the measured gas moves 1.2 to 2.3 K there.)
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wheeltherm import replay
from wheeltherm.logio import DecodeStats, load_dbc
from wheeltherm.session import CORNERS, Session, read_session, write_session

ROOT = Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "data" / "sample_session.csv"
SECONDS = 300.0
WARMUP_S = 2.0

# prediction, measurement, bound (CSV units).  Measured worst corner on this
# stretch: gas 1.9 K, pressure 0.017 bar, liner 4.0 K, disc 114 K; a stuck
# prediction misses by 18 K, 0.16 bar, 19 K and 520 K.
BOUNDS = {
    "TGasPred": ("TTyreGas", 5.7),
    "pTyrePred": ("pTyre", 0.052),
    "TLinerPred": ("TLiner", 12.0),
    "TDiscPred": ("TDisc", 340.0),
}


@pytest.fixture(scope="module")
def replayed(tmp_path_factory: pytest.TempPathFactory) -> tuple[Session, Session]:
    sample = read_session(SAMPLE)
    m = sample.time < sample.time[0] + SECONDS
    measured = Session(sample.time[m] - sample.time[m][0], {k: v[m] for k, v in sample.channels.items()})
    csv = tmp_path_factory.mktemp("bounds") / "first5min.csv"
    write_session(csv, measured)
    dbc = load_dbc()
    src = replay.load_source(csv, dbc)
    run = replay.run_stdio(src, every=10)  # every 10th tick's frames: 10 Hz is plenty for a bound
    assert run.stopped is None
    return replay.predictions(src, run, dbc, DecodeStats()), measured


def errors(pred: Session, measured: Session, name: str, meas_name: str, corner: str) -> tuple[float, float]:
    """Largest |prediction - measurement| after the warm-up, and the same for
    the prediction held at its first value."""
    p = pred[f"{name}{corner}"]
    ok = ~np.isnan(p) & (pred.time > WARMUP_S)
    assert ok.sum() > 0.9 * SECONDS * 10, (name, corner)
    meas = np.interp(pred.time[ok], measured.time, measured[f"{meas_name}{corner}"])
    first = p[~np.isnan(p)][0]
    return float(np.max(np.abs(p[ok] - meas))), float(np.max(np.abs(first - meas)))


@pytest.mark.parametrize("name", list(BOUNDS))
def test_prediction_within_bound_a_stuck_model_breaks(replayed: tuple[Session, Session], name: str) -> None:
    pred, measured = replayed
    meas_name, bound = BOUNDS[name]
    for corner in CORNERS:
        err, stuck = errors(pred, measured, name, meas_name, corner)
        assert err < bound, (corner, err, bound)
        assert stuck > bound, f"{name}{corner}: a model stuck at its start scores {stuck:.3g}, inside {bound}"
        # and the model does clearly better than standing still
        assert err < 0.35 * stuck, (corner, err, stuck)
