"""The command line's options: defaults read from the library, choices from its registries."""

from __future__ import annotations

import argparse
import inspect
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from milp_uav.cli import EXIT_INPUT, build_parser, main
from milp_uav.cli.run import clustering_options
from milp_uav.clustering import CLUSTERING_METHODS, cluster
from milp_uav.clustering.exact import ExactClusteringOptions
from milp_uav.experiments.figures import FigureConfig
from milp_uav.experiments.gaps import GapConfig, build_instance, generated_instances
from milp_uav.explain import explain_model
from milp_uav.problems.routing_io import SOLUTION_FORMAT_NAME
from milp_uav.problems.uav import ch_subset
from milp_uav.routing import ROUTERS, route
from milp_uav.scenario import Scenario
from milp_uav.scenario_models import scenario_routing_instance

TINY = [
    *("--set", "n_sensors=60", "--set", "width_m=1000", "--set", "height_m=1000"),
    *("--set", "capacity=15", "--set", "range_m=300"),
]


def parse(*args: str) -> argparse.Namespace:
    return build_parser().parse_args(list(args))


def subparsers() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    return dict(parser._subparsers._group_actions[0].choices)  # type: ignore[union-attr]


def test_every_method_option_offers_the_registry() -> None:
    """Each --clustering / --method and --router lists exactly the library's methods."""
    seen = 0
    for name, parser in subparsers().items():
        for action in parser._actions:
            if action.dest in ("clustering", "method"):
                assert tuple(action.choices or ()) == CLUSTERING_METHODS, name
                seen += 1
            if action.dest == "router":
                assert tuple(action.choices or ()) == ROUTERS, name
                seen += 1
    assert seen == 7  # run (2), cluster, export, route, instance, gap


def test_defaults_are_the_librarys() -> None:
    exact = ExactClusteringOptions()
    clustered = parse("cluster")
    assert (clustered.time_limit, clustered.grid_step, clustered.linking) == (
        exact.time_limit_s,
        exact.grid_step_m,
        exact.linking,
    )
    explain_limit = inspect.signature(explain_model).parameters["time_limit_s"].default
    assert parse("explain", "--problem", "p2").time_limit == explain_limit
    cluster_default = inspect.signature(cluster).parameters["method"].default
    assert parse("instance", "--out", "x.json").clustering == cluster_default
    gap, config = parse("gap"), GapConfig()
    assert tuple(gap.methods.split(",")) == config.methods
    assert (tuple(gap.time_limits), gap.exact_time_limit) == (
        config.time_limits_s,
        config.exact_time_limit_s,
    )
    figures, fig = parse("figures"), FigureConfig()
    assert (figures.scenarios, figures.heuristic_time, figures.milp_time) == (
        fig.scenarios,
        fig.heuristic_time_s,
        fig.milp_clustering_time_s,
    )
    router = inspect.signature(route).parameters["router"].default
    assert parse("route", "--instance", "x.json").router == router


def test_run_passes_the_p2_time_limit_to_the_milp_only() -> None:
    args = parse("run", "--clustering", "milp", "--clustering-time-limit", "7")
    assert clustering_options(args) == {"time_limit_s": 7.0}
    args = parse("run", "--clustering", "milp", "--clustering-time-limit", "7", "-v")
    assert clustering_options(args) == {"time_limit_s": 7.0, "log": True}
    assert clustering_options(parse("run", "--clustering", "milp")) is None  # the library's
    assert clustering_options(parse("run")) is None


