"""Export a problem's MILP for a scenario as .lp or .mps (what ``milp-uav export`` writes)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from milp_uav.errors import InputError
from milp_uav.field import SensorField
from milp_uav.problems.clustering import ClusteringInstance
from milp_uav.scenario import Scenario

PROBLEMS = ("p2", "p4")
EXPORT_FORMATS = ("lp", "mps")
P2_EXPORT_OBJECTIVES = ("count", "cost", "weighted")
P4_EXPORT_OBJECTIVES = {
    "served": "served",
    "fleet": "fleet",
    "cost": "total_cost",
    "weighted": "weighted",
}
# The candidate grid of P2 is refused before it is allocated when it is this large.
# Building the model takes about 0.6 KB and 60 us per sensor-site pair (measured with
# ``milp-uav explain --problem p2 --no-solve``: 203,384 pairs in 249 MB and 12 s on the
# paper's field at the default 100 m step, 812,947 pairs in 622 MB and 47 s at 50 m);
# solving it takes more.
MAX_GRID_SITES = 1_000_000
MAX_P2_PAIRS = 5_000_000


def default_objective(problem: str) -> str:
    """The objective a problem is exported with unless told: P2 count, P4 weighted."""
    return "count" if problem == "p2" else "weighted"


def export_path(out: str | Path, fmt: str | None) -> tuple[Path, str]:
    """The file an export writes and its format: ``fmt``, else the suffix of ``out``."""
    out = Path(out)
    suffix = out.suffix.lower().lstrip(".")
    if fmt is None:
        if suffix not in EXPORT_FORMATS:
            raise InputError(f"--out {out}: give --format lp|mps or a file ending in .lp or .mps")
        return out, suffix
    if fmt not in EXPORT_FORMATS:
        raise InputError(f"--format {fmt!r}: use lp or mps")
    if suffix == fmt:
        return out, fmt
    if suffix in EXPORT_FORMATS:
        return out.with_suffix(f".{fmt}"), fmt
    return out.with_name(out.name + f".{fmt}"), fmt


def check_p2_grid(scenario: Scenario, grid_step_m: float) -> None:
    """Refuse, before anything is allocated, a candidate grid too fine for memory.

    The grid has ceil(W / step) x ceil(H / step) sites; each sensor pairs with the sites
    within d_th of it, about pi d_th^2 / step^2 of them.
    """
    step = float(grid_step_m)
    if not (step > 0 and math.isfinite(step)):
        raise InputError(f"--grid-step: must be a positive number of metres, got {grid_step_m!r}")
    f = scenario.field
    sites = (f.width_m / step) * (f.height_m / step)  # a float: never overflows
    if sites > MAX_GRID_SITES:
        least = math.sqrt(f.width_m * f.height_m / MAX_GRID_SITES)
        raise InputError(
            f"--grid-step {step:g}: about {sites:.3g} candidate sites over the "
            f"{f.width_m:g} x {f.height_m:g} m area, at most {MAX_GRID_SITES:,}; "
            f"give a step of at least {least:.3g} m"
        )
    r = scenario.cluster.range_m
    pairs = f.n_sensors * min(math.ceil(sites), math.pi * r * r / (step * step))
    if pairs > MAX_P2_PAIRS:
        least = r * math.sqrt(math.pi * f.n_sensors / MAX_P2_PAIRS)
        raise InputError(
            f"--grid-step {step:g}: about {pairs:.3g} sensor-site pairs within d_th = {r:g} m "
            f"({f.n_sensors} sensors), at most {MAX_P2_PAIRS:,}; "
            f"give a step of at least {least:.3g} m"
        )


def export_problem(
    scenario: Scenario,
    problem: str,
    out: str | Path,
    *,
    fmt: str | None = None,
    grid_step_m: float = 100.0,
    linking: str = "aggregated",
    objective: str = "count",
    clustering: str = "algo1",
    instance_path: str | Path | None = None,
    field: SensorField | None = None,
) -> tuple[Path, str]:
    """Build the model of ``problem`` for the scenario (of ``field``, a field of the user's,
    when given) and write it; returns (path, summary)."""
    from milp_uav.solve import compile_model, export_model

    out, fmt = export_path(out, fmt)
    if problem == "p2":
        if objective not in P2_EXPORT_OBJECTIVES:
            raise InputError(
                f"--objective {objective!r}: P2 exports with one of "
                f"{', '.join(P2_EXPORT_OBJECTIVES)}"
            )
        model, _ = p2_model(scenario, grid_step_m, linking, objective, field)
    elif problem == "p4":
        if objective not in P4_EXPORT_OBJECTIVES:
            raise InputError(
                f"--objective {objective!r}: P4 exports with one of "
                f"{', '.join(P4_EXPORT_OBJECTIVES)}"
            )
        model = _p4_model(scenario, objective, clustering, instance_path, field)
    else:
        raise InputError(f"problem {problem!r} not understood; use one of {', '.join(PROBLEMS)}")
    path = export_model(model, out)
    compiled = compile_model(model)
    summary = (
        f"{len(compiled.columns)} variables ({compiled.n_integer} integer), "
        f"{len(compiled.rows)} rows, {compiled.matrix.nnz} nonzeros"
    )
    return path, summary


def p2_model(
    scenario: Scenario,
    grid_step_m: float,
    linking: str = "aggregated",
    objective: str = "count",
    field: SensorField | None = None,
) -> tuple[object, ClusteringInstance]:
    """The P2 assignment model of a scenario (or of ``field``, a field of the user's with its
    scenario) on a grid of candidate sites, and its instance.

    Refused before it is built: a grid too fine for memory (:func:`check_p2_grid`), or too
    coarse for every sensor to have a candidate site within d_th.
    """
    from milp_uav.clustering.exact import (
        ExactClusteringOptions,
        assignment_instance,
        candidate_sites,
    )
    from milp_uav.field import generate_field
    from milp_uav.models.p2_assignment import build_p2_model

    check_p2_grid(scenario, grid_step_m)
    options = ExactClusteringOptions(grid_step_m=grid_step_m, linking=linking)
    field = generate_field(scenario) if field is None else field
    sites = candidate_sites(scenario, field, options)
    instance = assignment_instance(scenario, field, sites, name=scenario.name)
    alone = instance.n_points - len(np.unique(instance.pairs[:, 0]))
    if alone:
        r = scenario.cluster.range_m
        raise InputError(
            f"--grid-step {grid_step_m:g}: {alone} of {instance.n_points} sensors have no "
            f"candidate site within d_th = {r:g} m; give a step of at most {r * math.sqrt(2):.4g} m"
        )
    model = build_p2_model(
        instance, linking=linking, cover_rows=options.cover_rows, objective=objective
    )
    return model, instance


def _p4_model(
    scenario: Scenario,
    objective: str,
    clustering: str,
    instance_path: str | Path | None,
    field: SensorField | None = None,
) -> object:
    from milp_uav.models.p4_arc import build_p4_arc_model
    from milp_uav.problems.routing_io import read_routing_instance
    from milp_uav.scenario_models import scenario_routing_instance

    if instance_path is not None:
        instance = read_routing_instance(instance_path)
    else:
        instance = scenario_routing_instance(scenario, clustering, field=field)
    if instance.objective == "cost" and objective != "cost":
        raise InputError(
            f"{instance.name}: a 'cost' instance (every customer served) exports "
            "with --objective cost only"
        )
    return build_p4_arc_model(instance, objective=P4_EXPORT_OBJECTIVES[objective])
