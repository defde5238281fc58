"""Python side of the independent truth (tools/truth/wt_truth.h), through ctypes.

    truth = Truth()                                   # build/lib/libwheeltherm_truth.so
    par = truth.load_params(Path("data/truth_params.toml"), hidden=["exhaust_heating"])
    out = truth.run(par, start, inputs)               # [n][corner][OUT_*]

The parameter schema (names, defaults) comes from the library itself
(wtt_param_info), so this file repeats no physics and no table.  A
parameter file is TOML with the sections of the schema ("vehicle", "tyre",
"rim", "brake.front", "brake.rear", "env", "effects"); a key it does not
give keeps the library's default.  Unknown keys, wrong types and values the
library refuses are errors naming the file, the line and the field.
"""

from __future__ import annotations

import ctypes
import re
import tomllib
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np

from wheeltherm.errors import WheelthermError

ROOT = Path(__file__).resolve().parents[2]
LIBRARY = ROOT / "build" / "lib" / "libwheeltherm_truth.so"
DT_S = 0.01
CORNERS = 4

# --- contract with wt_truth.h (enum wtt_in / wtt_out) ------------------------------
IN_V, IN_A_LONG, IN_A_LAT, IN_YAW, IN_BRAKE_BAL, IN_THROTTLE, IN_T_AIR, IN_T_TRACK, IN_BLANKING = range(9)
IN_COUNT = IN_BLANKING + CORNERS
OUT_NAMES = ("omega", "p_brake_bar", "t_liner_ir_k", "p_gauge_kpa", "t_tpms_k", "t_disc_tc_k", "t_gas_k",
             "t_disc_face_k", "t_disc_mean_k", "t_rim_k", "t_liner_k", "t_bulk_k", "t_rib0_k", "t_rib1_k",
             "t_rib2_k", "t_pad_k", "t_caliper_k", "t_hub_k", "t_well_air_k", "fz_n", "fx_n", "fy_n",
             "slip_ratio", "slip_angle_rad", "patch_length_m", "mu_pad", "q_brake_w", "q_tyre_w",
             "q_amb_w", "heat_j")
OUT = {name: i for i, name in enumerate(OUT_NAMES)}
OUT_COUNT = len(OUT_NAMES)
(OUT_OMEGA, OUT_P_BRAKE, OUT_LINER_IR, OUT_P_GAUGE, OUT_TPMS, OUT_DISC_TC, OUT_GAS, OUT_DISC_FACE,
 OUT_DISC_MEAN, OUT_RIM, OUT_LINER, OUT_BULK, OUT_RIB0) = range(13)
OUT_PAD, OUT_CALIPER, OUT_HUB, OUT_WELL_AIR = 15, 16, 17, 18
OUT_FZ, OUT_FX, OUT_FY, OUT_SLIP_RATIO, OUT_SLIP_ANGLE, OUT_PATCH, OUT_MU_PAD = 19, 20, 21, 22, 23, 24, 25
OUT_Q_BRAKE, OUT_Q_TYRE, OUT_Q_AMB, OUT_HEAT = 26, 27, 28, 29

# Keys of the model's car sheet (data/car.toml) that describe the same hardware
# in the truth: a truth file that omits one takes the car sheet's value.
CAR_SHEET_KEYS = {
    "vehicle.wheelbase_m": "vehicle.wheelbase_m",
    "vehicle.track_m": "vehicle.track_m",
    "vehicle.driven_axle": "vehicle.driven_axle",
    "brake.front.piston_area_cm2": "brake.front.piston_area_cm2",
    "brake.front.effective_radius_mm": "brake.front.effective_radius_mm",
    "brake.rear.piston_area_cm2": "brake.rear.piston_area_cm2",
    "brake.rear.effective_radius_mm": "brake.rear.effective_radius_mm",
}


class Params:
    """A truth parameter vector with names."""

    def __init__(self, keys: list[str], values: np.ndarray) -> None:
        self.keys = keys
        self.index = {k: i for i, k in enumerate(keys)}
        self.values = values

    def __getitem__(self, key: str) -> float:
        return float(self.values[self.index[key]])

    def __setitem__(self, key: str, value: float) -> None:
        if key not in self.index:
            raise KeyError(f"unknown truth parameter {key!r}")
        self.values[self.index[key]] = float(value)

    def copy(self) -> "Params":
        return Params(self.keys, self.values.copy())

    def effects(self) -> dict[str, bool]:
        return {k[8:]: bool(self.values[i]) for i, k in enumerate(self.keys) if k.startswith("effects.")}


def _line_of(text: str, section: str, key: str) -> int | None:
    """Line number (1-based) of key inside [section] of a TOML text, for error messages."""
    current = ""
    for n, line in enumerate(text.splitlines(), 1):
        s = line.strip()
        m = re.match(r"^\[([^\]]+)\]", s)
        if m:
            current = m.group(1).strip()
        elif current == section and re.match(rf"^{re.escape(key)}\s*=", s):
            return n
    return None