def test_a_p2_time_limit_with_another_method_is_refused(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["run", "--clustering", "kmeans", "--clustering-time-limit", "5"]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--clustering-time-limit" in err and "kmeans" in err


def test_the_p2_time_limit_is_in_the_help(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit):
        main(["run", "--help"])
    out = capsys.readouterr().out
    assert "--clustering-time-limit S" in out
    assert f"(default {ExactClusteringOptions().time_limit_s:g})" in " ".join(out.split())


def test_ch_subsets_follow_one_seed_rule() -> None:
    """The same seed and size draw the same sorted, distinct CHs; another seed others."""
    a, b = ch_subset(40, 12, seed=3), ch_subset(40, 12, seed=3)
    assert np.array_equal(a, b) and len(set(a.tolist())) == 12
    assert np.all(np.diff(a) > 0) and a[0] >= 0 and a[-1] < 40
    assert not np.array_equal(a, ch_subset(40, 12, seed=4))
    assert np.array_equal(ch_subset(5, 5, seed=0), np.arange(5))
    with pytest.raises(ValueError, match="cannot draw 6 of 5"):
        ch_subset(5, 6, seed=0)


def test_the_instance_command_and_the_gap_study_draw_the_same_chs() -> None:
    scenario = Scenario.default().with_overrides([a for a in TINY if a != "--set"])
    payload = generated_instances(scenario.replace(seed=0), [3], 1, {})[0]
    from_gap = build_instance(payload)
    from_cli = scenario_routing_instance(scenario.replace(seed=0), "algo1", chs=3)
    assert from_gap.labels == from_cli.labels and len(from_cli.labels) == 4
    assert np.array_equal(from_gap.travel_time, from_cli.travel_time)


def test_the_routing_solution_file(tmp_path: Path) -> None:
    out = tmp_path / "i.json"
    assert main(["instance", *TINY, "--chs", "3", "--out", str(out)]) == 0
    sol = tmp_path / "s.json"
    assert main(["route", "--instance", str(out), "--router", "greedy", "--json", str(sol)]) == 0
    data = json.loads(sol.read_text())
    assert (data["format"], data["version"]) == (SOLUTION_FORMAT_NAME, 1)
    served = sorted(j for r in data["routes"] for j in r)
    assert data["served"] == len(served) and served == sorted(set(served))
    assert set(data) == {
        "format",
        "version",
        "instance",
        "routes",
        "served",
        "vehicles",
        "cost",
        "feasible",
        "violations",
        "solver",
    }


def test_python_dash_m_runs_the_command_line() -> None:
    proc = subprocess.run(
        [sys.executable, "-m", "milp_uav.cli", "--version"],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0 and proc.stdout.startswith("milp-uav ")


INSTANCE_12 = Path(__file__).resolve().parents[2] / "instances" / "paper-default-12chs.json"


def test_solver_is_refused_for_a_heuristic_and_an_absent_solver_in_one_line(
    capsys: pytest.CaptureFixture[str],
) -> None:
    from milp_uav.solvers import SOLVER_NAMES, available_solvers

    route_args = ["route", "--instance", str(INSTANCE_12)]
    assert main([*route_args, "--router", "tabu", "--solver", "highs"]) == EXIT_INPUT
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "tabu solves no MILP" in err
    assert main(["run", *TINY, "--paper", "--solver", "highs"]) == EXIT_INPUT  # algo1 + tabu
    assert "solves no MILP" in capsys.readouterr().err
    absent = [s for s in SOLVER_NAMES if s not in available_solvers()]
    if absent:
        assert main([*route_args, "--router", "milp", "--solver", absent[0]]) == EXIT_INPUT
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and f"'{absent[0]}' is not available here" in err


@pytest.mark.solver("scip")
def test_route_with_another_solver_proves_the_same_optimum(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    """The 12-CH instance by set partitioning on HiGHS and on SCIP: one optimum, and the
    record names the solver that proved it."""
    values = {}
    for solver in ("highs", "scip"):
        out = tmp_path / f"{solver}.json"
        args = ["route", "--instance", str(INSTANCE_12), "--router", "sp", "--solver", solver]
        assert main([*args, "--json", str(out)]) == 0
        capsys.readouterr()
        data = json.loads(out.read_text())
        info = data["solver"]
        assert info["method"] == f"{solver}-sp" and info["termination"] == "optimal"
        values[solver] = info["objective"]
    assert values["scip"] == pytest.approx(values["highs"], rel=1e-6)
