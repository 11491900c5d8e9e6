"""Atomic file writes: a failure leaves the old file, or nothing.

Every writer of this library (:func:`~seq2seq_pose.save_model`,
:func:`~seq2seq_pose.io.write_tum`, the command line's outputs, the demo
report) writes into a temporary file in the target's folder, flushes and
fsyncs it, and only then publishes it under the target's name. A full disk, a
file-size limit, an exception or a Ctrl-C part-way leaves the target as it was
and removes the temporary file.

An existing target is only replaced with ``overwrite=True`` (``os.replace``,
atomic on POSIX and Windows). Without it the write is exclusive: the file is
published with ``os.link``, which fails where the name exists, so a file that
appeared while the program ran (another program's output) is never replaced.

A process killed outright (SIGKILL, a power cut) cannot remove its temporary
file: it is named ``.NAME.PID-XXXXXXXX.part`` beside the target, and the next
write of the same target removes those whose process has ended.
"""

from __future__ import annotations

import contextlib
import errno
import os
import re
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path

# Temporary files of an older version (``.NAME.XXXXXXXX.part``, no process
# id) are removed once this old (s): none of its writes lasts that long.
STALE_AFTER_S = 3600.0
_PART = re.compile(r"(?:(?P<pid>\d+)-)?[a-z0-9_]{8}")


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


def _running(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OverflowError, OSError):
        return True  # someone else's process, or unknowable: keep its file
    return True


def stale_parts(path) -> list[Path]:
    """The temporary files of writes of ``path`` whose process has ended.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> folder = pathlib.Path(tempfile.mkdtemp())
    >>> (folder / ".a.csv.999999999-abcdefgh.part").write_bytes(b"half")
    4
    >>> [p.name for p in stale_parts(folder / "a.csv")]
    ['.a.csv.999999999-abcdefgh.part']
    """
    path = Path(os.fspath(path))
    prefix, found = f".{path.name}.", []
    try:
        entries = list(os.scandir(path.parent))
    except OSError:
        return []
    for entry in entries:
        name = entry.name
        if not (name.startswith(prefix) and name.endswith(".part")):
            continue
        match = _PART.fullmatch(name[len(prefix) : -len(".part")])
        if match is None:
            continue  # another target's (".a.b.…" for "a"), or not ours
        try:
            if not entry.is_file(follow_symlinks=False):
                continue
            age = time.time() - entry.stat(follow_symlinks=False).st_mtime
        except OSError:
            continue
        pid = match.group("pid")
        if (pid is not None and not _running(int(pid))) or (
            pid is None and age > STALE_AFTER_S
        ):
            found.append(path.parent / name)
    return sorted(found)


def _remove_stale(path: Path) -> None:
    for part in stale_parts(path):
        with contextlib.suppress(OSError):
            os.unlink(part)


def _appeared(path: Path, owner: str) -> FileExistsError:
    return FileExistsError(
        f"{owner}: {path} appeared while this ran (another program wrote it?) "
        "and was left as it is; pass overwrite=True (--force on the command "
        "line) to replace it"
    )


def _publish(temporary: str, path: Path, exclusive: bool, owner: str) -> None:
    """Give ``temporary`` the name ``path``: never over an existing file when
    ``exclusive``."""
    if not exclusive:
        os.replace(temporary, path)
        return
    try:
        os.link(temporary, path)  # fails where the name exists: no race
    except FileExistsError:
        raise _appeared(path, owner) from None
    except OSError as exc:
        if exc.errno not in (errno.EPERM, errno.ENOTSUP, errno.EOPNOTSUPP, errno.EXDEV):
            raise
        # A file system without hard links: check, then rename (a race of
        # microseconds instead of none).
        if path.exists() or path.is_symlink():
            raise _appeared(path, owner) from None
        os.replace(temporary, path)
        return
    os.unlink(temporary)


@contextlib.contextmanager
def atomic_write(
    path,
    mode: str = "wb",
    *,
    overwrite: bool = False,
    exclusive: bool | None = None,
    owner: str = "write",
    **kwargs,
) -> Iterator:
    """Open a temporary file beside ``path``; on success publish it as ``path``.

    Parameters
    ----------
    path : str or path-like
        The target file.
    mode : {"wb", "w"}
        Binary or text; ``kwargs`` (``encoding``, ``newline``) go to ``open``.
    overwrite : bool, default=False
        Replace an existing target; without it, ``FileExistsError``.
    exclusive : bool or None, default=None
        Never replace a file: one there at the start raises
        ``FileExistsError`` before anything is written, and so does one that
        appeared while the program ran (the new file is published with
        ``os.link``, which fails where the name exists). None: ``not
        overwrite``. ``exclusive=False`` with ``overwrite=False`` checks at the
        start only, and replaces a file that appeared since.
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
    >>> with atomic_write(target, "w", encoding="utf-8") as fh:
    ...     _ = fh.write("again")
    Traceback (most recent call last):
    FileExistsError: write: ... exists already; pass overwrite=True ...
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_write: mode must be 'wb' or 'w', got {mode!r}")
    if exclusive is None:
        exclusive = not overwrite
    elif exclusive and overwrite:
        raise ValueError(
            f"{owner}: overwrite=True and exclusive=True exclude each other"
        )
    path = check_target(path, overwrite=overwrite, owner=owner)
    folder = path.parent
    _remove_stale(path)
    descriptor, temporary = tempfile.mkstemp(
        dir=folder, prefix=f".{path.name}.{os.getpid()}-", suffix=".part"
    )
    try:
        with open(descriptor, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(temporary, _mode_for(path))
        _publish(temporary, path, exclusive, owner)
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


def write_bytes(
    path,
    data: bytes,
    *,
    overwrite: bool = False,
    exclusive: bool | None = None,
    owner: str = "write",
):
    """Write ``data`` to ``path`` atomically (parameters of :func:`atomic_write`)."""
    with atomic_write(
        path, "wb", overwrite=overwrite, exclusive=exclusive, owner=owner
    ) as fh:
        fh.write(data)


def write_text(
    path,
    text: str,
    *,
    overwrite: bool = False,
    exclusive: bool | None = None,
    owner: str = "write",
):
    """Write ``text`` (UTF-8) to ``path`` atomically (parameters of
    :func:`atomic_write`)."""
    with atomic_write(
        path,
        "w",
        overwrite=overwrite,
        exclusive=exclusive,
        owner=owner,
        encoding="utf-8",
        newline="",
    ) as fh:
        fh.write(text)
