"""A plan as GeoJSON for GIS tools: the docks, the CH sites, their members, the routes.

One FeatureCollection: a Point per dock (``kind`` "dock"; with several docks, its index
``dock``, and every route and collected CH says which dock it flies from); a Point per CH site
(``kind`` "cluster_head": its id, member count, data volume in packets, deadline, the UAV
that collects it and when the collection ends); a Point per sensor (``kind`` "sensor":
its CH, and its own packets and deadline when the field has them), written when the
field has at most ``MAX_MEMBER_POINTS`` sensors (else left out, and the top-level
``members_written`` says so); a LineString per route (``kind`` "route": its dock, hover
points, its dock; the CHs in order, their completion times, take-off and landing times and
the energy).

Coordinates. A field read from GeoJSON is written back in longitude/latitude (WGS84, as
RFC 7946 requires) through the projection the document keeps. A metric field has no
place on Earth: a CSV field is written in the CSV's own x, y (so that a user whose CSV
holds projected coordinates, e.g. UTM metres, assigns that CRS to the layer and sees the
plan in place), a generated field in its local metres. Such a file is not RFC 7946
(which has no member for another CRS); the top-level ``coordinate_frame`` says what the
coordinates are, and no GIS tool should read them as degrees.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from milp_uav.io import write_text_atomic
from milp_uav.solution import SolutionDocument

MAX_MEMBER_POINTS = 5_000  # sensors written as points at most; beyond, the CH sites only

LONLAT = "longitude/latitude on WGS84 (RFC 7946)"
CSV_FRAME = "the sensor file's own x, y in metres: not longitude/latitude"
LOCAL_FRAME = "the field's local x, y in metres (a generated field): not longitude/latitude"


def coordinate_frame(doc: SolutionDocument) -> str:
    """What the GeoJSON of this document's plan holds as coordinates."""
    if doc.frame is None:
        return LOCAL_FRAME
    return LONLAT if doc.frame.proj is not None else CSV_FRAME


def plan_geojson(doc: SolutionDocument) -> dict[str, Any]:
    """The document's plan as a GeoJSON FeatureCollection (see the module docstring)."""
    sensors = np.asarray(doc.sensors, dtype=float).reshape(-1, 2)
    with_members = len(sensors) <= MAX_MEMBER_POINTS
    heads = doc.cluster_heads
    hover = [p for r in doc.routes for p in r.hover_points]
    d = len(doc.docks)
    local = np.vstack(
        [
            np.asarray(doc.docks, dtype=float).reshape(-1, 2),
            np.asarray([(c.x, c.y) for c in heads], dtype=float).reshape(-1, 2),
            sensors if with_members else np.empty((0, 2)),
            np.asarray(hover, dtype=float).reshape(-1, 2),
        ]
    )
    out = local if doc.frame is None else doc.frame.to_source(local)
    points = [[float(x), float(y)] for x, y in out]
    k, n = len(heads), len(sensors) if with_members else 0
    multi = doc.multi_dock  # one dock: the features as they always were, without indices
    features = [
        _point(points[j], {"kind": "dock", **({"dock": j} if multi else {})}) for j in range(d)
    ]
    features += _cluster_heads(doc, points[d : d + k], multi)
    if with_members:
        features += _sensors(doc, points[d + k : d + k + n])
    features += _routes(doc, points[:d], points[d + k + n :], multi)
    t = doc.totals
    return {
        "type": "FeatureCollection",
        "name": doc.scenario.name,
        "coordinate_frame": coordinate_frame(doc),
        "members_written": with_members,
        "uavs_used": t.uavs_used,
        "chs_visited": t.chs_visited,
        "energy_j": t.energy_j,
        "features": features,
    }


def write_plan_geojson(doc: SolutionDocument, path: str | Path) -> tuple[Path, str]:
    """Write the plan's GeoJSON atomically; returns the path and the coordinate frame."""
    text = json.dumps(plan_geojson(doc), indent=1, allow_nan=False)
    return write_text_atomic(path, text + "\n"), coordinate_frame(doc)


def _point(coordinates: list[float], properties: dict[str, Any]) -> dict[str, Any]:
    return {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": coordinates},
        "properties": properties,
    }


def _cluster_heads(
    doc: SolutionDocument, points: list[list[float]], multi: bool = False
) -> list[dict[str, Any]]:
    stops = {
        c: (r.uav, t) for r in doc.routes for c, t in zip(r.chs, r.completion_times_s, strict=True)
    }
    dock_of = {c: r.dock for r in doc.routes for c in r.chs}
    t_d = doc.scenario.mission.deadline_s
    out = []
    for c, xy in zip(doc.cluster_heads, points, strict=True):
        members = list(c.members)
        packets = (
            doc.scenario.data.packets_per_ch
            if doc.sensor_packets is None
            else int(doc.sensor_packets[members].sum())
        )
        deadline = (
            t_d
            if doc.sensor_deadlines_s is None or not members
            else float(doc.sensor_deadlines_s[members].min())
        )
        uav, done = stops.get(c.id, (None, None))
        props = {
            "kind": "cluster_head",
            "ch": c.id,
            "members": len(members),
            "packets": packets,
            "deadline_s": deadline,
            "uav": uav,
            "completion_s": done,
        }
        if multi:
            props["dock"] = dock_of.get(c.id)
        out.append(_point(xy, props))
    return out


def _sensors(doc: SolutionDocument, points: list[list[float]]) -> list[dict[str, Any]]:
    owner = {s: c.id for c in doc.cluster_heads for s in c.members}
    out = []
    for i, xy in enumerate(points):
        props: dict[str, Any] = {"kind": "sensor", "sensor": i, "ch": owner.get(i)}
        if doc.sensor_packets is not None:
            props["packets"] = int(doc.sensor_packets[i])
        if doc.sensor_deadlines_s is not None:
            props["deadline_s"] = float(doc.sensor_deadlines_s[i])
        out.append(_point(xy, props))
    return out


def _routes(
    doc: SolutionDocument, docks: list[list[float]], hover: list[list[float]], multi: bool = False
) -> list[dict[str, Any]]:
    """A LineString per route from its own dock (a route whose dock does not exist is left
    out: the checker reports it)."""
    out = []
    first = 0
    for r in doc.routes:
        stops = hover[first : first + len(r.chs)]
        first += len(r.chs)
        if not 0 <= r.dock < len(docks):
            continue
        dock = docks[r.dock]
        out.append(
            {
                "type": "Feature",
                "geometry": {"type": "LineString", "coordinates": [dock, *stops, dock]},
                "properties": {
                    "kind": "route",
                    "uav": r.uav,
                    **({"dock": r.dock} if multi else {}),
                    "chs": list(r.chs),
                    "completion_times_s": list(r.completion_times_s),
                    "departure_s": r.departure_s,
                    "return_time_s": r.return_time_s,
                    "energy_j": r.energy_j,
                },
            }
        )
    return out
