"""Verb ``display``: a live view of the ECU's predictions per corner.

``wheeltherm display --interface socketcan --channel can0`` (any python-can
interface, ``--bitrate``, ``--bus-option KEY=VALUE``) or ``wheeltherm display
--replay LOG [--speed 4]``; ``--serve`` serves the same app to a browser
(textual-serve: every browser tab runs its own display process).

Modules: :mod:`.state` (decode, checks, windows, alarms: no UI),
:mod:`.feed` (bus with reconnect, log replay, firmware underneath, recorder),
:mod:`.app` (the textual app), :mod:`.config` (windows from the car file),
:mod:`.units`, :mod:`.bench` (CPU use at 100 Hz input).
"""

from __future__ import annotations

import argparse
import logging
import math
import shlex
import sys
from pathlib import Path
from typing import Any

import can

from ..errors import WheelthermError
from ..logio import load_dbc
from ..replay import ECU_PATH, ROOT

DEFAULT_CAR = ROOT / "data" / "car.toml"


def _option_value(text: str) -> Any:
    low = text.lower()
    if low in ("true", "false"):
        return low == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def bus_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    kwargs: dict[str, Any] = {"interface": args.interface}
    if args.channel is not None:
        kwargs["channel"] = args.channel
    if args.bitrate is not None:
        kwargs["bitrate"] = args.bitrate
    for spec in args.bus_option or []:
        key, sep, value = spec.partition("=")
        if not sep or not key:
            raise WheelthermError(None, None, "--bus-option", f"expected KEY=VALUE, got {spec!r}")
        kwargs[key] = _option_value(value)
    return kwargs


def open_bus(kwargs: dict[str, Any]) -> can.BusABC:
    """can.Bus, with every way it fails to open as one WheelthermError.

    python-can's interface modules log warnings as they are imported (a vendor
    library or an optional module missing); the error that follows says the same
    in one line, so they are held back while the bus opens."""
    can_log = logging.getLogger("can")
    level = can_log.level
    can_log.setLevel(logging.ERROR)
    try:
        return can.Bus(**kwargs)
    except Exception as exc:  # noqa: BLE001 - a backend without its vendor library fails in any way
        # (kvaser without canlib: NameError); the usual ones say enough by their message.
        usual = (can.CanError, OSError, ValueError, ImportError, TypeError, NotImplementedError)
        why = str(exc) if isinstance(exc, usual) else f"{type(exc).__name__}: {exc}"
        what = f"{kwargs.get('interface')} channel {kwargs.get('channel', '(default)')}"
        raise WheelthermError(None, None, "--interface", f"cannot open {what}: {why}") from None
    finally:
        can_log.setLevel(level)


def _serve_command(args: argparse.Namespace) -> str:
    """The display command each browser session runs: this one without --serve."""
    out: list[str] = []
    if args.interface is not None:
        out += ["--interface", args.interface]
    if args.replay is not None:
        out += ["--replay", str(args.replay.resolve()), "--speed", repr(args.speed)]
    for opt in ("channel", "bitrate", "car", "dbc", "units"):
        value = getattr(args, opt)
        if value is not None:
            out += [f"--{opt}", str(value.resolve()) if isinstance(value, Path) else str(value)]
    for spec in args.bus_option or []:
        out += ["--bus-option", spec]
    return shlex.join([sys.executable, "-m", "wheeltherm.cli", "display", *out])


def build(args: argparse.Namespace) -> tuple[Any, Any]:
    """The state and the feed the CLI would run (opens the bus or the log)."""
    from .config import load_config
    from .feed import BusFeed, Recorder, ReplayFeed
    from .state import DisplayState
    from .units import UNITS

    dbc = load_dbc(args.dbc) if args.dbc is not None else load_dbc()
    car = args.car if args.car is not None else (DEFAULT_CAR if DEFAULT_CAR.is_file() else None)
    state = DisplayState(dbc, load_config(car), UNITS[args.units])
    if args.replay is not None:
        if not (math.isfinite(args.speed) and args.speed > 0):
            raise WheelthermError(None, None, "--speed", f"must be > 0, got {args.speed:g}")
        if not args.replay.is_file():
            raise WheelthermError(args.replay, None, None, "no such file")
        recorder = Recorder(args.record) if args.record is not None else None
        return state, ReplayFeed(state, args.replay, dbc, args.speed, ecu=args.ecu, recorder=recorder)
    kwargs = bus_kwargs(args)
    bus = open_bus(kwargs)
    try:
        recorder = Recorder(args.record) if args.record is not None else None
    except WheelthermError:
        bus.shutdown()
        raise
    describe = f"{args.interface}:{args.channel}" if args.channel is not None else args.interface
    return state, BusFeed(state, lambda: open_bus(kwargs), describe, recorder=recorder, bus=bus)


def cmd_display(args: argparse.Namespace) -> int:
    if args.serve:
        from textual_serve.server import Server

        if args.record is not None:
            raise WheelthermError(args.record, None, "--record", "not with --serve: every browser tab "
                                  "runs its own display; record from one display or with candump")
        cmd = _serve_command(args)
        print(f"serving {cmd} on http://{args.host}:{args.port}", file=sys.stderr)
        Server(cmd, host=args.host, port=args.port, title="wheeltherm display").serve()
        return 0
    from .app import DisplayApp

    state, feed = build(args)
    app = DisplayApp(state, feed, refresh_hz=args.refresh_hz)
    app.run()
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    p = sub.add_parser(
        "display", help="live per-corner view of the predictions on a bus or a log",
        description="Terminal display of the ECU's predictions per corner (FL FR / RL RR) against the "
                    "car file's target windows, with the Status frame, CRC and alive-counter checks, "
                    "alarms, trends. Exit 2 when the bus or the log cannot be opened.",
    )
    where = p.add_mutually_exclusive_group(required=True)
    where.add_argument("--interface", metavar="I", help="python-can interface (socketcan, pcan, kvaser, "
                       "vector, slcan, virtual, udp_multicast, ...)")
    where.add_argument("--replay", type=Path, metavar="LOG",
                       help="a CAN log or session CSV; with only inputs in it, the firmware runs underneath")
    p.add_argument("--channel", metavar="C", help="channel of --interface (can0, PCAN_USBBUS1, ...)")
    p.add_argument("--bitrate", type=int, metavar="BPS", help="bit rate, where the interface sets it")
    p.add_argument("--bus-option", action="append", metavar="KEY=VALUE",
                   help="any further can.Bus option (repeatable)")
    p.add_argument("--speed", type=float, default=1.0, help="replay this many times faster (default 1)")
    p.add_argument("--car", type=Path, metavar="TOML",
                   help="car file with a [display] section of target windows (default data/car.toml)")
    p.add_argument("--dbc", type=Path, metavar="DBC", help="another copy of dbc/wheeltherm.dbc")
    p.add_argument("--units", choices=("metric", "imperial"), default="metric",
                   help="metric: degC and bar; imperial: degF and psi")
    p.add_argument("--record", type=Path, metavar="FILE",
                   help="log every frame while displaying (.asc .blf .log .trc .csv .mf4 ...: any python-can format)")
    p.add_argument("--refresh-hz", type=float, default=10.0, help=argparse.SUPPRESS)
    p.add_argument("--serve", action="store_true", help="serve the display to a browser (textual-serve)")
    p.add_argument("--host", default="localhost", help="with --serve: address to listen on")
    p.add_argument("--port", type=int, default=8000, help="with --serve: port (default 8000)")
    p.add_argument("--ecu", type=Path, default=ECU_PATH, help=argparse.SUPPRESS)
    p.set_defaults(func=cmd_display)
