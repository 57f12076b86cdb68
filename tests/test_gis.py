"""The plan as GeoJSON: features, properties and the coordinate frame of each kind of field."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from milp_uav import gis
from milp_uav.solution import SolutionDocument


def test_a_generated_field_is_written_in_its_local_metres(
    tiny_document: SolutionDocument, tmp_path: Path
) -> None:
    """The tiny document's dock, CHs, sensors and routes, at their own x, y, said so."""
    path, frame = gis.write_plan_geojson(tiny_document, tmp_path / "plan.geojson")
    plan = json.loads(path.read_text())
    assert frame == plan["coordinate_frame"] == gis.LOCAL_FRAME
    by_kind: dict[str, list[dict]] = {}
    for f in plan["features"]:
        by_kind.setdefault(f["properties"]["kind"], []).append(f)
    assert by_kind["dock"][0]["geometry"]["coordinates"] == list(tiny_document.dock)
    heads = {f["properties"]["ch"]: f for f in by_kind["cluster_head"]}
    for c in tiny_document.cluster_heads:
        assert heads[c.id]["geometry"]["coordinates"] == [c.x, c.y]
        assert heads[c.id]["properties"]["members"] == len(c.members)
        assert heads[c.id]["properties"]["packets"] == tiny_document.scenario.data.packets_per_ch
    sensors = [f["geometry"]["coordinates"] for f in by_kind["sensor"]]
    assert sensors == tiny_document.sensors.tolist()
    routes = by_kind["route"]
    assert len(routes) == len(tiny_document.routes)
    for f, r in zip(routes, tiny_document.routes, strict=True):
        assert f["geometry"]["coordinates"][1:-1] == [list(p) for p in r.hover_points]
        assert f["properties"]["energy_j"] == r.energy_j
        assert f["properties"]["completion_times_s"] == list(r.completion_times_s)
    done = {
        c: t for r in tiny_document.routes for c, t in zip(r.chs, r.completion_times_s, strict=True)
    }
    assert {c: f["properties"]["completion_s"] for c, f in heads.items()} == done


def test_members_are_left_out_of_a_large_field(
    tiny_document: SolutionDocument, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(gis, "MAX_MEMBER_POINTS", len(tiny_document.sensors) - 1)
    plan = gis.plan_geojson(tiny_document)
    kinds = [f["properties"]["kind"] for f in plan["features"]]
    assert plan["members_written"] is False and "sensor" not in kinds
    assert kinds.count("cluster_head") == len(tiny_document.cluster_heads)


def test_every_dock_is_a_point_and_each_route_leaves_from_its_own(
    two_dock_document: SolutionDocument,
) -> None:
    """Two docks (200, 500) and (800, 500): two dock points with their index; UAV 0's line
    starts and ends at dock 0, UAV 1's at dock 1; each route and collected CH names its dock."""
    plan = gis.plan_geojson(two_dock_document)
    docks = [f for f in plan["features"] if f["properties"]["kind"] == "dock"]
    assert [(f["properties"]["dock"], f["geometry"]["coordinates"]) for f in docks] == [
        (0, [200.0, 500.0]),
        (1, [800.0, 500.0]),
    ]
    routes = [f for f in plan["features"] if f["properties"]["kind"] == "route"]
    ends = [(f["properties"]["dock"], f["geometry"]["coordinates"]) for f in routes]
    assert [(k, line[0], line[-1]) for k, line in ends] == [
        (0, [200.0, 500.0], [200.0, 500.0]),
        (1, [800.0, 500.0], [800.0, 500.0]),
    ]
    assert ends[1][1][1:-1] == [[800.0, 800.0], [800.0, 200.0]]
    heads = {
        f["properties"]["ch"]: f["properties"]["dock"]
        for f in plan["features"]
        if f["properties"]["kind"] == "cluster_head"
    }
    assert heads == {0: 0, 1: 1, 2: 1}


def test_a_one_dock_plan_carries_no_dock_indices(tiny_document: SolutionDocument) -> None:
    """One dock: the features as before the docks were several (no 'dock' property)."""
    plan = gis.plan_geojson(tiny_document)
    assert all("dock" not in f["properties"] for f in plan["features"])
