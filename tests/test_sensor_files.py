"""Users' own fields: CSV in metres and GeoJSON in lon/lat, through the pipeline and the checker."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from pyproj import Geod

from milp_uav.check import check_solution
from milp_uav.errors import InputError, ScenarioError
from milp_uav.physics.collection import collection_time_s
from milp_uav.pipeline import run_pipeline
from milp_uav.problems.clustering import Clustering
from milp_uav.problems.uav import instance_from_clustering
from milp_uav.scenario import Scenario
from milp_uav.sensor_files import MIN_SIDE_M, SensorFile, read_sensor_file
from milp_uav.solution import SolutionDocument

SCENARIO = Scenario().replace(range_m=300.0, capacity=20, name="own-field")
LON0, LAT0 = 2.35, 48.85  # Paris


def write_csv(path: Path, rows: list[str], header: str = "x,y,packets,deadline_s") -> Path:
    path.write_text("# a field of the user's\n" + header + "\n" + "\n".join(rows) + "\n")
    return path


def random_csv(path: Path, n: int = 40, side: float = 1500.0, seed: int = 3) -> Path:
    """n sensors in a side x side square offset from the origin, each with its packets and
    every fifth with a deadline."""
    rng = np.random.default_rng(seed)
    xy = rng.uniform(0, side, size=(n, 2)) + np.array([1000.0, -500.0])
    rows = [
        f"{float(x)!r},{float(y)!r},{int(rng.integers(100, 2000))},{'' if i % 5 else 60.0 + i}"
        for i, (x, y) in enumerate(xy)
    ]
    return write_csv(path, rows)


def lonlat_points(n: int, half_side_m: float, seed: int = 4) -> np.ndarray:
    """n lon/lat points in a square of 2 x half_side_m around (LON0, LAT0)."""
    rng = np.random.default_rng(seed)
    east, north = rng.uniform(-half_side_m, half_side_m, size=(2, n))
    geod = Geod(ellps="WGS84")
    lon, lat, _ = geod.fwd(
        np.full(n, LON0),
        np.full(n, LAT0),
        np.degrees(np.arctan2(east, north)),
        np.hypot(east, north),
    )
    return np.column_stack([lon, lat])


def write_geojson(path: Path, lonlat: np.ndarray, properties: list[dict] | None = None) -> Path:
    props = properties or [{} for _ in lonlat]
    features = [
        {"type": "Feature", "geometry": {"type": "Point", "coordinates": [lo, la]}, "properties": p}
        for (lo, la), p in zip(lonlat.tolist(), props, strict=True)
    ]
    path.write_text(json.dumps({"type": "FeatureCollection", "features": features}))
    return path


def test_a_csv_field_sets_the_scenario_and_keeps_its_data(tmp_path: Path) -> None:
    """The box of the points, shifted to (0, 0), becomes the area; packets and deadlines stay."""
    f = write_csv(tmp_path / "f.csv", ["100,200,5,", "400,600,7,30", "250,300,1,45.5"])
    sf = read_sensor_file(f, SCENARIO)
    assert sf.scenario.field.n_sensors == 3
    assert (sf.field.width_m, sf.field.height_m) == (300.0, 400.0)
    assert sf.field.dock == (150.0, 200.0)  # the box's centre
    assert sf.field.sensors.tolist() == [[0.0, 0.0], [300.0, 400.0], [150.0, 100.0]]
    assert sf.field.packets is not None and sf.field.packets.tolist() == [5, 7, 1]
    assert sf.field.deadlines_s is not None
    assert sf.field.deadlines_s.tolist() == [SCENARIO.mission.deadline_s, 30.0, 45.5]
    assert sf.field.frame is not None
    assert sf.field.frame.to_source(sf.field.sensors).tolist() == [
        [100, 200],
        [400, 600],
        [250, 300],
    ]
    assert any("n_sensors = 2000 is replaced" in note for note in sf.notes)


def test_x_m_columns_comments_and_a_degenerate_box(tmp_path: Path) -> None:
    """x_m, y_m are read; points on one line get a side of MIN_SIDE_M, centred on them."""
    f = write_csv(tmp_path / "f.csv", ["# a comment", "10,5", "", "10,50"], header="X_m, y_m")
    sf = read_sensor_file(f, SCENARIO)
    assert sf.field.width_m == MIN_SIDE_M and sf.field.height_m == 45.0
    assert sf.field.sensors[:, 0].tolist() == [MIN_SIDE_M / 2] * 2
    assert sf.field.packets is None and sf.field.deadlines_s is None


def test_the_scenario_dock_is_kept_when_it_lies_in_the_box(tmp_path: Path) -> None:
    """An explicit dock is in the CSV's own metres; outside the box it gives way to the centre."""
    f = write_csv(tmp_path / "f.csv", ["100,200", "400,600"], header="x,y")
    inside = read_sensor_file(f, SCENARIO.replace(dock_x_m=150.0, dock_y_m=250.0))
    assert inside.field.dock == (50.0, 50.0)
    outside = read_sensor_file(f, SCENARIO.replace(dock_x_m=10.0, dock_y_m=10.0))
    assert outside.field.dock == (150.0, 200.0)
    assert any("outside the sensors' box" in note for note in outside.notes)


