"""The textual app: four corners laid out like the car, status below.

The screen is redrawn from :meth:`DisplayState.view` about ``refresh_hz``
times a second (the feed thread keeps ingesting at the bus rate in between);
a widget is touched only when its text or class changed, and the trend plots
are redrawn once a second.  Keys: ``a`` acknowledges the alarms, ``u`` toggles
the units, ``q`` quits.
"""

from __future__ import annotations

import math
from typing import Protocol

from textual.app import App, ComposeResult
from textual.containers import Grid, Vertical
from textual.css.query import NoMatches
from textual.timer import Timer
from textual.widgets import Footer, Static
from textual_plotext import PlotextPlot

from ..session import CORNERS
from .state import DisplayState, View
from .units import IMPERIAL, METRIC

CLASSES = ("ok", "low", "high", "stale", "na", "plain", "warn", "down")
ROWS = (("Liner", "liner", "", None), ("Pressure", "pressure", "TPMS", "tpms_p"),
        ("Gas", "gas", "TPMS", "tpms_gas"), ("Disc", "disc", "TPMS age", "tpms_age"))


class Feed(Protocol):
    describe: str

    def now(self) -> float: ...
    def start(self) -> None: ...
    def stop(self) -> None: ...


class CornerPanel(Vertical):
    def __init__(self, corner: str) -> None:
        super().__init__(id=f"corner-{corner}", classes="corner")
        self.corner = corner
        self.border_title = corner

    def compose(self) -> ComposeResult:
        with Grid(classes="values"):
            for label, fld, label2, fld2 in ROWS:
                yield Static(label, classes="label")
                yield Static("---", id=f"{self.corner}-{fld}", classes="value na", markup=False)
                yield Static(label2, classes="label")
                if fld2 is None:
                    yield Static("", classes="value")
                else:
                    yield Static("---", id=f"{self.corner}-{fld2}", classes="value na", markup=False)
        yield PlotextPlot(id=f"{self.corner}-trend", classes="trend")


