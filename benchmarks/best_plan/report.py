"""The tables of benchmarks/best_plan/README.md from results.csv (printed as markdown).

python benchmarks/best_plan/report.py
"""

from __future__ import annotations

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import markdown_table, read_rows  # noqa: E402
from run import FIELDS  # noqa: E402

COLUMNS = [f for f in FIELDS if f != "error"]  # every plan ran without one


def main() -> None:
    rows = read_rows(HERE / "results.csv")
    print(markdown_table(rows, COLUMNS))
    print()
    # the best plan against the paper's pipeline on each (field, deadline)
    by_key: dict[tuple[str, str], dict[str, dict[str, str]]] = {}
    for row in rows:
        by_key.setdefault((row["field"], row["deadline_s"]), {})[row["config"]] = row
    out = []
    for (field, deadline), configs in by_key.items():
        paper, best = configs.get("paper"), configs.get("best")
        if not paper or not best or best.get("error") or paper.get("error"):
            continue
        saved = 1 - float(best["energy_kj"]) / float(paper["energy_kj"])
        out.append(
            {
                "field": field,
                "deadline_s": deadline,
                "paper: unserved, UAVs, kJ": f"{paper['unserved_sensors']}, {paper['uavs']}, "
                f"{paper['energy_kj']}",
                "best: unserved, UAVs, kJ": f"{best['unserved_sensors']}, {best['uavs']}, "
                f"{best['energy_kj']}",
                "energy saved": f"{100 * saved:.1f} %",
                "best time s": best["time_s"],
                "best peak MB": best["peak_mb"],
            }
        )
    if out:
        print(markdown_table(out, list(out[0])))


if __name__ == "__main__":
    main()
