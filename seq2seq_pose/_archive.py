"""The container of a model file: a zip archive opened safely.

Every cap is checked on the declared sizes before anything is inflated, and
a file that is not one (a FIFO, a directory, a device, a symlink loop, a
truncated zip, a pickle) is named for what it is in one line.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import stat
import struct
import zipfile
import zlib
from pathlib import Path

from ._version import __version__
from .exceptions import ReaderError

FORMAT = "seq2seq_pose.model"
READ_VERSIONS = (1, 2)
METADATA = "metadata.json"
PAYLOAD = "model.skops"  # format version 1
STATE = "model.json"  # format version 2, beside arrays/N.npy

# Caps checked on the declared sizes before anything is inflated (zipfile
# never inflates an entry beyond its declared size). They bound what a file
# in all may inflate to, not the ratio of one entry, so a degenerate but valid
# model (a scaler fitted on zeros: arrays that compress 1000:1) loads, while
# a few MB that would inflate to GiBs, or one entry referenced 3000 times by
# the central directory, is refused at once.
MAX_ENTRIES = 10_000  # a model holds a few per array
MAX_MEMBER_BYTES = 1 << 30  # 1 GiB, one entry
MAX_METADATA_BYTES = 8 << 20  # metadata.json
# The JSON of the model: parsing it costs memory and (skops) time in
# proportion. save_model never writes a larger model.json; a skops schema of a
# file written before format version 2 (its networks' whole training history,
# indented) may be larger: load_model(path, trusted=True) reads one.
MAX_SCHEMA_BYTES = 8 << 20  # model.json
MAX_SKOPS_SCHEMA_BYTES = 8 << 20  # schema.json inside model.skops
# All entries together (the skops payload's inner ones too): at most
# TOTAL_FLOOR, or TOTAL_RATIO times the file's size, and never MAX_TOTAL_BYTES.
# Real models inflate about 1.1 times (float arrays) to 10 times (JSON).
TOTAL_FLOOR = 128 << 20
TOTAL_RATIO = 20
MAX_TOTAL_BYTES = 4 << 30


def _mib(n: int) -> str:
    return f"{n / (1 << 20):.1f} MiB"


def _declared_entries(data: bytes | None, fh=None) -> int | None:
    """The entry count of a zip's end record, read before zipfile parses its
    central directory (which costs memory per entry); None if not found."""
    if fh is not None:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        fh.seek(max(0, size - (1 << 16) - 22))
        tail = fh.read()
    else:
        tail = data[-(1 << 16) - 22 :]
    at = tail.rfind(b"PK\x05\x06")
    if at < 0 or len(tail) < at + 22:
        return None
    entries = struct.unpack("<H", tail[at + 10 : at + 12])[0]
    if entries != 0xFFFF or at < 20 or tail[at - 20 : at - 16] != b"PK\x06\x07":
        return entries
    offset = struct.unpack("<Q", tail[at - 12 : at - 4])[0]  # the zip64 record
    if fh is not None:
        fh.seek(offset)
        record = fh.read(56)
    else:
        record = data[offset : offset + 56]
    if len(record) < 40 or record[:4] != b"PK\x06\x06":
        return None
    return struct.unpack("<Q", record[32:40])[0]


class _Budget:
    """What the entries of a model file, inner ones included, may inflate to
    in all."""

    def __init__(self, path, size: int):
        self.path = path
        self.size = size
        self.limit = min(MAX_TOTAL_BYTES, max(TOTAL_FLOOR, TOTAL_RATIO * size))
        self.used = 0

    def spend(self, n: int, where: str) -> None:
        self.used += n
        if self.used > self.limit:
            raise ReaderError(
                f"{self.path}: its entries{where} would inflate to "
                f"{_mib(self.used)} or more in all, more than the "
                f"{_mib(self.limit)} a model file of {_mib(self.size)} may hold "
                "(real models inflate about 1 to 10 times); refused (a zip bomb?)"
            )


def _check_members(
    path, infos, budget: _Budget, where: str = "", trusted: bool = False
) -> None:
    """Refuse a zip whose entries would inflate beyond the caps, or that
    references one entry's data more than once (fan-out)."""
    inside = f" (inside {where})" if where else ""
    if len(infos) > MAX_ENTRIES:
        raise ReaderError(
            f"{path}: {len(infos)} entries{inside}, more than a model file "
            f"holds ({MAX_ENTRIES}); refused"
        )
    names = [i.filename for i in infos]
    if len(set(names)) != len(names):
        twice = sorted({n for n in names if names.count(n) > 1})[:3]
        raise ReaderError(
            f"{path}: entries{inside} named twice ({twice}), which save_model "
            "never writes; refused (a zip bomb or a damaged file)"
        )
    # Each entry's data lies between its local header and the next entry's:
    # one that overlaps the next shares its data, which a zip bomb does to
    # inflate one compressed block many times.
    spans = sorted(infos, key=lambda i: i.header_offset)
    for one, two in zip(spans, spans[1:]):
        end = one.header_offset + 30 + len(one.orig_filename.encode("utf-8"))
        if end + one.compress_size > two.header_offset:
            raise ReaderError(
                f"{path}: entries {one.filename!r} and {two.filename!r}{inside} "
                "share their data (an entry referenced more than once), which "
                "save_model never writes; refused (a zip bomb?)"
            )
    for info in infos:
        skops_schema = False
        if info.filename == METADATA and not where:
            limit = MAX_METADATA_BYTES
        elif info.filename == STATE and not where:
            limit = MAX_SCHEMA_BYTES
        elif info.filename == "schema.json" and where and not trusted:
            limit, skops_schema = MAX_SKOPS_SCHEMA_BYTES, True
        else:
            limit = MAX_MEMBER_BYTES
        if info.file_size > limit and skops_schema:
            raise ReaderError(
                f"{path}: entry {info.filename!r}{inside} would inflate to "
                f"{_mib(info.file_size)}, more than the {_mib(limit)} this "
                "seq2seq_pose reads from a file it cannot trust; refused (a zip "
                "bomb?). A model file written before format version 2 may hold "
                "that much training history: if you made it yourself, "
                "load_model(path, trusted=True) reads it, and save_model writes "
                "it again, smaller"
            )
        if info.file_size > limit:
            raise ReaderError(
                f"{path}: entry {info.filename!r}{inside} would inflate to "
                f"{_mib(info.file_size)}, more than the {_mib(limit)} a model "
                "file may hold; refused (a zip bomb or not a model file)"
            )
        budget.spend(info.file_size, inside)


