"""Read the CSV exports of ``rostopic echo -b run.bag -p /topic > topic.csv``.

Such a file has one row per message and the columns ``%time`` (receive time,
ns), ``field.header.seq``, ``field.header.stamp`` (header stamp, ns),
``field.header.frame_id`` and the message fields flattened with dots, arrays
numbered (``field.ranges0``, ``field.pose.pose.position.x``, ...). The message
type is recognised from the columns and mapped to the same frames as
:func:`~seq2seq_pose.io.read_bag`.
"""

from __future__ import annotations

import io
import os
import warnings
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import pandas as pd

from .._angles import quat_to_yaw
from .._robot import TICKS_PER_REV
from ..exceptions import DataWarning, ReaderError
from ..recording import LASER_ATTRS, check_recording
from ._files import file_problem, is_gzip, read_bytes
from ._frames import (
    check_laser_geometry,
    check_unit_quaternions,
    encoder_frame,
    laser_frame,
    negative_ranges_to_nan,
    odom_frame,
    pose_frame,
    reader_error,
    stamps_from_ns,
    topic_key,
)

STAMP_COLUMN = "field.header.stamp"
_STAMP_LIMIT_NS = 2**32 * 1_000_000_000
_NAN = ["nan", "NaN", "-nan", "NAN"]
_POSE = ("position.x", "position.y", "orientation.x", "orientation.y",
         "orientation.z", "orientation.w")  # fmt: skip
_ODOM_COLUMNS = (
    *(f"field.pose.pose.{f}" for f in _POSE),
    "field.twist.twist.linear.x",
    "field.twist.twist.linear.y",
    "field.twist.twist.angular.z",
)


_LAYOUT_NAMES = {
    "laser": "LaserScan",
    "odom": "Odometry",
    "pose": "PoseStamped",
    "omni_delta": "FourWheelOmniDelta",
    "joint_state": "JointState",
}


def _indexed(columns, prefix: str) -> list[str]:
    """``prefix0, prefix1, ...`` columns present, in index order."""
    found = []
    while f"{prefix}{len(found)}" in columns:
        found.append(f"{prefix}{len(found)}")
    return found


def _layout(columns) -> tuple[str, list[str]]:
    """The message layout of an export and the value columns it needs."""
    ordered, columns = list(columns), set(columns)
    if "field.ranges0" in columns and "field.angle_min" in columns:
        geometry = [f"field.{k}" for k in LASER_ATTRS]
        ranges = _indexed(columns, "field.ranges")
        odd = [c for c in ordered if c.startswith("field.ranges")]
        odd = [c for c in odd if c not in set(ranges)]
        if odd:  # a misspelt or missing column would cut the scan short
            raise ReaderError(
                f"column {odd[0]!r}: expected field.ranges{len(ranges)} after "
                f"field.ranges{len(ranges) - 1} (the ranges columns must be "
                f"numbered field.ranges0, field.ranges1 ... without a gap; the "
                f"{len(odd)} ranges column(s) from there on would be lost)"
            )
        return "laser", geometry + ranges
    if set(_ODOM_COLUMNS) <= columns:
        return "odom", list(_ODOM_COLUMNS)
    for prefix in ("field.pose.pose.", "field.pose."):
        if {prefix + f for f in _POSE} <= columns:
            return "pose", [prefix + f for f in _POSE]
    if "field.dtheta1" in columns:
        return "omni_delta", [f"field.dtheta{k}" for k in range(1, 5)]
    if "field.position0" in columns:
        return "joint_state", _indexed(columns, "field.position")
    raise ReaderError(
        "columns of no supported message type (LaserScan, Odometry, PoseStamped, "
        f"JointState, FourWheelOmniDelta): {sorted(columns)[:8]}"
    )


