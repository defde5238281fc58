"""The model, through ctypes: the reference (double) and fixed builds of
``firmware/core`` and the firmware's application (``firmware/app``) behind the
host port ``firmware/ports/hostlib``, which runs the app exactly as the ECU
does (timeouts, fallbacks, validity, bounds).

No equation of the model and no rule of the app lives here: this module moves
arrays in and out.
"""

from __future__ import annotations

import ctypes
import functools
import logging
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Mapping

import numpy as np

from .errors import WheelthermError
from .session import CORNERS

if TYPE_CHECKING:
    from .params import Phys

log = logging.getLogger(__name__)

REPO = Path(__file__).resolve().parents[2]
KIND_X, KIND_GAIN, KIND_RATIO, KIND_FLAGS = 0, 1, 2, 3
Q_SHIFT = {KIND_X: 16, KIND_GAIN: 40, KIND_RATIO: 32, KIND_FLAGS: 0}
C_TO_K = 273.15
ALL_CORNERS = 0b1111  # run_recorded's corners: bit c for corner c (FL FR RL RR)
AXLE_CORNERS = (0b0011, 0b1100)  # the front axle's corners, the rear's

# hostlib output -> CSV prediction channel (unit conversion from model units)
PREDICTION_CHANNELS = {
    "t_liner_k": "TLinerPred",
    "p_gauge_kpa": "pTyrePred",
    "t_gas_k": "TGasPred",
    "t_disc_k": "TDiscPred",
    "t_rim_k": "TRimPred",
    "t_bulk_k": "TBulkPred",
    "t_surf_k": "TSurfPred",
}


def library_path(kind: str) -> Path:
    env = os.environ.get(f"WHEELTHERM_LIB_{kind.upper()}")
    return Path(env) if env else REPO / "build" / "lib" / f"libwheeltherm_{kind}.so"


@dataclass(frozen=True)
class ParamField:
    name: str
    kind: int
    count: int
    offset: int


