"""diagnose, outputs: the Markdown report with its plots, the JSON, the new
parameter TOML."""

from __future__ import annotations

import argparse
import io
import math
import multiprocessing
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .. import effects as fx
from ..calibrate import Problem
from ..core import CORNERS
from ..metrics import PHASES
from ..parallel import default_workers, frozen_heap
from ..params import Phys, schema
from ..plots import envelope_with_gaps, true_runs
from ..session import Session, write_atomic
from .localise import (UNEXPLAINED_FACTOR, Residuals, Unexplained, localise, noise_by_quantity,
                       residuals_of, unexplained, worst_windows)
from .search import SCORE_MARGIN, SCORE_THRESHOLD, Diagnosis

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def import_matplotlib() -> None:
    """Matplotlib, imported when the figures are first drawn, or earlier by a
    caller with a core to spare (the verb, while the candidates fit): half a
    second that need not come before the search."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401

def _fmt_toml_value(name: str, v: float | np.ndarray, count: int) -> str:
    if count == 1:
        return repr(float(v)) if not float(v).is_integer() else f"{float(v):.1f}"
    if name in fx.KCONV_FIELDS:
        rows = ",\n".join("  [" + ", ".join(f"{x:.6g}" for x in row) + "]"
                          for row in np.asarray(v).reshape(fx.KCONV_ROWS, -1))
        return "[\n" + rows + ",\n]"
    return "[" + ", ".join(f"{x:.9g}" for x in np.asarray(v)) + "]"


def params_toml(phys: Phys, set_by_params: set[str], changed: set[str], header: list[str]) -> str:
    """A parameter file in the schema of data/params.toml: every effect, every key
    the input parameter file set, every key the diagnosis changed."""
    fields = schema()
    keep = set_by_params | changed
    lines = [f"# {h}" for h in header] + [""]
    lines.append("[effects]")
    for name, on in phys.effects().items():
        lines.append(f"{name} = {'true' if on else 'false'}")
    sections: dict[str, list[str]] = {}
    for f in fields.values():
        if f.section == "effects" or f.name not in keep:
            continue
        sections.setdefault(f.toml_section, []).append(
            f"{f.key} = {_fmt_toml_value(f.name, phys[f.name], f.count)}")
    for sec, body in sections.items():
        lines += ["", f"[{sec}]", *body]
    return "\n".join(lines) + "\n"


def changed_fields(a: Phys, b: Phys) -> set[str]:
    out = set()
    for f in schema().values():
        if f.section != "effects" and not np.allclose(np.asarray(a[f.name]), np.asarray(b[f.name]),
                                                      rtol=1e-12, atol=0.0):
            out.add(f.name)
    return out


def result_json(problem: Problem, d: Diagnosis, gaps: list[Unexplained] | None = None) -> dict:
    def clean(rmse: dict[str, float]) -> dict[str, float | None]:
        return {k: (round(v, 6) if math.isfinite(v) else None) for k, v in rmse.items()}
    return {
        "baseline_rmse": clean(d.baseline.evaluation.rmse_test),
        "steps": [{"effect": s.effect, "score": round(s.score, 4),
                   "rmse_before": clean(s.rmse_before), "rmse_after": clean(s.rmse_after),
                   "coefficient": s.coefficient,
                   "value": None if s.value is None else round(s.value, 6)} for s in d.steps],
        "named": d.named,
        "ambiguous": d.ambiguous,
        "ambiguous_noise": None if not math.isfinite(d.ambiguous_noise) else round(d.ambiguous_noise, 4),
        "indistinguishable": {e: {"trades_off_with": k, "correlation": round(c, 4)}
                              for e, (k, c) in d.indistinguishable.items()},
        "final_rmse": clean(d.final.evaluation.rmse_test),
        "default_rmse": clean(d.default_rmse),
        "calibrated": {k: round(v, 6) for k, v in d.final.knobs.items()},
        "rounds": [[{"effect": e, "score": round(s, 4) if math.isfinite(s) else None}
                    for e, s in r] for r in d.rounds],
        "held_out_from_s": round(problem.t_split, 2),
        "calibration": {k: e.as_json() for k, e in (d.final.estimates or {}).items()},
        "undetermined": d.final.undetermined,
        "unexplained": [g.as_json() for g in (gaps or [])],
        "threshold": SCORE_THRESHOLD,
        "margin": SCORE_MARGIN,
    }


def _table(header: list[str], rows: list[list[str]]) -> str:
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(out)


def _num(v: float, q: str) -> str:
    if not math.isfinite(v):
        return "-"
    return f"{v * 1000:.1f}" if q.startswith("pTyre") else f"{v:.2f}"


UNITS = {"pTyre": "mbar", "TTyreGas": "°C", "TLiner": "°C", "TDisc": "°C"}


# Figure margins in inches (no constrained layout: it costs more than the
# drawing); room for two-line y labels on the left and the title on top.
MARGIN_LEFT_IN, MARGIN_RIGHT_IN = 0.85, 0.15
MARGIN_TOP_IN, MARGIN_BOTTOM_IN = 0.45, 0.5
PNG_DPI = 90


def _png(fig: Figure) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=PNG_DPI)
    return buf.getvalue()


def _figure(width_in: float, height_in: float, bottom_in: float = MARGIN_BOTTOM_IN) -> Figure:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width_in, height_in))
    FigureCanvasAgg(fig)
    fig.subplots_adjust(left=MARGIN_LEFT_IN / width_in, right=1.0 - MARGIN_RIGHT_IN / width_in,
                        top=1.0 - MARGIN_TOP_IN / height_in, bottom=bottom_in / height_in)
    return fig


def _corner_figure(res: Residuals, quantity: str, row_height_in: float
                   ) -> tuple[Figure, list[str], list, float]:
    """One residual axis per corner of a quantity, time shared; the factor to its unit."""
    names = [quantity + c for c in CORNERS if quantity + c in res.err]
    fig = _figure(11, row_height_in * len(names) + 0.8)
    axes = list(fig.subplots(len(names), 1, sharex=True, squeeze=False,
                             gridspec_kw={"hspace": 0.12})[:, 0])
    return fig, names, axes, (1000.0 if quantity == "pTyre" else 1.0)


def _finish_corner_figure(fig: Figure, axes: list, names: list[str], quantity: str, t_split: float,
                          legend_cols: int, title: str) -> Figure:
    """Held-out split, zero line, labels and legend on every corner's axis."""
    for ax, name in zip(axes, names):
        ax.axvline(t_split, color="black", ls="--", lw=1)
        ax.axhline(0, color="black", lw=0.5)
        ax.set_ylabel(f"{name}\n[{UNITS[quantity]}]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper left", fontsize=7, ncol=legend_cols)
    axes[-1].set_xlabel("time [s]  (dashed: start of the held-out part)")
    fig.suptitle(title)
    return fig