def test_ch_data_and_deadline_rules_can_be_switched_off(tmp_path: Path) -> None:
    f = write_csv(tmp_path / "f.csv", ["100,200,5,10", "400,600,7,30"])
    sf = read_sensor_file(f, SCENARIO, ch_data="scenario", ch_deadline="scenario")
    assert sf.field.packets is None and sf.field.deadlines_s is None
    assert any("packets are ignored" in n for n in sf.notes)


def run_and_check(sf: SensorFile, router: str = "sp") -> SolutionDocument:
    result = run_pipeline(sf.scenario, "algo1", router, field=sf.field, field_notes=sf.notes)
    doc = result.document
    assert check_solution(doc) == []
    assert doc.origin.source == "given"
    again = SolutionDocument.from_json(doc.to_json())
    assert again == doc and check_solution(again) == []
    return doc


def test_a_csv_field_through_the_pipeline_is_valid_and_round_trips(tmp_path: Path) -> None:
    sf = read_sensor_file(random_csv(tmp_path / "f.csv"), SCENARIO)
    doc = run_and_check(sf)
    data = doc.to_dict()
    assert data["version"] == 4 and len(data["sensor_packets"]) == 40
    assert doc.totals.chs_visited == len(doc.cluster_heads)
    assert sf.field.packets is not None
    packets = sum(int(sf.field.packets[list(c.members)].sum()) for c in doc.cluster_heads)
    assert doc.totals.data_collected_bits == packets * SCENARIO.data.packet_bits


def test_a_geojson_field_through_the_pipeline_is_valid(tmp_path: Path) -> None:
    points = lonlat_points(30, 700.0)
    props = [{"packets": 500 + i, "name": f"s{i}"} for i in range(30)]
    props[7]["deadline_s"] = 40.0
    sf = read_sensor_file(write_geojson(tmp_path / "f.geojson", points, props), SCENARIO)
    doc = run_and_check(sf)
    assert doc.frame is not None and doc.frame.proj is not None and "+proj=aeqd" in doc.frame.proj
    back = doc.frame.to_source(doc.sensors)
    assert np.max(np.abs(back - points)) < 1e-6


def test_the_projection_round_trips_and_keeps_distances(tmp_path: Path) -> None:
    """lon/lat -> metres -> lon/lat within 1e-6 degrees; distances in the projected frame
    within 0.1 % of the geodesic ones on a 5 km field."""
    points = lonlat_points(60, 2500.0)
    sf = read_sensor_file(write_geojson(tmp_path / "f.geojson", points), SCENARIO)
    assert sf.field.frame is not None
    assert np.max(np.abs(sf.field.frame.to_source(sf.field.sensors) - points)) < 1e-6
    i, j = np.triu_indices(len(points), 1)
    xy = sf.field.sensors
    planar = np.hypot(*(xy[i] - xy[j]).T)
    _, _, geodesic = Geod(ellps="WGS84").inv(points[i, 0], points[i, 1], points[j, 0], points[j, 1])
    assert 4000.0 < sf.field.width_m < 5100.0
    assert np.max(np.abs(planar / geodesic - 1.0)) < 1e-3


def test_the_dock_lonlat_is_projected_into_the_field(tmp_path: Path) -> None:
    points = lonlat_points(10, 500.0)
    f = write_geojson(tmp_path / "f.geojson", points)
    sf = read_sensor_file(f, SCENARIO, dock_lonlat=(float(points[3, 0]), float(points[3, 1])))
    assert np.allclose(sf.field.dock, sf.field.sensors[3], atol=1e-6)


