"""What the display knows: every frame decoded through the DBC, checked, held.

No user interface here: :class:`DisplayState` takes frames with the time they
arrived (:meth:`DisplayState.ingest`) and gives a :class:`View` of the
present (:meth:`DisplayState.view`) with every value formatted and classed
against its window.  Time is always passed in (bus time, log time or a test's
clock), never read from the wall.

Checks on every frame
    Frames of IDs the DBC does not know, and DBC IDs with fewer bytes than the
    message (a DBC mismatch), are counted and dropped; so are frames that do not
    decode.  Output frames of the ECU carry an AUTOSAR E2E profile 2 CRC and
    alive counter (docs/ARCHITECTURE.md): a frame whose CRC fails is counted
    and its values are not used; a counter that jumps counts the frames missed
    between, one that repeats counts as repeated.  Values outside their DBC
    range (the not-available code) show as ``---``.

Memory is bounded: the trends are deques of ``trend_s / trend_step_s`` points.
"""

from __future__ import annotations

import math
import threading
from collections import Counter, deque
from dataclasses import dataclass, field

import can
from cantools.autosar.end_to_end import compute_profile2_crc
from cantools.database.can import Database
from cantools.database.can import Message as DbcMessage

from ..errors import WheelthermError
from ..logio import DBC_NAME, is_e2e
from ..session import CORNERS
from .config import DisplayConfig, Window
from .units import METRIC, Units

# Display field -> DBC signal name prefix (the corner follows).
PREDICTED = {"liner": "TLinerPred", "pressure": "pTyrePred", "gas": "TGasPred", "disc": "TDiscPred"}
MEASURED = {"tpms_p": "pTyre", "tpms_gas": "TTyreGas", "tpms_status": "TpmsStatus"}
STATUS = "Status"
ALARMED = ("liner", "pressure", "disc")  # the predictions that have a window

NAN = math.nan


@dataclass
class Reading:
    value: float = NAN
    t: float = -math.inf  # when it arrived


@dataclass
class Alarm:
    """One window's alarm with hysteresis.  It arms once the value has been
    inside its window, so a cold start is coloured, not alarmed; then it goes
    on when the value leaves the window and off once it is ``hysteresis`` back inside."""

    armed: bool = False
    on: bool = False
    side: str = ""
    since: float = NAN
    acknowledged: bool = False

    def update(self, window: Window, value: float, t: float) -> None:
        where = window.where(value)
        if not where:
            return
        if not self.armed:
            self.armed = where == "ok"
            return
        if not self.on and where != "ok":
            self.on, self.side, self.since, self.acknowledged = True, where, t, False
        elif self.on and window.back_inside(value):
            self.on = False
        elif self.on and where != "ok":
            self.side = where


@dataclass
class Corner:
    name: str
    values: dict[str, Reading]
    trend: deque[tuple[float, float, float]]  # (t, liner degC, pressure bar)
    alarms: dict[str, Alarm]
    next_trend_t: float = -math.inf


@dataclass
class Counts:
    frames: int = 0
    error_frames: int = 0
    unknown_id: int = 0  # not in the DBC
    wrong_length: int = 0  # a DBC ID with fewer bytes than the DBC says: DBC mismatch
    undecodable: int = 0
    crc_errors: Counter[str] = field(default_factory=Counter)
    counter_jumps: Counter[str] = field(default_factory=Counter)
    missing: Counter[str] = field(default_factory=Counter)  # frames lost, from the alive counter
    repeated: Counter[str] = field(default_factory=Counter)  # alive counter did not move
    out_of_range: int = 0


@dataclass(frozen=True)
class Cell:
    """A value as shown: text and CSS class (ok low high stale na plain)."""

    text: str
    cls: str


@dataclass(frozen=True)
class CornerView:
    name: str
    cells: dict[str, Cell]  # liner pressure gas disc tpms_p tpms_gas tpms_age
    alarms: tuple[str, ...]  # fields in alarm
    trend_t: tuple[float, ...]  # seconds before now (<= 0)
    trend_liner: tuple[float, ...]  # in display units
    trend_pressure: tuple[float, ...]


@dataclass(frozen=True)
class View:
    corners: dict[str, CornerView]
    alarm: str  # banner text, '' when no alarm is on
    alarm_acknowledged: bool
    status: str  # the firmware's Status frame, decoded
    status_cls: str  # ok warn stale
    checks: str  # frame checks
    checks_cls: str  # ok warn
    link: str
    link_cls: str  # ok warn down