def _flatten(doc: Mapping, prefix: str = "") -> Iterable[tuple[str, str, object]]:
    for k, v in doc.items():
        if isinstance(v, Mapping):
            yield from _flatten(v, f"{prefix}{k}.")
        else:
            yield prefix.rstrip("."), k, v


class Truth:
    """ctypes binding of tools/truth/wt_truth.h."""

    def __init__(self, path: Path = LIBRARY) -> None:
        if not path.exists():
            raise WheelthermError(path, None, None, "missing; build it with `make build/lib/libwheeltherm_truth.so`")
        self.lib = ctypes.CDLL(str(path))
        self.lib.wtt_param_info.restype = ctypes.c_int
        self.lib.wtt_param_info.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_char_p),
                                            ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_char_p)]
        self.lib.wtt_effect_name.restype = ctypes.c_char_p
        self.lib.wtt_effect_name.argtypes = [ctypes.c_int]
        self.lib.wtt_run.restype = ctypes.c_int
        self.lib.wtt_run.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                                     ctypes.c_void_p, ctypes.c_char_p, ctypes.c_size_t]
        keys, defaults, docs = [], [], []
        i = 0
        key, doc, d = ctypes.c_char_p(), ctypes.c_char_p(), ctypes.c_double()
        while self.lib.wtt_param_info(i, ctypes.byref(key), ctypes.byref(d), ctypes.byref(doc)) == 0:
            keys.append(key.value.decode())
            defaults.append(d.value)
            docs.append(doc.value.decode())
            i += 1
        self.keys, self.defaults, self.docs = keys, np.array(defaults), dict(zip(keys, docs))
        self.effect_names: list[str] = []
        while (name := self.lib.wtt_effect_name(len(self.effect_names))) is not None:
            self.effect_names.append(name.decode())

    def default_params(self) -> Params:
        return Params(self.keys, self.defaults.copy())

    def load_params(self, path: Path | None, car_sheet: Path | None = None, hidden: Iterable[str] = (),
                    overrides: Mapping[str, float] | None = None) -> Params:
        """Defaults, then the car sheet's hardware keys, then the truth file, then
        `hidden` effects switched on, then overrides by full key."""
        par = self.default_params()
        if car_sheet is not None:
            for key, value in self._read(car_sheet, allowed=CAR_SHEET_KEYS, strict=False).items():
                par[CAR_SHEET_KEYS[key]] = value
        if path is not None:
            for key, value in self._read(path).items():
                par[key] = value
        for name in hidden:
            if name not in self.effect_names:
                raise ValueError(f"unknown effect {name!r}; known: {', '.join(self.effect_names)}")
            par[f"effects.{name}"] = 1.0
        for key, value in (overrides or {}).items():
            if key not in par.index:
                raise ValueError(f"unknown truth parameter {key!r}")
            par[key] = float(value)
        return par

    def _read(self, path: Path, allowed: Mapping[str, str] | None = None, strict: bool = True) -> dict[str, float]:
        try:
            text = Path(path).read_text()
            doc = tomllib.loads(text)
        except tomllib.TOMLDecodeError as e:
            raise WheelthermError(path, getattr(e, "lineno", None), None, f"not TOML: {e}") from e
        out: dict[str, float] = {}
        for section, key, value in _flatten(doc):
            full = f"{section}.{key}" if section else key
            known = allowed if allowed is not None else self.keys
            if full not in known:
                if strict:
                    raise WheelthermError(path, _line_of(text, section, key), full, "unknown truth parameter")
                continue
            if isinstance(value, bool):
                value = 1.0 if value else 0.0
            if not isinstance(value, (int, float)):
                raise WheelthermError(path, _line_of(text, section, key), full,
                                      f"must be a number, not {type(value).__name__}")
            out[full] = float(value)
        return out

    def run(self, par: Params, start: np.ndarray, inputs: np.ndarray) -> np.ndarray:
        """Simulate; start[4][2] = (soak K, set gauge kPa), inputs[n][IN_COUNT]."""
        values = np.ascontiguousarray(par.values, dtype=np.float64)
        if values.size != len(self.keys):
            raise ValueError(f"{values.size} parameters, the library has {len(self.keys)}")
        inputs = np.ascontiguousarray(inputs, dtype=np.float64)
        if inputs.ndim != 2 or inputs.shape[1] != IN_COUNT:
            raise ValueError(f"inputs of shape {inputs.shape}, want (n, {IN_COUNT})")
        start = np.ascontiguousarray(start, dtype=np.float64)
        n = inputs.shape[0]
        out = np.empty((n, CORNERS, OUT_COUNT), dtype=np.float64)
        err = ctypes.create_string_buffer(256)
        rc = self.lib.wtt_run(values.ctypes.data, start.ctypes.data, inputs.ctypes.data, n, out.ctypes.data,
                              err, len(err))
        if rc != 0:
            raise ValueError(f"truth parameters: {err.value.decode()}")
        return out
