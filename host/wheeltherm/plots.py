"""PNG plots of predicted vs measured, one file per corner.

Figures are drawn on matplotlib's Agg canvas directly, so the library never
touches pyplot's global state or needs a display. A series longer than the
plot is wide in pixels is drawn through its envelope (the lowest and the
highest point of each pixel column, in time order): the picture is the same,
drawing a 16-minute session at 100 Hz takes a fraction of the time.
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .forked import ForkedCall
from .metrics import PAIRS
from .session import CHANNELS, CORNERS, Session, write_atomic

log = logging.getLogger(__name__)


ENVELOPE_BUCKETS = 2000  # per series; more than the 1100 pixel columns of a panel


def envelope(t: np.ndarray, y: np.ndarray, buckets: int = ENVELOPE_BUCKETS) -> tuple[np.ndarray, np.ndarray]:
    """The finite points of (t, y), thinned to the min and max of each of ``buckets`` runs."""
    finite = np.isfinite(y)
    t, y = t[finite], y[finite]
    n = y.size
    if n <= 4 * buckets:
        return t, y
    k = -(-n // buckets)
    pad = np.full(buckets * k, np.nan)
    pad[:n] = y
    rows = pad.reshape(buckets, k)
    rows = rows[~np.all(np.isnan(rows), axis=1)]
    base = np.arange(rows.shape[0]) * k
    lo = base + np.nanargmin(rows, axis=1)
    hi = base + np.nanargmax(rows, axis=1)
    idx = np.unique(np.concatenate([lo, hi, [0, n - 1]]))
    return t[idx], y[idx]


def envelope_with_gaps(t: np.ndarray, y: np.ndarray, buckets: int = ENVELOPE_BUCKETS
                       ) -> tuple[np.ndarray, np.ndarray]:
    """(t, y) thinned like :func:`envelope`, but a run without a finite value
    stays a NaN, so the line breaks where the data do (a gap narrower than a
    run, below a pixel column, closes)."""
    n = y.size
    if n <= 4 * buckets:
        return t, y
    k = -(-n // buckets)
    rows_n = -(-n // k)
    pad = np.full(rows_n * k, np.nan)
    pad[:n] = y
    rows = pad.reshape(rows_n, k)
    empty = np.all(np.isnan(rows), axis=1)
    safe = np.where(empty[:, None], 0.0, rows)
    base = np.arange(rows_n) * k
    lo = base + np.nanargmin(safe, axis=1)
    hi = base + np.nanargmax(safe, axis=1)
    idx = np.unique(np.concatenate([lo[~empty], hi[~empty], base[empty], [0, n - 1]]))
    return t[idx], y[idx]


def true_runs(time: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """(start, width) of every run of ``mask``, first to last instant of the run
    (what ``fill_between(..., where=mask)`` shades)."""
    on = np.concatenate([[False], np.asarray(mask, dtype=bool), [False]])
    edges = np.flatnonzero(np.diff(on.astype(np.int8)))
    return [(float(time[a]), float(time[b - 1] - time[a])) for a, b in zip(edges[::2], edges[1::2])]


def import_matplotlib() -> None:
    """What drawing needs, imported ahead (by a forked child waiting for its data)."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401


def braking_spans(
    time: np.ndarray, brake_bar: np.ndarray, threshold_bar: float
) -> list[tuple[float, float]]:
    """(start, end) of every stretch where the brake pressure is above the threshold."""
    on = np.concatenate([[False], np.nan_to_num(brake_bar) > threshold_bar, [False]])
    edges = np.flatnonzero(np.diff(on.astype(np.int8)))
    return [(float(time[a]), float(time[b - 1])) for a, b in zip(edges[::2], edges[1::2])]


def plot_corner(
    pred: Session,
    meas: Session,
    corner: str,
    path: str | Path,
    *,
    brake_threshold_bar: float = 2.0,
    overwrite: bool = False,
) -> Path:
    """One panel per channel pair with data; braking zones of this corner's axle shaded."""
    # Imported here: a replay draws in a forked child, and the parent need not carry matplotlib.
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    out = Path(path)
    panels = [
        (m + corner, p + corner) for m, p in PAIRS if p + corner in pred or m + corner in meas
    ]
    fig = Figure(figsize=(11, 2.4 * max(len(panels), 1) + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(max(len(panels), 1), 1, sharex=True, squeeze=False)[:, 0]
    brake_name = "pBrakeF" if corner.startswith("F") else "pBrakeR"
    src = meas if brake_name in meas else pred
    spans = (
        braking_spans(src.time, src[brake_name], brake_threshold_bar) if brake_name in src else []
    )
    for ax, (m_name, p_name) in zip(axes, panels):
        if spans:
            # one collection for all the zones, full height whatever the y range
            ax.broken_barh([(a, b - a) for a, b in spans], (0, 1), transform=ax.get_xaxis_transform(),
                           color="tab:red", alpha=0.12, lw=0)
        if m_name in meas and meas.has_values(m_name):
            ax.plot(*envelope(meas.time, meas[m_name]), ".", ms=2, color="black",
                    label=f"{m_name} (measured)")
        if p_name in pred:
            ax.plot(*envelope(pred.time, pred[p_name]), lw=1.2, color="tab:blue",
                    label=f"{p_name} (predicted)")
        unit = CHANNELS[m_name].unit.replace("degC", "°C")
        ax.set_ylabel(f"[{unit}]")
        ax.legend(loc="upper left", fontsize=8)
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle(
        f"{corner}: predicted vs measured (shaded: {brake_name} > {brake_threshold_bar:g} bar)"
    )
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    write_atomic(out, buf.getvalue(), overwrite)
    log.info("wrote %s", out)
    return out


def plot_corners(
    pred: Session,
    meas: Session,
    out_dir: str | Path,
    stem: str = "corner",
    *,
    brake_threshold_bar: float = 2.0,
    overwrite: bool = False,
    workers: int = 1,
) -> list[Path]:
    """``<stem>_FL.png`` ... ``<stem>_RR.png`` in out_dir.

    With ``workers`` > 1 (and fork), a forked copy of this process draws
    every other corner meanwhile: drawing is Python and holds the GIL, and
    the copy shares the sessions and the imported matplotlib with this one."""
    d = Path(out_dir)
    paths = {c: d / f"{stem}_{c}.png" for c in CORNERS}

    def draw(corners: tuple[str, ...]) -> None:
        for c in corners:
            plot_corner(pred, meas, c, paths[c], brake_threshold_bar=brake_threshold_bar, overwrite=overwrite)

    if workers > 1 and hasattr(os, "fork"):
        _draw_beside(draw, CORNERS[1::2], CORNERS[0::2])
    else:
        draw(CORNERS)
    return [paths[c] for c in CORNERS]


def _draw_beside(draw: Callable[[tuple[str, ...]], None], theirs: tuple[str, ...],
                 mine: tuple[str, ...]) -> None:
    """draw(theirs) in a forked child while draw(mine) runs here; an error of
    the child's is raised here, after both are done (this one's own first)."""
    child = ForkedCall(draw, theirs)
    try:
        draw(mine)
    except BaseException:
        with contextlib.suppress(Exception):
            child.result()  # reaped; this process's own error is the one raised
        raise
    child.result()
