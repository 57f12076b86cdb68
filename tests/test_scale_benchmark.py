"""The scaling benchmark (benchmarks/scale): a tiny run end to end, its merge and its fit."""

from __future__ import annotations

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path
from types import ModuleType

import pytest

SCALE = Path(__file__).resolve().parent.parent / "benchmarks" / "scale"


def _module(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(f"scale_{name}", SCALE / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _run(out: Path, *options: str) -> list[dict]:
    command = [sys.executable, str(SCALE / "run.py"), "--out-dir", str(out), *options]
    subprocess.run(command, check=True, capture_output=True, text=True, timeout=300)
    return json.loads((out / "results.json").read_text())["runs"]


@pytest.mark.solver
def test_tiny_run_rows_are_consistent(tmp_path: Path) -> None:
    """400 sensors with four grid docks and with one: every row complete and consistent."""
    options = ["--sizes", "400", "--docks", "both", "--dock-grid-m", "1200"]
    runs = _run(tmp_path, *options, "--routing-time-limit", "2")
    assert {(r["sensors"], r["docks"]) for r in runs} == {(400, "grid"), (400, "one")}
    by_docks = {r["docks"]: r for r in runs}
    # side 5 km * sqrt(400 / 2000) = 2236 m: two 1200 m cells a side
    assert by_docks["grid"]["n_docks"] == 4 and by_docks["one"]["n_docks"] == 1
    for r in runs:
        assert r["outcome"] == "done", r
        assert 0 < r["chs_served"] <= r["chs_reachable"] <= r["chs"]
        assert math.isclose(r["served_share"], r["chs_served"] / r["chs_reachable"], abs_tol=1e-4)
        assert r["sensors_in_served_chs"] <= 400
        assert r["uavs"] >= 1 and r["energy_kj"] > 0
        assert r["components"] >= 1 and 0 <= r["coupled"] <= r["components"]
        for stage in ("field", "clustering", "instance", "routing"):
            assert r[f"{stage}_s"] > 0
            assert 0 < r[f"{stage}_peak_mb"] <= r["peak_mb"]
        assert r["wall_s"] >= sum(r[f"{s}_s"] for s in ("field", "clustering", "routing"))
    # one dock: the document is built and the independent checker accepts it
    assert by_docks["one"]["check"] == "valid" and by_docks["one"]["violations"] == 0
    assert by_docks["grid"]["check"] in ("valid", "not available for several docks")
    csv_lines = (tmp_path / "results.csv").read_text().splitlines()
    assert len(csv_lines) == 3 and csv_lines[0].startswith("sensors,docks,pipeline")


def test_run_over_the_wall_limit_is_recorded_not_hung(tmp_path: Path) -> None:
    """A run past its wall limit is killed and its row says so."""
    runs = _run(tmp_path, "--sizes", "400", "--docks", "one", "--wall-limit", "0.2")
    (row,) = runs
    assert row["outcome"] == "over time" and "killed after 0.2 s" in row["error"]
    assert row["wall_s"] < 60


def test_merge_replaces_rows_by_key(tmp_path: Path) -> None:
    """A rerun replaces the rows of its (sensors, docks, pipeline) and keeps the others."""
    run = _module("run")
    first = [
        {"sensors": 500, "docks": d, "pipeline": "algo1+tabu", "chs": 1} for d in ("grid", "one")
    ]
    run.merge(tmp_path, first, {"command": "first"})
    again = {"sensors": 500, "docks": "one", "pipeline": "algo1+tabu", "chs": 2}
    other = {"sensors": 500, "docks": "one", "pipeline": "kmeans+tabu", "chs": 3}
    run.merge(tmp_path, [again, other], {"command": "second"})
    data = json.loads((tmp_path / "results.json").read_text())
    got = {(r["docks"], r["pipeline"]): r["chs"] for r in data["runs"]}
    assert got == {("grid", "algo1+tabu"): 1, ("one", "algo1+tabu"): 2, ("one", "kmeans+tabu"): 3}
    assert [m["command"] for m in data["meta"]] == ["first", "second"]
    assert len((tmp_path / "results.csv").read_text().splitlines()) == 4


def test_fitted_exponent_recovers_a_power_law() -> None:
    """The least-squares exponent of t = c M^b is b, whatever c; one size gives none."""
    report = _module("report")
    for b, c in ((1.0, 0.01), (1.37, 3.0), (2.0, 1e-6)):
        points = [(m, c * m**b) for m in (2000.0, 8000.0, 32000.0, 128000.0)]
        assert report.fit_exponent(points) == pytest.approx(b)
    assert report.fit_exponent([(2000.0, 1.0), (2000.0, 2.0)]) is None


def test_report_plots_and_fills_the_readme(tmp_path: Path) -> None:
    """The report draws scale.png and rewrites only the marked part of the README."""
    report = _module("report")
    runs = [
        {
            "sensors": m,
            "docks": d,
            "pipeline": "algo1+tabu",
            "outcome": "done",
            "n_docks": 1,
            "chs": m // 40,
            "chs_reachable": m // 40,
            "chs_served": m // 40,
            "wall_s": 1.0,
            "peak_mb": 300.0,
            **{f"{s}_s": 1e-3 * m ** (1 + k / 10) for k, s in enumerate(report.STAGES)},
        }
        for m in (2000, 8000)
        for d in ("grid", "one")
    ]
    (tmp_path / "results.json").write_text(json.dumps({"runs": runs, "meta": []}))
    (tmp_path / "README.md").write_text(f"before\n{report.BEGIN}\nold\n{report.END}\nafter\n")
    command = [sys.executable, str(SCALE / "report.py"), "--dir", str(tmp_path)]
    subprocess.run(command, check=True, capture_output=True, text=True, timeout=120)
    assert (tmp_path / "scale.png").stat().st_size > 1000
    text = (tmp_path / "README.md").read_text()
    assert text.startswith("before\n") and text.endswith("after\n") and "old" not in text
    assert "| clustering | 1.10 (M = 2000, 8000) |" in text
