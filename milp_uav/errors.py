"""Errors for user mistakes: the command line prints them as one line, never a traceback."""

from __future__ import annotations


class InputError(ValueError):
    """Bad input from the user: a scenario value, a file, an option.

    The message names what is wrong and where (key, file, line where known), so
    that the command line can print it on one line and exit non-zero.
    """


class ScenarioError(InputError):
    """A scenario parameter is missing, unknown, of the wrong type or out of range.

    ``key`` is the dotted key at fault (``uav.speed_mps``), when there is one, so
    that a file reader can point at its line.
    """

    def __init__(self, message: str, *, key: str | None = None) -> None:
        super().__init__(message)
        self.key = key


class DocumentError(InputError):
    """A solution document (JSON) is malformed or does not have the expected structure."""


class InstanceError(InputError):
    """A routing or clustering instance file (Solomon, pmedcap, ...) is malformed."""


class OutputError(InputError):
    """An output file or folder cannot be written: a directory or device in its place, a
    read-only folder, a full disk. The message names the path; the previous file is kept."""
