"""Reading the files a user names: regular files only, never more than a stated size.

A FIFO would block a reader forever and ``/dev/zero`` never ends, so every input file
sawbench reads as a whole goes through :func:`read_bytes` (or :func:`read_text`): it opens
without blocking, checks that it is a regular file, and refuses one over its size limit
before reading it.
"""
from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import ValidationError

MIB = 1024 * 1024


def _human(n: int) -> str:
    return f"{n / MIB:g} MiB" if n >= MIB else f"{n} bytes"


def check_regular(path: str | Path) -> Path:
    """``path`` itself when it names an existing regular file; otherwise a clear :class:`ValidationError`."""
    p = Path(path)
    try:
        mode = os.stat(p).st_mode
    except FileNotFoundError:
        raise ValidationError(f"{p}: no such file") from None
    except OSError as exc:
        raise ValidationError(f"{p}: cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(mode):
        raise ValidationError(f"{p}: is a folder; expected a file")
    if not stat.S_ISREG(mode):
        raise ValidationError(f"{p}: not a regular file (a pipe, device or socket); sawbench reads only files")
    return p


def read_bytes(path: str | Path, max_bytes: int, what: str = "file") -> bytes:
    """The bytes of the regular file ``path``, refusing one larger than ``max_bytes``.

    The file is opened with ``O_NONBLOCK`` and checked with ``fstat`` on the open
    descriptor, so a FIFO or device put in its place between the check and the read is
    refused too, never waited on.
    """
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise ValidationError(f"{p}: no such file") from None
    except IsADirectoryError:
        raise ValidationError(f"{p}: is a folder; expected a file") from None
    except OSError as exc:
        raise ValidationError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        info = os.fstat(fd)
        if stat.S_ISDIR(info.st_mode):
            raise ValidationError(f"{p}: is a folder; expected a file")
        if not stat.S_ISREG(info.st_mode):
            raise ValidationError(f"{p}: not a regular file (a pipe, device or socket); sawbench reads only files")
        if info.st_size > max_bytes:
            raise ValidationError(f"{p}: {_human(info.st_size)} is larger than the limit for a {what} "
                                  f"({_human(max_bytes)})")
    except BaseException:
        os.close(fd)
        raise
    with os.fdopen(fd, "rb") as fh:
        data = fh.read(max_bytes + 1)
    if len(data) > max_bytes:  # grew while being read
        raise ValidationError(f"{p}: larger than the limit for a {what} ({_human(max_bytes)})")
    return data


def read_text(path: str | Path, max_bytes: int, what: str = "file") -> str:
    """:func:`read_bytes` decoded as UTF-8; a decoding error names the line and byte."""
    data = read_bytes(path, max_bytes, what)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise ValidationError(f"{path}:{line}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                              f"{exc.start}); save the {what} as UTF-8") from None