def _check_info(path, info: dict) -> None:
    """Refuse ``metadata.json`` fields of the wrong type or version."""
    version = info.get("format_version")
    if type(version) is not int:
        raise ReaderError(
            f"{path}: metadata.json: format_version must be an integer, got "
            f"{str(version)[:80]!r}"
        )
    if version not in READ_VERSIONS:
        known = " and ".join(map(str, READ_VERSIONS))
        raise ReaderError(
            f"{path}: model file format_version {version}, this seq2seq_pose "
            f"{__version__} reads format_version {known} only (written by a "
            "newer seq2seq_pose, or damaged)"
        )
    expected = {
        "versions": (dict, "a table of package versions"),
        "user": (dict, "a table (the metadata given to save_model)"),
        "class": (str, "a class path"),
        "classes": (list, "a list of class paths"),
    }
    for key, (kind, what) in expected.items():
        if key not in info:
            raise ReaderError(f"{path}: metadata.json has no {key!r} ({what})")
        if not isinstance(info[key], kind):
            raise ReaderError(
                f"{path}: metadata.json: {key!r} must be {what}, got "
                f"{str(info[key])[:80]!r}"
            )
    bad = [v for v in info["versions"].values() if not isinstance(v, str)]
    bad += [c for c in info["classes"] if not isinstance(c, str)]
    if bad:
        raise ReaderError(
            f"{path}: metadata.json: versions and classes must be text, got "
            f"{str(bad[0])[:80]!r}"
        )


_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISSOCK, "a socket"),
)


def _open_file(path: Path, what: str = "model file"):
    """``path`` opened for reading, once it is an existing regular file; a
    one-line ReaderError naming the cause if not. Never blocks (a FIFO)."""
    try:
        descriptor = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except FileNotFoundError:
        if os.path.islink(path):
            raise ReaderError(
                f"cannot open {what} {path}: a symbolic link to a missing file"
            ) from None
        raise ReaderError(f"no such {what}: {path}") from None
    except PermissionError:
        raise ReaderError(
            f"cannot read {what} {path}: permission denied (no read permission "
            "for this user)"
        ) from None
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            raise ReaderError(
                f"cannot open {what} {path}: a loop of symbolic links ({exc.strerror})"
            ) from None
        if exc.errno == errno.EISDIR:
            raise ReaderError(f"{path} is a directory, not a {what}") from None
        raise ReaderError(f"cannot open {what} {path}: {exc.strerror or exc}") from None
    mode = os.fstat(descriptor).st_mode
    if not stat.S_ISREG(mode):
        os.close(descriptor)
        kind = next((k for test, k in _KINDS if test(mode)), "a special file")
        if kind == "a directory":
            raise ReaderError(f"{path} is a directory, not a {what}")
        raise ReaderError(f"{path} is {kind}, not a regular file: not a {what}")
    with contextlib.suppress(AttributeError, OSError):
        os.set_blocking(descriptor, True)
    return os.fdopen(descriptor, "rb")


