"""The project's own instances in instances/ are what the package generates today."""

from __future__ import annotations

from pathlib import Path

import pytest

from milp_uav.cli import main

INSTANCES = Path(__file__).resolve().parent.parent / "instances"


@pytest.mark.parametrize(
    ("name", "args"),
    [("paper-default-12chs.json", ["--chs", "12"]), ("paper-default-routing.json", [])],
)
def test_committed_routing_instances_regenerate_byte_for_byte(
    name: str, args: list[str], tmp_path: Path
) -> None:
    committed = INSTANCES / name
    if not committed.exists():
        pytest.skip(f"{committed} is not in this checkout (an installed package has no instances/)")
    out = tmp_path / name
    assert main(["instance", *args, "--out", str(out)]) == 0
    assert out.read_bytes() == committed.read_bytes(), (
        f"{name} drifted: regenerate it with 'milp-uav instance {' '.join(args)} --out "
        f"instances/{name}'"
    )
