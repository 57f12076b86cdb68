"""Shared helpers of the benchmark scripts: machine facts, incremental CSV, markdown tables.

Every benchmark writes its rows as soon as each finishes (an interrupted run keeps what
it measured) and a README beside them with the command that produced them.
"""

from __future__ import annotations

import csv
import datetime
import os
import platform
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def machine_info() -> dict[str, str]:
    import highspy
    import numpy
    import pyomo

    try:
        load = " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        load = "?"
    try:
        import ortools

        ortools_version = ortools.__version__
    except Exception:
        ortools_version = "?"
    from milp_uav.solve import _new_highs

    h = _new_highs(highspy)
    return {
        "date": datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC"),
        "python": platform.python_version(),
        "cpus": str(os.cpu_count()),
        "load_at_start": load,
        "highs": f"{h.versionMajor()}.{h.versionMinor()}.{h.versionPatch()}",
        "pyomo": pyomo.version.version,
        "ortools": ortools_version,
        "numpy": numpy.__version__,
        "machine": platform.machine(),
    }


class CsvLog:
    """Append rows to a CSV file, writing the header once; rows already there can be skipped."""

    def __init__(self, path: Path, fields: Sequence[str], *, resume: bool = False) -> None:
        self.path = path
        self.fields = list(fields)
        self.done: list[dict[str, str]] = []
        if resume and path.exists():
            with path.open() as handle:
                self.done = list(csv.DictReader(handle))
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            with path.open("w", newline="") as handle:
                csv.DictWriter(handle, self.fields).writeheader()

    def has(self, **key: Any) -> bool:
        # compare as written: 100.0 is stored as "100"
        return any(all(row.get(k) == _fmt(v) for k, v in key.items()) for row in self.done)

    def write(self, row: dict[str, Any]) -> None:
        with self.path.open("a", newline="") as handle:
            csv.DictWriter(handle, self.fields).writerow({k: _fmt(row.get(k)) for k in self.fields})
            handle.flush()
        self.done.append({k: _fmt(row.get(k)) for k in self.fields})


def _fmt(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.10g}"
    return str(value)


def markdown_table(rows: Iterable[dict[str, Any]], columns: Sequence[str]) -> str:
    rows = list(rows)
    out = ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
    for row in rows:
        out.append("| " + " | ".join(_fmt(row.get(c)) for c in columns) + " |")
    return "\n".join(out)


def peak_memory_mb() -> float:
    """Peak resident memory of this process so far, in MB (Linux reports kB)."""
    import resource

    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)


def read_rows(path: Path) -> list[dict[str, str]]:
    """The rows of a result CSV, or none when the benchmark has not been run."""
    return list(csv.DictReader(path.open())) if path.exists() else []


def read_meta(path: Path) -> dict[str, object]:
    """A benchmark's ``*_run.json`` (command, machine, total time), or nothing."""
    import json

    return json.loads(path.read_text()) if path.exists() else {}


def command_line() -> str:
    return "python " + " ".join([str(Path(sys.argv[0]).as_posix()), *sys.argv[1:]])
