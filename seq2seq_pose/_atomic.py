"""Atomic file writes: a failure leaves the old file, or nothing.

Every writer of this library (:func:`~seq2seq_pose.save_model`,
:func:`~seq2seq_pose.io.write_tum`, the command line's outputs, the demo
report) writes into a temporary file in the target's folder, flushes and
fsyncs it, and only then renames it over the target (``os.replace``, atomic
on POSIX and Windows). A full disk, a file-size limit, an exception or a
Ctrl-C part-way leaves the target as it was and removes the temporary file.
An existing target is only replaced with ``overwrite=True``.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path


def check_target(path, *, overwrite: bool = False, owner: str = "write") -> Path:
    """``path`` as a Path once it may be written; ``FileExistsError`` (an
    existing file without ``overwrite``) or ``IsADirectoryError`` if not."""
    path = Path(os.fspath(path))
    if path.is_dir():
        raise IsADirectoryError(f"{owner}: {path} is a directory, not a file")
    if not overwrite and (path.exists() or path.is_symlink()):
        raise FileExistsError(
            f"{owner}: {path} exists already; pass overwrite=True "
            "(--force on the command line) to replace it"
        )
    return path


def _mode_for(path: Path) -> int:
    """The permission bits the target gets: those of the file it replaces,
    or what ``open`` would give a new file (0o666 less the umask)."""
    try:
        return path.stat().st_mode & 0o7777
    except OSError:
        mask = os.umask(0)
        os.umask(mask)
        return 0o666 & ~mask


@contextlib.contextmanager
def atomic_write(
    path, mode: str = "wb", *, overwrite: bool = False, owner: str = "write", **kwargs
) -> Iterator:
    """Open a temporary file beside ``path``; on success rename it to ``path``.

    Parameters
    ----------
    path : str or path-like
        The target file.
    mode : {"wb", "w"}
        Binary or text; ``kwargs`` (``encoding``, ``newline``) go to ``open``.
    overwrite : bool, default=False
        Replace an existing target; without it, ``FileExistsError``.
    owner : str
        The function named in error messages.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> target = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_write(target, "w", encoding="utf-8") as fh:
    ...     _ = fh.write("hello")
    >>> target.read_text()
    'hello'
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_write: mode must be 'wb' or 'w', got {mode!r}")
    path = check_target(path, overwrite=overwrite, owner=owner)
    folder = path.parent
    descriptor, temporary = tempfile.mkstemp(
        dir=folder, prefix=f".{path.name}.", suffix=".part"
    )
    try:
        with open(descriptor, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(temporary, _mode_for(path))
        check_target(path, overwrite=overwrite, owner=owner)  # appeared meanwhile?
        os.replace(temporary, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(temporary)
        raise
    _sync_folder(folder)


def _sync_folder(folder: Path) -> None:
    """Make the rename itself durable (POSIX; a no-op where folders cannot
    be opened)."""
    try:
        descriptor = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)


def write_bytes(path, data: bytes, *, overwrite: bool = False, owner: str = "write"):
    """Write ``data`` to ``path`` atomically."""
    with atomic_write(path, "wb", overwrite=overwrite, owner=owner) as fh:
        fh.write(data)


def write_text(path, text: str, *, overwrite: bool = False, owner: str = "write"):
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    with atomic_write(
        path, "w", overwrite=overwrite, owner=owner, encoding="utf-8", newline=""
    ) as fh:
        fh.write(text)
