"""TUM trajectory files: ``timestamp tx ty tz qx qy qz qw``, one pose a line.

The format of the TUM RGB-D benchmark, read by ``evo`` (``evo_ape tum ...``)
and most SLAM evaluation tools. Planar poses are written with ``tz = 0`` and
the quaternion of a rotation by yaw about z; reading keeps x, y and the yaw
of the quaternion (eq. 3.1) and drops z, roll and pitch.
"""

from __future__ import annotations

import os

import numpy as np
import pandas as pd

from .._angles import quat_to_yaw, yaw_to_quat
from .._atomic import atomic_write, check_target
from ..exceptions import ReaderError
from ..recording import check_topic_frame
from ._files import file_problem

HEADER = "# timestamp tx ty tz qx qy qz qw"


_QUAT = ("qx", "qy", "qz", "qw")


def _poses_array(poses, degrees: bool) -> np.ndarray:
    if isinstance(poses, pd.DataFrame):
        if "yaw" not in poses.columns and set(_QUAT) <= set(poses.columns):
            # an odometry frame: the yaw of its quaternion (radians)
            q = (poses[c].to_numpy(np.float64) for c in _QUAT)
            poses = poses.assign(yaw=quat_to_yaw(*q))
            degrees = False
        missing = [c for c in ("x", "y", "yaw") if c not in poses.columns]
        if missing:
            raise ValueError(
                f"write_tum: poses has no column(s) {missing}; expected x, y and "
                "yaw or qx, qy, qz, qw"
            )
        poses = poses[["x", "y", "yaw"]]
    arr = np.asarray(poses, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(
            f"write_tum: poses must have shape (n, 3) (x, y, yaw), got {arr.shape}"
        )
    if degrees:
        arr = np.column_stack([arr[:, :2], np.radians(arr[:, 2])])
    return arr


def write_tum(
    path, stamps, poses=None, *, degrees: bool = False, overwrite: bool = False
) -> None:
    """Write planar poses as a TUM trajectory file.

    Parameters
    ----------
    path : str or os.PathLike
        File to write, atomically: a failure part-way leaves the old file,
        or nothing.
    stamps : array-like of shape (n,), or a DataFrame of poses
        Stamps in seconds, written with 9 decimals. A DataFrame with a
        ``stamp`` column and the pose columns (what ``PoseModel.predict``
        returns, a ground-truth or an ``odom`` frame) is written whole:
        ``write_tum(path, frame)``.
    poses : array-like of shape (n, 3), or DataFrame with x, y and yaw or
        qx, qy, qz, qw, default=None
        Positions (m) and yaw (radians unless ``degrees``); values written
        with 9 decimals. Left out when ``stamps`` is a frame.
    degrees : bool, default=False
        Yaw given in degrees.
    overwrite : bool, default=False
        Replace an existing file.

    Raises
    ------
    ValueError
        Shapes that do not match, or non-finite values.
    FileExistsError
        ``path`` exists and ``overwrite`` is False.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "est.tum"
    >>> write_tum(path, [0.0, 0.1], [[0.0, 0.0, 0.0], [0.1, 0.0, np.pi / 2]])
    >>> path.read_text().splitlines()[2].split()
    ['0.100000000', '0.100000000', '0.000000000', '0.000000000', '0.000000000',
     '0.000000000', '0.707106781', '0.707106781']
    >>> import pandas as pd
    >>> frame = pd.DataFrame({"stamp": [0.0], "x": 1.0, "y": 2.0, "yaw": 0.0})
    >>> write_tum(path, frame, overwrite=True)
    >>> path.read_text().splitlines()[1].split()[:3]
    ['0.000000000', '1.000000000', '2.000000000']
    """
    if poses is None:
        if not (isinstance(stamps, pd.DataFrame) and "stamp" in stamps.columns):
            raise ValueError(
                "write_tum: give stamps and poses, or one DataFrame with stamp, "
                "x, y and yaw (or qx, qy, qz, qw)"
            )
        stamps, poses = stamps["stamp"], stamps
    check_target(path, overwrite=overwrite, owner="write_tum")
    t = np.asarray(stamps, dtype=np.float64)
    arr = _poses_array(poses, degrees)
    if t.shape != (len(arr),):
        raise ValueError(
            f"write_tum: stamps must have shape ({len(arr)},) like poses, got {t.shape}"
        )
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(arr))):
        raise ValueError("write_tum: stamps and poses must be finite")
    qx, qy, qz, qw = yaw_to_quat(arr[:, 2])
    table = np.column_stack([t, arr[:, 0], arr[:, 1], np.zeros(len(t)), qx, qy, qz, qw])
    with atomic_write(path, "w", overwrite=overwrite, owner="write_tum") as fh:
        np.savetxt(fh, table, fmt="%.9f", delimiter=" ", header=HEADER[2:])


