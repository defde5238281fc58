"""Session CSV contract: catalogue vs DBC, reading, writing, bad input, resampling."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from wheeltherm.errors import WheelthermError
from wheeltherm.logio import load_dbc
from wheeltherm.session import (
    CHANNELS,
    CORNERS,
    REQUIRED,
    Kind,
    Session,
    hold,
    read_session,
    resample,
    write_session,
)

PRED_PREFIXES = ("TLinerPred", "pTyrePred", "TGasPred", "TDiscPred", "TRimPred", "TBulkPred",
                 "TSurfPred")


def make_session(seconds: float = 5.0, measured: bool = True, preds: bool = True) -> Session:
    """A synthetic session that moves every channel, TPMS held at 1 Hz like the sensor."""
    t = np.arange(int(round(seconds * 100))) / 100.0
    ch: dict[str, np.ndarray] = {}
    tpms_t = np.floor(t)
    for i, c in enumerate(CORNERS):
        ch[f"nWheel{c}"] = 100 + 20 * np.sin(t / 3 + i)
        ch[f"blanking{c}"] = np.full_like(t, 25.0 * i)
        ch[f"pTyre{c}"] = np.round(1.8 + 0.01 * tpms_t + 0.001 * i, 3)
        ch[f"TTyreGas{c}"] = np.round(30 + 0.5 * tpms_t + i, 1)
        if measured:
            ch[f"TLiner{c}"] = 40 + np.sin(t) + i
            ch[f"TDisc{c}"] = 300 + 50 * np.sin(t / 2) + i
        if preds:
            for k, p in enumerate(PRED_PREFIXES):
                base = 2.0 if p == "pTyrePred" else 50.0 + 10 * k
                ch[p + c] = base + 0.1 * np.sin(t + i)
    ch["pBrakeF"] = np.clip(80 * np.sin(t), 0, None)
    ch["pBrakeR"] = 0.6 * ch["pBrakeF"]
    ch["aLong"] = -3 * np.sin(t)
    ch["aLat"] = 5 * np.cos(t / 2)
    ch["TAir"] = np.full_like(t, 21.3)
    ch["TTrack"] = np.full_like(t, 35.0)
    return Session(t, ch)


def write_csv(path: Path, header: list[str], rows: list[list[str]]) -> Path:
    path.write_text(",".join(header) + "\n" + "".join(",".join(r) + "\n" for r in rows))
    return path


def minimal_rows(n: int = 3) -> tuple[list[str], list[list[str]]]:
    header = list(REQUIRED)
    rows = [[f"{0.01 * i:.2f}"] + ["1"] * (len(header) - 1) for i in range(n)]
    return header, rows


def test_every_channel_is_a_dbc_signal_with_the_same_unit() -> None:
    dbc = load_dbc()
    signals = {s.name: s for m in dbc.messages for s in m.signals}
    for name, ch in CHANNELS.items():
        if name == "time":
            continue
        assert name in signals, name
        assert (signals[name].unit or "") == ch.unit, name


def test_catalogue_has_the_issue_contract() -> None:
    assert len([n for n, c in CHANNELS.items() if c.kind is Kind.PREDICTION]) == 28
    for c in CORNERS:
        assert CHANNELS[f"pTyre{c}"].required and CHANNELS[f"pTyre{c}"].kind is Kind.TPMS
        assert not CHANNELS[f"TLiner{c}"].required
    assert not CHANNELS["aLat"].required and CHANNELS["pBrakeF"].required


def test_write_then_read_round_trip(tmp_path: Path) -> None:
    s = make_session(2.0)
    s.channels["TLinerFL"][::3] = np.nan
    write_session(tmp_path / "s.csv", s)
    r = read_session(tmp_path / "s.csv")
    assert r.names == s.names
    for n in s.names:
        np.testing.assert_allclose(r[n], s[n], rtol=1e-9, equal_nan=True)
    assert list(tmp_path.iterdir()) == [tmp_path / "s.csv"]


def test_missing_required_column(tmp_path: Path) -> None:
    header, rows = minimal_rows()
    i = header.index("pBrakeR")
    del header[i]
    for r in rows:
        del r[i]
    with pytest.raises(WheelthermError) as e:
        read_session(write_csv(tmp_path / "s.csv", header, rows))
    assert (e.value.line, e.value.field) == (1, "pBrakeR")
    assert str(e.value).startswith(f"{tmp_path / 's.csv'}:1: pBrakeR: required column missing")


def test_non_numeric_cell_names_line_and_column(tmp_path: Path) -> None:
    header, rows = minimal_rows(5)
    rows[3][header.index("TTrack")] = "warm"
    with pytest.raises(WheelthermError) as e:
        read_session(write_csv(tmp_path / "s.csv", header, rows))
    assert (e.value.line, e.value.field) == (5, "TTrack")
    assert "warm" in e.value.message


@pytest.mark.parametrize("cell", ["nan", "inf", "1_000", "0x10", "1e999"])
def test_numbers_python_would_take_are_rejected(tmp_path: Path, cell: str) -> None:
    header, rows = minimal_rows()
    header.append("TLinerFL")
    for r in rows:
        r.append("40")
    rows[1][-1] = cell
    with pytest.raises(WheelthermError) as e:
        read_session(write_csv(tmp_path / "s.csv", header, rows))
    assert (e.value.line, e.value.field) == (3, "TLinerFL")


def test_empty_cells_only_in_optional_channels(tmp_path: Path) -> None:
    header, rows = minimal_rows()
    header.append("TDiscRR")
    for r in rows:
        r.append("")
    rows[2][-1] = "410.5"
    s = read_session(write_csv(tmp_path / "ok.csv", header, rows))
    assert np.isnan(s["TDiscRR"][:2]).all() and s["TDiscRR"][2] == 410.5
    rows[1][header.index("nWheelRL")] = ""
    with pytest.raises(WheelthermError) as e:
        read_session(write_csv(tmp_path / "bad.csv", header, rows))
    assert (e.value.line, e.value.field) == (3, "nWheelRL")


def test_time_must_increase(tmp_path: Path) -> None:
    header, rows = minimal_rows(4)
    rows[2][0] = rows[1][0]
    with pytest.raises(WheelthermError) as e:
        read_session(write_csv(tmp_path / "s.csv", header, rows))
    assert (e.value.line, e.value.field) == (4, "time")


def test_empty_file_and_header_only(tmp_path: Path) -> None:
    (tmp_path / "empty.csv").write_text("")
    with pytest.raises(WheelthermError) as e:
        read_session(tmp_path / "empty.csv")
    assert e.value.line == 1 and "empty" in e.value.message
    header, _ = minimal_rows()
    with pytest.raises(WheelthermError) as e:
        read_session(write_csv(tmp_path / "h.csv", header, []))
    assert e.value.line == 2 and "no data rows" in e.value.message


def test_ragged_row_and_duplicate_column(tmp_path: Path) -> None:
    header, rows = minimal_rows()
    rows[1] = rows[1][:-1]
    with pytest.raises(WheelthermError) as e:
        read_session(write_csv(tmp_path / "r.csv", header, rows))
    assert e.value.line == 3
    header, rows = minimal_rows()
    header.append("TAir")
    for r in rows:
        r.append("3")
    with pytest.raises(WheelthermError) as e:
        read_session(write_csv(tmp_path / "d.csv", header, rows))
    assert (e.value.line, e.value.field) == (1, "TAir")


def test_unknown_columns_are_ignored(tmp_path: Path) -> None:
    header, rows = minimal_rows()
    header.append("gear")
    for r in rows:
        r.append("3")
    s = read_session(write_csv(tmp_path / "s.csv", header, rows))
    assert "gear" not in s


def test_write_refuses_to_overwrite(tmp_path: Path) -> None:
    out = tmp_path / "s.csv"
    out.write_text("precious\n")
    with pytest.raises(WheelthermError) as e:
        write_session(out, make_session(0.5))
    assert e.value.path == str(out)
    assert out.read_text() == "precious\n"
    write_session(out, make_session(0.5), overwrite=True)
    assert read_session(out).time.size == 50
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.csv"]


def test_hold_and_resample_to_100_hz() -> None:
    t_src = np.array([0.0, 1.0, 2.0])
    v_src = np.array([1.0, 2.0, 3.0])
    t = np.array([-0.5, 0.0, 0.5, 0.999, 1.0 - 1e-7, 1.5, 2.0, 7.0])
    np.testing.assert_array_equal(hold(t_src, v_src, t), [np.nan, 1, 1, 1, 2, 2, 3, 3])
    s = Session(np.array([0.0, 0.013, 0.05]), {"TAir": np.array([10.0, 11.0, 12.0])})
    r = resample(s)
    np.testing.assert_allclose(r.time, np.arange(6) / 100)
    np.testing.assert_array_equal(r["TAir"], [10, 10, 11, 11, 11, 12])
