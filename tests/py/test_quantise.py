"""The one quantisation of compiled parameters into the fixed build's integers
(core.quantise_field), used by the ctypes fixed build and by tools/paramgen.py."""

from __future__ import annotations

import pytest

from wheeltherm.core import KIND_FLAGS, KIND_GAIN, KIND_RATIO, KIND_X, Q_SHIFT, ParamField, quantise_field
from wheeltherm.errors import WheelthermError


def field(kind: int) -> ParamField:
    return ParamField(f"k{kind}", kind, 1, 0)


@pytest.mark.parametrize("kind", [KIND_X, KIND_GAIN])
def test_int32_limits(kind: int) -> None:
    step = 1.0 / (1 << Q_SHIFT[kind])
    assert quantise_field(field(kind), [-(2**31) * step]).tolist() == [-(2**31)]
    assert quantise_field(field(kind), [(2**31 - 1) * step]).tolist() == [2**31 - 1]
    for v in ((2**31) * step, (-(2**31) - 1) * step):
        with pytest.raises(WheelthermError, match=f"k{kind}: .*does not fit"):
            quantise_field(field(kind), [v])


def test_ratio_is_int64() -> None:
    step = 1.0 / (1 << Q_SHIFT[KIND_RATIO])
    assert quantise_field(field(KIND_RATIO), [(2**40) * step]).tolist() == [2**40]
    assert quantise_field(field(KIND_RATIO), [-(2.0**63) * step]).tolist() == [-(2**63)]
    with pytest.raises(WheelthermError):
        quantise_field(field(KIND_RATIO), [(2.0**63) * step])


def test_flags_are_uint32() -> None:
    assert quantise_field(field(KIND_FLAGS), [0.0, 2.0**32 - 1]).tolist() == [0, 2**32 - 1]
    for v in (-1.0, 2.0**32):
        with pytest.raises(WheelthermError, match="does not fit"):
            quantise_field(field(KIND_FLAGS), [v])


def test_not_a_number_does_not_fit() -> None:
    with pytest.raises(WheelthermError):
        quantise_field(field(KIND_X), [float("nan")])