def _shade(ax, time: np.ndarray, mask: np.ndarray, lo: float, hi: float, **style) -> None:
    """Shade from lo to hi wherever mask holds (fill_between's where=, as one collection)."""
    ax.broken_barh(true_runs(time, mask), (lo, hi - lo), **style)


def residuals_figure(before: Residuals, after: Residuals, quantity: str, t_split: float,
                     windows: list[tuple[float, float, str]]) -> Figure:
    """Per corner, the residual of the calibrated start and of the diagnosed model
    (each series drawn through its envelope: the same picture, fewer points)."""
    fig, names, axes, k = _corner_figure(before, quantity, 2.2)
    braking = before.phase == "braking"
    standstill = before.phase == "standstill"
    for ax, name in zip(axes, names):
        lo, hi = np.nanmin(before.err[name] * k), np.nanmax(before.err[name] * k)
        _shade(ax, before.time, braking, lo, hi, color="tab:red", alpha=0.10, lw=0, label="braking")
        _shade(ax, before.time, standstill, lo, hi, color="tab:gray", alpha=0.15, lw=0,
               label="standstill")
        ax.plot(*envelope_with_gaps(before.time, before.err[name] * k), lw=0.8, color="tab:orange",
                label="before")
        ax.plot(*envelope_with_gaps(after.time, after.err[name] * k), lw=0.8, color="tab:blue",
                label="after")
        for a, _, n in windows:
            if n == name:
                ax.axvspan(a, a + 60.0, color="tab:purple", alpha=0.12, lw=0, label="largest gap")
    return _finish_corner_figure(
        fig, axes, names, quantity, t_split, 5,
        f"{quantity}: prediction - measurement, calibrated start vs diagnosed model")


def phases_figure(loc_before: dict, loc_after: dict) -> Figure:
    quantities = list(next(iter(loc_before["phase"].values())).keys())
    fig = _figure(11, 3.2, bottom_in=0.6)
    fig.subplots_adjust(left=0.5 / 11, wspace=0.25)
    axes = fig.subplots(1, len(quantities), squeeze=False)[0]
    x = np.arange(len(PHASES))
    for ax, q in zip(axes, quantities):
        k = 1000.0 if q == "pTyre" else 1.0
        b = [loc_before["phase"][p][q] * k for p in PHASES]
        a = [loc_after["phase"][p][q] * k for p in PHASES]
        ax.bar(x - 0.2, b, 0.4, color="tab:orange", label="before")
        ax.bar(x + 0.2, a, 0.4, color="tab:blue", label="after")
        ax.set_xticks(x, PHASES, rotation=30, fontsize=8)
        ax.set_title(f"{q} RMSE [{UNITS[q]}]", fontsize=9)
    axes[0].legend(fontsize=7)
    fig.suptitle("held-out residual RMSE by driving phase")
    return fig


