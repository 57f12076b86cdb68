"""The ``milp-uav`` command line: parses, calls the library, prints. No logic of its own.

One module per sub-command, each with ``add_parser(subparsers)`` and ``run(args)``;
the option groups they share are in :mod:`milp_uav.cli.options`.

Exit status: 0 success, 1 the checker found violations, 2 bad input (or a file that
cannot be read or written, or memory exhausted), 3 an internal error (a bug: one line
says how to report it; ``--debug`` or ``MILP_UAV_DEBUG=1`` shows the traceback), 130
interrupted. Every failure is one line on stderr, never a traceback; every output path
is checked before any work, so that a bad path is refused before a long solve.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import traceback
from collections.abc import Sequence

from milp_uav import __version__
from milp_uav.cli import (
    check,
    cluster,
    explain,
    export,
    figures,
    gap,
    instance,
    route,
    run,
    scenario,
)
from milp_uav.cli.exits import (
    DEBUG_ENV,
    EXIT_INPUT,
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_VIOLATIONS,
)
from milp_uav.cli.options import Parser, UsageError
from milp_uav.cli.outputs import check_paths
from milp_uav.errors import InputError

__all__ = [
    "DEBUG_ENV",
    "EXIT_INPUT",
    "EXIT_INTERNAL",
    "EXIT_INTERRUPTED",
    "EXIT_OK",
    "EXIT_VIOLATIONS",
    "UsageError",
    "build_parser",
    "main",
]

# the sub-commands in the order --help lists them
COMMANDS = (run, cluster, export, route, instance, gap, figures, explain, check, scenario)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="milp-uav",
        description="Energy-efficient multi-UAV data collection from clustered IoT sensors "
        "with deadlines: exact MILP models on HiGHS and the paper's metaheuristics.",
        epilog="Exit status: 0 success, 1 the checker found violations, 2 bad input (or a file "
        "that cannot be read or written), 3 internal error, 130 interrupted.",
    )
    parser.add_argument("--version", action="version", version=f"milp-uav {__version__}")
    parser.add_argument(
        "--debug",
        action="store_true",
        help=f"show the traceback of an internal error (or set {DEBUG_ENV}=1)",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


# -- the guard -------------------------------------------------------------------------------


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; every failure is one line on stderr and an exit status (see above)."""
    args_list = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args_list or os.environ.get(DEBUG_ENV, "") not in ("", "0")
    # a solver's log handler that meets a closed pipe (milp-uav ... | head) stays quiet
    # instead of printing logging's own traceback
    logging.raiseExceptions = debug
    try:
        parser = build_parser()
        args = parser.parse_args(args_list)
        if getattr(args, "handler", None) is None:
            parser.print_help()
            return EXIT_INPUT
        check_paths(args)
        return int(args.handler(args))
    except KeyboardInterrupt:
        _say("interrupted")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # e.g. piped into head: stop quietly
        _silence_stdout()
        return EXIT_OK
    except InputError as err:
        _say(f"error: {err}")
        return EXIT_INPUT
    except OSError as err:
        if err.filename is None:
            return _internal_error(err, debug)
        _say(f"error: {err.filename}: {err.strerror or err}")
        return EXIT_INPUT
    except MemoryError:
        _say("error: out of memory: the problem is too large for this machine")
        return EXIT_INPUT
    except Exception as err:
        return _internal_error(err, debug)


def _internal_error(err: BaseException, debug: bool) -> int:
    if debug:
        traceback.print_exception(err, file=sys.stderr)
    text = " ".join(str(err).split())
    text = text if len(text) <= 300 else text[:297] + "..."
    hint = "" if debug else f"; rerun with --debug (or {DEBUG_ENV}=1) to see the traceback"
    _say(
        f"internal error: {type(err).__name__}: {text} (a bug in milp-uav; please report it "
        f"with the command and the output of 'milp-uav --version'{hint})"
    )
    return EXIT_INTERNAL


def _say(text: str) -> None:
    """One line on stderr, whatever the message holds."""
    print("milp-uav: " + " ".join(text.split()), file=sys.stderr)


def _silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError):
        pass
