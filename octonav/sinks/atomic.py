"""Atomic writes: a temporary name beside the target, renamed into place when complete.

Only a regular file (or a name not yet taken) is replaced by a rename. A symlink is followed:
the file it points to is replaced and the link stays. A FIFO or a character device (a pipe,
`/dev/null`, a terminal) is written through as a stream, in place — never replaced. A folder,
a socket or a block device is an error naming the path.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path


class OutputTargetError(IsADirectoryError):
    """An output path that names something a file cannot be written over (a folder, a socket)."""


def resolve_target(path: Path | str) -> tuple[Path, bool]:
    """Where writing `path` goes (symlinks followed), and whether it is a stream (FIFO, tty).

    Raises `OutputTargetError` for a folder, a socket or a block device.
    """
    target = Path(os.path.realpath(path))  # follows every link, also a dangling one
    try:
        mode = target.stat().st_mode
    except FileNotFoundError:
        return target, False
    if stat.S_ISREG(mode):
        return target, False
    if stat.S_ISFIFO(mode) or stat.S_ISCHR(mode):
        return target, True
    kind = "a folder" if stat.S_ISDIR(mode) else "a socket" if stat.S_ISSOCK(mode) else (
        "a block device" if stat.S_ISBLK(mode) else "not a regular file")  # fmt: skip
    raise OutputTargetError(f"{path}: is {kind}; give a file name to write to")


def check_target(path: Path | str | None) -> None:
    """Fail early (before any work) when `path` cannot be written as a file."""
    if path is not None:
        resolve_target(path)


@contextlib.contextmanager
def atomic_path(path: Path | str) -> Iterator[Path]:
    """Yield a temporary path beside `path`; rename it over `path` only if the block succeeds.

    A stream target (FIFO, character device) is yielded itself: written through, in place.
    """
    target, stream = resolve_target(path)
    if stream:
        yield target
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".part", dir=target.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; results are ordinary files
    try:
        yield tmp
        resolve_target(target)  # made a folder meanwhile: still never replaced
        os.replace(tmp, target)
    finally:
        if tmp.exists() or tmp.is_symlink():
            if tmp.is_dir():
                shutil.rmtree(tmp, ignore_errors=True)
            else:
                tmp.unlink()


def atomic_write_text(path: Path | str, text: str) -> None:
    """Write `text` to `path` atomically (through, for a FIFO or a character device)."""
    with atomic_path(path) as tmp:
        with open(tmp, "w") as handle:
            handle.write(text)
