"""The front door: ``milp_uav`` re-exports the public API, lazily, typed, and refuses foreign
keywords by name."""

from __future__ import annotations

import ast
import dataclasses
import doctest
import importlib
import inspect
import subprocess
import sys
import typing
from pathlib import Path

import pytest

import milp_uav
from milp_uav import api
from milp_uav.clustering import cluster as cluster_internal
from milp_uav.clustering.algorithm1 import Algorithm1Options
from milp_uav.clustering.baselines import hca
from milp_uav.clustering.exact import ExactClusteringOptions
from milp_uav.clustering.keywords import ClusteringKeywords, ClusteringOptions
from milp_uav.clustering.relocation import move_towards_dock
from milp_uav.errors import InputError
from milp_uav.field import generate_field
from milp_uav.problems.uav import uav_routing_instance
from milp_uav.routing.auto_exact import ExactOptions
from milp_uav.routing.branch_price_cut import BranchPriceCutOptions
from milp_uav.routing.column_generation import ColumnGenerationOptions
from milp_uav.routing.exact import ArcMilpOptions
from milp_uav.routing.keywords import RouterKeywords
from milp_uav.routing.ortools_router import OrToolsOptions
from milp_uav.routing.pyvrp_router import PyvrpOptions
from milp_uav.routing.set_partitioning import SetPartitioningOptions
from milp_uav.routing.vrpsolver_router import VrpSolverOptions
from milp_uav.scenario import Scenario

PACKAGE = Path(milp_uav.__file__).resolve().parent
ROUTER_OPTIONS = (
    OrToolsOptions,
    PyvrpOptions,
    ArcMilpOptions,
    SetPartitioningOptions,
    ColumnGenerationOptions,
    BranchPriceCutOptions,
    ExactOptions,
    VrpSolverOptions,
)
# route() and cluster() take these as parameters of their own, not through the TypedDicts
OWN_PARAMETERS = {"time_limit_s", "seed"}


def test_every_public_name_is_the_object_of_its_module() -> None:
    for name, module in milp_uav._EXPORTS.items():
        assert getattr(milp_uav, name) is getattr(importlib.import_module(module), name), name
    assert set(milp_uav.__all__) == {"__version__", *milp_uav._EXPORTS}
    assert set(milp_uav._EXPORTS) <= set(dir(milp_uav))


def test_the_type_checker_sees_every_public_name() -> None:
    """The TYPE_CHECKING block imports exactly the lazily loaded names, from their modules."""
    tree = ast.parse((PACKAGE / "__init__.py").read_text())
    block = next(n for n in tree.body if isinstance(n, ast.If) and "TYPE_CHECKING" in ast.dump(n))
    seen = {
        alias.name: node.module
        for node in block.body
        if isinstance(node, ast.ImportFrom) and node.module != "typing"
        for alias in node.names
    }
    assert seen == milp_uav._EXPORTS


def test_an_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match="no attribute 'solve_everything'"):
        _ = milp_uav.solve_everything  # type: ignore[attr-defined]