def unexplained_figure(res: Residuals, gaps: list[Unexplained], quantity: str, t_split: float
                       ) -> Figure:
    """The diagnosed model's residual of one quantity, per corner, against the
    band of UNEXPLAINED_FACTOR x the sensor's noise."""
    fig, names, axes, k = _corner_figure(res, quantity, 2.0)
    sigma = gaps[0].noise * k
    where = ", ".join(g.where for g in gaps)
    braking = res.phase == "braking"
    for ax, name in zip(axes, names):
        e = res.err[name] * k
        lo, hi = np.nanmin(e), np.nanmax(e)
        _shade(ax, res.time, braking, lo, hi, color="tab:red", alpha=0.10, lw=0, label="braking")
        ax.plot(*envelope_with_gaps(res.time, e), lw=0.8, color="tab:blue", label="diagnosed model")
        ax.axhspan(-UNEXPLAINED_FACTOR * sigma, UNEXPLAINED_FACTOR * sigma, color="tab:green",
                   alpha=0.2, lw=0, label=f"±{UNEXPLAINED_FACTOR:g} x sensor noise")
    return _finish_corner_figure(fig, axes, names, quantity, t_split, 3,
                                 f"{quantity}: what the model does not explain ({where})")


# Figures to draw, set before the drawing processes fork (they inherit them).
_FIGURES: list[tuple[Callable[..., Figure], tuple]] = []


def _draw(i: int) -> bytes:
    fn, args = _FIGURES[i]
    return _png(fn(*args))


def draw_figures(figures: dict[Path, tuple[Callable[..., Figure], tuple]], overwrite: bool,
                 workers: int) -> None:
    """Each figure ``path: (builder, args)`` drawn and written as PNG; in
    ``workers`` forked processes side by side (drawing is Python and holds the
    GIL), which share the residuals with this one instead of pickling them."""
    start_figures(figures, overwrite, workers)()


def start_figures(figures: dict[Path, tuple[Callable[..., Figure], tuple]], overwrite: bool,
                  workers: int) -> Callable[[], None]:
    """``draw_figures`` begun: with ``workers`` > 1 the drawing processes are
    forked and at work when this returns, so the caller can do its own work
    meanwhile (the report's text, the final fit's Jacobian); the function
    returned waits for them and writes the PNGs (in order).  In-process, the
    figures are drawn and written by that function."""
    paths = list(figures)
    if workers > 1 and len(paths) > 1 and "fork" in multiprocessing.get_all_start_methods():
        _FIGURES[:] = [figures[p] for p in paths]
        ctx = multiprocessing.get_context("fork")
        pool = ProcessPoolExecutor(max_workers=min(workers, len(paths)), mp_context=ctx)
        try:
            with frozen_heap():
                futures = [pool.submit(_draw, i) for i in range(len(paths))]  # forks: _FIGURES set
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        finally:
            _FIGURES.clear()

        def finish() -> None:
            with pool:
                for path, fut in zip(paths, futures):
                    write_atomic(path, fut.result(), overwrite)
        return finish

    def draw_here() -> None:
        for path in paths:
            fn, args = figures[path]
            write_atomic(path, _png(fn(*args)), overwrite)
    return draw_here


def find_gaps(session: Session, problem: Problem, d: Diagnosis, baseline: Residuals | None = None
              ) -> tuple[Residuals, Residuals, list[Unexplained], dict[str, float]]:
    """Residuals of the calibrated start (``baseline``, if already at hand) and of
    the diagnosed model, and where the latter's held-out residual stays well
    above the sensors' noise."""
    # on the problem's input matrix; the two core runs side by side (the core
    # releases the GIL), one when nothing was named (the final fit is the baseline)
    if baseline is not None:
        res_b = baseline
        res_a = res_b if d.final is d.baseline else residuals_of(session, d.final.phys, problem.raw)
    elif d.final is d.baseline:
        res_b = res_a = residuals_of(session, d.baseline.phys, problem.raw)
    else:
        with ThreadPoolExecutor(max_workers=2) as pool:
            res_b, res_a = pool.map(lambda phys: residuals_of(session, phys, problem.raw),
                                    (d.baseline.phys, d.final.phys))
    held = session.time >= problem.t_split
    noise = noise_by_quantity(session, problem.names)
    return res_b, res_a, unexplained(localise(res_a, held), res_a, held, noise), noise