def test_a_multipoint_and_an_old_wgs84_crs_are_read(tmp_path: Path) -> None:
    points = lonlat_points(5, 300.0)
    f = tmp_path / "f.json"
    f.write_text(
        json.dumps(
            {
                "type": "MultiPoint",
                "crs": {"type": "name", "properties": {"name": "urn:ogc:def:crs:OGC:1.3:CRS84"}},
                "coordinates": [[lo, la, 35.0] for lo, la in points.tolist()],
            }
        )
    )
    assert read_sensor_file(f, SCENARIO).field.n_sensors == 5


def test_a_ch_holds_its_members_packets_and_their_least_deadline(tmp_path: Path) -> None:
    """Two CHs of three and two sensors: a CH's service time is the collection of its
    members' packets together, its due the least member deadline less that time."""
    rows = ["0,0,1000,", "20,0,3000,25", "10,15,2000,90", "900,900,50000,", "910,900,1,"]
    sf = read_sensor_file(write_csv(tmp_path / "f.csv", rows), SCENARIO)
    clustering = Clustering(
        np.array([[10.0, 5.0], [905.0, 900.0]]), np.array([0, 0, 0, 1, 1]), "hand"
    )
    members = [clustering.members(c) for c in range(clustering.n_chs)]
    instance = instance_from_clustering(
        sf.scenario, clustering, sf.field.ch_packets(members), sf.field.ch_deadlines_s(members)
    )
    for c, (packets, deadline) in enumerate([(6000, 25.0), (50001, SCENARIO.mission.deadline_s)]):
        expected = float(collection_time_s(0.0, sf.scenario, packets))
        assert instance.service[c + 1] == expected
        assert instance.due[c + 1] == pytest.approx(deadline - expected)
    assert instance.service[1] < instance.service[2]
    default = instance_from_clustering(sf.scenario, clustering)
    assert default.service[1] == default.service[2] == float(collection_time_s(0.0, sf.scenario))


def test_the_checker_flags_a_route_that_misses_a_member_deadline(tmp_path: Path) -> None:
    """A document whose field is given a tighter member deadline than its route meets is
    refused at that stop, though every reported time is right."""
    sf = read_sensor_file(random_csv(tmp_path / "f.csv", n=20), SCENARIO)
    doc = run_and_check(sf)
    route = max(doc.routes, key=lambda r: max(r.completion_times_s))
    last = route.chs[-1]
    member = next(c for c in doc.cluster_heads if c.id == last).members[0]
    assert doc.sensor_deadlines_s is not None
    tight = doc.sensor_deadlines_s.copy()
    tight[member] = route.completion_times_s[-1] - 1.0
    tampered = dataclasses.replace(doc, sensor_deadlines_s=tight, field_origin=None)
    kinds = {(v.kind, v.where.split("(CH ")[-1]) for v in check_solution(tampered)}
    assert ("deadline", f"{last})") in kinds


def test_the_checker_recomputes_collection_from_member_packets(tmp_path: Path) -> None:
    """Doubling one sensor's packets changes its CH's collection time: the reported
    completion times no longer match."""
    sf = read_sensor_file(random_csv(tmp_path / "f.csv", n=20), SCENARIO)
    doc = run_and_check(sf)
    ch = doc.routes[0].chs[0]
    member = next(c for c in doc.cluster_heads if c.id == ch).members[0]
    assert doc.sensor_packets is not None
    more = doc.sensor_packets.copy()
    more[member] = 10**9
    tampered = dataclasses.replace(doc, sensor_packets=more, field_origin=None)
    assert any(v.kind == "report" for v in check_solution(tampered))


def test_a_changed_sensor_deadline_breaks_the_recorded_hash(tmp_path: Path) -> None:
    sf = read_sensor_file(random_csv(tmp_path / "f.csv", n=20), SCENARIO)
    doc = run_and_check(sf)
    assert doc.sensor_deadlines_s is not None
    later = doc.sensor_deadlines_s + 1.0
    tampered = dataclasses.replace(doc, sensor_deadlines_s=later)
    assert any(v.where == "field.sha256" for v in check_solution(tampered))


