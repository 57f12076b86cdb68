"""Time and peak memory of `milp-uav cluster` at constant sensor density.

Each run is one `milp-uav cluster` process under GNU time (`/usr/bin/time -v`): CPU time
(user + system), wall time and maximum resident set size. On a shared machine the CPU
time is the figure to compare (the wall time includes waiting for the cores). The field
grows at 2,000 sensors per 25 km^2 (side = 5 km * sqrt(M / 2000)), one dock at the
centre, every other value the paper's default. Rows are appended to results.csv as each
run ends. ``--src DIR`` runs the package found in DIR instead of the installed one (to
measure another revision: ``git archive`` it there), ``--label`` names the revision.

    nice python benchmarks/clustering_scale/run.py --label after
"""

from __future__ import annotations

import argparse
import csv
import math
import os
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
FIELDS = [
    "label",
    "method",
    "sensors",
    "side_m",
    "chs",
    "cpu_s",
    "wall_s",
    "peak_rss_mb",
    "command",
]


def command(method: str, sensors: int) -> list[str]:
    side = 5000.0 * math.sqrt(sensors / 2000)
    return [
        "milp-uav",
        "cluster",
        "--method",
        method,
        "--set",
        f"field.n_sensors={sensors}",
        "--set",
        f"field.width_m={side:g}",
        "--set",
        f"field.height_m={side:g}",
    ]


def measure(method: str, sensors: int, src: str | None) -> dict[str, object]:
    env = dict(os.environ)
    if src:
        env["PYTHONPATH"] = src
    cmd = command(method, sensors)
    done = subprocess.run(
        ["/usr/bin/time", "-v", *cmd], env=env, capture_output=True, text=True, check=False
    )
    if done.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{done.stdout}\n{done.stderr}")
    wall = re.search(r"Elapsed \(wall clock\) time .*: (?:(\d+):)?(\d+):([\d.]+)", done.stderr)
    user = re.search(r"User time \(seconds\): ([\d.]+)", done.stderr)
    system = re.search(r"System time \(seconds\): ([\d.]+)", done.stderr)
    rss = re.search(r"Maximum resident set size \(kbytes\): (\d+)", done.stderr)
    chs = re.search(r": (\d+) CHs", done.stdout)
    assert wall and user and system and rss and chs, done.stdout + done.stderr
    hours, minutes, seconds = wall.groups()
    return {
        "method": method,
        "sensors": sensors,
        "side_m": round(5000.0 * math.sqrt(sensors / 2000)),
        "chs": int(chs.group(1)),
        "cpu_s": round(float(user.group(1)) + float(system.group(1)), 2),
        "wall_s": round(int(hours or 0) * 3600 + int(minutes) * 60 + float(seconds), 2),
        "peak_rss_mb": round(int(rss.group(1)) / 1024, 1),
        "command": " ".join(cmd),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--label", required=True, help="revision name written in the table")
    parser.add_argument("--src", help="run the package in this directory (PYTHONPATH)")
    parser.add_argument("--sensors", type=int, nargs="+", default=[2000, 8000, 32000])
    parser.add_argument("--methods", nargs="+", default=["algo1", "kmeans", "hca"])
    parser.add_argument("--out", type=Path, default=HERE / "results.csv")
    args = parser.parse_args()
    new = not args.out.exists()
    with args.out.open("a", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=FIELDS)
        if new:
            writer.writeheader()
        for sensors in args.sensors:
            for method in args.methods:
                row = {"label": args.label, **measure(method, sensors, args.src)}
                writer.writerow(row)
                handle.flush()
                print(row, file=sys.stderr)


if __name__ == "__main__":
    main()
