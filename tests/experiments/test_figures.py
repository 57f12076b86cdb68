"""The figure sweeps on a tiny field: every figure is written, and the exact routing is
never beaten by the heuristics."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from milp_uav.cli import main
from milp_uav.errors import InputError
from milp_uav.experiments.figures import FigureConfig, run_figures
from milp_uav.scenario import Scenario

TINY = Scenario().replace(n_sensors=250, width_m=2500.0, height_m=2500.0, capacity=40)
CONFIG = FigureConfig(
    scenarios=1,
    ranges_m=(500.0,),
    batteries_mah=(1200.0, 3500.0),
    deadlines_s=(80.0, 140.0),
    heuristic_time_s=0.3,
    exact_time_s=20.0,
    milp_clustering_time_s=5.0,
)


@pytest.mark.solver
def test_every_figure_is_written_and_exact_routing_is_never_beaten(tmp_path: Path) -> None:
    run = run_figures(TINY, [1, 2, 3, 4, 5, 6], CONFIG, tmp_path)
    names = {p.name for p in run.files}
    assert {f"fig{k}.png" for k in range(1, 7)} <= names
    assert run.failed == 0
    fig1 = list(csv.DictReader((tmp_path / "fig1.csv").open()))
    assert len(fig1) == 1
    assert int(fig1[0]["milp_chs"]) <= int(fig1[0]["algo1_chs"])
    assert int(float(fig1[0]["milp_bound"])) <= int(fig1[0]["milp_chs"])
    for name, axis in (("fig34.csv", "battery_mah"), ("fig56.csv", "deadline_s")):
        rows = list(csv.DictReader((tmp_path / name).open()))
        exact = {(r["variant"], r[axis]): r for r in rows if r["router"] == "sp"}
        for r in rows:
            if r["router"] == "sp" or r["variant"] == "algo1-range":
                continue
            e = exact[(r["variant"], r[axis])]
            assert e["proven"] == "True"
            mine = (-int(r["served"]), int(r["uavs"]), float(r["energy_kj"]))
            best = (-int(e["served"]), int(e["uavs"]), float(e["energy_kj"]) * (1 - 1e-9))
            assert best <= mine
    rerun = run_figures(TINY, [3], CONFIG, tmp_path)
    assert rerun.ran == 0 and rerun.skipped == 2


def test_bad_figure_numbers_and_options() -> None:
    with pytest.raises(InputError, match="numbered 1 to 6"):
        run_figures(TINY, [7], CONFIG, Path("unused"))
    with pytest.raises(InputError, match="--scenarios"):
        FigureConfig(scenarios=0)
    assert main(["figures", "--fig", "x"]) == 2  # one line, no usage block


@pytest.mark.solver
def test_the_best_plan_curves_stand_beside_the_papers(tmp_path: Path) -> None:
    from dataclasses import replace

    config = replace(CONFIG, batteries_mah=(3500.0,), deadlines_s=(140.0,), best_plan_s=10.0)
    run = run_figures(TINY, [3, 4, 5, 6], config, tmp_path)
    assert run.failed == 0 and {"fig3.png", "fig5.png"} <= {p.name for p in run.files}
    for name in ("fig34.csv", "fig56.csv"):
        rows = list(csv.DictReader((tmp_path / name).open()))
        best = [r for r in rows if r["router"] == "best"]
        tabu = [r for r in rows if r["router"] == "tabu" and r["variant"] == "algo1"]
        assert len(best) == 1 and len(tabu) == 1
        # the best plan serves its own CHs: all of them here, at no more UAVs than Tabu
        assert int(best[0]["served"]) == int(best[0]["chs"])
        if int(tabu[0]["served"]) == int(tabu[0]["chs"]):
            assert int(best[0]["uavs"]) <= int(tabu[0]["uavs"])
    with pytest.raises(InputError, match="--best-plan"):
        FigureConfig(best_plan_s=-1.0)