class DisplayState:
    def __init__(self, dbc: Database, cfg: DisplayConfig, units: Units = METRIC) -> None:
        self.dbc = dbc
        self.cfg = cfg
        self.units = units
        self.lock = threading.Lock()
        self.counts = Counts()
        self._by_id: dict[tuple[int, bool], tuple[DbcMessage, list[tuple[str, str, str]], bool]] = {}
        self._limits: dict[str, tuple[float, float]] = {}
        wanted = {p + c: (c, f) for c in CORNERS for f, p in {**PREDICTED, **MEASURED}.items()}
        found: set[str] = set()
        for msg in dbc.messages:
            routes = []
            for s in msg.signals:
                if s.name in wanted:
                    routes.append((s.name, *wanted[s.name]))
                    found.add(s.name)
                half = float(s.scale) / 2
                lo = s.minimum - half if s.minimum is not None else -math.inf
                hi = s.maximum + half if s.maximum is not None else math.inf
                self._limits[s.name] = (lo, hi)
            self._by_id[(msg.frame_id, msg.is_extended_frame)] = (msg, routes, is_e2e(msg))
        missing = sorted(set(n for n in wanted if n.startswith(tuple(PREDICTED.values()))) - found)
        try:
            self._status = dbc.get_message_by_name(STATUS)
        except KeyError:
            missing.append(STATUS)
        if missing:
            raise WheelthermError(DBC_NAME, None, None, f"not the wheeltherm DBC: no {', '.join(missing[:4])}")
        self._e2e_ids = {m.frame_id: m.name for m in dbc.messages if is_e2e(m)}
        n_trend = int(math.ceil(cfg.trend_s / cfg.trend_step_s)) + 1
        self.corners = {
            c: Corner(c, {f: Reading() for f in (*PREDICTED, *MEASURED)}, deque(maxlen=n_trend),
                      {f: Alarm() for f in ALARMED})
            for c in CORNERS
        }
        self._windows = {c: {"liner": cfg.liner(), "pressure": cfg.pressure(), "disc": cfg.disc(c)}
                         for c in CORNERS}
        self._counter: dict[int, int] = {}
        self._last_e2e: dict[str, float] = {}
        self.status: dict[str, int | str] = {}
        self.status_t = -math.inf
        self.link_up = True
        self.link_text = ""
        self.link_since = NAN
        self.first_t = NAN

    # --- input side (the feed's thread) ----------------------------------------------

    def set_link(self, up: bool, text: str, t: float) -> None:
        with self.lock:
            if up != self.link_up:
                self.link_since = t
            self.link_up, self.link_text = up, text

    def ingest(self, frame: can.Message, t: float) -> None:
        """One frame off the bus (or the log), arrived at t [s]."""
        with self.lock:
            self._ingest(frame, t)

    def ingest_many(self, frames: list[tuple[can.Message, float]]) -> None:
        with self.lock:
            for frame, t in frames:
                self._ingest(frame, t)

    def _ingest(self, frame: can.Message, t: float) -> None:
        c = self.counts
        c.frames += 1
        if math.isnan(self.first_t):
            self.first_t = t
        if frame.is_error_frame:
            c.error_frames += 1
            return
        entry = self._by_id.get((frame.arbitration_id, frame.is_extended_id))
        if entry is None or frame.is_remote_frame:
            c.unknown_id += 1
            return
        msg, routes, e2e = entry
        if len(frame.data) < msg.length:
            c.wrong_length += 1
            return
        data = bytes(frame.data[: msg.length])
        if e2e and not self._e2e_ok(msg, data, t):
            return
        if msg is self._status:
            self._take_status(data, t)
            return
        if not routes:
            return
        try:
            decoded = msg.decode(data, decode_choices=False)
        except Exception:  # noqa: BLE001 - any decode failure is a counted bad frame
            c.undecodable += 1
            return
        touched: set[str] = set()
        for sig, corner, fld in routes:
            v = float(decoded[sig])  # type: ignore[arg-type]
            lo, hi = self._limits[sig]
            if not lo <= v <= hi:
                c.out_of_range += 1
                v = NAN
            r = self.corners[corner].values[fld]
            r.value, r.t = v, t
            if fld in PREDICTED:  # the trend is of the predictions: a TPMS frame first would hold a gap
                touched.add(corner)
            if fld in ALARMED:
                self.corners[corner].alarms[fld].update(self._windows[corner][fld], v, t)
        for corner in touched:
            self._trend(self.corners[corner], t)

    def _e2e_ok(self, msg: DbcMessage, data: bytes, t: float) -> bool:
        c = self.counts
        if compute_profile2_crc(data, msg.frame_id & 0xFF) != data[0]:
            c.crc_errors[msg.name] += 1
            return False
        counter = data[1] & 0x0F
        prev = self._counter.get(msg.frame_id)
        if prev is not None:
            step = (counter - prev) % 16
            if step == 0:
                c.repeated[msg.name] += 1
            elif step != 1:
                c.counter_jumps[msg.name] += 1
                c.missing[msg.name] += step - 1
        self._counter[msg.frame_id] = counter
        self._last_e2e[msg.name] = t
        return True

    def _take_status(self, data: bytes, t: float) -> None:
        try:
            decoded = self._status.decode(data, decode_choices=True)
        except Exception:  # noqa: BLE001
            self.counts.undecodable += 1
            return
        self.status = {k: (str(v) if not isinstance(v, (int, float)) else int(v))
                       for k, v in decoded.items() if k not in ("Crc", "AliveCounter")}
        self.status_t = t

    def _trend(self, corner: Corner, t: float) -> None:
        if t < corner.next_trend_t:
            return
        corner.next_trend_t = t + self.cfg.trend_step_s
        v = corner.values
        corner.trend.append((t, v["liner"].value, v["pressure"].value))

    # --- output side (the UI's thread) -----------------------------------------------

    def acknowledge(self) -> None:
        with self.lock:
            for corner in self.corners.values():
                for a in corner.alarms.values():
                    a.acknowledged = a.acknowledged or a.on

    def view(self, now: float) -> View:
        with self.lock:
            corners = {c: self._corner_view(k, now) for c, k in self.corners.items()}
            alarm, acked = self._alarm_text(now)
            status, status_cls = self._status_text(now)
            checks, checks_cls = self._checks_text(now)
            link, link_cls = self._link_text(now)
        return View(corners, alarm, acked, status, status_cls, checks, checks_cls, link, link_cls)

    def _model_waiting(self) -> bool:
        return self.status.get("ModelState") == "WAIT_TPMS"

    def _input_state(self, name: str) -> str:
        v = self.status.get(name)
        return v if isinstance(v, str) else "OK"

    def _corner_view(self, k: Corner, now: float) -> CornerView:
        u, cfg = self.units, self.cfg
        w = self._windows[k.name]
        v = k.values
        cells: dict[str, Cell] = {}
        waiting = self._model_waiting()
        for fld in PREDICTED:
            r = v[fld]
            text = (f"{u.fmt_pressure(r.value)} {u.pressure_unit}" if fld == "pressure"
                    else f"{u.fmt_temp(r.value, 0 if fld == 'disc' else 1)} {u.temp_unit}")
            if not math.isfinite(r.value):
                cls = "na"
            elif now - r.t > cfg.stale_after_s or waiting:
                cls = "stale"
            else:
                cls = w[fld].where(r.value) if fld in w else "plain"
            cells[fld] = Cell(text, cls)
        # TPMS: stale by its own age, by the firmware's verdict, or by the sensor's status.
        p, gas, st = v["tpms_p"], v["tpms_gas"], v["tpms_status"]
        age = now - p.t
        tpms_bad = (age > cfg.tpms_stale_after_s or self._input_state(f"stTpms{k.name}") in ("STALE", "MISSING")
                    or (math.isfinite(st.value) and st.value != 0))
        for fld, r, text in (("tpms_p", p, f"{u.fmt_pressure(p.value)} {u.pressure_unit}"),
                             ("tpms_gas", gas, f"{u.fmt_temp(gas.value)} {u.temp_unit}")):
            if not math.isfinite(r.value):
                cls = "na"
            elif tpms_bad:
                cls = "stale"
            else:
                cls = w["pressure"].where(r.value) if fld == "tpms_p" else "plain"
            cells[fld] = Cell(text, cls)
        if math.isfinite(p.t):
            sensor = self._tpms_choice(k.name, st.value)
            age_text = f"{age:.1f} s" + (f" {sensor}" if sensor else "")
        else:
            age_text = "none"
        cells["tpms_age"] = Cell(age_text, "stale" if tpms_bad else "ok")
        alarms = tuple(f for f, a in k.alarms.items() if a.on)
        ts = [(t - now, li, pr) for t, li, pr in k.trend]
        return CornerView(
            k.name, cells, alarms, tuple(x[0] for x in ts),
            tuple(u.temp(x[1]) for x in ts), tuple(u.pressure(x[2]) for x in ts),
        )

    def _tpms_choice(self, corner: str, value: float) -> str:
        if not math.isfinite(value) or value == 0:
            return ""
        try:
            sig = self.dbc.get_message_by_name(f"Tpms{corner}").get_signal_by_name(f"TpmsStatus{corner}")
            return str(sig.choices[int(value)]) if sig.choices else f"status {int(value)}"
        except (KeyError, TypeError):
            return f"status {int(value)}"

    def _alarm_text(self, now: float) -> tuple[str, bool]:
        u = self.units
        parts = []
        acked = True
        for c, k in self.corners.items():
            for fld, a in k.alarms.items():
                if not a.on:
                    continue
                acked = acked and a.acknowledged
                r = k.values[fld]
                w = self._windows[c][fld]
                if fld == "pressure":
                    val = f"{u.fmt_pressure(r.value)} {u.pressure_unit}"
                    lim = f"{u.fmt_pressure(w.hi if a.side == 'high' else w.lo)}"
                else:
                    val = f"{u.fmt_temp(r.value, 0)} {u.temp_unit}"
                    lim = f"{u.fmt_temp(w.hi if a.side == 'high' else w.lo, 0)}"
                rel = ">" if a.side == "high" else "<"
                stale = " (stale)" if now - r.t > self.cfg.stale_after_s else ""
                parts.append(f"{c} {fld} {a.side.upper()} {val} {rel} {lim}{stale}")
        return ("ALARM " + "; ".join(parts) if parts else "", acked)

    def _status_text(self, now: float) -> tuple[str, str]:
        if not self.status:
            return "Status: none received", "stale"
        groups: dict[str, list[str]] = {}
        counters = []
        model = ""
        for name, value in self.status.items():
            if name == "ModelState":
                model = str(value)
            elif isinstance(value, str):
                if value != "OK":
                    groups.setdefault(value.lower(), []).append(name.removeprefix("st"))
            else:
                counters.append(f"{name.removesuffix('Count').lower()}s {value}")
        inputs = "; ".join(f"{state} {' '.join(names)}" for state, names in groups.items()) or "inputs OK"
        age = now - self.status_t
        stale = age > self.cfg.stale_after_s
        text = f"model {model}  {inputs}  {' '.join(counters)}"
        if stale:
            text = f"Status STALE ({age:.1f} s old): " + text
        cls = "stale" if stale else ("ok" if model == "RUNNING" and not groups else "warn")
        return text, cls

    def _checks_text(self, now: float) -> tuple[str, str]:
        c = self.counts
        crc, jumps, missing, rep = (sum(x.values()) for x in (c.crc_errors, c.counter_jumps, c.missing, c.repeated))
        silent = [n for n, t in self._last_e2e.items() if now - t > self.cfg.stale_after_s]
        never = [n for n in self._e2e_ids.values() if n not in self._last_e2e]
        parts = [f"frames {c.frames}", f"CRC errors {crc}", f"counter jumps {jumps} ({missing} frames missing)"]
        if rep:
            parts.append(f"counter repeated {rep}")
        bad = [f"not in DBC {c.unknown_id}"] if c.unknown_id else []
        if c.wrong_length:
            bad.append(f"DBC mismatch (too short) {c.wrong_length}")
        if c.undecodable:
            bad.append(f"undecodable {c.undecodable}")
        if c.out_of_range:
            bad.append(f"n/a values {c.out_of_range}")
        if c.error_frames:
            bad.append(f"error frames {c.error_frames}")
        if crc:
            worst = c.crc_errors.most_common(1)[0][0]
            bad.append(f"CORRUPT {worst}")
        if silent:
            bad.append(f"SILENT {' '.join(sorted(silent))}")
        elif never and c.frames:
            bad.append(f"never seen {len(never)} output frames")
        text = "  ".join(parts + bad)
        return text, "warn" if (crc or jumps or rep or c.wrong_length or c.undecodable or silent) else "ok"

    def _link_text(self, now: float) -> tuple[str, str]:
        if not self.link_up:
            since = f" for {now - self.link_since:.1f} s" if math.isfinite(self.link_since) else ""
            return f"BUS DOWN{since}: {self.link_text}", "down"
        return self.link_text, "ok"
