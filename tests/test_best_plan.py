"""The best plan (``milp-uav run`` without a chosen pipeline): valid, never worse than the
paper's pipeline on the same field, within its budget, and its options' errors."""

from __future__ import annotations

import contextlib
import json
import math
import re
import threading
import time
from collections.abc import Iterator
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
@pytest.mark.parametrize(
    "seed", [1, pytest.param(2, marks=pytest.mark.slow), pytest.param(3, marks=pytest.mark.slow)]
)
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


@pytest.mark.solver
@pytest.mark.parametrize("docks", [None, [[500.0, 900.0], [1300.0, 900.0]]])
def test_with_a_hover_radius_the_best_plan_optimises_hover_points(docks: object) -> None:
    """A hover radius rules out the route-aware loop (it was an error after the routing):
    the best plan optimises the hover points instead, keeps them only if better, and the
    plan passes the checker (every stop within the radius, from its own dock)."""
    scenario = Scenario().replace(
        seed=1, deadline_s=60.0, mission_time_s=120.0, hover_radius_m=40.0, **SMALL
    )
    if docks is not None:
        scenario = scenario.replace(**{"field.docks": docks})
    best = best_plan(scenario, BestPlanOptions(budget_s=15.0))
    doc = best.document
    assert check_solution(doc) == []
    assert [s.name for s in best.stages] == ["clustering", "routing", "hover points"]
    line = best.stages[2].line
    sites = {ch.id: (ch.x, ch.y) for ch in doc.cluster_heads}
    moved = any(
        math.dist(p, sites[c]) > 1e-6
        for r in doc.routes
        for c, p in zip(r.chs, r.hover_points, strict=True)
    )
    if "no better plan" in line:  # the routes above the CHs were kept
        assert not moved
    else:
        assert "hover points within 40 m" in line and moved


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


# A few hundred sensors: each work-limited run takes a few seconds.
FIELD_200 = {
    "n_sensors": 200,
    "width_m": 2000.0,
    "height_m": 2000.0,
    "capacity": 30,
    "range_m": 400.0,
}
# The clock runs this many times faster under the slowed run: a 60 s budget is 3 s.
CLOCK_SPEED_UP = 20.0


def _plan(result) -> dict[str, object]:  # type: ignore[no-untyped-def]
    """The plan of a result: CHs (sites, members), routes (order, speeds, energy), totals
    and the stage lines; everything but the solver records, which hold run times."""
    doc = result.document.to_dict()
    return {k: v for k, v in doc.items() if k != "solver"}


@contextlib.contextmanager
def _slowed(monkeypatch: pytest.MonkeyPatch) -> Iterator[None]:
    """The process slowed down as a loaded machine would be: a thread burning CPU (it
    also holds Python's lock against the run's own Python code) and a clock running
    CLOCK_SPEED_UP times fast, so every wall-time limit the code reads comes that much
    sooner."""
    real = time.perf_counter
    origin = real()
    monkeypatch.setattr(time, "perf_counter", lambda: origin + CLOCK_SPEED_UP * (real() - origin))
    stop = threading.Event()

    def burn() -> None:
        while not stop.is_set():
            sum(i * i for i in range(2000))

    burner = threading.Thread(target=burn, daemon=True)
    burner.start()
    try:
        yield
    finally:
        stop.set()
        burner.join()
        monkeypatch.setattr(time, "perf_counter", real)


@pytest.mark.solver
def test_a_work_limited_plan_does_not_depend_on_the_machine_load(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The same scenario, seed and work limit give the same plan, slowed or not; the same
    slowing stops a wall-time-limited run of the same field early (it has teeth)."""
    scenario = Scenario().replace(seed=4, deadline_s=60.0, mission_time_s=120.0, **FIELD_200)
    options = BestPlanOptions(work_limit=2)
    calm = best_plan(scenario, options)
    with _slowed(monkeypatch):
        busy = best_plan(scenario, options)
        try:  # the default wall-time budget under the same slowing
            timed = best_plan(scenario, BestPlanOptions())
            # some stage stopped on its time (which one depends on the solvers' speed:
            # HiGHS 1.8 proves this P2 within its slowed time, 1.16 does not)
            stages = ("clustering", "routing")
            stopped_on_time = any(
                timed.document.solver[k].termination == "time_limit" for k in stages
            )
        except InputError as err:  # so slowed, it found no clustering at all in its time
            stopped_on_time = "time limit" in str(err)
    assert _plan(busy) == _plan(calm)
    assert busy.document.solver["clustering"].termination != "time_limit"
    assert all(s.line.endswith("work-limited, reproducible") for s in busy.stages)
    assert check_solution(calm.document) == []
    assert stopped_on_time


@pytest.mark.parametrize("units", [0, -3, math.nan, 2.5, "5", True, 10**9])
def test_a_bad_work_limit_is_one_line(units: object) -> None:
    with pytest.raises(InputError, match="work_limit: expected a whole number of work units"):
        BestPlanOptions(work_limit=units)  # type: ignore[arg-type]


def test_the_work_limit_refuses_other_processes() -> None:
    with pytest.raises(InputError, match="work_limit: the dock components must be solved"):
        BestPlanOptions(work_limit=5, workers=2)


@pytest.mark.parametrize(
    ("value", "message"),
    [
        ("0", "argument --work-limit: must be between 1 and"),
        ("-4", "argument --work-limit: must be between 1 and"),
        ("nan", "argument --work-limit: expected an integer, got 'nan'"),
        ("ten", "argument --work-limit: expected an integer, got 'ten'"),
        ("2.5", "argument --work-limit: expected an integer"),
    ],
)
def test_a_bad_work_limit_on_the_command_line_is_one_line(
    value: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["run", *TINY, "--work-limit", value]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err and "Traceback" not in err


def test_the_work_limit_is_the_best_plans_only(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", *TINY, "--work-limit", "5", "--router", "tabu"]) == EXIT_INPUT
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--work-limit: applies to the best plan only" in err[0]


@pytest.mark.solver
def test_at_cover_scale_other_covers_are_routed_and_the_best_plan_of_all_is_kept() -> None:
    from milp_uav.planner import OTHER_COVERS

    scenario = Scenario().replace(
        n_sensors=600, width_m=3000.0, height_m=3000.0, seed=5, deadline_s=100.0
    )
    # a work limit: every other cover is routed whatever the machine's speed
    best = best_plan(scenario, BestPlanOptions(work_limit=3, improve=False))
    assert check_solution(best.document) == []
    routing = best.stages[1].line
    routed = [n for n in range(1, OTHER_COVERS + 1) if f"other cover {n} (local search" in routing]
    assert routed == list(range(1, OTHER_COVERS + 1))
    # the kept plan is the best of those listed, in P4's order
    tried = routing.split("exact routing of ")[1].split("); best: ")[0]
    values = [
        (int(uavs), float(kj)) for uavs, kj in re.findall(r"CHs, (\d+) UAVs, ([\d.]+) kJ", tried)
    ]
    kept = (best.document.totals.uavs_used, round(best.document.totals.energy_j / 1e3, 2))
    assert kept == min(values)
