# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#       format_version: '1.3'
#       jupytext_version: 1.19.8
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # A first tour of milp-uav
#
# From a tiny scenario to a proven optimum, step by step: the Pyomo model of P4, its LP
# file, a HiGHS solve, Tabu search against the optimum, the independent checker and a map.
# This notebook is paired with `tutorial.py` (jupytext, percent format): edit either, then
# `jupytext --sync tutorial/tutorial.py`.

# %%
"""A first tour of milp-uav: from a tiny scenario to a proven optimum, step by step.

Run it from anywhere after installing the package:

    python tutorial/tutorial.py [OUTPUT_DIR]

It prints what each step does (``tutorial.ipynb`` is the same tour as a notebook, paired
by jupytext); the text it prints is stored beside it (``tutorial.out``). A test checks
that a fresh run prints what the project decides (the model, the proven optimum, the
checker's verdicts) as stored there; the lines a dependency decides (the LP writer's
layout, the Tabu search's trajectory, the orientation HiGHS picks among tied optimal
routes) are checked by their properties.
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np

from milp_uav.check import check_solution
from milp_uav.explain import model_families
from milp_uav.models.p4_arc import build_p4_arc_model
from milp_uav.objective import LexReference, lexicographic_gap
from milp_uav.pipeline import route_records
from milp_uav.plots import plot_solution
from milp_uav.problems.uav import uav_routing_instance
from milp_uav.routing import route
from milp_uav.routing.exact import solve_arc_milp
from milp_uav.scenario import Scenario
from milp_uav.solution import ClusterHead, SolutionDocument, Unvisited
from milp_uav.solve import export_model

# the folder named on the command line, else a fresh one (a notebook's argv is its kernel's)
named = len(sys.argv) > 1 and "ipykernel" not in sys.modules
out = Path(sys.argv[1]) if named else Path(tempfile.mkdtemp(prefix="milp-uav-tour-"))

# %%
print("1. A tiny scenario: the paper's physics, a 2 km x 2 km field, a 60 s deadline.")
scenario = Scenario().replace(
    width_m=2000.0,
    height_m=2000.0,
    n_sensors=4,
    deadline_s=60.0,
    mission_time_s=120.0,
    name="tutorial",
)
chs = np.array([[1000.0, 1600.0], [1500.0, 1500.0], [400.0, 1000.0], [1000.0, 300.0]])
print(f"   dock at {scenario.field.dock}; four cluster heads at {chs.tolist()}")

# %%
print("2. The routing instance: dock + CHs, flight and hover energy per arc.")
instance = uav_routing_instance(scenario, chs)
print(
    f"   collection above a CH: {instance.service[1]:.1f} s; "
    f"dock -> CH 1: {instance.travel_time[0, 1]:.2f} s, {instance.resource[0, 1] / 1e3:.3f} kJ "
    "(flight and hover)"
)

# %%
print("3. The Pyomo model of P4 (the fewest-UAVs level, all four CHs served):")
model = build_p4_arc_model(instance, objective="fleet", min_served=4)
sets, kinds, families = model_families(model)
for name, size in sets:
    print(f"   set {name}: {size}")
print(f"   variables: {kinds}")
for f in families:
    if f.kind == "constraint":
        print(f"   {f.name} [{f.tag}]: {f.size} rows, documented in {f.where.split(':')[0]}")

# %%
print("4. Export it as an LP file and read the first rows:")
lp_path = export_model(model, out / "tutorial.lp")
for line in lp_path.read_text().splitlines()[1:6]:
    print(f"   {line.strip()}")

# %%
print("5. Solve P4 exactly with HiGHS (most CHs served, then fewest UAVs, then least energy):")
exact = solve_arc_milp(instance)
print(
    f"   {exact.info.termination.value}: {exact.value.served} CHs served by "
    f"{exact.value.vehicles} UAVs, {exact.value.cost / 1e3:.3f} kJ"
)
for k, r in enumerate(exact.routes):
    print(f"   UAV {k}: dock -> CHs {[j - 1 for j in r]} -> dock")

# %%
print("6. A metaheuristic (OR-Tools Tabu search) against the optimum:")
tabu = route(instance, "tabu", solution_limit=50, time_limit_s=10.0)
ref = LexReference(
    exact.value.served,
    exact.value.vehicles,
    exact.value.cost,
    exact.value.served,
    exact.value.vehicles,
    exact.value.cost,
)
gap = lexicographic_gap(tabu.value.served, tabu.value.vehicles, tabu.value.cost, ref)
print(
    f"   Tabu: {tabu.value.served} served, {tabu.value.vehicles} UAVs, "
    f"{tabu.value.cost / 1e3:.3f} kJ; gap level '{gap.level}'"
)
print("   (a heuristic: its routes may differ between OR-Tools releases, never its validity)")

# %%
print("7. The solution documents, checked independently, and the optimum drawn:")
sensors = chs + np.array([0.0, 50.0])  # one sensor 50 m north of each CH (n_sensors = 4)
heads = [ClusterHead(c, float(x), float(y), (c,)) for c, (x, y) in enumerate(chs)]


def document(routes: tuple[tuple[int, ...], ...], method: str) -> SolutionDocument:
    """The document of these routes; a CH they leave out is listed as unvisited."""
    routed = {int(instance.labels[j]) for r in routes for j in r}
    left = [Unvisited(c, f"not routed by {method}") for c in range(len(chs)) if c not in routed]
    records = route_records(instance, routes)
    return SolutionDocument.build(scenario, sensors, heads, routes=records, unvisited=left)


doc = document(exact.routes, "HiGHS")
for label, checked in (("the optimum", doc), ("Tabu's routes", document(tabu.routes, "Tabu"))):
    print(f"   the independent checker finds {len(check_solution(checked))} violations in {label}")
plot = plot_solution(doc, out / "tutorial.png")
print(f"   map written ({plot.name})")

# %% [markdown]
# The map of the optimum, as written to `tutorial.png` (shown in the notebook only):

# %% tags=["active-ipynb"]
# from IPython.display import Image
#
# Image(filename=str(plot))
