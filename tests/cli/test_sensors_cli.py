"""``--sensors FILE`` and ``--geojson OUT`` from the command line: bad files give one line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from milp_uav.cli import EXIT_INPUT, main
from milp_uav.gis import CSV_FRAME, LONLAT
from milp_uav.scenario import MAX_SENSORS

LON, LAT = 2.35, 48.85


def feature(lon: float, lat: float, **props: object) -> dict:
    return {
        "type": "Feature",
        "geometry": {"type": "Point", "coordinates": [lon, lat]},
        "properties": props,
    }


def collection(*features: dict, **extra: object) -> str:
    return json.dumps({"type": "FeatureCollection", "features": list(features), **extra})


POINTS = [feature(LON, LAT), feature(LON + 0.001, LAT)]
EPSG_32631 = {"type": "name", "properties": {"name": "urn:ogc:def:crs:EPSG::32631"}}


@pytest.mark.parametrize(
    ("name", "content", "message"),
    [
        ("f.csv", "x\n1\n", "f.csv:1: no column 'y'"),
        ("f.csv", "x,y,z\n1,2,3\n", "f.csv:1: unknown column 'z'"),
        ("f.csv", "x,y,x_m\n1,2,3\n", "f.csv:1: column 'x' given twice"),
        ("f.csv", "# c\nx,y\n1,abc\n", "f.csv:3: y: expected a number, got 'abc'"),
        ("f.csv", "x,y\n1,nan\n", "f.csv:2: y: must be finite"),
        ("f.csv", "x,y\n1,inf\n", "f.csv:2: y: must be finite"),
        ("f.csv", "x,y\n1,2,3\n", "f.csv:2: 3 values, the header has 2 columns"),
        ("f.csv", "x,y,packets\n1,2,1.5\n", "f.csv:2: packets: expected a whole number"),
        ("f.csv", "x,y,packets\n1,2,-1\n", "f.csv:2: packets: expected a whole number"),
        ("f.csv", "x,y,packets\n1,2,\n", "f.csv:2: packets: expected a number"),
        ("f.csv", "x,y,deadline_s\n1,2,-3\n", "f.csv:2: deadline_s must be > 0"),
        ("f.csv", 'x,y\n"1,2\n', "f.csv:2: malformed CSV line"),
        ("f.csv", "", "f.csv: empty file"),
        ("f.csv", "# only a comment\n", "f.csv: no header line"),
        ("f.csv", "x,y\n", "f.csv: no sensors"),
        ("f.csv", "x,y\n0,0\n2e6,1\n", "f.csv: the sensors span 2e+06 x 1 m"),
        ("f.csv", b"x,y\n1,2 caf\xe9\n", "f.csv:2: not a UTF-8 text file"),
        ("f.csv", bytes(range(256)), "f.csv:2: not a UTF-8 text file"),
        ("f.txt", "x,y\n1,2\n", "f.txt: a sensor file ends in .csv"),
        ("f.geojson", "{", "f.geojson:1: malformed JSON"),
        ("f.geojson", "[]", "f.geojson: expected a GeoJSON object"),
        ("f.geojson", '{"type": "Point"}', "f.geojson: expected a FeatureCollection"),
        ("f.geojson", collection(), "f.geojson: no sensors"),
        ("f.geojson", collection(feature(LON, 91.0)), "feature 0: latitude 91.0 beyond +-90"),
        ("f.geojson", collection(*POINTS, feature(181, 0)), "feature 2: longitude 181"),
        (
            "f.geojson",
            collection(feature("2.3", LAT)),  # type: ignore[arg-type]
            "feature 0: longitude: expected a number",
        ),
        ("f.geojson", collection(*POINTS, crs=EPSG_32631), "f.geojson: the crs member names"),
        (
            "f.geojson",
            collection(
                POINTS[0],
                {"type": "Feature", "geometry": {"type": "LineString", "coordinates": []}},
            ),
            "feature 1: geometry is LineString, not Point",
        ),
        (
            "f.geojson",
            collection({"type": "Feature", "geometry": None, "properties": {}}),
            "feature 0: no geometry",
        ),
        (
            "f.geojson",
            collection(feature(LON, LAT, packets=3), feature(LON, LAT + 0.001)),
            "feature 1: no 'packets' property",
        ),
        ("f.geojson", collection(feature(LON, LAT, deadline=5)), "property 'deadline' is not read"),
        ("f.geojson", collection(feature(LON, LAT, deadline_s=0)), "deadline_s must be > 0"),
        ("f.geojson", collection(feature(LON, LAT, packets=True)), "packets: expected a number"),
        (
            "f.geojson",
            collection(feature(LON, LAT), feature(LON + 30, LAT)),
            "f.geojson: the sensors span",
        ),
    ],
)
def test_a_bad_sensor_file_is_one_line(
    name: str,
    content: str | bytes,
    message: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    """Each bad file is one line naming the file and the line or feature, exit status 2."""
    path = tmp_path / name
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content)
    assert main(["run", "--sensors", str(path), "--no-check"]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert message in err and str(tmp_path) in err


def test_too_many_sensors_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "many.csv"
    path.write_text("x,y\n" + "1,2\n" * (MAX_SENSORS + 1))
    assert main(["cluster", "--sensors", str(path)]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"many.csv:{MAX_SENSORS + 2}: more than 200,000 sensors" in err


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--ch-data", "scenario"], "--ch-data: applies to a field read with --sensors"),
        (["--dock-lonlat", "2,48"], "--dock-lonlat: applies to a field read with --sensors"),
        (["--sensors", "CSV", "--dock-lonlat", "2,48"], "is a CSV in metres"),
        (["--sensors", "GEO", "--dock-lonlat", "3,48"], "lies outside the sensors' box"),
        (["--sensors", "GEO", "--dock-lonlat", "3,95"], "latitude 95.0 beyond +-90"),
        (["--sensors", "GEO", "--dock-lonlat", "x"], "expected LON,LAT in degrees"),
        (["--sensors", "missing.csv"], "missing.csv: no such sensor file"),
        (["--sensors", "CSV", "--set", "hover_radius_m=10"], "not yet handled"),
    ],
)
def test_bad_sensor_options_are_one_line(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    csv_file = tmp_path / "f.csv"
    csv_file.write_text("x,y,packets\n0,0,5\n100,0,6\n")
    geo = tmp_path / "f.geojson"
    geo.write_text(collection(*POINTS))
    args = [{"CSV": str(csv_file), "GEO": str(geo)}.get(a, a) for a in args]
    assert main(["run", "--no-check", *args]) == EXIT_INPUT
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and message in err


def test_run_writes_the_plan_as_geojson_in_lonlat(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A GeoJSON field's plan comes back in lon/lat: the dock where --dock-lonlat put it, one
    Point per CH and per sensor, one LineString per route from and to the dock."""
    rng = np.random.default_rng(5)
    lonlat = np.column_stack([LON + rng.uniform(0, 0.02, 25), LAT + rng.uniform(0, 0.012, 25)])
    field = tmp_path / "field.geojson"
    field.write_text(collection(*(feature(lo, la, packets=800) for lo, la in lonlat.tolist())))
    dock = f"{LON + 0.01},{LAT + 0.006}"
    out = tmp_path / "plan.geojson"
    code = main(
        ["run", "--paper", "--sensors", str(field), "--dock-lonlat", dock, "--set", "range_m=300",
         "--geojson", str(out), "--json", str(tmp_path / "plan.json")]
    )  # fmt: skip
    printed = capsys.readouterr().out
    assert code == 0 and "independent check: valid" in printed
    assert "n_sensors = 2000 is replaced" in printed
    plan = json.loads(out.read_text())
    assert plan["type"] == "FeatureCollection" and plan["coordinate_frame"] == LONLAT
    kinds = [f["properties"]["kind"] for f in plan["features"]]
    doc = json.loads((tmp_path / "plan.json").read_text())
    assert kinds.count("dock") == 1 and kinds.count("sensor") == 25
    assert kinds.count("cluster_head") == len(doc["cluster_heads"])
    assert kinds.count("route") == len(doc["routes"]) == plan["uavs_used"]
    dock_xy = plan["features"][0]["geometry"]["coordinates"]
    assert np.allclose(dock_xy, [LON + 0.01, LAT + 0.006], atol=1e-9)
    sensors = [
        f["geometry"]["coordinates"]
        for f in plan["features"]
        if f["properties"]["kind"] == "sensor"
    ]
    assert np.max(np.abs(np.array(sensors) - lonlat)) < 1e-6
    heads = [f["properties"] for f in plan["features"] if f["properties"]["kind"] == "cluster_head"]
    assert sum(h["members"] for h in heads) == 25 and sum(h["packets"] for h in heads) == 25 * 800
    for f in plan["features"]:
        if f["properties"]["kind"] == "route":
            line = f["geometry"]["coordinates"]
            assert f["geometry"]["type"] == "LineString" and line[0] == line[-1] == dock_xy
            assert len(line) == len(f["properties"]["chs"]) + 2
            assert len(f["properties"]["completion_times_s"]) == len(f["properties"]["chs"])