# The first bytes of the files a pickle / joblib dump starts with: a pickle
# of protocol 2 or more, or joblib's compressed containers.
_PICKLE_STARTS = (b"\x80", b"\x78", b"\x1f\x8b", b"BZh", b"\xfd7zXZ", b"\x5d\x00")


def _not_a_zip(path, head: bytes, size: int) -> ReaderError | None:
    """The error for a file that is no zip: None for what may be a pickle
    (which ``trusted=True`` loads), else what it is."""
    if size == 0:
        return ReaderError(
            f"{path} is empty (0 bytes): not a model file (a write that failed?)"
        )
    if head.startswith(b"PK\x03\x04"):
        return ReaderError(
            f"{path}: damaged or truncated model file (a zip without its "
            "central directory: cut short, or not copied in full)"
        )
    if head.startswith(_PICKLE_STARTS):
        return None
    return ReaderError(
        f"{path} is not a seq2seq_pose model file (written by save_model)"
    )


class _NotOurs(Exception):
    """Not a file that save_model writes: ``args`` are the ReaderError to
    raise (None: what may be a pickle) and whether ``trusted=True`` may hand
    it to joblib."""


@contextlib.contextmanager
def _opened(path: Path):
    """``(metadata, archive)`` of a checked model file, for the caller to read
    its entries from while the block runs.

    Raises a ReaderError naming the file and the fault when it is missing,
    not a regular file, damaged, truncated, oversized or has wrong metadata;
    :class:`_NotOurs` (with the ReaderError to raise, or None for a possible
    pickle) when it is not a model file at all.
    """
    with _open_file(path) as fh:
        size = os.fstat(fh.fileno()).st_size
        head = fh.read(8)
        try:
            entries = _declared_entries(None, fh)
            if entries is not None and entries > MAX_ENTRIES:
                raise ReaderError(
                    f"{path}: {entries} entries, more than a model file holds "
                    f"({MAX_ENTRIES}); refused"
                )
            fh.seek(0)
            if not zipfile.is_zipfile(fh):
                error = _not_a_zip(path, head, size)
                # what is neither empty nor a cut zip may be a pickle
                raise _NotOurs(error, size > 0 and not head.startswith(b"PK"))
            fh.seek(0)
            with zipfile.ZipFile(fh) as archive:
                infos = archive.infolist()
                names = {i.filename for i in infos}
                if METADATA not in names or not names & {PAYLOAD, STATE}:
                    raise _NotOurs(
                        ReaderError(
                            f"{path} is a zip, but not a seq2seq_pose model file "
                            f"(written by save_model): it has no {METADATA} "
                            f"and {STATE} or {PAYLOAD}"
                        )
                    )
                budget = _Budget(path, size)
                _check_members(path, infos, budget)
                info = _read_json(path, archive, METADATA)
                if not isinstance(info, dict) or info.get("format") != FORMAT:
                    raise _NotOurs(
                        ReaderError(
                            f"{path} is not a seq2seq_pose model file: its "
                            f"{METADATA} does not name the format {FORMAT!r}"
                        )
                    )
                _check_info(path, info)
                need = PAYLOAD if info["format_version"] == 1 else STATE
                if need not in names:
                    raise ReaderError(
                        f"{path}: a model file of format_version "
                        f"{info['format_version']} without its {need!r}"
                    )
                yield info, archive, budget
        except (ReaderError, _NotOurs):
            raise
        except (
            zipfile.BadZipFile,
            zlib.error,
            EOFError,
            OSError,
            ValueError,
            NotImplementedError,  # an unknown compression method
            RuntimeError,  # an encrypted entry
            OverflowError,
            struct.error,
        ) as exc:
            raise ReaderError(
                f"{path}: damaged or truncated model file ({type(exc).__name__}: "
                f"{str(exc)[:200]})"
            ) from None


def _read_json(path, archive, name: str, where: str = ""):
    raw = archive.read(name)
    try:
        return json.loads(raw)
    except RecursionError:
        raise ReaderError(
            f"{path}: {where}{name} is nested too deeply to be what save_model writes"
        ) from None
    except ValueError as exc:
        if name == METADATA and not where:
            raise _NotOurs(
                ReaderError(
                    f"{path} is not a seq2seq_pose model file: its {METADATA} "
                    f"is not JSON ({str(exc)[:80]})"
                )
            ) from None
        raise ReaderError(
            f"{path}: {where}{name} is not JSON ({str(exc)[:80]})"
        ) from None