def test_documents_without_sensor_data_stay_version_3(tiny_document: SolutionDocument) -> None:
    """A document of a generated (or plain given) field is written as before, so older
    readers still read it; reading it gives no per-sensor data."""
    data = tiny_document.to_dict()
    assert data["version"] == 3 and "sensor_packets" not in data and "frame" not in data["field"]
    again = SolutionDocument.from_dict(data)
    assert again.sensor_packets is None and again.sensor_deadlines_s is None and again.frame is None
    generated = run_pipeline(Scenario().replace(n_sensors=50, width_m=800.0, height_m=800.0))
    data = generated.document.to_dict()
    assert data["version"] == 3 and data["field"] == {
        "source": "generated",
        "sha256": generated.document.origin.sha256,
    }


def test_the_example_field_plans_from_the_python_api() -> None:
    """The README's example file reads as 200 sensors with packets; ``plan(sensors=...)``
    gives a valid plan whose 60 s member deadlines hold."""
    from milp_uav import plan

    example = Path(__file__).resolve().parents[1] / "instances" / "example-field.geojson"
    sf = read_sensor_file(example, Scenario(), dock_lonlat=(-75.6972, 45.4215))
    assert sf.field.n_sensors == 200 and sf.field.packets is not None
    result = plan(sensors=sf, router="greedy")
    assert result.scenario.field.n_sensors == 200 and check_solution(result.document) == []
    assert result.instance is not None
    assert min(result.instance.due[1:] + result.instance.service[1:]) == 60.0


# -- several docks --------------------------------------------------------------------


def test_the_scenarios_docks_are_moved_into_the_local_frame(tmp_path: Path) -> None:
    """Docks in the CSV's own metres; the box starts at (100, 200), so each moves by that."""
    f = write_csv(tmp_path / "f.csv", ["100,200", "400,600"], header="x,y")
    sf = read_sensor_file(f, SCENARIO.replace(docks=[[150.0, 250.0], [400.0, 600.0]]))
    assert sf.field.docks == ((50.0, 50.0), (300.0, 400.0))
    assert sf.scenario.field.dock_positions == sf.field.docks
    assert sf.scenario.field.dock_x_m is None
    assert "2 docks" in sf.notes[0]
    with pytest.raises(ScenarioError, match="one dock only"):
        _ = sf.field.dock


def test_a_dock_outside_the_box_is_refused_naming_it(tmp_path: Path) -> None:
    f = write_csv(tmp_path / "f.csv", ["100,200", "400,600"], header="x,y")
    with pytest.raises(InputError, match=r"field.docks\[1\] \(10, 10\): lies outside the"):
        read_sensor_file(f, SCENARIO.replace(docks=[[150.0, 250.0], [10.0, 10.0]]))


def test_a_dock_grid_is_laid_over_the_files_box(tmp_path: Path) -> None:
    """A 300 x 400 m box and 200 m cells: 2 x 2 docks at the cells' centres, clipped."""
    f = write_csv(tmp_path / "f.csv", ["100,200", "400,600"], header="x,y")
    sf = read_sensor_file(f, SCENARIO.replace(dock_grid_m=200.0))
    assert sf.field.docks == ((100.0, 100.0), (300.0, 100.0), (100.0, 300.0), (300.0, 300.0))
    assert sf.scenario.field.dock_positions == sf.field.docks
    assert sf.scenario.field.dock_grid_m == 200.0


def test_several_dock_lonlats_are_projected_into_the_field(tmp_path: Path) -> None:
    points = lonlat_points(10, 500.0)
    f = write_geojson(tmp_path / "f.geojson", points)
    given = [(float(points[k, 0]), float(points[k, 1])) for k in (3, 7)]
    sf = read_sensor_file(f, SCENARIO, dock_lonlat=given)
    assert np.allclose(sf.field.docks, sf.field.sensors[[3, 7]], atol=1e-6)
    assert sf.scenario.field.dock_positions == sf.field.docks
    one = read_sensor_file(f, SCENARIO, dock_lonlat=given[:1])  # a list of one: one dock
    assert one.scenario.field.docks == () and one.field.docks == sf.field.docks[:1]
    with pytest.raises(InputError, match="--dock-lonlat 3,48: lies outside"):
        read_sensor_file(f, SCENARIO, dock_lonlat=[given[0], (3.0, 48.0)])
