"""The API reference documents every public name and builds with Sphinx, warnings as errors."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

import milp_uav

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_the_reference_lists_every_public_name() -> None:
    listed = re.findall(r"^\.\. auto\w+:: milp_uav\.(\w+)$", (DOCS / "api.rst").read_text(), re.M)
    assert sorted(listed) == sorted(set(milp_uav.__all__) - {"__version__"})


def test_the_reference_builds_without_a_warning(tmp_path: Path) -> None:
    """About 5 s; skipped without the dev extra (Sphinx)."""
    pytest.importorskip("sphinx")
    # in a process of its own, as a user runs it: nothing Sphinx changes leaks into the tests
    proc = subprocess.run(
        [sys.executable, str(DOCS / "build.py"), str(tmp_path)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert proc.stderr == ""
    page = (tmp_path / "api.html").read_text(encoding="utf-8")
    for name in ("plan", "cluster", "route", "check_solution", "load_scenario"):
        assert f'id="milp_uav.{name}"' in page, name
    assert "Parameters" in page and "Returns" in page  # napoleon read the numpydoc sections
