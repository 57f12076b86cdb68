"""Atomic, safe writes and careful reads: nothing half-written, nothing replaced by mistake."""

from __future__ import annotations

import errno
import os
import threading
from pathlib import Path

import pytest

from milp_uav.errors import InputError, OutputError
from milp_uav.io import (
    atomic_output,
    check_output_dir,
    check_output_file,
    parse_json,
    parse_toml,
    read_text_file,
    write_bytes_atomic,
    write_text_atomic,
)


def test_written_files_get_the_ordinary_mode_not_a_private_one(tmp_path: Path) -> None:
    umask = os.umask(0o022)
    try:
        path = write_text_atomic(tmp_path / "out.csv", "a,b\n")
    finally:
        os.umask(umask)
    assert path.stat().st_mode & 0o777 == 0o644


def test_write_creates_folders_and_leaves_no_temporary_file(tmp_path: Path) -> None:
    path = write_bytes_atomic(tmp_path / "a" / "b" / "x.png", b"\x89PNG")
    assert path.read_bytes() == b"\x89PNG"
    assert [p.name for p in path.parent.iterdir()] == ["x.png"]


@pytest.mark.parametrize("kind", ["directory", "fifo", "device"])
def test_non_regular_targets_are_refused_and_kept(kind: str, tmp_path: Path) -> None:
    if kind == "directory":
        target = tmp_path / "out.json"
        target.mkdir()
    elif kind == "fifo":
        target = tmp_path / "pipe"
        os.mkfifo(target)
    else:
        target = Path(os.devnull)
    message = "is a directory" if kind == "directory" else "not a regular file"
    with pytest.raises(OutputError, match=message):
        write_text_atomic(target, "{}\n")
    with pytest.raises(OutputError, match=message):
        check_output_file(target, "--json")
    if kind == "directory":
        assert target.is_dir()
    if kind == "fifo":
        assert target.is_fifo()
    if kind == "device":
        assert target.is_char_device()


def test_a_symbolic_link_is_written_through_to_its_target(tmp_path: Path) -> None:
    real = tmp_path / "runs" / "run-1.json"
    real.parent.mkdir()
    real.write_text("old\n")
    link = tmp_path / "latest.json"
    link.symlink_to(real)
    write_text_atomic(link, "new\n")
    assert link.is_symlink() and link.resolve() == real.resolve()
    assert real.read_text() == "new\n"


def test_temporary_names_are_unique(tmp_path: Path) -> None:
    """Two writers of the same file at once each get their own temporary file."""
    target = tmp_path / "map.png"
    with atomic_output(target) as first, atomic_output(target) as second:
        assert first != second and first.parent == second.parent == tmp_path
        first.write_bytes(b"one")
        second.write_bytes(b"two")
    assert target.read_bytes() == b"one"  # the outer block ends last
    assert [p.name for p in tmp_path.iterdir()] == ["map.png"]


def test_concurrent_plots_of_the_same_file_do_not_collide(tmp_path: Path) -> None:
    from milp_uav.plots import _pyplot, save_figure

    plt = _pyplot()
    target = tmp_path / "same.png"
    errors: list[BaseException] = []

    def draw() -> None:
        fig, ax = plt.subplots()
        ax.plot([0, 1], [1, 0])
        try:
            save_figure(fig, target)
        except BaseException as err:  # collected and asserted below
            errors.append(err)

    threads = [threading.Thread(target=draw) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert errors == []
    assert target.read_bytes().startswith(b"\x89PNG")
    assert [p.name for p in tmp_path.iterdir()] == ["same.png"]


def test_a_leftover_at_an_old_fixed_temporary_name_does_not_block_a_plot(tmp_path: Path) -> None:
    """The plot writer used the fixed name .<name>.tmp.png; a stale one broke the next run."""
    from milp_uav.plots import _pyplot, save_figure

    (tmp_path / ".map.png.tmp.png").mkdir()
    fig, _ = _pyplot().subplots()
    assert save_figure(fig, tmp_path / "map.png").read_bytes().startswith(b"\x89PNG")


def test_the_format_of_a_plot_follows_its_suffix(tmp_path: Path) -> None:
    from milp_uav.plots import _pyplot, image_format, save_figure

    fig, _ = _pyplot().subplots()
    assert save_figure(fig, tmp_path / "map.pdf").read_bytes().startswith(b"%PDF")
    with pytest.raises(InputError, match=r"unknown image format '\.pngg'"):
        image_format(tmp_path / "map.pngg")


def test_a_full_disk_keeps_the_previous_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    target = tmp_path / "solution.json"
    target.write_text("previous\n")

    def full(fd: int) -> None:
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", full)
    with pytest.raises(OutputError, match="No space left on device; the previous file is kept"):
        write_text_atomic(target, "new\n")
    assert target.read_text() == "previous\n"
    assert [p.name for p in tmp_path.iterdir()] == ["solution.json"]


def test_output_checks_before_any_work(tmp_path: Path, read_only_dir: Path) -> None:
    file = tmp_path / "file.txt"
    file.write_text("x")
    with pytest.raises(OutputError, match=r"--json .*file.txt is a file, not a folder"):
        check_output_file(file / "out.json", "--json")
    with pytest.raises(OutputError, match="is a file, not a folder"):
        check_output_dir(file, "--out")
    with pytest.raises(OutputError, match="cannot write in"):
        check_output_file(read_only_dir / "out.json", "--json")
    assert check_output_file(tmp_path / "new" / "deeper" / "out.json") == (
        tmp_path / "new" / "deeper" / "out.json"
    )
    assert not (tmp_path / "new").exists()  # checking creates nothing


@pytest.mark.parametrize(
    ("data", "message"),
    [
        (b"", "empty file"),
        (b"  \n\n", "empty file"),
        (bytes(range(256)), r"x.dat:2: not a UTF-8 text file \(byte 0x80 at offset 128\)"),
        (b"ok\n\x00\x00", "x.dat:2: not a text file"),
    ],
)
def test_reading_refuses_binary_and_empty_files(data: bytes, message: str, tmp_path: Path) -> None:
    path = tmp_path / "x.dat"
    path.write_bytes(data)
    with pytest.raises(InputError, match=message):
        read_text_file(path)


def test_reading_refuses_folders_devices_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no such scenario file"):
        read_text_file(tmp_path / "none.toml", kind="scenario file")
    with pytest.raises(InputError, match="is a directory"):
        read_text_file(tmp_path)
    with pytest.raises(InputError, match="not a regular file"):
        read_text_file("/dev/zero")  # would be read for ever


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("[" * 100_000 + "]" * 100_000, "f: malformed JSON: nested too deeply"),
        ('{\n"a":\n' + "9" * 5000 + "}", "f:3: malformed JSON: an integer of more than 4300"),
        ('{"a": 1,}', "f:1: malformed JSON: Expecting property name"),
    ],
)
def test_hostile_json(text: str, message: str) -> None:
    with pytest.raises(InputError, match=message):
        parse_json(text, "f")


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("a = " + "[" * 5000 + "]" * 5000, "f: malformed TOML: nested too deeply"),
        ("a = " + "{b = " * 3000 + "1" + "}" * 3000, "f: malformed TOML: nested too deeply"),
        ("x = 1\na = " + "9" * 5000, "f:2: malformed TOML: an integer of more than 4300 digits"),
        ("[a\n", "f:1: malformed TOML"),
    ],
)
def test_hostile_toml(text: str, message: str) -> None:
    with pytest.raises(InputError, match=message):
        parse_toml(text, "f")
