"""Routers against each other and against the checker; instance files; P4 export."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from routing_bruteforce import optimum
from uav_instances import REGIMES, random_uav_instance

from milp_uav.check import check_solution, check_trajectories
from milp_uav.cli import main
from milp_uav.errors import InstanceError
from milp_uav.models.p4_arc import arc_model_data, build_p4_arc_model, lexicographic_weights
from milp_uav.pipeline import run_pipeline
from milp_uav.problems.routing_io import (
    instance_to_dict,
    read_routing_instance,
    write_routing_instance,
)
from milp_uav.problems.solomon import read_solomon
from milp_uav.routing import EXACT_ROUTERS, ORTOOLS_ROUTERS, PEER_ROUTERS, ROUTERS, route
from milp_uav.routing.exact import solve_arc_milp
from milp_uav.scenario import Scenario
from milp_uav.solve import export_model, solve

SMALL = Scenario().replace(
    n_sensors=400, width_m=3000.0, height_m=3000.0, capacity=40, deadline_s=70.0, battery_mah=1500.0
)


@pytest.mark.solver
# the peer routers refuse the lexicographic UAV mission (tests/routing/test_vrpsolver_router.py)
@pytest.mark.parametrize("router", [r for r in ROUTERS if r not in PEER_ROUTERS])
def test_every_router_passes_the_independent_checker(router: str) -> None:
    result = run_pipeline(
        SMALL,
        "algo1",
        router,
        routing_time_limit_s=5.0,
        routing_options={} if router in EXACT_ROUTERS else {"solution_limit": 200},
    )
    doc = result.document
    assert check_solution(doc) == []
    assert doc.totals.chs_visited + len(doc.unvisited) == len(doc.cluster_heads)
    assert not check_trajectories(doc).violations


@pytest.mark.solver
@pytest.mark.parametrize("seed", range(6))
def test_no_metaheuristic_beats_the_proven_optimum(seed: int) -> None:
    inst = random_uav_instance(500 + seed, 6 + seed % 3, **REGIMES[seed % len(REGIMES)])
    exact = solve_arc_milp(inst)
    assert exact.info.proven_optimal
    served, vehicles, cost, _ = optimum(inst)
    assert (exact.value.served, exact.value.vehicles) == (served, vehicles)
    assert exact.value.cost == pytest.approx(cost, rel=1e-7)
    for router in ORTOOLS_ROUTERS:
        heuristic = route(inst, router, solution_limit=100, time_limit_s=5.0)
        assert heuristic.value.feasible
        assert not heuristic.lex.better_than(exact.lex), router


@pytest.mark.solver
def test_weighted_objective_gives_the_lexicographic_optimum(tmp_path: Path) -> None:
    """The exported single-objective model, read back by highspy, decodes to the optimum."""
    import highspy

    inst = random_uav_instance(11, 6, deadline_s=100.0, max_uavs=2)
    exact = solve_arc_milp(inst)
    model = build_p4_arc_model(inst, objective="weighted")
    path = export_model(model, tmp_path / "p4.mps")
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.setOptionValue("mip_rel_gap", 0.0)
    h.readModel(str(path))
    h.run()
    w_served, w_vehicle = lexicographic_weights(inst, arc_model_data(inst))
    expected = -w_served * exact.value.served + w_vehicle * exact.value.vehicles + exact.value.cost
    assert h.getInfo().objective_function_value == pytest.approx(expected, rel=1e-9)


@pytest.mark.solver
def test_exported_cost_level_solves_to_the_same_optimum(tmp_path: Path) -> None:
    import highspy

    inst = random_uav_instance(12, 7)
    exact = solve_arc_milp(inst)
    model = build_p4_arc_model(
        inst,
        objective="total_cost",
        min_served=exact.value.served,
        max_vehicles=exact.value.vehicles,
    )
    info = solve(model)
    path = export_model(model, tmp_path / "p4_cost.mps")
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    h.readModel(str(path))
    h.run()
    assert h.getInfo().objective_function_value == pytest.approx(info.objective, rel=1e-9)
    assert info.objective == pytest.approx(exact.value.cost, rel=1e-9)


def test_instance_file_round_trip(tmp_path: Path) -> None:
    inst = random_uav_instance(2, 5, max_uavs=3)
    path = write_routing_instance(inst, tmp_path / "i.json")
    back = read_routing_instance(path)
    assert instance_to_dict(back) == instance_to_dict(inst)


@pytest.mark.parametrize(
    ("edit", "message"),
    [
        (lambda d: d.pop("capacity"), "missing keys capacity"),
        (lambda d: d.update(format="x"), "format: expected"),
        (lambda d: d.update(objective="fast"), "objective: must be one of"),
        (lambda d: d["travel_time"][0].pop(), "travel_time"),
        (lambda d: d.update(horizon="late"), "horizon: expected a finite number"),
        (lambda d: d.update(max_vehicles=-1), "max_vehicles"),
    ],
)
def test_bad_instance_files(edit, message, tmp_path: Path) -> None:  # type: ignore[no-untyped-def]
    data = instance_to_dict(random_uav_instance(2, 3))
    edit(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(InstanceError, match=message):
        read_routing_instance(path)


@pytest.mark.data
@pytest.mark.parametrize(
    ("lines", "message"),
    [
        (lambda ls: ls.__setitem__(4, "  25   200   7"), ":5: expected 'NUMBER CAPACITY'"),
        (lambda ls: ls.__setitem__(12, "    3  22  75  30  99"), ":13: expected 7 numbers"),
        (lambda ls: ls.__setitem__(12, "    3  22  75  30  99  x  90"), ":13: not a number"),
        (lambda ls: ls.__setitem__(12, "    3  22  75  30  99  50  90"), ":13: due date 50 before"),
        (lambda ls: ls.remove("CUSTOMER"), "no 'CUSTOMER' section"),
    ],
)
def test_malformed_solomon_files_name_the_line(
    data_dir: Path, lines, message, tmp_path: Path
) -> None:  # type: ignore[no-untyped-def]
    text = (data_dir / "solomon" / "C101.txt").read_text().splitlines()
    lines(text)
    path = tmp_path / "bad.txt"
    path.write_text("\n".join(text) + "\n")
    with pytest.raises(InstanceError, match=message):
        read_solomon(path)


@pytest.mark.data
@pytest.mark.solver
@pytest.mark.parametrize(("name", "optimal"), [("C101", 191.3), ("R101", 617.1), ("RC101", 461.1)])
def test_solomon_25_optima(data_dir: Path, name: str, optimal: float) -> None:
    inst = read_solomon(data_dir / "solomon" / f"{name}.txt", customers=25)
    sol = solve_arc_milp(inst)
    assert sol.info.proven_optimal and sol.value.feasible and sol.value.served == 25
    assert sol.value.cost == pytest.approx(optimal, abs=1e-6)


@pytest.mark.solver
def test_route_and_instance_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    inst_path = tmp_path / "uav.json"
    assert (
        main(
            [
                "instance",
                "--out",
                str(inst_path),
                "--chs",
                "6",
                "--set",
                "n_sensors=300",
                "--set",
                "capacity=30",
            ]
        )
        == 0
    )
    assert (
        main(
            [
                "route",
                "--instance",
                str(inst_path),
                "--router",
                "milp",
                "--json",
                str(tmp_path / "sol.json"),
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "served 6" in out and "optimal" in out
    saved = json.loads((tmp_path / "sol.json").read_text())
    assert saved["feasible"] and saved["served"] == 6


def test_route_command_bad_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["route", "--instance", str(tmp_path / "none.txt")]) == 2
    assert "no such file" in capsys.readouterr().err


@pytest.mark.solver
def test_run_command_end_to_end(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    args = [
        "run",
        "--paper",
        "--set",
        "n_sensors=300",
        "--set",
        "width_m=2500",
        "--set",
        "height_m=2500",
        "--time-limit",
        "2",
        "--json",
        str(tmp_path / "s.json"),
        "--plot",
        str(tmp_path / "map.png"),
    ]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "independent check: valid" in out and "trajectory check" in out
    assert (tmp_path / "map.png").stat().st_size > 10_000
    assert main(["check", str(tmp_path / "s.json")]) == 0


@pytest.mark.solver
def test_battery_too_small_gives_a_valid_empty_document() -> None:
    sc = SMALL.replace(battery_mah=20.0)
    result = run_pipeline(sc, "algo1", "tabu", routing_options={"solution_limit": 10})
    doc = result.document
    assert doc.routes == () and len(doc.unvisited) == len(doc.cluster_heads)
    assert all("battery" in u.reason for u in doc.unvisited)
    assert check_solution(doc) == []
    assert np.isclose(doc.totals.energy_j, 0.0)
