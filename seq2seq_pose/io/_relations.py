"""Freiburg SLAM benchmark relations: reader and the relation error.

A ``.relations`` file (Kümmerle et al., "On measuring the accuracy of SLAM
algorithms", Autonomous Robots 27(4), 2009) has one relation per line,
``t1 t2 x y z roll pitch yaw``: the pose at ``t2`` expressed in the frame of
the pose at ``t1`` (s, m, rad; z, roll and pitch are 0 in 2D logs).
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pandas as pd

from .. import geometry
from ..exceptions import RecordingError
from ..geometry import wrap_angle
from ._files import file_problem, parse_float
from ._frames import reader_error

RELATION_FIELDS = ("t1", "t2", "x", "y", "yaw")
_N_FIELDS = 8  # t1 t2 x y z roll pitch yaw


def _is_number(token: str) -> bool:
    try:
        parse_float(token)
    except ValueError:
        return False
    return True


def read_relations(path) -> pd.DataFrame:
    """Read a Freiburg ``.relations`` file.

    Parameters
    ----------
    path : str or path-like
        Lines ``t1 t2 x y z roll pitch yaw``; blank lines and ``#`` comments
        are skipped.

    Returns
    -------
    relations : pandas.DataFrame
        Float64 columns ``t1, t2, x, y, yaw`` in file order.

    Raises
    ------
    ReaderError
        A missing or empty file, or a line that is not 8 finite numbers (its
        number).

    Examples
    --------
    >>> from importlib.resources import files
    >>> path = files("seq2seq_pose.datasets") / "data/intel/intel.relations"
    >>> rel = read_relations(path)
    >>> rel.shape, list(rel.columns)
    ((2984, 5), ['t1', 't2', 'x', 'y', 'yaw'])
    """
    path = Path(os.fspath(path))
    problem = file_problem(path)
    if problem is not None:  # missing, a FIFO, a device, a symlink loop
        raise reader_error(path, problem)
    rows = []
    with path.open("r", encoding="latin-1") as text:
        for lineno, line in enumerate(text, start=1):
            tokens = line.split()
            if not tokens or tokens[0].startswith("#"):
                continue
            if len(tokens) != _N_FIELDS:
                raise reader_error(
                    path,
                    f"line {lineno}: {len(tokens)} fields, expected 8 "
                    "(t1 t2 x y z roll pitch yaw)",
                )
            try:
                values = [parse_float(t) for t in tokens]
            except ValueError:
                bad = next(i for i, t in enumerate(tokens) if not _is_number(t))
                raise reader_error(
                    path,
                    f"line {lineno}: not 8 numbers (t1 t2 x y z roll pitch yaw): "
                    f"field {bad + 1}, {tokens[bad]!r}, is not a number",
                ) from None
            if not all(math.isfinite(v) for v in values):
                raise reader_error(path, f"line {lineno}: a NaN or inf field")
            t1, t2, x, y, _, _, _, yaw = values
            rows.append((t1, t2, x, y, yaw))
    if not rows:
        raise reader_error(path, "no relations in the file")
    return pd.DataFrame(np.array(rows), columns=list(RELATION_FIELDS))


def _lookup(stamps: np.ndarray, query: np.ndarray, tol: float) -> np.ndarray:
    """Index of the stamp nearest to each query; RecordingError beyond ``tol``."""
    if len(stamps) == 0:
        raise RecordingError("no poses to score")
    right = np.clip(np.searchsorted(stamps, query), 0, len(stamps) - 1)
    left = np.maximum(right - 1, 0)
    nearest = np.where(query - stamps[left] <= stamps[right] - query, left, right)
    gap = np.abs(stamps[nearest] - query)
    far = np.flatnonzero(gap > tol)
    if far.size:
        raise RecordingError(
            f"{far.size} relation stamp(s) have no pose within {tol} s, e.g. "
            f"{query[far[0]]!r} (nearest pose {gap[far[0]]:.3g} s away)"
        )
    return nearest


def relation_errors(stamps, poses, relations, *, tol=1e-3):
    """Translational and rotational errors of poses on benchmark relations.

    For each relation ``(t1, t2, x, y, yaw)`` the estimated poses at ``t1``
    and ``t2`` (the pose with the nearest stamp) give the motion
    ``pose(t2)`` in the frame of ``pose(t1)``; the translational error is the
    norm of the difference of its (x, y) with the relation's, the rotational
    error the absolute wrapped difference of the yaws. This is the metric of
    Kümmerle et al. (2009), whose tables report mean and std of both.

    Parameters
    ----------
    stamps : array-like of shape (n,)
        Increasing pose stamps (s).
    poses : array-like of shape (n, 3)
        ``x, y, yaw`` (m, m, rad).
    relations : pandas.DataFrame
        Columns ``t1, t2, x, y, yaw`` (:func:`read_relations`).
    tol : float, default=1e-3
        Largest gap (s) between a relation stamp and the pose used for it.

    Returns
    -------
    translation : ndarray of shape (n_relations,)
        Metres.
    rotation : ndarray of shape (n_relations,)
        Radians, in [0, pi].

    Examples
    --------
    >>> import pandas as pd
    >>> rel = pd.DataFrame({"t1": [0.0], "t2": [1.0], "x": [1.0], "y": [0.0],
    ...                     "yaw": [0.0]})
    >>> poses = [[0.0, 0.0, np.pi / 2], [0.0, 1.1, np.pi / 2]]
    >>> [e.round(3).tolist() for e in relation_errors([0.0, 1.0], poses, rel)]
    [[0.1], [0.0]]
    """
    stamps = np.asarray(stamps, np.float64)
    poses = np.asarray(poses, np.float64)
    if poses.shape != (len(stamps), 3):
        raise RecordingError(
            f"poses must have shape (n_stamps, 3) = ({len(stamps)}, 3), "
            f"got {poses.shape}"
        )
    i = _lookup(stamps, relations["t1"].to_numpy(np.float64), tol)
    j = _lookup(stamps, relations["t2"].to_numpy(np.float64), tol)
    truth = relations[["x", "y", "yaw"]].to_numpy(np.float64)
    rel_x, rel_y = geometry.relative(poses[i], poses[j])[:, :2].T
    translation = np.hypot(rel_x - truth[:, 0], rel_y - truth[:, 1])
    rotation = np.abs(wrap_angle(poses[j, 2] - poses[i, 2] - truth[:, 2]))
    return translation, np.atleast_1d(rotation)
