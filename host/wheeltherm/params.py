"""Car and parameter files (TOML) to the core's physical parameter struct.

The schema is not written here: it is ``WT_PHYS_FIELDS`` in
``firmware/core/wt_params.h``, read through the reference library.  TOML
sections are the schema's sections, with ``brake_front``/``brake_rear``
spelled ``[brake.front]``/``[brake.rear]`` as in the issue's car file.
Later sources override earlier ones: defaults, car file, parameter file,
then explicit overrides (``{"tyre.sel_coeff": 0.012}``).
"""

from __future__ import annotations

import ctypes
import difflib
import functools
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterable, Mapping

import numpy as np

from .core import CoreLibrary, library
from .errors import WheelthermError

REQUIRED, INTEGER = 1, 2
# Sections of the car file that are not model parameters: each is read by the tool it names.
HOST_SECTIONS = frozenset({"display"})


@dataclass(frozen=True)
class PhysField:
    section: str
    key: str
    count: int
    offset: int
    flags: int

    @property
    def toml_section(self) -> str:
        return self.section.replace("brake_", "brake.")

    @property
    def name(self) -> str:
        """Dotted name used in messages, overrides and reports."""
        return f"{self.toml_section}.{self.key}"


@functools.cache
def schema() -> dict[str, PhysField]:
    lib = library("ref").lib
    fields: dict[str, PhysField] = {}
    sec, key = ctypes.c_char_p(), ctypes.c_char_p()
    count, off, flags = ctypes.c_int(), ctypes.c_size_t(), ctypes.c_int()
    i = 0
    while lib.wt_phys_info(i, ctypes.byref(sec), ctypes.byref(key), ctypes.byref(count),
                           ctypes.byref(off), ctypes.byref(flags)) == 0:
        f = PhysField(sec.value.decode(), key.value.decode(), count.value, off.value, flags.value)
        fields[f.name] = f
        i += 1
    return fields


def phys_size() -> int:
    """sizeof(wt_phys_t): every field is doubles, the effects come last."""
    last = max(schema().values(), key=lambda f: f.offset)
    return last.offset + 8 * last.count


