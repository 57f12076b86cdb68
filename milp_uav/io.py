"""Files: atomic, safe writes of every output, and careful reads of the user's files.

Writing. Every output (solution documents, instance files, CSVs, plots, exported
models, cache entries) goes to a temporary file with a unique name in the target's
folder, which is then renamed onto the target: an interrupt, a crash or a full disk
never leaves a half-written file and never destroys the previous one, and two runs
writing the same file do not collide. The target must be a regular file or absent; a
directory, a FIFO, a device or a socket in its place is refused. A symbolic link is
followed on purpose: the file it points to is replaced and the link stays, as with an
ordinary write. New files get the mode an ordinary write gives (0666 less the umask).
:func:`check_output_file` and :func:`check_output_dir` test a path before any work, so
that a command can refuse a bad output path before it solves anything.

Reading. :func:`read_text_file` accepts a regular UTF-8 text file of at most
``MAX_INPUT_BYTES``; :func:`parse_json` and :func:`parse_toml` turn every failure of a
hostile file (bad syntax, deep nesting, a number of thousands of digits, exhausted
memory) into one error naming the file and, where known, the line.

A bottom layer: imports nothing from the package but its errors.
"""

from __future__ import annotations

import json
import os
import re
import stat
import sys
import tempfile
import tomllib
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from milp_uav.errors import InputError, OutputError

MAX_INPUT_BYTES = 1 << 30  # 1 GiB: far above any instance, far below exhausting memory


# -- writing ---------------------------------------------------------------------------------


def output_target(path: str | Path) -> Path:
    """The file that writing to ``path`` replaces: ``path``, or what its symbolic link names."""
    path = Path(path)
    return Path(os.path.realpath(path)) if path.is_symlink() else path


def check_output_file(path: str | Path, option: str | None = None) -> Path:
    """Refuse, before any work, an output file that could not be written; returns the path.

    Refused: a directory, FIFO, device or socket in its place, a read-only file, a path
    under a regular file, a folder where no file can be created.
    """
    label = _label(path, option)
    target = output_target(path)
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        mode = None
    except NotADirectoryError:
        mode = None  # a parent is a file: reported below
    except OSError as err:
        raise OutputError(f"{label}: cannot write: {err.strerror}") from None
    if mode is not None:
        _refuse_non_regular(label, mode)
        if not os.access(target, os.W_OK):
            raise OutputError(f"{label}: the file is read-only")
    _probe_folder(label, target.parent)
    return Path(path)


def check_output_dir(path: str | Path, option: str | None = None) -> Path:
    """Refuse, before any work, an output folder that could not be created or written."""
    label = _label(path, option)
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise OutputError(f"{label}: is a file, not a folder")
    _probe_folder(label, path)
    return path


def write_text_atomic(path: str | Path, text: str) -> Path:
    """Write a text file (UTF-8) atomically; see the module docstring."""
    return write_bytes_atomic(path, text.encode("utf-8"))


def write_bytes_atomic(path: str | Path, data: bytes) -> Path:
    """Write a file atomically: a unique temporary file beside it, then a rename."""
    with atomic_output(path) as tmp, tmp.open("wb") as handle:
        handle.write(data)
    return Path(path)


@contextmanager
def atomic_output(path: str | Path, *, suffix: str = ".tmp") -> Iterator[Path]:
    """A unique temporary path beside ``path``, renamed onto it when the block succeeds.

    For writers that want a file name (HiGHS's model writer, matplotlib): they write the
    temporary file, which is flushed to disk and renamed onto the target at the end of
    the block; on any error it is removed and the previous file stays. ``suffix`` ends
    the temporary name (a writer that picks its format by suffix needs the right one).
    An ``OSError`` (a full disk, a read-only folder) becomes an :class:`OutputError`.
    """
    label = str(path)
    target = output_target(path)
    existed = target.exists()
    tmp = _temporary_beside(label, target, suffix)
    try:
        yield tmp
        _sync(tmp)
        tmp.replace(target)
    except BaseException as err:
        tmp.unlink(missing_ok=True)
        if isinstance(err, OSError):
            kept = "; the previous file is kept" if existed else ""
            raise OutputError(f"{label}: cannot write: {_reason(err)}{kept}") from None
        raise


def _temporary_beside(label: str, target: Path, suffix: str) -> Path:
    """Create an empty temporary file with a unique name in the target's folder."""
    try:
        mode = target.stat().st_mode
    except (FileNotFoundError, NotADirectoryError):
        mode = None
    except OSError as err:
        raise OutputError(f"{label}: cannot write: {_reason(err)}") from None
    if mode is not None:
        _refuse_non_regular(label, mode)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except (FileExistsError, NotADirectoryError):
        above = _file_above(target.parent)
        raise OutputError(f"{label}: {above} is a file, not a folder") from None
    except OSError as err:
        raise OutputError(f"{label}: cannot create its folder: {_reason(err)}") from None
    try:
        fd, name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=suffix, dir=target.parent)
    except OSError as err:
        raise OutputError(f"{label}: cannot write in {target.parent}: {_reason(err)}") from None
    try:
        # mkstemp makes the file private (0600); give it the mode an ordinary write would
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)
    finally:
        os.close(fd)
    return Path(name)


def _sync(path: Path) -> None:
    with path.open("rb+") as handle:
        os.fsync(handle.fileno())


