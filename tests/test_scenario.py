"""The scenario: Table I defaults, validation with clear messages, TOML and overrides."""

from __future__ import annotations

import math
import re
from pathlib import Path

import pytest

from milp_uav.errors import ScenarioError
from milp_uav.scenario import Scenario, default_scenario_path, parameter_docs


def test_defaults_are_table_one() -> None:
    s = Scenario()
    assert (s.uav.altitude_m, s.uav.speed_mps, s.cluster.range_m) == (100.0, 30.0, 600.0)
    assert (s.radio.carrier_frequency_hz, s.radio.los_a, s.radio.los_b) == (2e9, 9.61, 0.16)
    assert (s.mission.deadline_s, s.mission.mission_time_s) == (140.0, 240.0)
    assert (s.cluster.capacity, s.data.packets_per_ch, s.field.n_sensors) == (120, 50_000, 2000)
    assert (s.radio.noise_power_dbm, s.radio.bandwidth_hz, s.data.slot_s) == (-109.0, 10e6, 0.1)
    assert (s.uav.battery_mah, s.radio.path_loss_exponent, s.radio.ch_power_dbm) == (3500, 2.7, 0)
    assert s.field.dock == (2500.0, 2500.0)


def test_embedded_file_equals_the_code_defaults() -> None:
    """instances/paper-default.toml and the dataclass defaults must not drift apart."""
    assert Scenario.default() == Scenario()
    assert default_scenario_path().name == "paper-default.toml"


def test_toml_round_trip() -> None:
    s = Scenario().replace(battery_mah=2500, dock_x_m=0.0, dock_y_m=0.0, max_uavs=4)
    assert Scenario.from_toml_text(s.to_toml()) == s


def test_overrides_dotted_and_leaf_keys() -> None:
    s = Scenario().with_overrides(
        ["uav.battery_mah=2500", "deadline_s=100", "seed=7", "collection_time_model=per-packet"]
    )
    assert s.uav.battery_mah == 2500.0 and isinstance(s.uav.battery_mah, float)
    assert s.mission.deadline_s == 100.0 and s.seed == 7
    assert s.data.collection_time_model == "per-packet"
    assert Scenario().with_overrides(["max_uavs=3"]).mission.max_uavs == 3
    assert Scenario().with_overrides(["max_uavs=3", "max_uavs=none"]).mission.max_uavs is None


def test_scenario_is_immutable() -> None:
    s = Scenario()
    with pytest.raises(AttributeError):
        s.uav.speed_mps = 10.0  # type: ignore[misc]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[uav]\nspeed_mps = -3\n", "x.toml:2: uav.speed_mps: must be > 0, got -3"),
        ("[uav]\naltitude_m = 0\n", "x.toml:2: uav.altitude_m: must be > 0"),
        ("[cluster]\ncapacity = 0\n", "cluster.capacity: must be >= 1"),
        ("[field]\n\nwidth_m = -5\n", "x.toml:3: field.width_m: must be > 0"),
        ("[field]\nwidth_m = nan\n", "field.width_m: must be finite"),
        ("[field]\nheight_m = inf\n", "field.height_m: must be finite"),
        ("[uav]\nspeed = 3\n", "x.toml:2: unknown key 'uav.speed' (did you mean 'speed_mps'?)"),
        ("colour = 1\n", "x.toml:1: unknown key 'colour'"),
        ('[uav]\nspeed_mps = "fast"\n', "uav.speed_mps: expected a number, got 'fast' (str)"),
        ("[cluster]\ncapacity = 1.5\n", "cluster.capacity: expected an integer"),
        ("[uav]\nspeed_mps = true\n", "uav.speed_mps: expected a number"),
        ("seed = 1\n[uav\n", "x.toml:2: malformed TOML"),
        ('[data]\ncollection_time_model = "x"\n', "must be one of volume, per-packet"),
        ("[uav]\nreserve_mah = 4000\n", "uav.reserve_mah: the reserve"),
        ("[field]\ndock_x_m = 6000\n", "lies outside"),
        ("uav = 3\n", "uav: expected a table [uav]"),
        ("seed = -1\n", "seed: expected a non-negative integer"),
    ],
)
def test_bad_values_name_the_key_and_line(text: str, message: str) -> None:
    with pytest.raises(ScenarioError) as err:
        Scenario.from_toml_text(text, source="x.toml")
    assert message in str(err.value)
    assert "\n" not in str(err.value)


def test_bad_overrides() -> None:
    with pytest.raises(ScenarioError, match="unknown key 'speedmps'"):
        Scenario().with_overrides(["speedmps=3"])
    with pytest.raises(ScenarioError, match="expected key=value"):
        Scenario().with_overrides(["speed_mps"])
    with pytest.raises(ScenarioError, match="must be finite"):
        Scenario().with_overrides(["battery_mah=inf"])


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="no such scenario file"):
        Scenario.from_toml(tmp_path / "nope.toml")


def test_every_parameter_is_documented() -> None:
    rows = parameter_docs()
    assert len(rows) > 40
    assert all(doc.strip() for _, _, doc in rows)
    keys = [k for k, _, _ in rows]
    assert len(keys) == len(set(keys))


