"""calibrate.bounded_lstsq (the screens' bounded Gauss-Newton step on the QR
of the Jacobian) against scipy's lsq_linear on the whole problem, which it
replaces: the same bounded minimum, with bounds active and not."""

import numpy as np
import pytest
from scipy.optimize import lsq_linear

from wheeltherm.calibrate import bounded_lstsq


def _problem(seed: int, m: int, p: int, cond: float):
    rng = np.random.default_rng(seed)
    u, _ = np.linalg.qr(rng.normal(size=(m, p)))
    v, _ = np.linalg.qr(rng.normal(size=(p, p)))
    a = (u * np.geomspace(1.0, 1.0 / cond, p)) @ v.T * 10.0
    b = rng.normal(size=m) * 0.05 + a @ rng.normal(size=p)
    return a, b


@pytest.mark.parametrize("seed", range(6))
@pytest.mark.parametrize("half_width", [0.05, 1.0, 100.0])  # most bounds active .. none
def test_same_bounded_minimum_as_lsq_linear(seed: int, half_width: float) -> None:
    a, b = _problem(seed, 2000, 17, 1e4)
    rng = np.random.default_rng(100 + seed)
    lo = -half_width * rng.uniform(0.0, 1.0, 17)
    hi = half_width * rng.uniform(0.0, 1.0, 17)
    lo[0] = 0.0  # a knob at its bound: one side closed, as extend passes it
    ref = lsq_linear(a, b, bounds=(lo, hi))
    x = bounded_lstsq(a, b, lo, hi)
    assert np.all(x >= lo) and np.all(x <= hi)
    cost_ref, cost = np.sum((a @ ref.x - b) ** 2), np.sum((a @ x - b) ** 2)
    assert cost == pytest.approx(cost_ref, rel=1e-9)
    np.testing.assert_allclose(x, ref.x, rtol=1e-6, atol=1e-6 * np.max(np.abs(ref.x)))


def test_rank_deficient_column_and_short_problem() -> None:
    a, b = _problem(7, 3000, 6, 10.0)
    a[:, 3] = 0.0  # a knob that moves nothing (a zero column of the Jacobian)
    lo, hi = np.full(6, -1.0), np.full(6, 1.0)
    ref = lsq_linear(a, b, bounds=(lo, hi))
    x = bounded_lstsq(a, b, lo, hi)
    assert np.sum((a @ x - b) ** 2) == pytest.approx(np.sum((a @ ref.x - b) ** 2), rel=1e-9)
    short_a, short_b = a[:5], b[:5]  # not taller than the knobs: lsq_linear itself
    np.testing.assert_array_equal(bounded_lstsq(short_a, short_b, lo, hi),
                                  lsq_linear(short_a, short_b, bounds=(lo, hi)).x)
