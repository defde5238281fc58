#!/usr/bin/env python3
"""Generate wt_can_scale.h: exact raw <-> model-unit maps for every DBC signal.

For each signal the header defines, with NAME the signal name upper-cased,

    WT_CAN_<NAME>_NUM, _DEN, _OFF   model = (raw * NUM + OFF) / DEN, exactly
    WT_CAN_<NAME>_RAW_MIN, _RAW_MAX the DBC [min|max] in raw units (ceil/floor),
                                    intersected with what the raw field holds
    WT_CAN_<NAME>_RAW_NA            "not available": the field's all-ones top (or
                                    its bottom) when it lies outside [min|max]

and for each message WT_CAN_<MSG>_FRAME_ID (cantools' --node output omits the
messages the node does not use, such as Sync).  The maps are built with
fractions.Fraction from the DBC's decimal scale and offset and the unit change
to model units, so no rounding enters the constants: the firmware's
wt_x_from_raw()/wt_x_to_raw() (wt_num.h) do the one rounding.

Model units: degC -> K, pressures of the tyre -> kPa, brake pressure stays
bar, % -> fraction, rad/s and m/s^2 unchanged, unit-less values unchanged.
"""
from __future__ import annotations

import argparse
import logging
import math
import sys
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import cantools

log = logging.getLogger("dbc_scale")

INT32_MIN = -(2**31)
INT32_MAX = 2**31 - 1

_KELVIN_OFFSET = Fraction("273.15")


@dataclass(frozen=True)
class Scale:
    num: int
    den: int
    off: int
    raw_min: int
    raw_max: int
    raw_na: int | None = None  # the "not available" code: an extreme of the field outside [min|max]


class DbcScaleError(Exception):
    pass


def unit_to_model(signal_name: str, unit: str | None) -> tuple[Fraction, Fraction]:
    """Factor and offset taking a value in the DBC unit to the model unit."""
    u = (unit or "").strip()
    if u == "degC":
        return Fraction(1), _KELVIN_OFFSET
    if u == "bar":
        # brake line pressure stays in bar (brake_torque_per_bar); tyre pressures go to kPa
        if signal_name.startswith("pBrake"):
            return Fraction(1), Fraction(0)
        if signal_name.startswith("pTyre"):
            return Fraction(100), Fraction(0)
        raise DbcScaleError(f"signal {signal_name}: no model unit known for a 'bar' signal")
    if u == "%":
        return Fraction(1, 100), Fraction(0)
    if u in ("rad/s", "m/s^2", ""):
        return Fraction(1), Fraction(0)
    raise DbcScaleError(f"signal {signal_name}: unit '{u}' has no model unit")


def _dbc_fraction(value: float) -> Fraction:
    # cantools hands out floats; their shortest repr is the decimal the DBC wrote
    return Fraction(repr(value))


def _int32(name: str, what: str, v: int) -> int:
    if not INT32_MIN <= v <= INT32_MAX:
        raise DbcScaleError(f"signal {name}: {what} = {v} does not fit int32")
    return v


def signal_scale(sig: cantools.database.can.Signal) -> Scale:
    scale = _dbc_fraction(sig.scale)
    offset = _dbc_fraction(sig.offset)
    if scale == 0:
        raise DbcScaleError(f"signal {sig.name}: scale is 0")
    factor, model_off = unit_to_model(sig.name, sig.unit)
    # model = (raw * scale + offset) * factor + model_off
    a = scale * factor
    b = offset * factor + model_off
    den = math.lcm(a.denominator, b.denominator)
    num = a * den
    off = b * den
    assert num.denominator == 1 and off.denominator == 1

    if sig.is_signed:
        type_min, type_max = -(2 ** (sig.length - 1)), 2 ** (sig.length - 1) - 1
    else:
        type_min, type_max = 0, 2**sig.length - 1
    raw_lo, raw_hi = type_min, type_max
    if sig.minimum is not None and sig.maximum is not None and sig.minimum != sig.maximum:
        r1 = (_dbc_fraction(sig.minimum) - offset) / scale
        r2 = (_dbc_fraction(sig.maximum) - offset) / scale
        lo, hi = (r1, r2) if r1 <= r2 else (r2, r1)
        raw_lo = max(type_min, math.ceil(lo))
        raw_hi = min(type_max, math.floor(hi))
        if raw_lo > raw_hi:
            raise DbcScaleError(f"signal {sig.name}: [min|max] holds no raw value")
    # the same rule as wheeltherm.logio.not_available_raw: the field's top, else its bottom
    raw_na = next((r for r in (type_max, type_min) if not raw_lo <= r <= raw_hi), None)
    return Scale(
        raw_na=raw_na,
        num=_int32(sig.name, "NUM", int(num)),
        den=_int32(sig.name, "DEN", den),
        off=_int32(sig.name, "OFF", int(off)),
        raw_min=_int32(sig.name, "RAW_MIN", raw_lo),
        raw_max=_int32(sig.name, "RAW_MAX", raw_hi),
    )


