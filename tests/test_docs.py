"""The API reference documents every public name and builds with Sphinx, warnings as errors."""

from __future__ import annotations

import re
import runpy
from pathlib import Path

import pytest

import milp_uav

DOCS = Path(__file__).resolve().parent.parent / "docs"


def test_the_reference_lists_every_public_name() -> None:
    listed = re.findall(r"^\.\. auto\w+:: milp_uav\.(\w+)$", (DOCS / "api.rst").read_text(), re.M)
    assert sorted(listed) == sorted(set(milp_uav.__all__) - {"__version__"})


# Sphinx's own napoleon calls a Sphinx API it deprecates: not a warning of the build
@pytest.mark.filterwarnings("ignore:The mapping interface for autodoc options")
def test_the_reference_builds_without_a_warning(tmp_path: Path) -> None:
    """About 5 s; skipped without the dev extra (Sphinx)."""
    pytest.importorskip("sphinx")
    build = runpy.run_path(str(DOCS / "build.py"))["build"]
    assert build(tmp_path) == 0
    page = (tmp_path / "api.html").read_text(encoding="utf-8")
    for name in ("plan", "cluster", "route", "check_solution", "load_scenario"):
        assert f'id="milp_uav.{name}"' in page, name
    assert "Parameters" in page and "Returns" in page  # napoleon read the numpydoc sections
