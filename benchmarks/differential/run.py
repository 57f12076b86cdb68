"""The differential benchmark: every router and clustering method on random cases, judged.

Cases are numbered 0, 1, 2, ...; case i has the kind ``SCHEDULE[i % 20]`` and the seed i
(:func:`milp_uav.testing.harness.case_list`: 1,000 cases hold 300 generic routing
instances, 200 non-metric ones, 150 Solomon subsets, 150 UAV scenarios and 200
clustering fields). Each case runs in a worker
process (``--jobs``); its report is appended to ``journal.jsonl`` as soon as it finishes,
so an interrupted run resumes where it stopped (same limits), and at the end the tally,
the cases and the failures are written atomically beside this script:

- ``tally.csv``: per kind and in all, instances, runs, declined, crashes, invalid,
  disagreements, seconds;
- ``cases.csv``: one row per case (kind, seed, size, description, oracle optimum,
  failures, seconds);
- ``failures.json``: every failure with its reproducer
  (``python -m milp_uav.testing --kind K --seed S --method M``);
- ``run.json``: the command, the limits, machine facts and the total time.

    python benchmarks/differential/run.py --instances 1000 --jobs 2

``--kind K`` runs cases of that kind only, with the seeds ``--first`` onwards (say
``--kind uav`` to weigh the pipeline, and its per-leg speeds, more than the schedule does).
"""

from __future__ import annotations

import argparse
import concurrent.futures
import csv
import io
import json
import os
import sys
import tempfile
import time
from dataclasses import asdict
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

from common import command_line, machine_info, read_meta  # noqa: E402

from milp_uav.testing.harness import (  # noqa: E402
    CaseReport,
    Failure,
    Limits,
    case_list,
    run_case,
    tally,
)
from milp_uav.testing.instances import KINDS  # noqa: E402

JOURNAL = "journal.jsonl"
TALLY_FIELDS = [
    "kind",
    "instances",
    "skipped",
    "runs",
    "declined",
    "crashes",
    "invalid",
    "disagreements",
    "overtime",
    "seconds",
    "slowest_run_s",
]
CASE_FIELDS = ["kind", "seed", "size", "failures", "seconds", "oracle", "description", "skipped"]


def _work(kind: str, seed: int, limits: dict[str, Any]) -> dict[str, Any]:
    return run_case(kind, seed, Limits(**limits)).to_dict()