def _c_int(v: int) -> str:
    # INT32_MIN cannot be written as a negated literal of type int
    return f"({v})" if v != INT32_MIN else "(-2147483647 - 1)"


def render(dbc_path: Path) -> str:
    try:
        db = cantools.database.load_file(str(dbc_path))
    except Exception as exc:  # cantools raises several unrelated types
        raise DbcScaleError(f"{dbc_path}: cannot load: {exc}") from exc
    lines = [
        "/*",
        f" * wt_can_scale.h - generated by tools/dbc_scale.py from {dbc_path.name}; do not edit.",
        " *",
        " * Per signal: model = (raw * NUM + OFF) / DEN exactly (model units: K, kPa for",
        " * tyre pressures, bar for brake pressure, fractions for %, SI otherwise), and the",
        " * DBC [min|max] in raw units.  Use with wt_x_from_raw()/wt_x_to_raw() (wt_num.h).",
        " */",
        "#ifndef WT_CAN_SCALE_H",
        "#define WT_CAN_SCALE_H",
        "",
    ]
    seen: dict[str, tuple[Scale, str]] = {}
    for msg in sorted(db.messages, key=lambda m: m.frame_id):
        mname = msg.name.upper()
        lines.append(f"#define WT_CAN_{mname}_FRAME_ID (0x{msg.frame_id:03X}u)")
        for sig in msg.signals:
            sc = signal_scale(sig)
            key = sig.name.upper()
            if key in seen:
                # E2E fields repeat in every output frame with the same layout
                if seen[key][0] != sc:
                    raise DbcScaleError(
                        f"signal {sig.name} in {msg.name} scales differently from the one in {seen[key][1]}"
                    )
                continue
            seen[key] = (sc, msg.name)
            unit = sig.unit or "-"
            lines += [
                f"/* {msg.name}.{sig.name} [{unit}] */",
                f"#define WT_CAN_{key}_NUM     {_c_int(sc.num)}",
                f"#define WT_CAN_{key}_DEN     {_c_int(sc.den)}",
                f"#define WT_CAN_{key}_OFF     {_c_int(sc.off)}",
                f"#define WT_CAN_{key}_RAW_MIN {_c_int(sc.raw_min)}",
                f"#define WT_CAN_{key}_RAW_MAX {_c_int(sc.raw_max)}",
            ]
            if sc.raw_na is not None:
                lines.append(f"#define WT_CAN_{key}_RAW_NA  {_c_int(sc.raw_na)}")
        lines.append("")
    lines += ["#endif /* WT_CAN_SCALE_H */", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    logging.basicConfig(level=logging.INFO, format="dbc_scale: %(message)s")
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dbc", type=Path, help="the DBC file")
    ap.add_argument("-o", "--output", type=Path, required=True, help="header to write")
    args = ap.parse_args(argv)
    try:
        text = render(args.dbc)
    except DbcScaleError as exc:
        log.error("%s", exc)
        return 2
    # write next to the target first, so a failure never leaves half a header behind
    tmp = args.output.with_suffix(args.output.suffix + ".tmp")
    args.output.parent.mkdir(parents=True, exist_ok=True)
    tmp.write_text(text)
    tmp.replace(args.output)
    return 0


if __name__ == "__main__":
    sys.exit(main())
