"""Accuracy bounds that a model doing nothing fails.

The firmware binary (stdio back end) replays the first five minutes of the
bundled session from a cold start; its gas temperature, pressure, liner and
disc predictions are compared with the measurements.  Each bound is 1.5-3x
the error measured on this stretch (see BOUNDS), and each is checked against a model that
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
# stretch, the default (uncalibrated) model against the independent truth of
# tools/truth: gas 7.4 K, pressure 0.059 bar, liner 15.7 K, disc 66 K; a stuck
# prediction misses by 23.7 K, 0.197 bar, 32.9 K and 326 K.  The bounds sit
# about 1.5x above the measured error (3x for the disc), so that they stay
# below what the stuck prediction misses by: 3x would not separate the two on
# the gas, pressure and liner of a model that runs cold before calibration.
BOUNDS = {
    "TGasPred": ("TTyreGas", 11.0),
    "pTyrePred": ("pTyre", 0.09),
    "TLinerPred": ("TLiner", 23.0),
    "TDiscPred": ("TDisc", 200.0),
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
        # and the model does clearly better than standing still (worst
        # measured: the liner, 0.48 of the stuck prediction's miss)
        assert err < 0.6 * stuck, (corner, err, stuck)