def _refuse_non_regular(label: str, mode: int) -> None:
    if stat.S_ISDIR(mode):
        raise OutputError(f"{label}: is a directory; give a file name")
    if not stat.S_ISREG(mode):
        raise OutputError(
            f"{label}: not a regular file (a FIFO, device or socket); refusing to replace it"
        )


def _probe_folder(label: str, folder: Path) -> None:
    """The folder (or the nearest existing ancestor it would be created in) takes new files."""
    existing = folder
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not existing.is_dir():
        raise OutputError(f"{label}: {_file_above(folder)} is a file, not a folder")
    try:
        fd, name = tempfile.mkstemp(prefix=".milp-uav-probe.", dir=existing)
    except OSError as err:
        raise OutputError(f"{label}: cannot write in {existing}: {_reason(err)}") from None
    os.close(fd)
    Path(name).unlink(missing_ok=True)


def _file_above(folder: Path) -> Path:
    """The first component of ``folder`` that exists and is not a folder."""
    for part in (*reversed(folder.parents), folder):
        if part.exists() and not part.is_dir():
            return part
    return folder


def _label(path: str | Path, option: str | None) -> str:
    return f"{option} {path}" if option else str(path)


def _reason(err: OSError) -> str:
    return err.strerror or type(err).__name__


# -- reading ---------------------------------------------------------------------------------


def read_text_file(
    path: str | Path, *, error: type[InputError] = InputError, kind: str = "file"
) -> str:
    """The text of a user's file; every failure is one ``error`` naming the file.

    Refused: a missing file, a directory, a FIFO or device, a file above
    ``MAX_INPUT_BYTES``, a file that is not UTF-8 text (a binary file), an empty file.
    ``kind`` names the file in "no such ..." (e.g. "scenario file").
    """
    path = Path(path)
    try:
        info = path.stat()
    except FileNotFoundError:
        raise error(f"{path}: no such {kind}") from None
    except OSError as err:
        raise error(f"{path}: cannot read: {_reason(err)}") from None
    if stat.S_ISDIR(info.st_mode):
        raise error(f"{path}: is a directory, not a {kind}")
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{path}: not a regular file (a FIFO, device or socket)")
    if info.st_size > MAX_INPUT_BYTES:
        raise error(f"{path}: too large ({info.st_size} bytes; at most {MAX_INPUT_BYTES})")
    try:
        data = path.read_bytes()
    except MemoryError:
        raise error(f"{path}: too large to read into memory") from None
    except OSError as err:
        raise error(f"{path}: cannot read: {_reason(err)}") from None
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as err:
        line = data.count(b"\n", 0, err.start) + 1
        raise error(
            f"{path}:{line}: not a UTF-8 text file (byte 0x{data[err.start]:02x} at offset "
            f"{err.start}); is it a binary file?"
        ) from None
    if "\x00" in text:
        line = text.count("\n", 0, text.index("\x00")) + 1
        raise error(f"{path}:{line}: not a text file (it holds a NUL byte)")
    if not text.strip():
        raise error(f"{path}: empty file")
    return text


class _DuplicateKeyError(ValueError):
    pass


def _no_duplicate_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    # json.loads keeps the last of two equal keys silently: a hand-edited file may then
    # not say what its author reads
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKeyError(f"duplicate key '{key:.60}' in one JSON object")
        out[key] = value
    return out


def parse_json(text: str, source: str, *, error: type[InputError] = InputError) -> Any:
    """Parse JSON text; every failure is one ``error`` naming ``source`` and the line.

    Two equal keys in one object are an error too.
    """
    try:
        return json.loads(text, object_pairs_hook=_no_duplicate_keys)
    except _DuplicateKeyError as err:
        raise error(f"{source}: {err}") from None
    except json.JSONDecodeError as err:
        raise error(
            f"{source}:{err.lineno}: malformed JSON: {err.msg} (line {err.lineno}, "
            f"column {err.colno})"
        ) from None
    except RecursionError:
        raise error(f"{source}: malformed JSON: nested too deeply") from None
    except MemoryError:
        raise error(f"{source}: too large to read into memory") from None
    except ValueError:  # Python's limit on the digits of an integer
        raise error(_too_many_digits(text, source, "JSON")) from None


def parse_toml(text: str, source: str, *, error: type[InputError] = InputError) -> dict[str, Any]:
    """Parse TOML text; every failure is one ``error`` naming ``source`` and the line."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        found = re.search(r"at line (\d+)", str(err))
        where = f"{source}:{found.group(1)}" if found else source
        raise error(f"{where}: malformed TOML: {err}") from None
    except RecursionError:
        raise error(f"{source}: malformed TOML: nested too deeply") from None
    except MemoryError:
        raise error(f"{source}: too large to read into memory") from None
    except ValueError:  # Python's limit on the digits of an integer
        raise error(_too_many_digits(text, source, "TOML")) from None


def _too_many_digits(text: str, source: str, kind: str) -> str:
    limit = sys.get_int_max_str_digits()
    found = re.search(rf"\d{{{limit + 1},}}", text) if limit else None
    where = f"{source}:{text.count(chr(10), 0, found.start()) + 1}" if found else source
    return f"{where}: malformed {kind}: an integer of more than {limit} digits"