def test_importing_the_package_loads_no_dependency() -> None:
    """``import milp_uav`` stays cheap: no numpy, no solver, no modeller."""
    code = (
        "import sys, milp_uav; "
        "print(sorted(m for m in sys.modules if m.split('.')[0] in "
        "{'numpy', 'pyomo', 'ortools', 'cvxpy', 'scipy', 'matplotlib', 'highspy', 'typing'} "
        "or m.startswith('milp_uav.')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", out.stdout


def test_the_package_is_marked_typed() -> None:
    assert (PACKAGE / "py.typed").is_file()


def _hints(cls: type) -> dict[str, object]:
    return typing.get_type_hints(cls)


def test_router_keywords_are_the_routers_option_fields() -> None:
    """Each router's fields (but the time limit) are in RouterKeywords with the same type."""
    keywords = _hints(RouterKeywords)
    fields: set[str] = set()
    for cls in ROUTER_OPTIONS:
        for name, hint in _hints(cls).items():
            if name in OWN_PARAMETERS - {"seed"}:
                continue
            fields.add(name)
            assert keywords.get(name) == hint, (cls.__name__, name)
    assert set(keywords) == fields


def test_clustering_keywords_are_the_methods_options() -> None:
    """Algorithm 1's, the MILP's, the move's and HCA's options, with the same types."""
    keywords = _hints(ClusteringKeywords)
    expected: dict[str, object] = {}
    for cls in (Algorithm1Options, ExactClusteringOptions):
        expected.update({k: v for k, v in _hints(cls).items() if k not in OWN_PARAMETERS})
    move = typing.get_type_hints(move_towards_dock)
    expected.update(relocation=move["method"], step_m=move["step_m"])
    expected["linkage"] = typing.get_type_hints(hca)["linkage"]
    assert keywords == expected
    assert set(_hints(ClusteringOptions)) == set(expected) | OWN_PARAMETERS


def test_front_door_signatures_name_the_internal_parameters() -> None:
    """The typed wrappers pass every parameter of the entry points they wrap."""
    front = inspect.signature(api.route).parameters
    inner = inspect.signature(importlib.import_module("milp_uav.routing").route).parameters
    assert list(front) == list(inner)
    assert list(inspect.signature(api.cluster).parameters) == [
        "scenario",
        "field",
        "method",
        "time_limit_s",
        "seed",
        "options",
    ]


@pytest.fixture(scope="module")
def small() -> Scenario:
    return Scenario().replace(n_sensors=40, width_m=1000.0, height_m=1000.0, seed=3)


@pytest.mark.parametrize(
    ("router", "keyword"),
    [("tabu", "seed"), ("pyvrp", "first_solution"), ("sp", "ng_size"), ("milp", "max_routes")],
)
def test_a_router_refuses_another_routers_keyword_by_name(router: str, keyword: str) -> None:
    instance = uav_routing_instance(Scenario(), [[1000.0, 1600.0]])
    with pytest.raises(InputError, match=rf"router '{router}' takes no option {keyword};"):
        milp_uav.route(instance, router, **{keyword: 1})  # type: ignore[misc]


@pytest.mark.parametrize(
    ("method", "keywords", "named"),
    [
        ("hca", {"seed": 1}, "seed"),
        ("hca", {"time_limit_s": 1.0}, "time_limit_s"),
        ("kmeans", {"linkage": "single"}, "linkage"),
        ("milp", {"relocation": "socp"}, "relocation"),
        ("algo1", {"grid_step_m": 50.0}, "grid_step_m"),
    ],
)
def test_a_method_refuses_another_methods_keyword_by_name(
    small: Scenario, method: str, keywords: dict[str, object], named: str
) -> None:
    field = generate_field(small)
    with pytest.raises(InputError, match=rf"method '{method}' takes no option {named};"):
        cluster_internal(small, field, method, **keywords)


def test_a_seed_replaces_the_scenarios_seed_for_the_random_starts(small: Scenario) -> None:
    field = generate_field(small)
    mine = milp_uav.cluster(small, field, "kmeans", seed=11)
    theirs = cluster_internal(small.replace(seed=11), field, "kmeans")
    assert mine.ch_positions.tolist() == theirs.ch_positions.tolist()
    assert mine.assignment.tolist() == theirs.assignment.tolist()
    with pytest.raises(InputError, match="seed"):
        milp_uav.cluster(small, field, "kmeans", seed=-1)


def test_the_front_door_cluster_is_the_methods_call(small: Scenario) -> None:
    field = generate_field(small)
    a = milp_uav.cluster(small, field, "algo1-short", max_iterations=50, time_limit_s=30.0)
    b = cluster_internal(small, field, "algo1-short", max_iterations=50, time_limit_s=30.0)
    assert a.ch_positions.tolist() == b.ch_positions.tolist()


def test_load_scenario_reads_a_file_and_changes_values(tmp_path: Path) -> None:
    path = tmp_path / "s.toml"
    path.write_text("[uav]\nbattery_mah = 2000\n")
    scenario = milp_uav.load_scenario(path, {"mission.deadline_s": 90.0, "n_sensors": 12})
    assert (scenario.uav.battery_mah, scenario.mission.deadline_s) == (2000.0, 90.0)
    assert scenario.field.n_sensors == 12
    assert milp_uav.load_scenario() == Scenario.default()
    with pytest.raises(InputError, match="unknown key"):
        milp_uav.load_scenario(changes={"uav.speed": 3.0})


@pytest.mark.solver
def test_check_solution_takes_a_document_a_result_or_a_file(tmp_path: Path) -> None:
    scenario = milp_uav.load_scenario(changes={"n_sensors": 30, "width_m": 800.0})
    result = milp_uav.plan(scenario, "algo1-short", routing_options={"solution_limit": 10})
    path = result.document.write(tmp_path / "solution.json")
    assert milp_uav.check_solution(result) == []
    assert milp_uav.check_solution(path) == milp_uav.check_solution(str(path)) == []
    broken = dataclasses.replace(result.document, cluster_heads=result.document.cluster_heads[1:])
    assert milp_uav.check_solution(broken) != []


@pytest.mark.solver
def test_the_examples_in_the_front_doors_docstrings_hold() -> None:
    failures, tried = doctest.testmod(api, optionflags=doctest.NORMALIZE_WHITESPACE)
    assert tried >= 10 and failures == 0


USER_CODE = """
import numpy as np
from milp_uav import Scenario, cluster, generate_field, plan, route, uav_routing_instance

scenario = Scenario()
field = generate_field(scenario)
cluster(scenario, field, "milp", time_limit_s=5.0, grid_step_m=50.0, formulation="cover")
cluster(scenario, field, "milp", grid_step_m="fine")
instance = uav_routing_instance(scenario, np.array([[1000.0, 1600.0]]))
route(instance, "pyvrp", time_limit_s=1.0, seed=3, max_iterations=100)
route(instance, "tabu", solution_limt=30)
plan(scenario, routing_options={"solution_limit": "many"})
plan(scenario, clustering_options={"seed": 2, "relocation": "stepwise"})
"""


def test_a_type_checker_checks_the_front_doors_keywords(tmp_path: Path) -> None:
    """Misspelt or mistyped options are found before any run (about 8 s; needs mypy)."""
    pytest.importorskip("mypy")
    user = tmp_path / "user.py"
    user.write_text(USER_CODE)
    # in a process of its own: mypy raises the interpreter's recursion limit
    proc = subprocess.run(
        [sys.executable, "-m", "mypy", str(user), "--cache-dir", str(tmp_path / "cache")],
        capture_output=True,
        text=True,
        timeout=300,
    )
    out = proc.stdout
    errors = [line for line in out.splitlines() if ": error: " in line]
    assert proc.returncode == 1, proc.stderr
    assert [int(line.split(":")[1]) for line in errors] == [8, 11, 12], out
    assert 'Argument "grid_step_m" to "cluster" has incompatible type "str"' in errors[0]
    assert 'Unexpected keyword argument "solution_limt" for "route"' in errors[1]
    assert 'Argument "routing_options" to "plan"' in errors[2]