def test_derived_energies() -> None:
    s = Scenario().replace(reserve_mah=500)
    assert s.uav.usable_energy_j == pytest.approx(3000 * 3.6 * 11.1)
    assert math.isclose(s.data.ch_bits, 50_000 * 8192)


def test_every_integer_and_size_has_an_upper_limit_listed_by_keys() -> None:
    """An integer beyond a float, or a size that would exhaust memory, is refused up front."""
    import dataclasses

    from milp_uav.scenario import _GROUPS

    for group in _GROUPS.values():
        for f in dataclasses.fields(group):
            if "int" in str(f.type):
                assert f.metadata["le"] is not None, f.name
    docs = {key: doc for key, _, doc in parameter_docs()}
    assert docs["field.n_sensors"].endswith("[>= 1, <= 200,000]")
    assert docs["mission.max_uavs"].endswith("[>= 1, <= 10,000]")
    assert "at most 10,000,000 slots" in docs["mission.mission_time_s"]


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"n_sensors": 10**18}, "field.n_sensors: must be <= 200,000, got 1000000000000000000"),
        ({"width_m": 10**400}, "field.width_m: must be finite, got an integer of 401 digits"),
        ({"packets_per_ch": 10**5000}, "got an integer of about 5001 digits"),
        ({"seed": 2**64}, "seed: expected a non-negative integer up to 2**63 - 1"),
        ({"slot_s": 1e-6}, "makes 2.4e+08 time slots; at most 10,000,000"),
        ({"hover_radius_m": 1e300}, "uav.hover_radius_m: must be <= 100,000"),
        ({"tip_speed_mps": 1e300}, "rotor.tip_speed_mps: must be <= 10,000"),
    ],
)
def test_absurd_sizes_are_refused_before_anything_is_allocated(
    changes: dict[str, object], message: str
) -> None:
    with pytest.raises(ScenarioError) as err:
        Scenario().replace(**changes)
    assert message in str(err.value) and len(str(err.value)) < 200


def test_hostile_scenario_files(tmp_path: Path) -> None:
    cases = {
        "nested.toml": "a = " + "[" * 5000 + "]" * 5000,
        "digits.toml": "seed = 1\n[field]\nn_sensors = " + "9" * 5000,
        "binary.toml": "\udcff",
        "empty.toml": "",
    }
    expected = {
        "nested.toml": "nested.toml: malformed TOML: nested too deeply",
        "digits.toml": "digits.toml:3: malformed TOML: an integer of more than 4300 digits",
        "binary.toml": "binary.toml:1: not a UTF-8 text file",
        "empty.toml": "empty.toml: empty file",
    }
    for name, text in cases.items():
        path = tmp_path / name
        path.write_bytes(text.encode("utf-8", "surrogateescape"))
        with pytest.raises(ScenarioError) as err:
            Scenario.from_toml(path)
        assert expected[name] in str(err.value)


def test_several_docks_round_trip_and_keep_their_order() -> None:
    s = Scenario().with_overrides(["field.docks=[[1000, 1000], [4000, 4000.5]]"])
    assert s.field.dock_positions == ((1000.0, 1000.0), (4000.0, 4000.5))
    assert s.field.n_docks == 2
    assert Scenario.from_toml_text(s.to_toml()) == s
    # one dock: the documents' scenario record does not change
    assert "docks" not in Scenario().to_dict()["field"]


def test_a_dock_grid_puts_a_dock_at_every_cell_centre_inside_the_area() -> None:
    s = Scenario().replace(width_m=5000, height_m=3000, dock_grid_m=2000)
    docks = s.field.dock_positions
    assert len(docks) == 3 * 2
    assert all(0 <= x <= 5000 and 0 <= y <= 3000 for x, y in docks)
    assert docks[0] == (1000.0, 1000.0)
    assert len(set(docks)) == len(docks)


@pytest.mark.parametrize(
    ("override", "words"),
    [
        ("field.docks=[[1, 2, 3]]", "field.docks[0]: expected [x, y]"),
        ("field.docks=5", "expected a list of [x, y] pairs"),
        ("field.docks=[[9000, 1]]", "dock 0 (9000, 1) lies outside"),
        ("field.docks=[[1, true]]", "field.docks[0]"),
        ("field.docks=[[1, nan]]", "two finite numbers"),
        ("field.dock_grid_m=1", "at most 10,000"),
    ],
)
def test_bad_docks_are_refused_in_one_line(override: str, words: str) -> None:
    with pytest.raises(ScenarioError, match=re.escape(words)):
        Scenario().with_overrides([override])


def test_docks_given_two_ways_are_refused() -> None:
    with pytest.raises(ScenarioError, match="one way"):
        Scenario().with_overrides(["dock_x_m=10", "dock_grid_m=2500"])


def test_a_one_dock_step_refuses_a_field_with_several() -> None:
    s = Scenario().with_overrides(["dock_grid_m=2500"])
    with pytest.raises(ScenarioError, match="one dock only; the scenario has 4"):
        _ = s.field.dock
