"""The tutorial as a notebook: paired with tutorial.py (jupytext), and it runs in a kernel.

Executed with nbclient on a kernel of this interpreter, it prints what the script prints
(checked as ``test_tutorial.py`` checks the script) and shows the map inline. Skipped
without the notebook extra (``pip install -e ".[notebook]"``).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from noise import NOISE
from tutorial_output import STORED, differences

TUTORIAL = Path(__file__).resolve().parent.parent / "tutorial"


def test_the_notebook_is_the_script() -> None:
    """Same cells in both files: ``jupytext --sync tutorial/tutorial.py`` after an edit."""
    jupytext = pytest.importorskip("jupytext")
    nbformat = pytest.importorskip("nbformat")
    script = jupytext.read(TUTORIAL / "tutorial.py")
    notebook = nbformat.read(TUTORIAL / "tutorial.ipynb", as_version=4)
    assert [(c.cell_type, c.source) for c in notebook.cells] == [
        (c.cell_type, c.source) for c in script.cells
    ]
    assert notebook.metadata["jupytext"]["formats"] == "ipynb,py:percent"
    assert all(not c.get("outputs") for c in notebook.cells)  # stored without outputs


@pytest.mark.solver
def test_the_notebook_runs_prints_the_tour_and_shows_the_map() -> None:
    """About 15 s: a kernel of this interpreter runs every cell."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    notebook = nbformat.read(TUTORIAL / "tutorial.ipynb", as_version=4)
    nbclient.NotebookClient(notebook, timeout=300, kernel_name="python3").execute()
    outputs = [o for c in notebook.cells if c.cell_type == "code" for o in c.outputs]
    printed = "".join(o.text for o in outputs if o.output_type == "stream" and o.name == "stdout")
    assert [o for o in outputs if o.output_type == "stream" and o.name == "stderr"] == []
    assert [line for line in printed.splitlines() if NOISE.search(line)] == []
    assert differences(printed, STORED.read_text()) == []
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) == 1  # the map, inline
