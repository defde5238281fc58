"""The wheeltherm console script: verbs, exit status 2 on bad input, nothing overwritten."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from test_session import make_session

from wheeltherm import cli
from wheeltherm.session import read_session, write_session

from realdata import REALDATA as REAL  # noqa: E402
from wheeltherm.logio import load_dbc  # noqa: E402


@pytest.fixture()
def csv_path(tmp_path: Path) -> Path:
    path = tmp_path / "session.csv"
    write_session(path, make_session(3.0))
    return path


def _one_error_line(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.parametrize("suffix", [".log", ".asc", ".blf", ".trc"])
def test_csv2log_log2csv_round_trip(tmp_path: Path, csv_path: Path, suffix: str) -> None:
    log = tmp_path / f"s{suffix}"
    back = tmp_path / "back.csv"
    assert cli.main(["csv2log", str(csv_path), str(log)]) == 0
    assert cli.main(["log2csv", str(log), str(back)]) == 0
    a, b = read_session(csv_path), read_session(back)
    np.testing.assert_allclose(b["nWheelRR"], a["nWheelRR"], atol=0.005 + 1e-9)
    np.testing.assert_allclose(b["pTyreFL"], a["pTyreFL"], atol=0.0005 + 1e-9)
    # a prediction goes out at its message's DBC cycle time (PredA: 100 ms),
    # held between: equal at the rows it was sent at
    step = load_dbc().get_message_by_name("PredARL").cycle_time // 10
    np.testing.assert_allclose(b["TLinerPredRL"][::step], a["TLinerPredRL"][::step], atol=0.005 + 1e-9)


def test_bad_csv_exits_2_and_writes_nothing(
    tmp_path: Path, csv_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lines = csv_path.read_text().splitlines()
    header = lines[0].split(",")
    row = lines[7].split(",")
    row[header.index("pBrakeF")] = "12x"
    lines[7] = ",".join(row)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    out = tmp_path / "out.log"
    assert cli.main(["csv2log", str(bad), str(out)]) == cli.EXIT_BAD_INPUT
    assert _one_error_line(capsys) == f"wheeltherm: {bad}:8: pBrakeF: not a number: '12x'"
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "session.csv"]


def test_missing_column_exits_2(
    tmp_path: Path, csv_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    lines = csv_path.read_text().splitlines()
    keep = [i for i, n in enumerate(lines[0].split(",")) if n != "TTrack"]
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(",".join(r.split(",")[i] for i in keep) for r in lines) + "\n")
    assert cli.main(["csv2log", str(bad), str(tmp_path / "o.blf")]) == 2
    assert f"{bad}:1: TTrack: required column missing" in _one_error_line(capsys)
    assert not (tmp_path / "o.blf").exists()


def test_existing_output_is_not_overwritten(
    tmp_path: Path, csv_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out.asc"
    out.write_text("precious")
    assert cli.main(["csv2log", str(csv_path), str(out)]) == 2
    assert "exists; not overwritten" in _one_error_line(capsys)
    assert out.read_text() == "precious"
    assert cli.main(["csv2log", "--force", str(csv_path), str(out)]) == 0
    assert out.read_text() != "precious"


def test_csv_is_not_a_log_format(
    tmp_path: Path, csv_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert cli.main(["csv2log", str(csv_path), str(tmp_path / "x.csv")]) == 2
    assert "not a CAN log format" in _one_error_line(capsys)
    assert cli.main(["log2csv", str(csv_path), str(tmp_path / "y.csv")]) == 2
    assert "not a CAN log format" in _one_error_line(capsys)
    assert not (tmp_path / "x.csv").exists() and not (tmp_path / "y.csv").exists()


def test_foreign_log_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log = REAL / "civic-type-r-turnonanddrive.log"
    out = tmp_path / "civic.csv"
    assert cli.main(["log2csv", str(log), str(out)]) == 2
    assert f"{log}: no input frames for dbc/wheeltherm.dbc" in _one_error_line(capsys)
    assert not out.exists()


def test_garbage_log_line_exits_2(
    tmp_path: Path, csv_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "s.log"
    assert cli.main(["csv2log", str(csv_path), str(log)]) == 0
    lines = log.read_text().splitlines(keepends=True)
    lines[99] = "(0.2) can0 100#ZZ\n"
    log.write_text("".join(lines))
    out = tmp_path / "out.csv"
    assert cli.main(["log2csv", str(log), str(out)]) == 2
    assert f"{log}:100: " in _one_error_line(capsys)
    assert not out.exists()


def test_truncated_log_needs_allow_partial(
    tmp_path: Path, csv_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "s.blf"
    assert cli.main(["csv2log", str(csv_path), str(log)]) == 0
    data = log.read_bytes()
    log.write_bytes(data[: len(data) * 2 // 3])
    out = tmp_path / "out.csv"
    assert cli.main(["log2csv", str(log), str(out)]) == 2
    assert "--allow-partial" in _one_error_line(capsys)
    assert not out.exists()
    assert cli.main(["log2csv", "--allow-partial", str(log), str(out)]) == 0
    assert 0 < len(read_session(out)) < len(read_session(csv_path))


def test_a_listed_verb_module_that_does_not_import_fails_loudly(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    monkeypatch.setattr(cli, "VERB_MODULES", [*cli.VERB_MODULES, "wheeltherm.no_such_verb"])
    with pytest.raises(ModuleNotFoundError):
        cli.main(["csv2log", "a.csv", "b.log"])


def test_console_script_runs() -> None:
    script = Path(sys.executable).with_name("wheeltherm")
    done = subprocess.run([str(script), "--help"], capture_output=True, text=True, timeout=60)
    assert done.returncode == 0
    assert "csv2log" in done.stdout and "log2csv" in done.stdout


def test_log2csv_summary_counts_decode_problems(
    tmp_path: Path, csv_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    log = tmp_path / "s.log"
    assert cli.main(["csv2log", str(csv_path), str(log)]) == 0
    capsys.readouterr()
    assert cli.main(["log2csv", str(log), str(tmp_path / "back.csv")]) == 0
    out = capsys.readouterr().out
    assert ("0 CRC errors, 0 alive-counter jumps, 0 frames shorter than their message, "
            "0 values outside the DBC range") in out