class Phys:
    """A wt_phys_t: starts at the core's defaults."""

    def __init__(self) -> None:
        self.values = np.zeros(phys_size() // 8, dtype=np.float64)
        lib = library("ref").lib
        lib.wt_phys_defaults(self.values.ctypes.data_as(ctypes.c_void_p))
        self.sources: list[str] = []

    def copy(self) -> "Phys":
        other = Phys.__new__(Phys)
        other.values = self.values.copy()
        other.sources = list(self.sources)
        return other

    def _slice(self, name: str) -> tuple[PhysField, slice]:
        f = schema().get(name)
        if f is None:
            raise KeyError(name)
        return f, slice(f.offset // 8, f.offset // 8 + f.count)

    def __getitem__(self, name: str) -> float | np.ndarray:
        f, s = self._slice(name)
        v = self.values[s]
        return float(v[0]) if f.count == 1 else v.copy()

    def __setitem__(self, name: str, value: float | bool | Iterable[float]) -> None:
        f, s = self._slice(name)
        arr = np.asarray(value, dtype=np.float64).reshape(-1)
        if arr.size != f.count:
            raise ValueError(f"{name}: expected {f.count} values, got {arr.size}")
        self.values[s] = arr

    def effects(self) -> dict[str, bool]:
        return {f.key: bool(self[f.name]) for f in schema().values() if f.section == "effects"}

    def to_ctypes(self) -> ctypes.Array:
        """A ctypes double array laid out exactly as wt_phys_t."""
        return (ctypes.c_double * self.values.size).from_buffer_copy(self.values.tobytes())

    def compile(self, lib: CoreLibrary | None = None) -> ctypes.Array:
        """wt_params_compile(): the compiled (reference, double) parameter set."""
        lib = lib or library("ref")
        out = (ctypes.c_uint8 * lib.params_size)()
        err = ctypes.create_string_buffer(256)
        rc = lib.lib.wt_params_compile(self.values.ctypes.data_as(ctypes.c_void_p), ctypes.addressof(out),
                                       err, ctypes.sizeof(err))
        if rc != 0:
            message = err.value.decode()
            field = message.split(" = ", 1)[0] if " = " in message else None
            where = " + ".join(self.sources) or None
            raise WheelthermError(where, None, field, message.split(": ", 1)[-1])
        return out


def _line_of(text: str, section: str | None, key: str | None) -> int | None:
    """1-based line of `key =` inside `[section]` (or of the section header)."""
    current: str | None = None
    header_line = None
    for n, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        m = re.match(r"^\[\s*([A-Za-z0-9_.\s]+?)\s*\]", stripped)
        if m:
            current = m.group(1).replace(" ", "")
            if current == section:
                header_line = n
            continue
        if current == section and key is not None and re.match(rf"^{re.escape(key)}\s*=", stripped):
            return n
    return header_line


def _flatten_sections(doc: Mapping[str, Any]) -> dict[str, dict[str, Any]]:
    """{'brake': {'front': {...}}} -> {'brake.front': {...}}"""
    out: dict[str, dict[str, Any]] = {}
    for name, table in doc.items():
        if not isinstance(table, dict):
            out.setdefault("", {})[name] = table
        elif name == "brake" and all(isinstance(v, dict) for v in table.values()):
            for axle, sub in table.items():
                out[f"brake.{axle}"] = sub
        else:
            out[name] = table
    return out


def _coerce(path: Path, text: str, f: PhysField, value: Any) -> list[float]:
    line = _line_of(text, f.toml_section, f.key)
    if f.section == "effects":
        if not isinstance(value, bool):
            raise WheelthermError(path, line, f.name, f"expected true or false, got {value!r}")
        return [1.0 if value else 0.0]
    flat = value
    if isinstance(value, list):
        flat = [x for row in value for x in (row if isinstance(row, list) else [row])]
    items = flat if isinstance(flat, list) else [flat]
    if len(items) != f.count:
        raise WheelthermError(path, line, f.name, f"expected {f.count} number(s), got {len(items)}")
    for x in items:
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise WheelthermError(path, line, f.name, f"expected a number, got {x!r}")
        if f.flags & INTEGER and float(x) != int(x):
            raise WheelthermError(path, line, f.name, f"expected an integer, got {x!r}")
    return [float(x) for x in items]


def apply_toml(phys: Phys, path: str | Path, required: bool = False) -> set[str]:
    """Read one TOML file into phys; return the field names it set.  With
    required=True (a car file) every WT_PHYS_REQUIRED key must be present."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as e:
        raise WheelthermError(path, None, None, f"cannot read: {e.strerror}") from None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        raise WheelthermError(path, line, None, f"not UTF-8 text: {e.reason} at byte {e.start}") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        m = re.search(r"line (\d+)", str(e))
        raise WheelthermError(path, int(m.group(1)) if m else None, None, f"not valid TOML: {e}") from None
    fields = schema()
    sections = {f.toml_section for f in fields.values()}
    seen: set[str] = set()
    for section, table in _flatten_sections(doc).items():
        if section in HOST_SECTIONS:
            continue
        if section not in sections:
            hint = difflib.get_close_matches(section, sorted(sections), n=1)
            raise WheelthermError(path, _line_of(text, section, None), f"[{section}]",
                                  "unknown section" + (f" (did you mean [{hint[0]}]?)" if hint else ""))
        for key, value in table.items():
            name = f"{section}.{key}"
            f = fields.get(name)
            if f is None:
                keys = [g.key for g in fields.values() if g.toml_section == section]
                hint = difflib.get_close_matches(key, keys, n=1)
                raise WheelthermError(path, _line_of(text, section, key), name,
                                      "unknown key" + (f" (did you mean {hint[0]}?)" if hint else ""))
            phys[name] = _coerce(path, text, f, value)
            seen.add(name)
    if required:
        for f in fields.values():
            if f.flags & REQUIRED and f.name not in seen:
                raise WheelthermError(path, _line_of(text, f.toml_section, None), f.name,
                                      "missing required key")
    phys.sources.append(str(path))
    return seen


def load_phys(car_path: str | Path, params_path: str | Path | None = None,
              overrides: Mapping[str, Any] | None = None) -> Phys:
    phys = Phys()
    apply_toml(phys, car_path, required=True)
    if params_path is not None:
        apply_toml(phys, params_path)
    for name, value in (overrides or {}).items():
        if name not in schema():
            raise WheelthermError(None, None, name, "unknown parameter")
        phys[name] = value
    return phys
