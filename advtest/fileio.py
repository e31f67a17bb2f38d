"""Opening user-named input files safely: regular files only, never blocking in ``open()``.

``open()`` of a FIFO waits for a writer forever, and a character device (``/dev/zero``) never
ends; both are refused here before anything is read. The file is opened with ``O_NONBLOCK``
(which makes opening a FIFO return at once), checked with ``fstat`` on the open descriptor (no
race between the check and the read), then switched back to blocking reads.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path
from typing import BinaryIO


class NotRegularFileError(OSError):
    """A path that exists but is not a regular file (a FIFO, a device, a socket, a folder)."""


def file_kind(mode: int) -> str:
    """A short name for the file type of ``st_mode`` (``FIFO``, ``folder``, ...)."""
    for test, name in ((stat.S_ISDIR, "folder"), (stat.S_ISFIFO, "FIFO (named pipe)"),
                       (stat.S_ISCHR, "character device"), (stat.S_ISBLK, "block device"),
                       (stat.S_ISSOCK, "socket"), (stat.S_ISREG, "regular file")):
        if test(mode):
            return name
    return "special file"


def check_regular(path: str | os.PathLike[str]) -> None:
    """Raise ``NotRegularFileError`` unless ``path`` is (or links to) a regular file.

    ``stat`` never blocks, whatever the file is. A missing path raises ``FileNotFoundError``.
    """
    mode = os.stat(path).st_mode
    if not stat.S_ISREG(mode):
        raise NotRegularFileError(f"{path}: not a regular file (a {file_kind(mode)})")


def open_regular(path: str | os.PathLike[str]) -> BinaryIO:
    """Open ``path`` for binary reading if it is a regular file; never blocks in ``open``.

    Raises:
        NotRegularFileError: ``path`` is a FIFO, a device, a socket or a folder.
        OSError: it cannot be opened (missing, permissions, ...).
    """
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0)
    fd = os.open(path, flags)
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):
            raise NotRegularFileError(f"{path}: not a regular file (a {file_kind(mode)})")
        os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_regular_bytes(path: str | os.PathLike[str], limit: int | None = None) -> bytes:
    """The bytes of a regular file (at most ``limit`` of them); see ``open_regular``."""
    with open_regular(path) as handle:
        return handle.read() if limit is None else handle.read(limit)


def read_regular_text(path: str | os.PathLike[str]) -> str:
    """A regular file's text, UTF-8; see ``open_regular``."""
    return read_regular_bytes(Path(path)).decode("utf-8")