def _calibration_rows(d: Diagnosis) -> list[list[str]]:
    rows = []
    for e in (d.final.estimates or {}).values():
        sig = "-" if not np.isfinite(e.rel_sigma) else f"±{100 * e.rel_sigma:.0f} %"
        verdict = "at bound" if e.at_bound else ("determined" if e.determined else "NOT determined")
        rows.append([f"`{e.name}`", f"{e.start:.4g}", f"{e.value:.4g}", f"{e.lo:.3g}..{e.hi:.3g}", sig,
                     verdict, e.correlated_with and f"{e.correlated_with} ({e.correlation:+.2f})" or "-"])
    return rows


def write_report(report_dir: Path, session: Session, problem: Problem, d: Diagnosis,
                 args: argparse.Namespace, firmware: dict[str, dict[str, float]] | None,
                 overwrite: bool, baseline: Residuals | None = None) -> list[Unexplained]:
    """``baseline``: ``residuals_of`` the calibrated start, if already at hand."""
    res_b, res_a, gaps, noise = find_gaps(session, problem, d, baseline)
    held = session.time >= problem.t_split
    loc_b, loc_a = localise(res_b, held), localise(res_a, held)
    scales = {ch.name: ch.scale for ch in problem.channels}
    windows = sorted(worst_windows(res_b, scales), key=lambda w: -w[1])
    quantities = list(dict.fromkeys(ch.quantity for ch in problem.channels))
    gap_quantities = list(dict.fromkeys(g.quantity for g in gaps))
    figures: dict[Path, tuple[Callable[..., Figure], tuple]] = {
        report_dir / f"residuals_{q}.png": (residuals_figure, (res_b, res_a, q, problem.t_split, windows))
        for q in quantities}
    figures[report_dir / "phases.png"] = (phases_figure, (loc_b, loc_a))
    for q in gap_quantities:
        figures[report_dir / f"unexplained_{q}.png"] = (
            unexplained_figure, (res_a, [g for g in gaps if g.quantity == q], q, problem.t_split))
    # the figures drawn in their processes while the text (and with it the
    # final fit's uncertainties, a Jacobian of model runs) is made here
    figures_written = start_figures(figures, overwrite, getattr(args, "jobs", None) or default_workers())
    try:
        md = _report_text(args, problem, d, firmware, gaps, noise, loc_b, loc_a, quantities,
                          gap_quantities, windows)
    finally:
        figures_written()
    path = report_dir / "report.md"
    write_atomic(path, "\n".join(md).encode(), overwrite)
    return gaps