def write_atomic(path: Path, text: str) -> None:
    """Write to a unique temporary file beside ``path``, then rename it over ``path``."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8", newline="") as handle:
            handle.write(text)
            handle.flush()
            os.fsync(handle.fileno())
        Path(tmp).replace(path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_journal(path: Path, limits: dict[str, Any]) -> dict[tuple[str, int], CaseReport]:
    """Reports already journalled with the same limits (a torn last line is ignored)."""
    done: dict[tuple[str, int], CaseReport] = {}
    if not path.exists():
        return done
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            continue
        if entry.get("limits") == limits:
            report = CaseReport.from_dict(entry["report"])
            done[(report.kind, report.seed)] = report
    return done


def _csv_text(rows: list[dict[str, Any]], fields: list[str]) -> str:
    out = io.StringIO()
    writer = csv.DictWriter(out, fields, extrasaction="ignore", lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return out.getvalue()


def _oracle_text(oracle: dict[str, Any]) -> str:
    if "skipped" in oracle:
        return "none: " + str(oracle["skipped"])
    if "served" in oracle:
        if not oracle["feasible"]:
            return "infeasible"
        return (
            f"{oracle['served']} served, {oracle['vehicles']} vehicles, cost {oracle['cost']:.6f}"
        )
    if "chs_anywhere" in oracle:
        return f"{oracle['chs_anywhere']} CHs anywhere, {oracle['chs_on_sensors']} on the sensors"
    return ""


def write_results(out: Path, reports: list[CaseReport], meta: dict[str, Any]) -> None:
    reports = sorted(reports, key=lambda r: r.seed)
    write_atomic(out / "tally.csv", _csv_text(tally(reports), TALLY_FIELDS))
    rows = [
        {
            "kind": r.kind,
            "seed": r.seed,
            "size": r.size,
            "failures": len(r.failures),
            "seconds": r.seconds,
            "oracle": _oracle_text(r.oracle),
            "description": r.description,
            "skipped": r.skipped,
        }
        for r in reports
    ]
    write_atomic(out / "cases.csv", _csv_text(rows, CASE_FIELDS))
    failures = [f.to_dict() for r in reports for f in r.failures]
    write_atomic(out / "failures.json", json.dumps(failures, indent=1) + "\n")
    write_atomic(out / "run.json", json.dumps(meta, indent=1) + "\n")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--instances", type=int, default=1000)
    parser.add_argument("--first", type=int, default=0, help="number of the first case")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--time-limit", type=float, default=Limits.time_limit_s)
    parser.add_argument("--out", type=Path, default=HERE)
    parser.add_argument("--fresh", action="store_true", help="ignore the journal of an earlier run")
    parser.add_argument(
        "--kind", choices=KINDS, help="cases of this kind only, seeds --first onwards"
    )
    args = parser.parse_args()
    if args.instances < 1 or args.jobs < 1:
        parser.error("--instances and --jobs must be at least 1")
    from tqdm import tqdm

    limits = asdict(Limits(time_limit_s=args.time_limit))
    args.out.mkdir(parents=True, exist_ok=True)
    journal = args.out / JOURNAL
    if args.fresh:
        journal.unlink(missing_ok=True)
    wanted = (
        case_list(args.instances, args.first)
        if args.kind is None
        else [(args.kind, seed) for seed in range(args.first, args.first + args.instances)]
    )
    done = read_journal(journal, limits)
    reports = [done[c] for c in wanted if c in done]
    todo = [c for c in wanted if c not in done]
    meta: dict[str, Any] = {"command": command_line(), "limits": limits, "machine": machine_info()}
    start = time.perf_counter()
    failed = sum(len(r.failures) for r in reports)
    broken = interrupted = False
    previous = read_meta(args.out / "run.json") if done else {}
    with (
        concurrent.futures.ProcessPoolExecutor(args.jobs) as pool,
        journal.open("a", encoding="utf-8") as log,
        tqdm(total=len(wanted), initial=len(reports), unit="case", dynamic_ncols=True) as bar,
    ):
        futures = {pool.submit(_work, kind, seed, limits): (kind, seed) for kind, seed in todo}
        try:
            for future in concurrent.futures.as_completed(futures):
                kind, seed = futures[future]
                try:
                    report = CaseReport.from_dict(future.result())
                except concurrent.futures.process.BrokenProcessPool:
                    broken = True  # a worker died: what is not journalled runs again on resume
                    break
                except Exception as err:  # the case could not be run or returned: a crash
                    report = CaseReport(kind, seed, "")
                    report.failures.append(
                        Failure(kind, seed, "worker", "crash", "exception", repr(err)[:600])
                    )
                log.write(json.dumps({"limits": limits, "report": report.to_dict()}) + "\n")
                log.flush()
                reports.append(report)
                failed += len(report.failures)
                bar.set_postfix(failures=failed)
                bar.update()
        except KeyboardInterrupt:
            interrupted = True  # the journal keeps every finished case: rerun to resume
        if broken or interrupted:
            pool.shutdown(wait=False, cancel_futures=True)
    meta["wall_seconds"] = round(
        float(previous.get("wall_seconds", 0.0)) + time.perf_counter() - start, 1
    )
    meta["case_seconds_total"] = round(sum(r.seconds for r in reports), 1)
    meta["cases"] = len(reports)
    write_results(args.out, reports, meta)
    rows = tally(reports)
    for row in rows:
        print(", ".join(f"{k}={row[k]}" for k in TALLY_FIELDS))
    if broken or interrupted:
        why = "interrupted" if interrupted else "a worker process died"
        print(f"{why}; run the same command again to finish the remaining cases")
        return 130 if interrupted else 3
    return 0 if rows[-1]["crashes"] + rows[-1]["invalid"] + rows[-1]["disagreements"] == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
