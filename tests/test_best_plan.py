"""The best plan (``milp-uav run`` without a chosen pipeline): valid, never worse than the
paper's pipeline on the same field, within its budget, and its options' errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from milp_uav.check import check_solution
from milp_uav.cli import EXIT_INPUT, EXIT_OK, main
from milp_uav.errors import InputError
from milp_uav.objective import LexValue
from milp_uav.pipeline import run_pipeline
from milp_uav.planner import BestPlanOptions, best_plan, speeds_scenario
from milp_uav.scenario import Scenario

SMALL = {"n_sensors": 120, "width_m": 1800.0, "height_m": 1800.0, "capacity": 15, "range_m": 300.0}


def _lex(doc) -> LexValue:  # type: ignore[no-untyped-def]
    t = doc.totals
    return LexValue.of(t.chs_visited, t.uavs_used, t.energy_j)


@pytest.mark.solver
@pytest.mark.parametrize("seed", [1, 2, 3])
def test_the_best_plan_is_valid_and_no_worse_than_the_paper(seed: int) -> None:
    scenario = Scenario().replace(seed=seed, deadline_s=60.0, mission_time_s=120.0, **SMALL)
    best = best_plan(scenario, BestPlanOptions(budget_s=15.0))
    assert check_solution(best.document) == []
    paper = run_pipeline(scenario, "algo1", "tabu")
    served_paper = paper.document.totals.chs_visited
    # the CHs differ, so compare what matters: sensors served by a UAV, then UAVs, energy
    assert best.document.totals.chs_visited == len(best.document.cluster_heads)
    if served_paper == len(paper.document.cluster_heads):
        assert not _lex(paper.document).better_than(
            LexValue.of(served_paper, best.document.totals.uavs_used, best.document.totals.energy_j)
        )
    assert best.scenario.uav.speed_profile == "optimal"
    assert all(len(r.leg_speeds_mps) == len(r.chs) + 1 for r in best.document.routes)
    assert [s.name for s in best.stages][:2] == ["clustering", "routing"]
    assert best.timings_s["total"] < 15.0 + 10.0


def test_speeds_stay_fixed_where_the_scenario_rules_them_out() -> None:
    sc, why = speeds_scenario(Scenario().replace(hover_radius_m=50.0), "optimal")
    assert sc.uav.speed_profile == "fixed" and "hover_radius_m" in why
    sc, why = speeds_scenario(Scenario(), "fixed")
    assert sc.uav.speed_profile == "fixed" and "scenario" in why
    assert speeds_scenario(Scenario(), "optimal")[0].uav.speed_profile == "optimal"


@pytest.mark.parametrize(
    ("changes", "message"),
    [({"budget_s": 0.0}, "budget: must be a positive"), ({"speeds": "fast"}, "speeds: 'fast'")],
)
def test_bad_options_are_one_line(changes: dict[str, object], message: str) -> None:
    with pytest.raises(InputError, match=message):
        BestPlanOptions(**changes)  # type: ignore[arg-type]


TINY = [f"--set={k}={v}" for k, v in SMALL.items()]


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["--budget", "5", "--router", "tabu"], "--budget: applies to the best plan only"),
        (["--speeds", "fixed", "--paper"], "--speeds: applies to the best plan only"),
        (["--time-limit", "5"], "--time-limit: applies to a chosen pipeline"),
        (["--clustering-time-limit", "5"], "--clustering-time-limit: applies to a chosen"),
        (["--paper", "--router", "sp"], "--paper: is Algorithm 1 with Tabu search; drop --router"),
        (["--budget", "0"], "argument --budget: must be a positive number"),
    ],
)
def test_run_modes_refuse_the_other_modes_options(
    argv: list[str], message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", *TINY, *argv]) == EXIT_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0]


def test_paper_is_the_papers_pipeline(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "paper.json"
    assert main(["run", *TINY, "--paper", "--json", str(out)]) == EXIT_OK
    doc = json.loads(out.read_text())
    assert doc["solver"]["clustering"]["method"] == "algo1"
    assert doc["solver"]["routing"]["method"] == "ortools-tabu"
    assert all("leg_speeds_mps" not in r for r in doc["routes"])  # every leg at v_u


@pytest.mark.solver
def test_run_without_a_pipeline_is_the_best_plan(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "best.json"
    assert main(["run", *TINY, "--budget", "20", "--json", str(out)]) == EXIT_OK
    printed = capsys.readouterr().out
    assert "best plan, clustering" in printed and "best plan, routing" in printed
    assert "independent check: valid" in printed
    doc = json.loads(out.read_text())
    assert doc["scenario"]["uav"]["speed_profile"] == "optimal"