def _report_text(args: argparse.Namespace, problem: Problem, d: Diagnosis,
                 firmware: dict[str, dict[str, float]] | None, gaps: list[Unexplained],
                 noise: dict[str, float], loc_b: dict, loc_a: dict, quantities: list[str],
                 gap_quantities: list[str], windows: list[tuple[float, float, str]]) -> list[str]:
    """report.md's lines."""
    md = [f"# wheeltherm diagnose: {args.session}", "",
          f"Car `{args.car}`, parameters `{args.params or 'defaults'}`"
          + (f", started without {', '.join(args.without)}" if args.without else "") + ".",
          f"Fitted on t < {problem.t_split:.0f} s, scored on the rest (held out).", ""]
    if d.named:
        verdict = "Named, in order: **" + "**, **".join(d.named) + "**."
    elif gaps:
        verdict = ("No effect of the catalogue cleared the threshold, but the model does not explain "
                   "this session: see *What the model cannot explain*.")
    else:
        verdict = ("No effect cleared the threshold, and the held-out residual is within "
                   f"{UNEXPLAINED_FACTOR:g} x the sensors' noise everywhere.")
    if d.ambiguous:
        verdict += (" Then **" + "** and **".join(d.ambiguous) + "** explain the held-out residual "
                    f"alike: their scores lie within the noise of the lead (1-sigma "
                    f"{d.ambiguous_noise:.3f}, jackknife over held-out blocks), so this session cannot "
                    "tell them apart and neither is switched on.")
    for e, (k, c) in d.indistinguishable.items():
        verdict += (f" `{e}` cannot be told from the calibrated `{k}` on this session (its coefficient "
                    f"trades off with it, correlation {c:+.2f}).")
    md += ["## Result", "", verdict, ""]
    rows = [[s.effect, f"{s.score:.3f}", s.coefficient or "-",
             "-" if s.value is None else f"{s.value:.4g}"] for s in d.steps]
    if rows:
        md += [_table(["effect", "score", "coefficient", "fitted"], rows), ""]
    md += ["## Calibration", "",
           "Fitted on the first part within physical bounds; 1-sigma relative uncertainty from the "
           "Jacobian at the solution (autocorrelation-corrected, see wheeltherm.calibrate).", ""]
    cal_rows = _calibration_rows(d)
    if cal_rows:
        md += [_table(["knob", "start", "fitted", "bounds", "uncertainty", "", "trades off with"], cal_rows), ""]
        if d.final.undetermined:
            md += ["This session cannot determine: " + ", ".join(f"`{n}`" for n in d.final.undetermined)
                   + " (uncertainty above ±50 %, or on a bound).", ""]
        if d.final.held:
            md += [f"Not refitted with `{d.named[-1]}`, whose term reaches some corners only (held where the "
                   "calibration before it had them, with that calibration's uncertainty): "
                   + ", ".join(f"`{n}`" for n in d.final.held) + ".", ""]
    else:
        md += ["Calibrated knobs: " + ", ".join(f"`{k}` = {v:.4g}" for k, v in d.final.knobs.items()), ""]
    md += ["## What the model cannot explain", ""]
    if gaps:
        md += [f"Held-out residual of the diagnosed model above {UNEXPLAINED_FACTOR:g} x the sensor's "
               "noise (estimated from the measurement itself: second differences every 0.5 s, "
               "floored at its resolution).", "",
               _table(["quantity", "where", "RMSE", "noise", "RMSE / noise"],
                      [[g.quantity, g.where, f"{_num(g.rmse, g.quantity)} {UNITS[g.quantity]}",
                        f"{_num(g.noise, g.quantity)} {UNITS[g.quantity]}", f"{g.rmse / g.noise:.1f}"]
                       for g in gaps]), ""]
        md += [f"![unexplained {q}](unexplained_{q}.png)" for q in gap_quantities] + [""]
    else:
        md += ["Nothing: every quantity's held-out residual is within "
               f"{UNEXPLAINED_FACTOR:g} x its sensor's noise (" + ", ".join(
                   f"{q} {_num(v, q)} {UNITS[q]}" for q, v in noise.items()) + ").", ""]
    md += ["## Held-out RMSE per channel", "",
           "start = the given parameters; before = start calibrated (base knobs); after = "
           "diagnosed model; firmware = the fixed build with start / new parameters replayed "
           "on stdio.", ""]
    rows = []
    for ch in problem.channels:
        q = ch.quantity
        row = [ch.name, UNITS[q], _num(d.default_rmse[ch.name], q),
               _num(d.baseline.evaluation.rmse_test[ch.name], q),
               _num(d.final.evaluation.rmse_test[ch.name], q)]
        if firmware:
            row += [_num(firmware["before"].get(ch.name, math.nan), q),
                    _num(firmware["after"].get(ch.name, math.nan), q)]
        rows.append(row)
    header = ["channel", "unit", "start", "before", "after"]
    if firmware:
        header += ["firmware start", "firmware after"]
    md += [_table(header, rows), ""]
    md += ["## Candidates per round", "",
           f"score = sum over quantities of ln(held-out error before / after); named when "
           f">= {SCORE_THRESHOLD} and >= {SCORE_MARGIN} (and twice the lead's jackknife noise) above the "
           "runner-up.", ""]
    for i, r in enumerate(d.rounds, 1):
        md.append(f"- round {i}: " + ", ".join(f"{e} {s:+.3f}" for e, s in r))
    md.append("")
    md += ["## Where the gap is (held-out part, before -> after)", ""]
    for view in ("phase", "speed", "axle", "corner"):
        rows = []
        for bucket, vals in loc_b[view].items():
            rows.append([bucket] + [f"{_num(vals.get(q, math.nan), q)} -> "
                                    f"{_num(loc_a[view][bucket].get(q, math.nan), q)}"
                                    for q in quantities])
        md += [f"### by {view}", "", _table([view] + [f"{q} [{UNITS[q]}]" for q in quantities], rows), ""]
    md += ["### over time: the minute with the largest gap per channel (before)", ""]
    md += [_table(["channel", "from [s]", "RMSE / scale"],
                  [[n, f"{a:.0f}", f"{v:.2f}"] for a, v, n in windows]), ""]
    md += ["![phases](phases.png)", ""] + [f"![{q}](residuals_{q}.png)" for q in quantities] + [""]
    return md
