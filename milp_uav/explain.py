"""``milp-uav explain``: what a model is made of, and where each piece is documented.

For a model built from a scenario it lists the sets and their sizes, the variables by
kind, every constraint family with its tag, its row count and the line of
``formulations/`` where the tag's equation is, and the LP relaxation bound against the
integer optimum (or the best bound within a time limit).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any


def formulations_dir() -> Path:
    """The formulation documents: packaged with the installation, else the source checkout."""
    packaged = Path(__file__).resolve().parent / "data" / "formulations"
    if packaged.is_dir():
        return packaged
    return Path(__file__).resolve().parent.parent / "formulations"


TAG = re.compile(r"^P\d[\w.]*$")
DEFAULT_TIME_LIMIT_S = 60.0  # of the LP and of the MILP


@dataclass(frozen=True)
class Family:
    name: str
    kind: str  # "constraint", "objective" or "set"
    tag: str
    size: int
    where: str  # "formulations/p2-clustering.md:42" or "not documented"


def tag_locations(directory: Path | None = None) -> dict[str, str]:
    """Where each tag's equation is: tag -> 'formulations/<file>:<line>' (first occurrence)."""
    directory = directory or formulations_dir()
    out: dict[str, str] = {}
    if not directory.is_dir():
        return out
    for path in sorted(directory.glob("*.md")):
        for number, line in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
            for tag in re.findall(r"\\tag\{([^}]+)\}", line):
                out.setdefault(tag, f"formulations/{path.name}:{number}")
    return out


def model_families(model: Any) -> tuple[list[tuple[str, int]], dict[str, int], list[Family]]:
    """(sets with sizes, variable counts by kind, constraint/objective families)."""
    import pyomo.environ as pyo

    where = tag_locations()
    sets = [
        (s.name, len(s))
        for s in model.component_objects(pyo.Set, descend_into=False)
        if not s.name.endswith("_index") and "_domain" not in s.name
    ]
    kinds = {"binary": 0, "integer": 0, "continuous": 0}
    for v in model.component_data_objects(pyo.Var, descend_into=True):
        if v.fixed:
            continue
        kinds["binary" if v.is_binary() else "integer" if v.is_integer() else "continuous"] += 1
    families = []
    for kind, ctype in (
        ("constraint", pyo.Constraint),
        ("objective", pyo.Objective),
        ("set", pyo.Set),
    ):
        for c in model.component_objects(ctype, descend_into=False):
            tag = (c.doc or "").strip()
            if not TAG.match(tag):
                continue
            families.append(Family(c.name, kind, tag, len(c), where.get(tag, "not documented")))
    return sets, kinds, families


def explain_model(
    model: Any,
    *,
    title: str,
    lp_and_mip: bool = True,
    time_limit_s: float = DEFAULT_TIME_LIMIT_S,
    log: bool = False,
    solver: str = "highs",
) -> str:
    """A plain-text description of the model (see the module docstring); ``log``: the
    solver's. The LP relaxation is HiGHS's; ``solver`` solves the MILP."""
    from milp_uav.solve import SolverOptions, solve, solve_lp_relaxation

    sets, kinds, families = model_families(model)
    lines = [title, "", "sets:"]
    lines += [f"  {name:24s} {size:>9d}" for name, size in sets]
    lines += ["", "variables (not fixed):"]
    lines += [f"  {kind:24s} {count:>9d}" for kind, count in kinds.items() if count]
    lines += ["", "constraint families:", f"  {'name':24s} {'tag':18s} {'rows':>9s}  documented at"]
    for f in families:
        if f.kind == "constraint":
            lines.append(f"  {f.name:24s} {f.tag:18s} {f.size:>9d}  {f.where}")
    lines += ["", "objectives (one active at a time):"]
    for f in families:
        if f.kind == "objective":
            active = "active" if getattr(model, f.name).active else ""
            lines.append(f"  {f.name:24s} {f.tag:18s} {active:>9s}  {f.where}")
    tagged_sets = [f for f in families if f.kind == "set"]
    if tagged_sets:
        lines += ["", "tagged sets (a constraint built into the index set):"]
        lines += [f"  {f.name:24s} {f.tag:18s} {f.size:>9d}  {f.where}" for f in tagged_sets]
    if lp_and_mip:
        options = SolverOptions(time_limit_s=time_limit_s, log=log)
        lp = solve_lp_relaxation(model, options)
        mip = solve(model, SolverOptions(time_limit_s=time_limit_s, log=log, solver=solver))
        lines += ["", "bounds of the active objective:"]
        lines.append(f"  LP relaxation         {_fmt(lp.objective)}")
        if mip.proven_optimal:
            lines.append(f"  integer optimum       {_fmt(mip.objective)}")
        else:
            lines.append(
                f"  best integer found    {_fmt(mip.objective)} (bound {_fmt(mip.best_bound)}, "
                f"{mip.termination.value} after {time_limit_s:g} s)"
            )
        if lp.objective is not None and mip.objective is not None and mip.objective != 0.0:
            gap = abs(mip.objective - lp.objective) / abs(mip.objective)
            lines.append(f"  LP gap                {gap:.2%}")
    return "\n".join(lines)


def _fmt(x: float | None) -> str:
    return "-" if x is None else f"{x:.6g}"


def problem_model(
    scenario: Any,
    problem: str,
    *,
    chs: int | None = None,
    grid_step_m: float = 100.0,
    linking: str = "aggregated",
    field: Any = None,
) -> tuple[Any, str]:
    """The model ``milp-uav explain`` describes, and its title (of ``field``, a field of
    the user's with its scenario, when given)."""
    from milp_uav.errors import InputError
    from milp_uav.export import p2_model
    from milp_uav.models.p4_arc import arc_model_data, build_p4_arc_model
    from milp_uav.scenario_models import scenario_routing_instance

    if problem == "p2":
        model, inst = p2_model(scenario, grid_step_m, linking, objective="count", field=field)
        return model, (
            f"P2 assignment model ({linking} linking) of '{scenario.name}': "
            f"{inst.n_points} sensors, {inst.n_sites} candidate sites ({grid_step_m:g} m grid)"
        )
    if problem == "p4":
        routing = scenario_routing_instance(scenario, "algo1", chs, field)
        data = arc_model_data(routing)
        served = len(data.customers)  # level 1 with no fleet limit: every reachable CH
        model = build_p4_arc_model(routing, objective="fleet", min_served=served, data=data)
        return model, (
            f"P4 arc model of '{scenario.name}' (level 2, fewest UAVs serving all "
            f"{served} reachable CHs): {routing.n_nodes - 1} CHs from Algorithm 1"
            + (" (drawn at random with the scenario's seed)" if chs is not None else "")
        )
    raise InputError(f"--problem {problem!r}: use p2 or p4")
