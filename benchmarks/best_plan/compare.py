"""Join best-plan runs of several versions (CSVs of ``run.py --configs best``) on field and
deadline: one CSV row per plan with each version's CHs, UAVs, energy, proof, time and
peak memory, and the energy change of each version against the first; printed as markdown.

    python benchmarks/best_plan/compare.py before=before.csv after=after.csv --out joined.csv
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import markdown_table, read_rows  # noqa: E402

KEPT = ("chs", "unserved_sensors", "uavs", "energy_kj", "proven", "time_s", "peak_mb", "valid")


def joined(versions: list[tuple[str, Path]]) -> list[dict[str, str]]:
    """One row per (field, deadline) that every version planned with the 'best' config."""
    tables = []
    for name, path in versions:
        rows = [r for r in read_rows(path) if r["config"] == "best"]
        if not rows:
            raise SystemExit(f"{path}: no 'best' rows (run.py --configs best --out {path})")
        tables.append((name, {(r["field"], r["deadline_s"]): r for r in rows}))
    first_name, first = tables[0]
    out = []
    for key in first:
        if not all(key in table for _, table in tables):
            continue
        row = {"field": key[0], "deadline_s": key[1]}
        for name, table in tables:
            row.update({f"{name}_{k}": table[key][k] for k in KEPT})
        base = float(first[key]["energy_kj"])
        for name, table in tables[1:]:
            change = 100 * (float(table[key]["energy_kj"]) / base - 1)
            row[f"{name}_energy_vs_{first_name}_pct"] = f"{change:+.2f}"
        out.append(row)
    return out


def summary(rows: list[dict[str, str]], names: list[str]) -> list[dict[str, str]]:
    """The markdown view: per version 'CHs, UAVs, kJ, s', and the energy changes."""
    out = []
    for row in rows:
        line = {"field": row["field"], "deadline_s": row["deadline_s"]}
        for name in names:
            line[f"{name}: CHs, UAVs, kJ, s"] = ", ".join(
                row[f"{name}_{k}"] for k in ("chs", "uavs", "energy_kj", "time_s")
            )
        for name in names[1:]:
            line[f"energy {name}"] = row[f"{name}_energy_vs_{names[0]}_pct"] + " %"
        out.append(line)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("versions", nargs="+", metavar="NAME=CSV", help="versions, first = base")
    parser.add_argument("--out", type=Path, help="write the joined rows here (CSV)")
    args = parser.parse_args()
    versions = []
    for spec in args.versions:
        name, sep, path = spec.partition("=")
        if not sep or not name or not path:
            parser.error(f"{spec!r}: give NAME=CSV")
        versions.append((name, Path(path)))
    if len(versions) < 2:
        parser.error("give at least two versions")
    rows = joined(versions)
    if args.out is not None and rows:
        with args.out.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            writer.writerows(rows)
    names = [name for name, _ in versions]
    table = summary(rows, names)
    if table:
        print(markdown_table(table, list(table[0])))


if __name__ == "__main__":
    main()
