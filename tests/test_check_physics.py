"""The checker's own physics against a table computed with bc, and against the package's."""

from __future__ import annotations

import ast
import math
import shutil
import subprocess
import sys
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from milp_uav import check_physics as mine
from milp_uav import physics as theirs
from milp_uav.check import route_timing
from milp_uav.scenario import Scenario
from milp_uav.solution import SolutionDocument

TABLE_SCRIPT = Path(__file__).with_name("check_physics_table.bc")
SC = Scenario()  # Table I, the rotor constants of Zeng et al. (2019), H = 100 m
H = SC.uav.altitude_m
ABOVE = H  # slant distance right above a CH
OFF_150 = math.hypot(150.0, H)  # slant distance 150 m off a CH ("Range")

# name -> value, printed by `BC_LINE_LENGTH=0 bc -l tests/check_physics_table.bc`
TABLE = {
    "power_30": 356.2886509197504183,
    "power_10": 126.0336867737211483,
    "power_0": 168.49,
    "free_space_loss_above": 78.46237209932830005,
    "elevation_150": 33.69006752597978691,
    "los_90": 0.9999750745379030202,
    "los_150": 0.8306170289891096047,
    "path_loss_above": 79.46284568310814267,
    "path_loss_150": 87.79948215832396135,
    "rate_above": 98136343.25906769272,
    "rate_150": 70535609.49985102685,
    "collection_volume_above": 4.2,
    "collection_volume_150": 5.9,
    "collection_per_packet_above": 5000.0,
    "route_energy": 13579.77144089825184,
}

PER_PACKET = SC.replace(collection_time_model="per-packet")

