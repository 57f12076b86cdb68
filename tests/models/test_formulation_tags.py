"""Every constraint family of every model carries the tag of its equation in formulations/,
and every tagged equation there exists in the code: a reader can go both ways."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import pyomo.environ as pyo
import pytest
from tiny_instances import tiny_instance

from milp_uav.models.p2_assignment import build_p2_model
from milp_uav.models.p4_arc import build_p4_arc_model
from milp_uav.models.p4_set_partitioning import build_p4_sp_model

FORMULATIONS = Path(__file__).resolve().parents[2] / "formulations"
TAG = re.compile(r"^(P\d|MD\.arc)[\w.]*$")


def code_tags(model: pyo.ConcreteModel) -> set[str]:
    tags = set()
    for kind in (pyo.Constraint, pyo.Objective, pyo.Set):
        for component in model.component_objects(kind, descend_into=True):
            doc = (component.doc or "").strip()
            if TAG.match(doc):
                tags.add(doc)
    return tags


def untagged_constraints(model: pyo.ConcreteModel) -> list[str]:
    return [
        c.name
        for c in model.component_objects(pyo.Constraint)
        if not TAG.match((c.doc or "").strip())
    ]


def document_tags(name: str) -> set[str]:
    text = (FORMULATIONS / name).read_text()
    return set(re.findall(r"\\tag\{([^}]+)\}", text))


def p2_models() -> list[pyo.ConcreteModel]:
    import numpy as np

    from milp_uav.clustering.cover import coverage
    from milp_uav.models.p2_cover import add_hall_cut, build_p2_cover_model

    inst = tiny_instance()
    cover = build_p2_cover_model(coverage(inst.sites, inst.points, 1.0), 2)
    add_hall_cut(cover, np.array([1.0, 1.0]), 2.0)
    return [
        build_p2_model(inst, linking="strong", cover_rows=True, objective="count", max_sites=2),
        build_p2_model(inst, linking="aggregated", objective="weighted"),
        cover,
    ]


def p4_models() -> list[pyo.ConcreteModel]:
    import numpy as np

    from milp_uav.problems.uav import uav_routing_instance
    from milp_uav.scenario import Scenario

    sc = Scenario().replace(max_uavs=2)
    inst = uav_routing_instance(
        sc, np.array([[2000.0, 2500.0], [2500.0, 3000.0], [3000.0, 2000.0]])
    )
    return [
        build_p4_arc_model(inst, objective="total_cost", min_served=2, max_vehicles=2),
        build_p4_arc_model(inst, objective="served"),
        build_p4_arc_model(inst, objective="fleet"),
        build_p4_arc_model(inst, objective="weighted"),
    ]


def p4_sp_models() -> list[pyo.ConcreteModel]:
    routes = [(1,), (2,), (1, 2)]
    costs = [1.0, 1.0, 1.5]
    return [
        build_p4_sp_model(routes, costs, objective="served", fleet_limit=1),
        build_p4_sp_model(routes, costs, objective="fleet", min_served=2),
        build_p4_sp_model(routes, costs, objective="total_cost", max_vehicles=1, partition=True),
    ]


def p1_joint_models() -> list[pyo.ConcreteModel]:
    import numpy as np

    from milp_uav.models.p1_joint import build_p1_joint_model

    routes, costs = [(0,), (1,), (0, 1)], [1.0, 1.0, 1.5]
    pairs = np.array([[0, 0], [1, 1], [1, 0]])
    return [
        build_p1_joint_model(routes, costs, pairs, 2, 2),
        build_p1_joint_model(routes, costs, pairs, 2, 2, objective="energy", max_vehicles=1),
    ]


MODELS: dict[str, tuple[Callable[[], list[pyo.ConcreteModel]], str]] = {
    "p1-joint": (p1_joint_models, "p1-joint.md"),
    "p4-sp": (p4_sp_models, "p4-set-partitioning.md"),
    "p2": (p2_models, "p2-clustering.md"),
    "p4-arc": (p4_models, "p4-routing.md"),
}


@pytest.mark.parametrize("name", sorted(MODELS))
def test_tags_match_both_ways(name: str) -> None:
    build, doc = MODELS[name]
    models = build()
    in_code = set().union(*(code_tags(m) for m in models))
    in_doc = document_tags(doc)
    assert in_code - in_doc == set(), f"tags in the code but not in formulations/{doc}"
    assert in_doc - in_code == set(), f"tags in formulations/{doc} but not in the code"
    for m in models:
        assert untagged_constraints(m) == []


def md_arc_models() -> list[pyo.ConcreteModel]:
    import numpy as np

    from milp_uav.models.p4_arc_depots import build_md_arc_model, dock_arc_data
    from milp_uav.problems.uav import uav_multi_depot_instance
    from milp_uav.scenario import Scenario

    sc = Scenario().replace(
        **{"field.docks": [[1500, 2500], [3500, 2500]], "max_uavs": 2, "max_uavs_per_dock": 1}
    )
    md = uav_multi_depot_instance(
        sc, np.array([[2000.0, 2500.0], [2500.0, 3000.0], [3000.0, 2000.0]])
    )
    docks = dock_arc_data(md, (0, 1), (2, 3, 4))
    return [
        build_md_arc_model(md, docks, objective="served"),
        build_md_arc_model(md, docks, objective="fleet", min_served=2),
        build_md_arc_model(md, docks, objective="total_cost", max_vehicles=2, partition=True),
    ]


def test_multi_dock_arc_tags_match_both_ways() -> None:
    """The depot-indexed arc model and the MD.arc.* equations of formulations/multi-dock.md."""
    models = md_arc_models()
    in_code = set().union(*(code_tags(m) for m in models))
    in_doc = {t for t in document_tags("multi-dock.md") if t.startswith("MD.arc.")}
    assert in_code - in_doc == set(), "tags in the code but not in formulations/multi-dock.md"
    assert in_doc - in_code == set(), "tags in formulations/multi-dock.md but not in the code"
    for m in models:
        assert untagged_constraints(m) == []