def read_tum(path) -> pd.DataFrame:
    """Read a TUM trajectory file into a frame ``stamp, x, y, yaw``.

    Lines starting with ``#`` and blank lines are skipped. Yaw (radians, in
    (-pi, pi]) comes from the quaternion by eq. 3.1; z, roll and pitch are
    dropped. Stamps follow the stamp policy of the data model (sorted and
    de-duplicated with a :class:`~seq2seq_pose.DataWarning`).

    Parameters
    ----------
    path : str or os.PathLike

    Returns
    -------
    pandas.DataFrame
        Columns ``stamp, x, y, yaw`` (float64).

    Raises
    ------
    ReaderError
        Missing file, no pose, a line without 8 numbers (the message names
        the line), a non-finite value or a zero quaternion.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "est.tum"
    >>> write_tum(path, [0.0, 0.1], [[0.0, 0.0, 0.0], [0.1, 0.0, np.pi / 2]])
    >>> read_tum(path).round(4)
       stamp    x    y     yaw
    0    0.0  0.0  0.0  0.0000
    1    0.1  0.1  0.0  1.5708
    """
    name = os.fspath(path)
    problem = file_problem(name)
    if problem is not None:  # missing, a FIFO, a device, a symlink loop
        raise ReaderError(f"read_tum: cannot read {name!r}: {problem}")
    try:
        with open(name, encoding="utf-8") as fh:
            lines = fh.read().splitlines()
    except OSError as exc:
        raise ReaderError(f"read_tum: cannot read {name!r} ({exc})") from None
    except UnicodeDecodeError:
        raise ReaderError(f"read_tum: {name!r} is not a text file") from None
    rows = []
    for number, line in enumerate(lines, start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        fields = text.replace(",", " ").split()
        odd = next((i for i, v in enumerate(fields) if "_" in v), None)
        if odd is not None:
            raise ReaderError(
                f"read_tum: {name!r} line {number}, field {odd + 1}: "
                f"{fields[odd]!r} is not a number (an underscore)"
            )
        try:
            values = [float(v) for v in fields]
        except ValueError:
            values = []
        if len(values) != 8:
            raise ReaderError(
                f"read_tum: {name!r} line {number}: expected 8 numbers "
                f"'timestamp tx ty tz qx qy qz qw', got {text[:80]!r}"
            )
        rows.append(values)
    if not rows:
        raise ReaderError(f"read_tum: {name!r} has no pose")
    table = np.array(rows)
    bad = ~np.isfinite(table).all(axis=1) | ~np.any(table[:, 4:] != 0, axis=1)
    if bad.any():
        raise ReaderError(
            f"read_tum: {name!r}: {int(bad.sum())} pose(s) with non-finite values "
            "or a zero quaternion"
        )
    frame = pd.DataFrame(
        {
            "stamp": table[:, 0],
            "x": table[:, 1],
            "y": table[:, 2],
            "yaw": quat_to_yaw(*table[:, 4:].T),
        }
    )
    return check_topic_frame(frame, f"TUM file {name!r}")


def write_kitti(path, poses, *, overwrite: bool = False) -> None:
    """Write planar poses as a KITTI odometry file: the 12 numbers of the
    3x4 pose matrix ``[R | t]`` a line (row-major, 9 decimals), no stamps.

    ``poses`` is what :func:`write_tum` takes as its poses: an ``(n, 3)``
    array ``x, y, yaw`` (radians) or a frame with ``x, y`` and ``yaw`` or a
    quaternion. Written atomically.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "est.kitti"
    >>> write_kitti(path, [[1.0, 2.0, 0.0]])
    >>> path.read_text().split()[3], path.read_text().split()[7]
    ('1.000000000', '2.000000000')
    """
    check_target(path, overwrite=overwrite, owner="write_kitti")
    arr = _poses_array(poses, degrees=False)
    c, s = np.cos(arr[:, 2]), np.sin(arr[:, 2])
    zero, one = np.zeros(len(arr)), np.ones(len(arr))
    x, y = arr[:, 0], arr[:, 1]
    rows = np.column_stack([c, -s, zero, x, s, c, zero, y, zero, zero, one, zero])
    with atomic_write(
        path, "w", overwrite=overwrite, owner="write_kitti", newline=""
    ) as fh:
        np.savetxt(fh, rows, fmt="%.9f")