class CoreLibrary:
    """One build of the core (``ref`` or ``fix``) loaded through ctypes."""

    def __init__(self, kind: str) -> None:
        path = library_path(kind)
        if not path.exists():
            raise FileNotFoundError(f"{path} is missing: run `make build` first")
        self.kind = kind
        self.lib = ctypes.CDLL(str(path))
        lib = self.lib
        lib.wt_hl_is_double.restype = ctypes.c_int
        lib.wt_hl_in_cols.restype = ctypes.c_int
        lib.wt_hl_in_name.restype = ctypes.c_char_p
        lib.wt_hl_in_name.argtypes = [ctypes.c_int]
        lib.wt_hl_out_per_corner.restype = ctypes.c_int
        lib.wt_hl_out_name.restype = ctypes.c_char_p
        lib.wt_hl_out_name.argtypes = [ctypes.c_int]
        lib.wt_hl_out_q.argtypes = [ctypes.c_int]
        lib.wt_hl_params_size.restype = ctypes.c_size_t
        lib.wt_hl_run.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32, ctypes.c_void_p]
        lib.wt_hl_run.restype = ctypes.c_int
        lib.wt_hl_run_every.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32, ctypes.c_int32,
                                        ctypes.c_void_p]
        lib.wt_hl_run_every.restype = ctypes.c_int
        lib.wt_hl_run_quiet.argtypes = lib.wt_hl_run_every.argtypes
        lib.wt_hl_run_quiet.restype = ctypes.c_int
        lib.wt_hl_record.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32, ctypes.c_void_p,
                                     ctypes.c_void_p]
        lib.wt_hl_record.restype = ctypes.c_int
        lib.wt_hl_run_recorded.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p, ctypes.c_int32,
                                           ctypes.c_int32, ctypes.c_void_p]
        lib.wt_hl_run_recorded.restype = ctypes.c_int
        lib.wt_hl_run_recorded_corners.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_void_p,
                                                   ctypes.c_int32, ctypes.c_int32, ctypes.c_uint32,
                                                   ctypes.c_void_p]
        lib.wt_hl_run_recorded_corners.restype = ctypes.c_int
        lib.wt_hl_recording_size.restype = ctypes.c_size_t
        lib.wt_hl_tick_rec_size.restype = ctypes.c_size_t
        lib.wt_param_info.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_char_p),
                                      ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int),
                                      ctypes.POINTER(ctypes.c_size_t)]
        lib.wt_effect_name.restype = ctypes.c_char_p
        lib.wt_effect_name.argtypes = [ctypes.c_int]
        self.is_double = bool(lib.wt_hl_is_double())
        if self.is_double:
            # The physical schema and its compiler are only in the reference build.
            lib.wt_phys_info.argtypes = [ctypes.c_int, ctypes.POINTER(ctypes.c_char_p),
                                         ctypes.POINTER(ctypes.c_char_p), ctypes.POINTER(ctypes.c_int),
                                         ctypes.POINTER(ctypes.c_size_t), ctypes.POINTER(ctypes.c_int)]
            lib.wt_phys_defaults.argtypes = [ctypes.c_void_p]
            lib.wt_params_compile.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_char_p,
                                              ctypes.c_size_t]
            lib.wt_params_compile.restype = ctypes.c_int
        self.in_names = [lib.wt_hl_in_name(i).decode() for i in range(lib.wt_hl_in_cols())]
        n_out = lib.wt_hl_out_per_corner()
        self.out_names = [lib.wt_hl_out_name(i).decode() for i in range(n_out)]
        self.out_q = [lib.wt_hl_out_q(i) for i in range(n_out)]
        self.params_size = int(lib.wt_hl_params_size())
        self.param_fields = self._param_fields()
        self.effect_names = []
        while (name := lib.wt_effect_name(len(self.effect_names))) is not None:
            self.effect_names.append(name.decode())

    def param_axles(self) -> np.ndarray:
        """Per double of the compiled parameters (reference build): the axle
        it belongs to, or -1 for a field both axles share.  Every field of
        more than one element is per axle, axle-major (its count WT_AXLES
        times its per-axle count: wt_params.h), and the core reads an axle's
        part only for that axle's corners."""
        if not self.is_double:
            raise ValueError("the compiled doubles are the reference build's")
        if sum(f.count for f in self.param_fields) * 8 != self.params_size:
            raise RuntimeError("wt_params_t is not its fields' doubles alone")
        axles = np.full(self.params_size // 8, -1, dtype=np.int8)
        for f in self.param_fields:
            if f.count > 1:
                if f.count % len(AXLE_CORNERS):
                    raise RuntimeError(f"{f.name}: {f.count} elements, not per axle")
                per_axle = f.count // len(AXLE_CORNERS)
                axles[f.offset // 8: f.offset // 8 + f.count] = np.arange(f.count) // per_axle
        return axles

    def _param_fields(self) -> list[ParamField]:
        fields = []
        name, kind, count, off = ctypes.c_char_p(), ctypes.c_int(), ctypes.c_int(), ctypes.c_size_t()
        while self.lib.wt_param_info(len(fields), ctypes.byref(name), ctypes.byref(kind),
                                     ctypes.byref(count), ctypes.byref(off)) == 0:
            fields.append(ParamField(name.value.decode(), kind.value, count.value, off.value))
        return fields

    def run(self, params: ctypes.Array, raw_inputs: np.ndarray, every: int = 1,
            frames: bool = True) -> np.ndarray:
        """Run the batch: raw_inputs (n, in_cols) int32 -> (n, 4, out_per_corner) float64
        in model units.  With every > 1 only ticks 0, every, 2 every ... are
        returned (row j is tick j * every): the same values, 1/every of the
        memory.  ``frames=False``: the app packs and sends no output frame
        (``wt_hl_run_quiet``): the same outputs for a fifth less work.  The
        GIL is released during the run (ctypes), and the run keeps its state
        on its own stack: threads may run it side by side."""
        raw = self._check_raw(raw_inputs)
        if every < 1:
            raise ValueError(f"every must be >= 1, not {every}")
        n = raw.shape[0]
        n_out = len(self.out_names)
        out = np.zeros((-(-n // every), 4, n_out), dtype=np.float64 if self.is_double else np.int64)
        if not frames:
            rc = self.lib.wt_hl_run_quiet(ctypes.addressof(params), raw.ctypes.data, n, every,
                                          out.ctypes.data)
        elif every == 1:
            rc = self.lib.wt_hl_run(ctypes.addressof(params), raw.ctypes.data, n, out.ctypes.data)
        else:
            rc = self.lib.wt_hl_run_every(ctypes.addressof(params), raw.ctypes.data, n, every,
                                          out.ctypes.data)
        if rc != 0:
            raise RuntimeError(f"wt_hl_run failed ({rc})")
        if self.is_double:
            return out
        return out.astype(np.float64) / np.power(2.0, np.array(self.out_q, dtype=np.float64))

    def record(self, params: ctypes.Array, raw_inputs: np.ndarray) -> "Recording":
        """Run the app once over the session and keep what it handed the model
        each tick (``wt_hl_record``), for ``run_recorded``."""
        raw = self._check_raw(raw_inputs)
        rec = (ctypes.c_uint8 * int(self.lib.wt_hl_recording_size()))()
        ticks = np.zeros(raw.shape[0] * int(self.lib.wt_hl_tick_rec_size()), dtype=np.uint8)
        if self.lib.wt_hl_record(ctypes.addressof(params), raw.ctypes.data, raw.shape[0], rec,
                                 ticks.ctypes.data) != 0:
            raise RuntimeError("wt_hl_record failed")
        return Recording(self, rec, ticks, raw.shape[0])

    def run_recorded(self, params: ctypes.Array, recording: "Recording", every: int = 1,
                     upto: int | None = None, corners: int = ALL_CORNERS) -> np.ndarray | None:
        """The model alone over a recording's first ``upto`` ticks (all: None),
        every ``every``-th tick as ``run(..., every, frames=False)`` returns
        it, but only the prediction columns (``PREDICTION_CHANNELS``) and
        ``started`` are written (the others are 0).  None when these
        parameters would have made the app hand the model other inputs (its
        fields of ``WT_HL_APP_PARAMS`` differ from the recording's): run the
        app then.  ``corners`` (bit c: corner c): only those corners run
        (``wt_hl_run_recorded_corners``), the others' rows are as an
        unstarted corner's.  The GIL is released, as in ``run``."""
        if recording.lib is not self:
            raise ValueError("a recording of another build")
        n = recording.n_ticks if upto is None else min(upto, recording.n_ticks)
        if every < 1:
            raise ValueError(f"every must be >= 1, not {every}")
        out = np.zeros((-(-n // every), 4, len(self.out_names)),
                       dtype=np.float64 if self.is_double else np.int64)
        if corners == ALL_CORNERS:
            rc = self.lib.wt_hl_run_recorded(ctypes.addressof(params), recording.rec, recording.ticks.ctypes.data,
                                             n, every, out.ctypes.data)
        else:
            rc = self.lib.wt_hl_run_recorded_corners(ctypes.addressof(params), recording.rec,
                                                     recording.ticks.ctypes.data, n, every, corners,
                                                     out.ctypes.data)
        if rc == -2:
            return None
        if rc != 0:
            raise RuntimeError(f"wt_hl_run_recorded failed ({rc})")
        if self.is_double:
            return out
        return out.astype(np.float64) / np.power(2.0, np.array(self.out_q, dtype=np.float64))

    def _check_raw(self, raw_inputs: np.ndarray) -> np.ndarray:
        raw = np.ascontiguousarray(raw_inputs, dtype=np.int32)
        if raw.ndim != 2 or raw.shape[1] != len(self.in_names):
            raise ValueError(f"raw inputs must be (n, {len(self.in_names)})")
        return raw


@dataclass(frozen=True)
class Recording:
    """What the app handed the model over one session (``CoreLibrary.record``)."""
    lib: CoreLibrary
    rec: ctypes.Array
    ticks: np.ndarray
    n_ticks: int


@functools.cache
def library(kind: str = "ref") -> CoreLibrary:
    return CoreLibrary(kind)


def quantise_field(f: ParamField, values: np.ndarray) -> np.ndarray:
    """One field's doubles as the fixed build's integers (round to nearest);
    a value its type (int32, int64 for ratios, uint32 for flags) cannot hold
    is refused."""
    q = np.rint(np.asarray(values, dtype=np.float64) * float(1 << Q_SHIFT[f.kind]))
    if f.kind == KIND_FLAGS:
        lo, hi = 0.0, float(1 << 32)
    elif f.kind == KIND_RATIO:
        lo, hi = -float(1 << 63), float(1 << 63)
    else:
        lo, hi = -float(1 << 31), float(1 << 31)
    # hi is exclusive: 2^63 - 1 is not a double, and a double below 2^63 fits.
    if not np.isfinite(q).all() or (q < lo).any() or (q >= hi).any():
        raise WheelthermError(None, None, f.name, f"{values} does not fit its fixed-point format")
    return q.astype(np.int64)


def quantise(compiled: ctypes.Array, ref: CoreLibrary, fix: CoreLibrary) -> ctypes.Array:
    """A reference (double) compiled parameter set in the fixed build's layout and
    Q formats."""
    values = np.frombuffer(compiled, dtype=np.float64)
    buf = (ctypes.c_uint8 * fix.params_size)()
    fixed_fields = {f.name: f for f in fix.param_fields}
    for f in ref.param_fields:
        ff = fixed_fields[f.name]
        q = quantise_field(f, values[f.offset // 8: f.offset // 8 + f.count])
        if f.kind == KIND_FLAGS:
            dtype: type[np.integer] = np.uint32
        else:
            dtype = np.int64 if f.kind == KIND_RATIO else np.int32
        np.frombuffer(buf, dtype=dtype, count=f.count, offset=ff.offset)[:] = q.astype(dtype)
    return buf


class Model:
    """A compiled parameter set bound to one build of the core."""

    def __init__(self, phys: "Phys", kind: str = "ref") -> None:
        self.phys = phys
        self.ref = library("ref")
        self.compiled = phys.compile(self.ref)
        self.kind = kind
        if kind == "ref":
            self.lib = self.ref
            self.params = self.compiled
        elif kind == "fix":
            self.lib = library("fix")
            self.params = quantise(self.compiled, self.ref, self.lib)
        else:
            raise ValueError(f"unknown build {kind!r}")

    def run_raw(self, raw_inputs: np.ndarray, every: int = 1, frames: bool = True) -> np.ndarray:
        return self.lib.run(self.params, raw_inputs, every, frames)

    def run(self, channels: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
        """Run over a 100 Hz session (CSV channel names, CSV units) and return the
        prediction channels (``TLinerPredFL`` ...) in CSV units, NaN before a
        corner started, plus the estimator's loads (``FzFL``, ``qBrakeFL`` ...),
        vehicle state (``vVehicle``, ``aLatVehicle``) and the app's Status
        (``ModelState``, ``stWheelFL`` ..., ``Bounded``, ``satCount`` ...)."""
        from .inputs import raw_input_matrix

        out = self.run_raw(raw_input_matrix(channels, self.lib.in_names))
        return outputs_to_channels(out, self.lib.out_names)


LOAD_CHANNELS = {
    "fz_n": "Fz", "fx_n": "Fx", "fy_n": "Fy", "v_slide_long_ms": "vSlideLong",
    "q_brake_w": "qBrake", "q_fp_w": "qFP", "q_sel_w": "qSEL",
}
# the estimator's vehicle speed [m/s] and lateral acceleration [m/s^2]
VEHICLE_CHANNELS = {"v_x_ms": "vVehicle", "a_y_ms2": "aLatVehicle"}
# the app's Status of each tick: per corner (input statuses as the DBC's VAL_
# numbers, what the model received) ...
STATUS_CORNER_CHANNELS = {"st_wheel": "stWheel", "st_tpms": "stTpms", "omega_in_rad_s": "nWheelIn"}
# ... and of the vehicle (flags; the app's running totals, not wrapping)
STATUS_CHANNELS = {
    "model_state": "ModelState", "st_imu": "stImu", "implausible": "Implausible", "bounded": "Bounded",
    "overrun_ticks": "overrunTicks", "lost_ticks": "lostTicks", "clamps": "clampTotal",
    "not_available": "notAvailableTotal", "sat_count": "satCount",
}


def model_to_csv_units(output: str, values: np.ndarray) -> np.ndarray:
    """A prediction output of the core (K, kPa gauge) in CSV units (degC, bar gauge)."""
    return values / 100.0 if output == "p_gauge_kpa" else values - C_TO_K


def outputs_to_channels(out: np.ndarray, out_names: list[str]) -> dict[str, np.ndarray]:
    col = {name: i for i, name in enumerate(out_names)}
    result: dict[str, np.ndarray] = {}
    for c, corner in enumerate(CORNERS):
        started = out[:, c, col["started"]] > 0
        for name, channel in PREDICTION_CHANNELS.items():
            v = model_to_csv_units(name, out[:, c, col[name]])
            v[~started] = np.nan
            result[f"{channel}{corner}"] = v
        for name, channel in LOAD_CHANNELS.items():
            result[f"{channel}{corner}"] = out[:, c, col[name]].copy()
        for name, channel in STATUS_CORNER_CHANNELS.items():
            result[f"{channel}{corner}"] = out[:, c, col[name]].copy()
    for name, channel in VEHICLE_CHANNELS.items():
        result[channel] = out[:, 0, col[name]].copy()
    for name, channel in STATUS_CHANNELS.items():
        result[channel] = out[:, 0, col[name]].copy()
    return result