class DisplayApp(App[int]):
    TITLE = "wheeltherm display"
    CSS = """
    Screen { layout: vertical; }
    #alarm { height: 1; background: #c00000; color: white; text-style: bold; padding: 0 1; display: none; }
    #alarm.on { display: block; }
    #alarm.acknowledged { background: #5a0000; text-style: none; }
    #car { layout: grid; grid-size: 2 2; grid-gutter: 0 1; height: 1fr; }
    .corner { border: round #5f87af; border-title-align: center; border-title-style: bold; padding: 0 1; }
    .corner.alarm { border: heavy #ff3030; }
    .values { grid-size: 4 4; grid-columns: 9 14 9 1fr; height: 4; }
    .label { color: #8a8a8a; }
    .value { text-style: bold; height: 1; }
    .label { height: 1; }
    .ok { color: #3fcf5f; }
    .low { color: #5fafff; }
    .high { color: #ff4040; }
    .stale { color: #6c6c6c; text-style: italic; }
    .na { color: #6c6c6c; }
    .plain { color: #e0e0e0; }
    .warn { color: #ffd75f; }
    .down { color: #ff4040; text-style: bold; }
    .trend { height: 1fr; min-height: 6; }
    .line { height: 1; padding: 0 1; }
    """
    BINDINGS = [("q", "quit", "quit"), ("a", "acknowledge", "acknowledge alarms"), ("u", "units", "°C/°F")]

    def __init__(self, state: DisplayState, feed: Feed, *, refresh_hz: float = 10.0,
                 plot_every: int = 10, start_feed: bool = True, timer: bool = True) -> None:
        super().__init__()
        self.state = state
        self.feed = feed
        self.refresh_hz = refresh_hz
        self.plot_every = plot_every
        self.start_feed = start_feed
        self.timer = timer
        self.sub_title = feed.describe
        self.last_view: View | None = None
        self._shown: dict[str, tuple[str, str]] = {}
        self._widgets: dict[str, Static] = {}
        self._panels: dict[str, CornerPanel] = {}
        self._plots: dict[str, PlotextPlot] = {}
        self._banner: Static | None = None
        self.refreshes = 0
        self._timer: Timer | None = None

    def compose(self) -> ComposeResult:
        yield Static("", id="alarm", markup=False)
        with Grid(id="car"):
            for c in CORNERS:
                yield CornerPanel(c)
        yield Static("", id="status", classes="line", markup=False)
        yield Static("", id="checks", classes="line", markup=False)
        yield Static("", id="link", classes="line", markup=False)
        yield Footer()

    def on_mount(self) -> None:
        # Held, not queried on every refresh: textual caches query_one's answers keyed by the
        # DOM's change count, so every change of the DOM (the footer recomposing) would add
        # another set of entries to the screen's cache (an LRU of 1024, filling slowly).
        self._panels = {c: self.query_one(f"#corner-{c}", CornerPanel) for c in CORNERS}
        self._plots = {c: self.query_one(f"#{c}-trend", PlotextPlot) for c in CORNERS}
        self._banner = self.query_one("#alarm", Static)
        for c in CORNERS:
            self._setup_plot(c)
        if self.start_feed:
            self.feed.start()
        if self.timer:
            self._timer = self.set_interval(1.0 / self.refresh_hz, self._tick)
        self.refresh_view()

    def _tick(self) -> None:
        try:
            self.refresh_view()
        except NoMatches:
            pass  # the screen is being torn down

    def on_unmount(self) -> None:
        if self._timer is not None:
            self._timer.stop()
        if self.start_feed:
            self.feed.stop()

    def action_acknowledge(self) -> None:
        self.state.acknowledge()
        self.refresh_view()

    def action_units(self) -> None:
        with self.state.lock:
            self.state.units = IMPERIAL if self.state.units is METRIC else METRIC
        for c in CORNERS:
            self._setup_plot(c)
        self.refresh_view(plots=True)

    # --- drawing ---------------------------------------------------------------------

    def _set(self, widget_id: str, text: str, cls: str) -> None:
        old_text, old_cls = self._shown.get(widget_id, (None, None))
        if (text, cls) == (old_text, old_cls):
            return
        self._shown[widget_id] = (text, cls)
        w = self._widgets.get(widget_id)
        if w is None:
            w = self._widgets[widget_id] = self.query_one(f"#{widget_id}", Static)
        if text != old_text:
            w.update(text, layout=False)  # every cell has a fixed size
        if cls != old_cls:
            if old_cls:
                w.remove_class(old_cls)
            else:
                w.remove_class(*CLASSES)
            if cls:
                w.add_class(cls)

    def refresh_view(self, now: float | None = None, plots: bool | None = None) -> View:
        """Redraw from the state at ``now`` (default: the feed's clock)."""
        view = self.state.view(self.feed.now() if now is None else now)
        self.last_view = view
        for c, cv in view.corners.items():
            for fld, cell in cv.cells.items():
                self._set(f"{c}-{fld}", cell.text, cell.cls)
            self._panels[c].set_class(bool(cv.alarms), "alarm")
        banner = self._banner
        assert banner is not None, "refresh_view before the app is mounted"
        if self._shown.get("alarm") != (view.alarm, str(view.alarm_acknowledged)):
            self._shown["alarm"] = (view.alarm, str(view.alarm_acknowledged))
            # layout=False: the banner is one line; showing or hiding it is its class's
            # (display) business.  A layout here re-rendered every widget on every refresh
            # while an alarm was on (its text moves with the value).
            banner.update(view.alarm + ("  [acknowledged]" if view.alarm and view.alarm_acknowledged
                                        else "  (a: acknowledge)" if view.alarm else ""), layout=False)
            banner.set_class(bool(view.alarm), "on")
            banner.set_class(bool(view.alarm) and view.alarm_acknowledged, "acknowledged")
        self._set("status", view.status, view.status_cls)
        self._set("checks", view.checks, view.checks_cls)
        self._set("link", view.link, view.link_cls)
        if plots or (plots is None and self.refreshes % self.plot_every == 0):
            for c, cv in view.corners.items():
                self._draw_plot(c, cv.trend_t, cv.trend_liner, cv.trend_pressure)
        self.refreshes += 1
        return view

    def _setup_plot(self, corner: str) -> None:
        self._plots[corner].plt.clear_figure()

    def _draw_plot(self, corner: str, t: tuple[float, ...], liner: tuple[float, ...],
                   pressure: tuple[float, ...]) -> None:
        widget = self._plots[corner]
        plt = widget.plt
        plt.clear_data()
        u = self.state.units
        keep = [i for i in range(len(t)) if math.isfinite(liner[i]) and math.isfinite(pressure[i])]
        span = self.state.cfg.trend_s
        plt.xlim(-span, 0)
        plt.xlabel("s")
        if keep:
            plt.plot([t[i] for i in keep], [liner[i] for i in keep], marker="braille", color="orange",
                     label=f"liner {u.temp_unit}")
            plt.plot([t[i] for i in keep], [pressure[i] for i in keep], marker="braille", color="cyan",
                     yside="right", label=f"p {u.pressure_unit}")
        widget.refresh()
