"""The README's screenshot: the display on a log at a chosen instant, SVG and PNG.

    python -m wheeltherm.display.screenshot --replay data/sample_session.csv --at 800 -o docs/display.png

The log is fed up to ``--at`` seconds without a clock (the firmware runs
underneath for a log of inputs), the headless app draws it, textual exports
SVG and cairosvg turns it into PNG.
"""

from __future__ import annotations

import argparse
import asyncio
from pathlib import Path

from ..logio import load_dbc
from . import DEFAULT_CAR
from .app import DisplayApp
from .config import load_config
from .feed import ReplayFeed
from .state import DisplayState
from .units import UNITS


def screenshot(log: Path, at_s: float, out_png: Path, units: str = "metric",
               size: tuple[int, int] = (132, 46)) -> Path:
    dbc = load_dbc()
    state = DisplayState(dbc, load_config(DEFAULT_CAR), UNITS[units])
    feed = ReplayFeed(state, log, dbc)
    svg = out_png.with_suffix(".svg")
    try:
        feed.feed_until(feed.t_start + at_s)

        async def shoot() -> None:
            app = DisplayApp(state, feed, start_feed=False, timer=False)
            async with app.run_test(size=size) as pilot:
                app.refresh_view(feed.t_start + at_s, plots=True)
                await pilot.pause()
                app.save_screenshot(filename=svg.name, path=str(svg.parent))

        asyncio.run(shoot())
    finally:
        feed.stop()
    import cairosvg

    cairosvg.svg2png(url=str(svg), write_to=str(out_png), output_width=size[0] * 12)
    svg.unlink()
    return out_png


def main() -> int:
    ap = argparse.ArgumentParser(description="screenshot of wheeltherm display on a log")
    ap.add_argument("--replay", type=Path, required=True)
    ap.add_argument("--at", type=float, default=800.0, help="seconds into the log")
    ap.add_argument("--units", choices=sorted(UNITS), default="metric")
    ap.add_argument("-o", "--output", type=Path, required=True, help="PNG file")
    args = ap.parse_args()
    print(screenshot(args.replay, args.at, args.output, args.units))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