def _stamps(values: pd.Series) -> np.ndarray:
    """Header stamps (integer ns) -> float64 seconds, or a ReaderError."""
    if not pd.api.types.is_integer_dtype(values.dtype):
        numeric = pd.to_numeric(values, errors="coerce")
        bad = np.flatnonzero(~np.isfinite(numeric.to_numpy(np.float64)))
        if bad.size:
            raise ReaderError(
                f"{STAMP_COLUMN} is not a number at data row {bad[0] + 1} "
                f"({bad.size} row(s))"
            )
        raise ReaderError(
            f"{STAMP_COLUMN} must hold integer nanoseconds, got {values.dtype}"
        )
    raw = values.to_numpy()
    # ROS time is uint32 seconds: beyond 2**32 s (and below 0) a stamp is
    # garbage (2**64 - 1, an unset stamp, would wrap to -1 ns as int64)
    bad = np.flatnonzero((raw < 0) | (raw >= _STAMP_LIMIT_NS))
    if bad.size:
        raise ReaderError(
            f"data row {bad[0] + 1}, column {STAMP_COLUMN!r}: {raw[bad[0]]} ns is "
            f"not a ROS time (0 to 2**32 s); {bad.size} row(s)"
        )
    ns = raw.astype(np.int64)
    return stamps_from_ns(ns // 1_000_000_000, ns % 1_000_000_000)


def _read_one(path: Path, ticks_per_rev) -> pd.DataFrame:
    """One CSV export -> one topic frame."""
    problem = file_problem(path)
    if problem is not None:  # missing, a FIFO, a device, a symlink loop
        raise ReaderError(problem)
    if path.stat().st_size == 0:
        raise ReaderError("the file is empty")
    data = read_bytes(path) if is_gzip(path) else None  # a bomb: ReaderError

    def source():  # read twice below: the header, then the whole table
        return path if data is None else io.BytesIO(data)

    try:
        header = pd.read_csv(source(), nrows=0).columns
    except Exception as exc:
        raise ReaderError(f"not a CSV export ({exc})") from exc
    if STAMP_COLUMN not in header:
        raise ReaderError(
            f"no {STAMP_COLUMN!r} column: read_topic_csv needs the header stamps "
            "of a message with a Header (%time is the receive time)"
        )
    layout, fields = _layout(header)
    missing = [f for f in fields if f not in header]
    if missing:  # recognised by one column, lacking others its frame needs
        raise ReaderError(
            f"a {_LAYOUT_NAMES[layout]} export needs the column(s) {missing}, "
            "which the header lacks"
        )
    try:
        # All columns (usecols would silently drop extra fields of a row) and
        # no index guessing; only "nan" spellings are NaN, so an empty field
        # (a short row) stays a string and is reported, never a silent NaN.
        with warnings.catch_warnings():
            warnings.simplefilter("error", pd.errors.ParserWarning)
            table = pd.read_csv(
                source(),
                index_col=False,
                engine="c",
                keep_default_na=False,
                na_values=_NAN,
            )
    except Exception as exc:  # a row with too many fields, bad quoting ...
        raise ReaderError(f"malformed CSV ({exc})".strip()) from exc
    if table.empty:
        raise ReaderError("the export has no messages")
    stamps = _stamps(table[STAMP_COLUMN])
    values = _numeric(table, fields)
    if layout == "laser":
        _check_geometry(path, values[:, :4])
    return _frame(layout, stamps, values, ticks_per_rev, str(path))


def _numeric(table: pd.DataFrame, fields: list[str]) -> np.ndarray:
    """The ``fields`` block as float64; a ReaderError at the first bad cell."""
    values = np.empty((len(table), len(fields)))
    for j, name in enumerate(fields):
        column = table[name]
        if not pd.api.types.is_numeric_dtype(column.dtype):
            converted = pd.to_numeric(column, errors="coerce")
            bad = np.flatnonzero((converted.isna() & column.notna()).to_numpy())
            if bad.size:
                raise ReaderError(
                    f"data row {bad[0] + 1}, column {name!r}: "
                    f"{column.iloc[bad[0]]!r} is not a number"
                )
            column = converted
        values[:, j] = column.to_numpy(np.float64)
    return values


def _check_geometry(path: Path, geometry: np.ndarray) -> None:
    """NaN or inf laser geometry is an error; a change between rows a
    warning (the first row's is kept, as read_bag does)."""
    bad = np.argwhere(~np.isfinite(geometry))
    if bad.size:
        row, col = bad[0]
        raise ReaderError(
            f"data row {row + 1}, column 'field.{LASER_ATTRS[col]}': "
            f"{float(geometry[row, col])}; the laser geometry must be finite"
        )
    changed = np.flatnonzero((geometry != geometry[0]).any(axis=1))
    if changed.size:
        warnings.warn(
            f"{path}: the scan geometry changes in {changed.size} row(s) (first "
            f"at data row {changed[0] + 1}); kept that of the first",
            DataWarning,
            stacklevel=4,
        )


def _frame(layout, stamps, values, ticks_per_rev, name) -> pd.DataFrame:
    # The error and warning messages are prefixed with the file and topic.
    if layout == "laser":
        geometry = dict(zip(LASER_ATTRS, values[0, :4]))
        check_laser_geometry(geometry, values.shape[1] - 4, None)
        ranges = negative_ranges_to_nan(values[:, 4:], None, name)
        return laser_frame(stamps, ranges, geometry)
    if layout == "odom":
        check_unit_quaternions(values[:, 2:6], None)
        return odom_frame(stamps, values)
    if layout == "pose":
        check_unit_quaternions(values[:, 2:6], None)
        yaw = quat_to_yaw(*values[:, 2:6].T)
        return pose_frame(stamps, np.column_stack([values[:, :2], yaw]))
    if values.shape[1] != 4:
        raise ReaderError(
            f"JointState with {values.shape[1]} positions; expected the 4 wheel "
            "angles of a 4-wheel base"
        )
    scale = ticks_per_rev / (2.0 * np.pi)
    if layout == "omni_delta":
        values = np.cumsum(values, axis=0)
    return encoder_frame(stamps, values * scale)


def csv_topic(path: Path) -> str:
    """Topic of ``<topic>.csv`` or ``<topic>.csv.gz``; ``""`` for other files."""
    for suffix in (".csv", ".csv.gz"):
        if path.name.endswith(suffix) and len(path.name) > len(suffix):
            return path.name[: -len(suffix)]
    return ""


def _sources(mapping_or_folder) -> dict[str, Path]:
    """Frame key -> CSV path, from a mapping or a folder of ``<topic>.csv``."""
    if isinstance(mapping_or_folder, Mapping):
        return {topic_key(t): Path(os.fspath(p)) for t, p in mapping_or_folder.items()}
    folder = Path(os.fspath(mapping_or_folder))
    if not folder.is_dir():
        raise reader_error(folder, "not a folder of <topic>.csv files")
    found = {csv_topic(p): p for p in sorted(folder.iterdir()) if csv_topic(p)}
    if not found:
        raise reader_error(folder, "the folder has no .csv files")
    return found


def read_topic_csv(mapping_or_folder, *, ticks_per_rev=TICKS_PER_REV):
    """Read ``rostopic echo -p`` CSV exports into a recording.

    Parameters
    ----------
    mapping_or_folder : dict of str to path, or path
        Topic -> CSV file (``{"/scan": "scan.csv"}``; the frame key is the
        topic without its leading ``/``, other ``/`` as ``_``), or a folder
        whose ``<key>.csv`` (or ``<key>.csv.gz``) files are read as topic
        ``key``.
    ticks_per_rev : float, default=27592
        Encoder counts per wheel turn (for JointState and FourWheelOmniDelta
        exports, which hold radians).

    Returns
    -------
    recording : dict of str to pandas.DataFrame
        Frames as :func:`~seq2seq_pose.io.read_bag` returns them, stamped by
        ``field.header.stamp``. Ranges are the exported decimal values (the
        export prints float32 ranges to float32 precision).

    Raises
    ------
    ReaderError
        A missing, empty or malformed file, one without ``field.header.stamp``
        or whose columns match no supported message type; the message names
        the file.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> text = ("%time,field.header.seq,field.header.stamp,field.header.frame_id,"
    ...         "field.pose.position.x,field.pose.position.y,field.pose.position.z,"
    ...         "field.pose.orientation.x,field.pose.orientation.y,"
    ...         "field.pose.orientation.z,field.pose.orientation.w\\n"
    ...         "1500000000,0,1000000000,map,1.0,2.0,0.0,0.0,0.0,0.0,1.0\\n")
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     _ = (pathlib.Path(tmp) / "ground_truth.csv").write_text(text)
    ...     read_topic_csv(tmp)["ground_truth"]
       stamp    x    y  yaw
    0    1.0  1.0  2.0  0.0
    """
    frames = {}
    for key, path in _sources(mapping_or_folder).items():
        try:
            frames[key] = _read_one(path, ticks_per_rev)
        except ReaderError as exc:
            raise reader_error(path, f"topic {key!r}: {exc}") from exc.__cause__
    return check_recording(frames)