def test_a_csv_plan_is_written_in_the_files_own_metres(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A CSV field's GeoJSON holds the CSV's own x, y (shifted back) and says it is not lon/lat;
    ``cluster`` reads the same file."""
    field = tmp_path / "field.csv"
    field.write_text("x_m,y_m,deadline_s\n500100,4200100,\n500400,4200300,50\n500900,4200150,\n")
    out = tmp_path / "plan.geojson"
    assert (
        main(["run", "--sensors", str(field), "--set", "range_m=200", "--geojson", str(out)]) == 0
    )
    assert "independent check: valid" in capsys.readouterr().out
    plan = json.loads(out.read_text())
    assert plan["coordinate_frame"] == CSV_FRAME
    sensors = [
        f["geometry"]["coordinates"]
        for f in plan["features"]
        if f["properties"]["kind"] == "sensor"
    ]
    assert sensors == [[500100, 4200100], [500400, 4200300], [500900, 4200150]]
    assert [
        f["properties"]["deadline_s"]
        for f in plan["features"]
        if f["properties"]["kind"] == "sensor"
    ] == [
        140.0,
        50.0,
        140.0,
    ]
    assert main(["cluster", "--sensors", str(field), "--set", "range_m=200"]) == 0
    assert "3 sensors" in capsys.readouterr().out


def test_instance_writes_each_chs_own_service_and_window(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The CH of more packets takes longer to collect, and the CH with a tight member
    deadline has that deadline as the end of its window."""
    field = tmp_path / "field.csv"
    field.write_text("x,y,packets,deadline_s\n0,0,1000,\n10,0,1000,30\n1500,0,90000,\n")
    out = tmp_path / "i.json"
    assert (
        main(["instance", "--sensors", str(field), "--set", "range_m=100", "--out", str(out)]) == 0
    )
    data = json.loads(out.read_text())
    service, due = data["service"][1:], data["due"][1:]
    ends = [s + d for s, d in zip(service, due, strict=True)]
    assert min(ends) == 30.0 and max(ends) == 140.0 and len(set(service)) >= 2
    assert ends[int(np.argmax(service))] == 140.0  # the CH of 90,000 packets


def test_dock_lonlat_may_be_repeated_for_several_docks(tmp_path: Path) -> None:
    """Two --dock-lonlat: the field read has two docks, at the two sensors' points."""
    from milp_uav.cli import build_parser
    from milp_uav.cli.options import load_field, load_scenario

    geo = tmp_path / "f.geojson"
    geo.write_text(collection(*POINTS))
    args = build_parser().parse_args(
        [
            *("cluster", "--sensors", str(geo)),
            *(f"--dock-lonlat={LON},{LAT}", f"--dock-lonlat={LON + 0.001},{LAT}"),
        ]
    )
    sf = load_field(args, load_scenario(args))
    assert sf is not None and sf.field.n_docks == 2
    assert np.allclose(sf.field.docks, sf.field.sensors, atol=1e-6)
    assert sf.scenario.field.dock_positions == sf.field.docks
