"""`--out` never replaces a non-regular file: FIFOs streamed, links followed, folders refused."""

from __future__ import annotations

import os
import threading
from pathlib import Path

import pytest
from typer.testing import CliRunner

from octonav.cli import app
from octonav.sinks.atomic import OutputTargetError, atomic_write_text

runner = CliRunner()


def test_regular_file_replaced_whole(tmp_path: Path) -> None:
    target = tmp_path / "a.json"
    target.write_text("old")
    atomic_write_text(target, "new")
    assert target.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["a.json"]


def test_symlink_followed_and_kept(tmp_path: Path) -> None:
    """The defect: the link became a regular file. Now the file it points to is written."""
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real.name)
    atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"
    dangling = tmp_path / "dangling.json"
    dangling.symlink_to("made.json")
    atomic_write_text(dangling, "x")
    assert dangling.is_symlink() and (tmp_path / "made.json").read_text() == "x"


def test_fifo_written_through_not_replaced(tmp_path: Path) -> None:
    """The defect: the FIFO became a regular file. Now it is written as a stream."""
    fifo = tmp_path / "pipe"
    os.mkfifo(fifo)
    got: list[str] = []
    reader = threading.Thread(target=lambda: got.append(fifo.read_text()))
    reader.start()
    atomic_write_text(fifo, "streamed\n")
    reader.join(10)
    assert got == ["streamed\n"] and fifo.is_fifo()


def test_character_device_written_through() -> None:
    """A terminal of the test's own (never a system device: the old code, run as root,
    renamed a file over /dev/null)."""
    master, slave = os.openpty()
    try:
        name = os.ttyname(slave)
        atomic_write_text(name, "through\n")
        assert Path(name).is_char_device()
        assert b"through" in os.read(master, 100)
    finally:
        os.close(master)
        os.close(slave)


def test_folder_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(OutputTargetError, match="is a folder"):
        atomic_write_text(tmp_path, "x")
    assert tmp_path.is_dir()


def test_detect_out_existing_folder_is_one_line_error(tmp_path: Path) -> None:
    """The defect: `detect --out FOLDER` was a traceback (after all the work)."""
    scan = tmp_path / "scan.bin"
    scan.write_bytes(b"\0" * 160)
    folder = tmp_path / "folder"
    folder.mkdir()
    result = runner.invoke(app, ["detect", str(scan), "--out", str(folder)])
    assert result.exit_code == 2
    lines = [line for line in result.output.splitlines() if line.strip()]
    assert len(lines) == 1 and "is a folder" in lines[0] and str(folder) in lines[0]
    assert folder.is_dir() and not list(folder.iterdir())
