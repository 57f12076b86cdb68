"""Whether two solution documents hold the same plan, ignoring what measures run time.

    python benchmarks/best_plan/same_plan.py A.json B.json

Compares every field of the two documents except run times and the time limits derived
from them (keys ``runtime_s``, ``time_limit_s``, ``seconds``, ``elapsed_s`` and any
``*_s`` key inside ``solver``, where only timings end so); prints ``same plan`` and exits
0, or prints the first paths that differ and exits 1.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

TIMING_KEYS = {"runtime_s", "time_limit_s", "seconds", "elapsed_s"}


def _strip(value: Any, in_solver: bool = False) -> Any:
    if isinstance(value, dict):
        return {
            k: _strip(v, in_solver or k == "solver")
            for k, v in value.items()
            if k not in TIMING_KEYS and not (in_solver and k.endswith("_s"))
        }
    if isinstance(value, list):
        return [_strip(v, in_solver) for v in value]
    return value


def differences(a: Any, b: Any, path: str = "") -> list[str]:
    """Paths where ``a`` and ``b`` differ (the first few levels down)."""
    if isinstance(a, dict) and isinstance(b, dict):
        out = [f"{path}/{k}" for k in sorted(set(a) ^ set(b))]
        for k in sorted(set(a) & set(b)):
            out += differences(a[k], b[k], f"{path}/{k}")
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [
            d
            for k, (x, y) in enumerate(zip(a, b, strict=True))
            for d in differences(x, y, f"{path}[{k}]")
        ]
    return [] if a == b else [path or "/"]


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: same_plan.py A.json B.json", file=sys.stderr)
        return 2
    a, b = (_strip(json.loads(Path(p).read_text())) for p in argv)
    diff = differences(a, b)
    if not diff:
        print("same plan")
        return 0
    print(f"{len(diff)} differences, first: " + ", ".join(diff[:10]))
    return 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
