"""Checks every text reader shares: a regular file, and numbers as data files
write them.

``float("0_4")`` is 4.0 and ``int("3_6")`` is 36 (Python's digit separators);
no data file means that, so :func:`parse_float` and :func:`parse_int` refuse
underscores. :func:`file_problem` tells a FIFO, a device, a folder or a
symlink loop from a missing file, before a reader blocks on a pipe or reads
``/dev/zero`` forever.
"""

from __future__ import annotations

import os
import stat


def file_problem(path, *, folder_ok: bool = False) -> str | None:
    """Why ``path`` is not a regular file to read, or None if it is one
    (or a folder, with ``folder_ok``).

    Examples
    --------
    >>> file_problem("/dev/zero")
    'a character device, not a regular file'
    >>> file_problem("/nonexistent/x.log")
    'no such file'
    """
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        return "no such file or folder" if folder_ok else "no such file"
    except OSError as exc:
        if exc.strerror and "symbolic links" in exc.strerror:
            return f"a symbolic link loop ({exc.strerror})"
        return f"cannot open it ({exc.strerror or exc})"
    if stat.S_ISREG(mode) or (folder_ok and stat.S_ISDIR(mode)):
        return None
    kinds = [
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO (named pipe)"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ]
    kind = next((name for test, name in kinds if test(mode)), "special")
    return f"{kind}, not a regular file"


def _refuse_underscore(token: str) -> None:
    if "_" in token:
        raise ValueError(
            f"{token!r} is not a number (an underscore; digit separators are "
            "Python syntax, not data)"
        )


def parse_float(token: str) -> float:
    """``float(token)``, except that ``0_4`` is a ValueError, not 4.0.

    Examples
    --------
    >>> parse_float("1e-3")
    0.001
    >>> parse_float("0_4")
    Traceback (most recent call last):
    ...
    ValueError: '0_4' is not a number (an underscore; ...)
    """
    _refuse_underscore(token)
    return float(token)


def parse_int(token: str) -> int:
    """``int(token)``, except that ``3_6`` is a ValueError, not 36."""
    _refuse_underscore(token)
    return int(token)
