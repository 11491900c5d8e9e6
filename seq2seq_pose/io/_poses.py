"""Pose files a user gives the command line (``evaluate --poses``, a ground
truth): a CSV ``stamp, x, y, yaw`` (or ``qx, qy, qz, qw``) or a TUM file, read
strictly: ``0_4`` is no number (Python's ``float`` reads it as 4.0), and a
FIFO, a folder, a device or a symlink loop is named as what it is."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pandas as pd

from ..exceptions import ReaderError, Seq2SeqPoseError
from ._files import file_problem, parse_float
from ._frames import reader_error
from ._ground_truth import pose_frame_of
from ._tum import read_tum

_STAMP_ALIASES = ("timestamp", "time", "t", "%time")


def pose_file_kind(path) -> str:
    """``"csv"``, ``"tum"``, ``"carmen"`` or ``"bag"``, by the file name."""
    path = Path(os.fspath(path))
    name = path.name.lower()
    if name.endswith((".csv", ".csv.gz")):
        return "csv"
    if name.endswith((".tum", ".txt")):
        return "tum"
    if name.endswith((".log", ".clf", ".log.gz", ".clf.gz", ".gz")):
        return "carmen"
    if name.endswith((".bag", ".mcap", ".db3")) or path.is_dir():
        return "bag"
    return "tum"


def _strict_numbers(frame: pd.DataFrame, path, lines: np.ndarray) -> None:
    """Refuse a text cell that is no number as a data file writes one."""
    for column in frame.columns:
        values = frame[column]
        if values.dtype.kind in "biuf":
            continue
        for row, cell in enumerate(values.tolist()):
            if isinstance(cell, str):
                try:
                    parse_float(cell.strip())
                except ValueError:
                    raise reader_error(
                        path,
                        f"line {int(lines[row])}, column {column!r}: {cell!r} is "
                        "not a number",
                    ) from None


def read_pose_csv(path) -> pd.DataFrame:
    """``stamp, x, y, yaw`` of a CSV of poses (``stamp`` may be named
    ``timestamp``, ``time``, ``t`` or ``%time``; yaw in radians, or
    ``qx, qy, qz, qw``).

    Raises
    ------
    ReaderError
        Not a CSV, a cell that is no number (``0_4`` included; the message
        names the file, line and column), missing columns, non-finite poses.

    Examples
    --------
    >>> import pathlib, tempfile
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "p.csv"
    >>> _ = path.write_text("stamp,x,y,yaw\\n0.0,0_5,0,0\\n")
    >>> read_pose_csv(path)
    Traceback (most recent call last):
    ...
    seq2seq_pose.exceptions.ReaderError: ...p.csv: line 2, column 'x': '0_5' is not...
    """
    try:
        frame = pd.read_csv(path, skip_blank_lines=False)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeError) as exc:
        raise reader_error(path, f"not a CSV of poses ({exc})") from None
    lines = np.arange(len(frame)) + 2  # the header is line 1
    blank = frame.isna().all(axis=1).to_numpy()
    frame, lines = frame.loc[~blank].reset_index(drop=True), lines[~blank]
    frame = frame.rename(columns=lambda c: str(c).strip().lstrip("#").strip())
    if "stamp" not in frame.columns:
        for alias in _STAMP_ALIASES:
            if alias in frame.columns:
                frame = frame.rename(columns={alias: "stamp"})
                break
    _strict_numbers(frame, path, lines)
    try:
        return pose_frame_of(frame, str(path))
    except Seq2SeqPoseError as exc:
        raise ReaderError(
            f"{exc} (a pose CSV has columns stamp, x, y and yaw (rad) or qx, qy, "
            "qz, qw)"
        ) from None


def read_poses(path, what: str = "poses") -> pd.DataFrame:
    """``stamp, x, y, yaw`` of a CSV or TUM file of poses.

    Parameters
    ----------
    path : str or path-like
    what : str, default="poses"
        What the file is, for the messages (``"ground-truth"`` ...).

    Raises
    ------
    ReaderError
        A missing file, or one that is no regular file (a FIFO, a folder, a
        device, a symlink loop: each named; never read, so never blocking), a
        KITTI or other file without stamps, or what :func:`read_pose_csv` and
        :func:`~seq2seq_pose.io.read_tum` raise.

    Examples
    --------
    >>> read_poses("/dev/zero")
    Traceback (most recent call last):
    ...
    seq2seq_pose.exceptions.ReaderError: /dev/zero: a character device, not a regular...
    """
    path = Path(os.fspath(path))
    problem = file_problem(path)
    if problem is not None:  # missing, a FIFO, a device, a symlink loop
        if problem == "no such file":
            problem = f"no such {what} file"
        else:
            problem += f" (the {what} must be a CSV or TUM file)"
        raise reader_error(path, problem)
    kind = pose_file_kind(path)
    if kind == "csv":
        return read_pose_csv(path)
    if kind == "tum":
        return read_tum(path)
    raise reader_error(
        path,
        f"{what} must be a CSV (stamp, x, y, yaw) or a TUM file; KITTI files have "
        "no stamps",
    )
