"""The P2 model in p-median mode against the Osman-Christofides published optima."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest

from milp_uav.clustering.exact import ExactClusteringOptions, solve_assignment
from milp_uav.errors import InstanceError
from milp_uav.problems.pmedcap import read_pmedcap


@pytest.mark.data
def test_every_file_reads_as_its_published_size(data_dir: Path) -> None:
    with (data_dir / "pmedcap_optimal.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert len(rows) == 20
    for row in rows:
        f = read_pmedcap(data_dir / "pmedcap" / f"{row['instance']}.txt")
        assert f.instance.n_points == int(row["n"])
        assert f.instance.n_medians == int(row["p"])
        assert f.instance.capacity == float(row["capacity"])
        assert f.optimal_value == int(row["optimal_value"])


@pytest.mark.data
@pytest.mark.solver
def test_first_instance_solves_to_its_published_optimum(data_dir: Path) -> None:
    f = read_pmedcap(data_dir / "pmedcap" / "pmedcap01.txt")
    result = solve_assignment(f.instance, ExactClusteringOptions(linking="strong", time_limit_s=60))
    assert result.info.proven_optimal
    assert result.info.objective == pytest.approx(713)
    loads = {}
    for i, j in enumerate(result.assignment):
        loads[j] = loads.get(j, 0) + f.instance.demands[i]
    assert len(loads) == 5 and max(loads.values()) <= 120


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("1 713\n3 1 120\n1 0 0 5\n2 1 1 5\n", "header announces 3 nodes, the file has 2"),
        ("1 713\n2 1 120\n1 0 0 5\n2 1 x 5\n", ":4: not a number"),
        ("1 713\n2 1\n1 0 0 5\n2 1 1 5\n", ":2: expected 3 integers"),
        ("1 713\n2 1 120\n1 0 0\n2 1 1 5\n", ":3: expected 'id x y demand'"),
        ("1\n", "too short"),
    ],
)
def test_malformed_files_name_the_line(text: str, message: str, tmp_path: Path) -> None:
    path = tmp_path / "bad.txt"
    path.write_text(text)
    with pytest.raises(InstanceError, match=message):
        read_pmedcap(path)
