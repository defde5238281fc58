"""The recorded mutation score (tests/mutation/baseline.json): what `make bench`
reports without a fresh `make mutate`, and when a recorded run still holds."""

from __future__ import annotations

import copy
import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(REPO / "tools"))

import bench  # noqa: E402
import mutate  # noqa: E402

RECORDED = REPO / "tests" / "mutation" / "baseline.json"


@pytest.fixture()
def recorded() -> dict:
    return json.loads(RECORDED.read_text())


def _write(tmp_path: Path, run: dict) -> Path:
    path = tmp_path / "baseline.json"
    path.write_text(json.dumps(run))
    return path


def test_recorded_run_names_its_commit_and_sources(recorded: dict) -> None:
    measured = recorded["measured"]
    assert len(measured["commit"].split("+")[0]) == 40
    assert sorted(measured["sources_sha256"]) == sorted(mutate.MUTATED)


def test_bench_reports_the_recorded_run_without_a_fresh_one(monkeypatch, tmp_path, recorded) -> None:
    monkeypatch.setattr(bench, "MUTATION_RESULTS", tmp_path / "absent.json")
    monkeypatch.setattr(bench, "MUTATION_RECORDED", RECORDED)
    figures = bench.mutation_score()
    assert figures["source"].startswith("recorded")
    assert figures["measured_on_commit"] == recorded["measured"]["commit"]
    changed = mutate.changed_sources(recorded["measured"])
    assert figures["firmware_changed_since"] is bool(changed)
    for d, v in recorded["directories"].items():
        assert figures[f"{d}.killed_of_valid"] == f"{v['killed']}/{v['killed'] + v['survived']}"
    killed = sum(v["killed"] for v in recorded["directories"].values())
    assert figures["firmware.killed_of_non_equivalent"].split("/")[0] == str(killed)


def test_bench_says_when_the_firmware_changed_since(monkeypatch, tmp_path, recorded) -> None:
    run = copy.deepcopy(recorded)
    run["measured"]["sources_sha256"] = mutate.source_hashes()   # as if measured on today's tree
    monkeypatch.setattr(bench, "MUTATION_RESULTS", tmp_path / "absent.json")
    monkeypatch.setattr(bench, "MUTATION_RECORDED", _write(tmp_path, run))
    figures = bench.mutation_score()
    assert figures["firmware_changed_since"] is False
    assert figures["changed_sources"] == "none"
    run["measured"]["sources_sha256"]["firmware/app/wt_app.c"] = "0" * 64
    _write(tmp_path, run)
    figures = bench.mutation_score()
    assert figures["firmware_changed_since"] is True
    assert figures["changed_sources"] == "firmware/app/wt_app.c"


def test_fresh_results_win_over_the_record(monkeypatch, tmp_path, recorded) -> None:
    fresh = copy.deepcopy(recorded)
    fresh["directories"]["firmware/core"]["killed"] -= 1
    fresh["directories"]["firmware/core"]["survived"] += 1
    path = tmp_path / "results.json"
    path.write_text(json.dumps(fresh))
    monkeypatch.setattr(bench, "MUTATION_RESULTS", path)
    figures = bench.mutation_score()
    assert figures["source"].startswith("fresh")
    v = fresh["directories"]["firmware/core"]
    assert figures["firmware/core.killed_of_valid"] == f"{v['killed']}/{v['killed'] + v['survived']}"
    assert "age_h" in figures


def test_recheck_refuses_changed_firmware(recorded) -> None:
    run = copy.deepcopy(recorded)
    run["measured"]["sources_sha256"] = dict(mutate.source_hashes(), **{"firmware/core/wt_model.c": "0" * 64})
    with pytest.raises(SystemExit, match="firmware/core/wt_model.c"):
        mutate.recheck(run)
