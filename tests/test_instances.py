"""The project's own instances in instances/ are what the package generates today."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from milp_uav.cli import main

INSTANCES = Path(__file__).resolve().parent.parent / "instances"


def _differences(a: Any, b: Any, where: str = "") -> list[str]:
    """Where two JSON values differ; numbers agree to 1e-6, relative or absolute.

    The CH positions come from a cone solver (Algorithm 1's move towards the dock, solved
    by Clarabel to about 1e-8), so their last digits change with its release (5e-11
    relative between Clarabel 0.7 and 0.11, close to the 1e-9 once asked here); 1e-6 (a
    few millimetres on the field) is far beyond that noise and below any change of model.
    """
    if isinstance(a, dict) and isinstance(b, dict):
        if a.keys() != b.keys():
            return [f"{where}: keys {sorted(a)} != {sorted(b)}"]
        return [d for k in a for d in _differences(a[k], b[k], f"{where}.{k}")]
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            return [f"{where}: length {len(a)} != {len(b)}"]
        return [
            d
            for i, (x, y) in enumerate(zip(a, b, strict=True))
            for d in _differences(x, y, f"{where}[{i}]")
        ]
    if isinstance(a, int | float) and isinstance(b, int | float) and not isinstance(a, bool):
        return [] if math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-6) else [f"{where}: {a} != {b}"]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


@pytest.mark.parametrize(
    ("name", "args"),
    [("paper-default-12chs.json", ["--chs", "12"]), ("paper-default-routing.json", [])],
)
def test_committed_routing_instances_regenerate(name: str, args: list[str], tmp_path: Path) -> None:
    committed = INSTANCES / name
    if not committed.exists():
        pytest.skip(f"{committed} is not in this checkout (an installed package has no instances/)")
    out = tmp_path / name
    assert main(["instance", *args, "--out", str(out)]) == 0
    differences = _differences(json.loads(out.read_text()), json.loads(committed.read_text()))
    assert not differences, (
        f"{name} drifted ({differences[:3]}): regenerate it with "
        f"'milp-uav instance {' '.join(args)} --out instances/{name}'"
    )


def test_the_comparison_sees_a_changed_number() -> None:
    assert _differences({"a": [1.0, 2500.0]}, {"a": [1.0, 2500.0 + 1e-5]}) == []
    assert _differences({"a": [1.0, 2500.0]}, {"a": [1.0, 2500.01]}) == [".a[1]: 2500.0 != 2500.01"]
    assert _differences({"a": [0.0]}, {"a": [1e-5]}) == [".a[0]: 0.0 != 1e-05"]