# name -> (the checker's value, the package's value)
CASES: dict[str, tuple[Callable[[], float], Callable[[], float]]] = {
    "power_30": (
        lambda: mine.propulsion_power_w(30.0, SC.rotor),
        lambda: float(theirs.propulsion_power_w(30.0, SC.rotor)),
    ),
    "power_10": (
        lambda: mine.propulsion_power_w(10.0, SC.rotor),
        lambda: float(theirs.propulsion_power_w(10.0, SC.rotor)),
    ),
    "power_0": (
        lambda: mine.hover_power_w(SC.rotor),
        lambda: theirs.hover_power_w(SC.rotor),
    ),
    "free_space_loss_above": (
        lambda: mine.free_space_loss_db(ABOVE, SC.radio),
        lambda: float(theirs.radio.free_space_path_loss_db(ABOVE, SC.radio)),
    ),
    "elevation_150": (
        lambda: mine.elevation_deg(H, OFF_150),
        lambda: float(theirs.elevation_angle_deg(H, OFF_150)),
    ),
    "los_90": (
        lambda: mine.los_probability(90.0, SC.radio.los_a, SC.radio.los_b),
        lambda: float(theirs.los_probability(90.0, SC.radio.los_a, SC.radio.los_b)),
    ),
    "los_150": (
        lambda: mine.los_probability(
            mine.elevation_deg(H, OFF_150), SC.radio.los_a, SC.radio.los_b
        ),
        lambda: float(
            theirs.los_probability(
                theirs.elevation_angle_deg(H, OFF_150), SC.radio.los_a, SC.radio.los_b
            )
        ),
    ),
    "path_loss_above": (
        lambda: mine.path_loss_db(0.0, H, SC.radio),
        lambda: float(theirs.path_loss_db(ABOVE, H, SC.radio)),
    ),
    "path_loss_150": (
        lambda: mine.path_loss_db(150.0, H, SC.radio),
        lambda: float(theirs.path_loss_db(OFF_150, H, SC.radio)),
    ),
    "rate_above": (
        lambda: mine.rate_bps(0.0, H, SC.radio),
        lambda: float(theirs.rate_bps(ABOVE, H, SC.radio)),
    ),
    "rate_150": (
        lambda: mine.rate_bps(150.0, H, SC.radio),
        lambda: float(theirs.rate_bps(OFF_150, H, SC.radio)),
    ),
    "collection_volume_above": (
        lambda: mine.collection_time_s(0.0, SC),
        lambda: float(theirs.collection_time_s(0.0, SC)),
    ),
    "collection_volume_150": (
        lambda: mine.collection_time_s(150.0, SC),
        lambda: float(theirs.collection_time_s(150.0, SC)),
    ),
    "collection_per_packet_above": (
        lambda: mine.collection_time_s(0.0, PER_PACKET),
        lambda: float(theirs.collection_time_s(0.0, PER_PACKET)),
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_both_implementations_match_the_bc_table(name: str) -> None:
    """Each quantity, computed by the checker and by the package, equals bc's value."""
    checker, package = CASES[name]
    assert checker() == pytest.approx(TABLE[name], rel=1e-12)
    assert package() == pytest.approx(TABLE[name], rel=1e-12)


def test_the_paper_notes_figures() -> None:
    """The rounded figures of paper-notes.md: 356.29 W, 168.49 W, 98.1 Mbit/s, 4.2 s, 5,000 s."""
    assert round(mine.propulsion_power_w(30.0, SC.rotor), 2) == 356.29
    assert round(mine.hover_power_w(SC.rotor), 2) == 168.49
    assert round(mine.rate_bps(0.0, H, SC.radio) / 1e6, 1) == 98.1
    assert mine.collection_time_s(0.0, SC) == pytest.approx(4.2)
    assert mine.collection_time_s(0.0, PER_PACKET) == pytest.approx(5000.0)


def test_route_energy_matches_the_bc_table(tiny_document: SolutionDocument) -> None:
    """The tiny document's first route (300 m east, 300 m north, back) by bc and by the checker."""
    assert route_timing(tiny_document, 0).energy_j == pytest.approx(
        TABLE["route_energy"], rel=1e-12
    )
    package = theirs.mission_energy_j([10.0, 10.0 * math.sqrt(2), 10.0], [4.2, 4.2], 30.0, SC.rotor)
    assert package == pytest.approx(TABLE["route_energy"], rel=1e-12)


def test_the_table_is_what_bc_prints() -> None:
    """Re-run the bc script: the table above is its output (bc is optional)."""
    bc = shutil.which("bc")
    if bc is None:
        pytest.skip("bc is not installed")
    proc = subprocess.run(
        [bc, "-l", str(TABLE_SCRIPT)],
        capture_output=True,
        text=True,
        timeout=60,
        stdin=subprocess.DEVNULL,
        env={"BC_LINE_LENGTH": "0", "PATH": "/usr/bin:/bin"},
        check=True,
    )
    printed = dict(line.split() for line in proc.stdout.splitlines() if line.strip())
    assert set(printed) == set(TABLE)
    for name, value in TABLE.items():
        assert float(printed[name]) == pytest.approx(value, rel=1e-15), name


positive = st.floats(min_value=1e-3, max_value=1e4, allow_nan=False)


@st.composite
def scenarios(draw: st.DrawFn) -> Scenario:
    speed = draw(st.floats(0.5, 120.0))
    return SC.replace(
        altitude_m=draw(st.floats(5.0, 3000.0)),
        speed_mps=speed,
        max_speed_mps=speed * 2,
        carrier_frequency_hz=draw(st.floats(1e8, 1e11)),
        los_a=draw(st.floats(0.1, 30.0)),
        los_b=draw(st.floats(0.01, 2.0)),
        excess_loss_los_db=draw(st.floats(0.0, 10.0)),
        excess_loss_nlos_db=draw(st.floats(0.0, 60.0)),
        ch_power_dbm=draw(st.floats(-30.0, 40.0)),
        noise_power_dbm=draw(st.floats(-150.0, -60.0)),
        bandwidth_hz=draw(st.floats(1e4, 1e9)),
        packets_per_ch=draw(st.integers(1, 10**6)),
        packet_size_kbyte=draw(st.floats(0.01, 100.0)),
        slot_s=draw(st.floats(1e-3, 10.0)),
        collection_time_model=draw(st.sampled_from(["volume", "per-packet"])),
        blade_profile_power_w=draw(st.floats(0.0, 500.0)),
        induced_power_w=draw(st.floats(0.0, 500.0)),
        tip_speed_mps=draw(st.floats(50.0, 300.0)),
        mean_induced_velocity_mps=draw(st.floats(0.5, 20.0)),
        fuselage_drag_ratio=draw(st.floats(0.0, 2.0)),
        rotor_solidity=draw(st.floats(0.01, 0.2)),
        rotor_disc_area_m2=draw(st.floats(0.01, 5.0)),
    )


@settings(max_examples=300, deadline=None)
@given(sc=scenarios(), offset=st.floats(0.0, 20_000.0), speed=st.floats(0.0, 150.0))
def test_the_two_implementations_agree_on_random_inputs(
    sc: Scenario, offset: float, speed: float
) -> None:
    """Power, path loss, rate and collection time agree on random scenarios and offsets."""
    h = sc.uav.altitude_m
    slant = math.hypot(offset, h)
    assert mine.propulsion_power_w(speed, sc.rotor) == pytest.approx(
        float(theirs.propulsion_power_w(speed, sc.rotor)), rel=1e-9
    )
    assert mine.hover_power_w(sc.rotor) == pytest.approx(theirs.hover_power_w(sc.rotor), rel=1e-12)
    assert mine.path_loss_db(offset, h, sc.radio) == pytest.approx(
        float(theirs.path_loss_db(slant, h, sc.radio)), rel=1e-12
    )
    rate = mine.rate_bps(offset, h, sc.radio)
    assert rate == pytest.approx(float(theirs.rate_bps(slant, h, sc.radio)), rel=1e-9)
    # a slot count is a ceiling: only where the amount is not a whole number to round-off
    data = sc.data
    if rate * data.slot_s == 0.0:  # no link: the upload never ends, in both
        assert mine.collection_time_s(offset, sc) == math.inf
        assert float(theirs.collection_time_s(offset, sc)) == math.inf
        return
    amount = (
        data.packet_bits / (rate * data.slot_s)
        if data.collection_time_model == "per-packet"
        else data.ch_bits / (rate * data.slot_s)
    )
    if abs(amount - round(amount)) > 1e-6 * max(1.0, amount):
        assert mine.collection_time_s(offset, sc) == pytest.approx(
            float(theirs.collection_time_s(offset, sc)), rel=1e-12
        )


FORBIDDEN = ("milp_uav.physics", "milp_uav.problems", "milp_uav.routing", "milp_uav.models")
FORBIDDEN_MODULES = ("milp_uav.solve",)


def _imported_modules(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
            names.update(f"{node.module}.{a.name}" for a in node.names)
    return names


def _forbidden(name: str) -> bool:
    return name in FORBIDDEN_MODULES or any(
        name == f or name.startswith(f + ".") for f in FORBIDDEN
    )


@pytest.mark.parametrize("module", ["check.py", "check_physics.py"])
def test_the_checker_imports_nothing_of_the_solvers(module: str) -> None:
    """Neither the checker nor its physics imports physics, problems, routing, models or solve."""
    import milp_uav

    path = Path(milp_uav.__file__).with_name(module)
    bad = sorted(n for n in _imported_modules(path) if _forbidden(n))
    assert bad == []


BLOCKER = """
import importlib.abc, sys
FORBIDDEN = {forbidden!r}
class Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if any(name == f or name.startswith(f + ".") for f in FORBIDDEN):
            raise ImportError("the checker must not import " + name)
        return None
sys.meta_path.insert(0, Block())
from milp_uav.check import check_solution
from milp_uav.solution import SolutionDocument
doc = SolutionDocument.read(sys.argv[1])
rebuilt = SolutionDocument.build(doc.scenario, doc.sensors, doc.cluster_heads, doc.routes)
print(len(check_solution(doc)), len(check_solution(rebuilt)))
"""


def test_the_checker_runs_with_the_solvers_unimportable(
    tiny_document: SolutionDocument, tmp_path: Path
) -> None:
    """In an interpreter where physics, problems, routing, models and solve cannot be
    imported, the checker still reads and checks a document (no import, not even a late one)."""
    path = tiny_document.write(tmp_path / "tiny.json")
    code = BLOCKER.format(forbidden=FORBIDDEN + FORBIDDEN_MODULES)
    proc = subprocess.run(
        [sys.executable, "-c", code, str(path)], capture_output=True, text=True, timeout=120
    )
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.split() == ["0", "0"]


def test_hover_power_is_propulsion_at_zero_speed() -> None:
    """Eq. 14 follows from eq. 13 at v = 0: zeta_B + zeta_I, for any rotor."""
    rotor = replace(SC.rotor, blade_profile_power_w=12.5, induced_power_w=7.25)
    assert mine.hover_power_w(rotor) == pytest.approx(19.75, rel=1e-15)
