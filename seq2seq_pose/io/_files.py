"""Checks every text reader shares: a regular file, and numbers as data files
write them.

``float("0_4")`` is 4.0 and ``int("3_6")`` is 36 (Python's digit separators);
no data file means that, so :func:`parse_float` and :func:`parse_int` refuse
underscores. :func:`file_problem` tells a FIFO, a device, a folder or a
symlink loop from a missing file, before a reader blocks on a pipe or reads
``/dev/zero`` forever.

:func:`read_bytes`, :func:`gunzip` and :func:`text_lines` read a plain or
gzipped file within bounds, so that a small gzip bomb (gigabytes of zeros or
newlines in a few megabytes) ends in a one-line
:class:`~seq2seq_pose.ReaderError`, not a ``MemoryError`` or minutes of
parsing: past ``INFLATE_FLOOR`` inflated bytes, gzip data may inflate at most
``INFLATE_RATIO`` times the compressed bytes read so far, and past
``EARLY_FLOOR`` at most ``EARLY_RATIO`` times (real logs and runs inflate under
5 times; a plain file's size is there to see, so it has no such bound), and no
line may be longer than ``MAX_LINE`` characters (real laser lines have a few
thousand).
"""

from __future__ import annotations

import codecs
import gzip
import io
import os
import stat
import zlib

from ..exceptions import ReaderError

GZIP_MAGIC = b"\x1f\x8b"
INFLATE_RATIO = 10  # real CARMEN logs and OptiOdom runs: 3.6 to 4.6
INFLATE_FLOOR = 8 << 20  # bytes any gzipped file may inflate to
# Past 1 MiB, 100 times already is a bomb: refused before much parsing.
EARLY_FLOOR, EARLY_RATIO = 1 << 20, 100
MAX_LINE = 1 << 20  # characters of one line (a real laser line: a few thousand)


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
        (stat.S_ISDIR, "a folder (directory)"),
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
    if not token.isascii():  # float() reads other scripts' digits too
        raise ValueError(f"{token!r} is not a number (not ASCII digits)")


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


def _mib(n: int) -> str:
    return f"{n / (1 << 20):.0f} MiB"


class _Bounded(io.RawIOBase):
    """A gzip stream that raises a ReaderError once it has inflated more than
    ``INFLATE_FLOOR`` bytes and more than ``INFLATE_RATIO`` times the gzip
    bytes read so far, or more than ``EARLY_FLOOR`` bytes and ``EARLY_RATIO``
    times (checked as it goes: a bomb fails within the first megabytes)."""

    def __init__(self, gz: gzip.GzipFile, packed: int):
        self._gz, self._packed, self._read = gz, packed, 0

    def readable(self) -> bool:
        return True

    def readinto(self, buffer) -> int:
        n = self._gz.readinto(buffer)
        self._read += n
        if self._read > EARLY_FLOOR:
            consumed = min(self._gz.fileobj.tell(), self._packed)
            ratio = INFLATE_RATIO if self._read > INFLATE_FLOOR else EARLY_RATIO
            if self._read > ratio * consumed:
                raise ReaderError(
                    f"the gzip data inflates more than {ratio} times (to "
                    f"over {_mib(self._read)} from {consumed} bytes; a gzip "
                    "bomb?); gunzip it and read the plain file if it is real"
                )
        return n

    def close(self) -> None:
        self._gz.close()
        super().close()


def is_gzip(path) -> bool:
    """Whether the file starts with the gzip magic bytes (sniffed, not the suffix)."""
    with open(path, "rb") as raw:
        return raw.read(2) == GZIP_MAGIC


def open_bounded(path):
    """A binary stream of a plain or gzipped file (sniffed); a gzipped one
    raises a :class:`~seq2seq_pose.ReaderError` once it has inflated more
    than ``INFLATE_FLOOR`` bytes and ``INFLATE_RATIO`` times the gzip bytes
    read."""
    if not is_gzip(path):
        return open(path, "rb")
    gz = gzip.open(path, "rb")
    return io.BufferedReader(_Bounded(gz, os.stat(path).st_size), 1 << 16)


def gunzip(raw: bytes) -> bytes:
    """``raw`` itself, or, if gzipped, its inflated bytes within the bounds
    of :func:`open_bounded`; corrupt gzip data is a ReaderError."""
    if raw[:2] != GZIP_MAGIC:
        return raw
    gz = gzip.GzipFile(fileobj=io.BytesIO(raw), mode="rb")
    try:
        with io.BufferedReader(_Bounded(gz, len(raw)), 1 << 16) as fh:
            return fh.read()
    except (OSError, EOFError, zlib.error) as exc:  # corrupt or truncated gzip
        raise ReaderError(f"corrupt or truncated gzip data ({exc})") from None


def read_bytes(path) -> bytes:
    """The bytes of a plain or gzipped file (sniffed), gzip within the bounds
    of :func:`open_bounded`; corrupt gzip data is a ReaderError too.

    Examples
    --------
    >>> import gzip, pathlib, tempfile
    >>> bomb = pathlib.Path(tempfile.mkdtemp()) / "bomb.csv.gz"
    >>> _ = bomb.write_bytes(gzip.compress(bytes(INFLATE_FLOOR + 1)))
    >>> read_bytes(bomb)
    Traceback (most recent call last):
    ...
    seq2seq_pose.exceptions.ReaderError: the gzip data inflates more than 100 times ...
    """
    try:
        with open_bounded(path) as fh:
            return fh.read()
    except (OSError, EOFError, zlib.error) as exc:  # corrupt or truncated gzip
        raise ReaderError(f"corrupt or truncated gzip data ({exc})") from None


def text_lines(path, encoding: str = "latin-1"):
    """``(line number, line)`` of the non-blank lines of a plain or gzipped
    text file, within bounds (lines without their end of line).

    Raises a :class:`~seq2seq_pose.ReaderError` (without the file name: the
    caller adds it) for a line longer than ``MAX_LINE`` characters, gzip data
    past the bounds of :func:`open_bounded`, and corrupt gzip data. Read in
    blocks, so that millions of blank lines cost little.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> log = pathlib.Path(tempfile.mkdtemp()) / "run.log"
    >>> _ = log.write_text("ODOM 1\\n\\nODOM 2\\n")
    >>> list(text_lines(log))
    [(1, 'ODOM 1'), (3, 'ODOM 2')]
    >>> _ = log.write_text("ODOM 1\\n" + "0" * (MAX_LINE + 1))
    >>> list(text_lines(log))
    Traceback (most recent call last):
    ...
    seq2seq_pose.exceptions.ReaderError: line 2 is longer than 1048576 characters ...
    """
    lineno, carry = 0, ""

    def too_long(number):
        return ReaderError(
            f"line {number} is longer than {MAX_LINE} characters (a text log's "
            "lines have a few thousand; not a text log?)"
        )

    try:
        with open_bounded(path) as fh:
            decoder = codecs.getincrementaldecoder(encoding)()
            while True:
                block = fh.read(1 << 20)
                lines = (carry + decoder.decode(block, final=not block)).split("\n")
                carry = lines.pop() if block else ""
                for line in lines:
                    lineno += 1
                    if len(line) > MAX_LINE:
                        raise too_long(lineno)
                    if line and not line.isspace():
                        yield lineno, line
                if len(carry) > MAX_LINE:
                    raise too_long(lineno + 1)
                if not block:
                    return
    except (OSError, EOFError, UnicodeError, zlib.error) as exc:  # corrupt gzip
        raise ReaderError(
            f"cannot read past line {lineno} ({type(exc).__name__}: {exc})"
        ) from None
