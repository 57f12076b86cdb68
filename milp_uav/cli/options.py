"""Option types and the option groups the sub-commands share.

Every default shown or used by a command is read from the library (an options class, or
the named default of the function the option feeds), so that it has one home; the one
exception is the router, whose default :mod:`milp_uav.routing` does not name. Choices of
methods come from the registries of :mod:`milp_uav.clustering` and :mod:`milp_uav.routing`.
"""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING, Any, NoReturn

from milp_uav.errors import InputError
from milp_uav.scenario import Scenario

if TYPE_CHECKING:
    from milp_uav.sensor_files import SensorFile

# Upper limits of options, so that a typo is refused before it allocates or runs for ages.
MAX_TIME_LIMIT_S = 1.0e7  # 115 days; OR-Tools refuses limits near 1e300
MAX_COUNT = 10_000  # --seeds, --scenarios, --chs, ...: instances or fields to generate
MAX_JOBS = 128  # one process each
MAX_THREADS = 1024


class UsageError(InputError):
    """A command-line option that argparse refused (unknown, missing, out of range)."""


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (no usage block) and exit status 2."""

    def error(self, message: str) -> NoReturn:
        raise UsageError(f"{message} (see '{self.prog} --help')")


# -- option types ----------------------------------------------------------------------------


def positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not (value > 0 and math.isfinite(value)):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text!r}")
    return value


def time_limit(text: str) -> float:
    value = positive_float(text)
    if value > MAX_TIME_LIMIT_S:
        raise argparse.ArgumentTypeError(
            f"must be at most {MAX_TIME_LIMIT_S:g} s (115 days), got {text!r}"
        )
    return value


def bounded_int(text: str, low: int, high: int) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text[:40]!r}") from None
    if not low <= value <= high:
        raise argparse.ArgumentTypeError(f"must be between {low} and {high:,}, got {text!r}")
    return value


def work_units(text: str) -> int:
    from milp_uav.work import MAX_WORK_UNITS

    return bounded_int(text, 1, MAX_WORK_UNITS)


def count(text: str) -> int:
    return bounded_int(text, 1, MAX_COUNT)


def jobs(text: str) -> int:
    return bounded_int(text, 1, MAX_JOBS)


def threads(text: str) -> int:
    return bounded_int(text, 1, MAX_THREADS)


def int_list(text: str) -> list[int]:
    items = [x for x in text.split(",") if x.strip()]
    if not items:
        raise argparse.ArgumentTypeError("expected at least one integer")
    try:
        return [count(x) for x in items]
    except argparse.ArgumentTypeError as err:
        raise argparse.ArgumentTypeError(f"in {text[:40]!r}: {err}") from None


def lonlat(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        lon, lat = (float(x) for x in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected LON,LAT in degrees, e.g. 2.35,48.85; got {text[:40]!r}"
        ) from None
    if not (math.isfinite(lon) and math.isfinite(lat)):
        raise argparse.ArgumentTypeError(f"must be finite, got {text[:40]!r}")
    return lon, lat


def time_limit_list(text: str) -> list[float]:
    items = [x for x in text.split(",") if x.strip()]
    if not items:
        raise argparse.ArgumentTypeError("expected at least one number")
    try:
        return [time_limit(x) for x in items]
    except argparse.ArgumentTypeError as err:
        raise argparse.ArgumentTypeError(f"in {text[:40]!r}: {err}") from None


# -- shared option groups --------------------------------------------------------------------


def add_scenario_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("scenario")
    g.add_argument(
        "--scenario",
        metavar="FILE",
        help="scenario TOML file (default: the embedded instances/paper-default.toml)",
    )
    g.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override one parameter, e.g. --set uav.battery_mah=2500 or --set deadline_s=100 "
        "(repeatable; see 'milp-uav scenario --keys')",
    )


def add_sensor_options(p: argparse.ArgumentParser) -> None:
    """``--sensors FILE`` (the user's own field) and how its per-sensor data are used."""
    from milp_uav.sensor_files import CH_DATA_RULES

    g = p.add_argument_group("your own field")
    g.add_argument(
        "--sensors",
        metavar="FILE",
        help="read the sensors from a file instead of generating them: CSV (.csv; columns "
        "x,y in m, optional packets and deadline_s) or GeoJSON (.geojson, .json; Point "
        "features in lon/lat); the file sets n_sensors, the area and the dock",
    )
    g.add_argument(
        "--dock-lonlat",
        type=lonlat,
        action="append",
        metavar="LON,LAT",
        help="the dock of a GeoJSON field, in degrees (default: the box's centre); repeat it "
        "for several docks; a negative longitude needs the = form: --dock-lonlat=-75.70,45.42",
    )
    g.add_argument(
        "--ch-data",
        choices=CH_DATA_RULES,
        default=None,
        help="a CH's data volume: the sum of its members' packets (members, the default "
        "when the file has a packets column) or data.packets_per_ch (scenario)",
    )
    g.add_argument(
        "--ch-deadline",
        choices=CH_DATA_RULES,
        default=None,
        help="a CH's deadline: the least of its members' deadline_s (members, the default "
        "when the file has them) or mission.deadline_s (scenario)",
    )


def load_field(args: argparse.Namespace, scenario: Scenario) -> SensorFile | None:
    """The field of ``--sensors`` (None without it); its scenario carries the file's field."""
    if args.sensors is None:
        for flag, value in (
            ("--dock-lonlat", args.dock_lonlat),
            ("--ch-data", args.ch_data),
            ("--ch-deadline", args.ch_deadline),
        ):
            if value is not None:
                raise InputError(f"{flag}: applies to a field read with --sensors FILE")
        return None
    from milp_uav.sensor_files import read_sensor_file

    return read_sensor_file(
        args.sensors,
        scenario,
        dock_lonlat=args.dock_lonlat,
        ch_data=args.ch_data or "members",
        ch_deadline=args.ch_deadline or "members",
    )


def load_scenario(args: argparse.Namespace) -> Scenario:
    """The scenario of ``--scenario`` (else the default) with the ``--set`` overrides."""
    scenario = Scenario.from_toml(args.scenario) if args.scenario else Scenario.default()
    return scenario.with_overrides(args.overrides) if args.overrides else scenario


def add_p2_model_options(p: argparse.ArgumentParser) -> None:
    from milp_uav.clustering.exact import ExactClusteringOptions
    from milp_uav.models import LINKING_VARIANTS

    g = p.add_argument_group("P2 model")
    g.add_argument(
        "--grid-step",
        type=positive_float,
        default=ExactClusteringOptions.grid_step_m,
        metavar="M",
        help="candidate CH sites on a grid with this step in metres "
        f"(default {ExactClusteringOptions.grid_step_m:g})",
    )
    g.add_argument(
        "--linking",
        choices=LINKING_VARIANTS,
        default=ExactClusteringOptions.linking,
        help="capacity rows only (aggregated) or also x_sc <= y_c (strong); "
        f"default {ExactClusteringOptions.linking}",
    )


def add_solver_options(
    p: argparse.ArgumentParser,
    *,
    time_limit_help: str,
    time_limit_default: float | None = None,
    with_threads: bool = False,
) -> None:
    """The limits of a command's solves; other settings of its solver belong here too.

    ``time_limit_default`` None: the option is passed on only when given, so that each
    method's own default applies.
    """
    p.add_argument(
        "--time-limit",
        type=time_limit,
        default=time_limit_default,
        metavar="S",
        help=time_limit_help,
    )
    if with_threads:
        p.add_argument(
            "--threads", type=threads, default=None, help="HiGHS threads (default: HiGHS's)"
        )
    from milp_uav.solvers import DEFAULT_SOLVER, SOLVER_NAMES

    p.add_argument(
        "--solver",
        choices=SOLVER_NAMES,
        default=None,
        help=f"MILP solver of the exact methods (default {DEFAULT_SOLVER}, through highspy; "
        "the others through Pyomo, where installed)",
    )


def solver_choice(args: argparse.Namespace, exact: bool, method: str) -> dict[str, str]:
    """``{"solver": name}`` when ``--solver`` was given, checked installed before any work;
    refused for a method that solves no MILP."""
    if args.solver is None:
        return {}
    if not exact:
        raise InputError(f"--solver: {method} solves no MILP; it applies to the exact methods")
    from milp_uav.solvers import require_solver

    require_solver(args.solver)
    return {"solver": args.solver}


def add_clustering_option(
    p: argparse.ArgumentParser | argparse._ArgumentGroup, help: str, flag: str = "--clustering"
) -> None:
    """A clustering method, one of the registry's, defaulting to the library's."""
    from milp_uav.clustering import CLUSTERING_METHODS, DEFAULT_CLUSTERING

    p.add_argument(
        flag,
        choices=CLUSTERING_METHODS,
        default=DEFAULT_CLUSTERING,
        help=help.format(default=DEFAULT_CLUSTERING),
    )


def add_router_option(p: argparse.ArgumentParser, help: str) -> None:
    """A routing method, one of the registry's."""
    from milp_uav.routing import DEFAULT_ROUTER, ROUTERS

    p.add_argument(
        "--router",
        choices=ROUTERS,
        default=DEFAULT_ROUTER,
        help=help.format(default=DEFAULT_ROUTER),
    )


def add_output_options(p: argparse.ArgumentParser, json_help: str, plot_help: str = "") -> None:
    """``--json OUT`` (a document) and, given its help, ``--plot OUT.png`` (a picture)."""
    p.add_argument("--json", metavar="OUT", help=json_help)
    if plot_help:
        p.add_argument("--plot", metavar="OUT.png", help=plot_help)


def add_verbose(p: argparse.ArgumentParser, what: str) -> None:
    p.add_argument("-v", "--verbose", action="store_true", help=f"show the {what} log")


def router_log_options(router: str, verbose: bool) -> dict[str, Any]:
    """Each router's own switch that lets its solver's log through (HiGHS, OR-Tools, PyVRP)."""
    if not verbose:
        return {}
    from milp_uav.routing import ORTOOLS_ROUTERS

    return {"log_search": True} if router in ORTOOLS_ROUTERS else {"log": True}


def add_sweep_options(p: argparse.ArgumentParser, jobs_help: str, out: str) -> None:
    p.add_argument("--jobs", type=jobs, default=1, help=jobs_help)
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on a Dask cluster")
    p.add_argument("--out", default=out, help=f"output folder (default {out})")
