"""The Freiburg benchmark relation error (Kümmerle et al. 2009)."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from numbers import Real

import numpy as np
import pandas as pd

from .._warnings import external_stacklevel
from ..exceptions import DataWarning
from ..geometry import wrap_angle
from ..recording import require_columns
from ._checks import RELATION_COLUMNS, _as_array, _columns
from ._errors import _relation_errors, _relative


# --------------------------------------------------------------------------
# the Freiburg relation error
# --------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class RelationError:
    """Per-relation errors of :func:`relation_error` and their statistics.

    Attributes
    ----------
    trans : ndarray of shape (n_relations,)
        Absolute translational errors (m).
    rot : ndarray of shape (n_relations,)
        Absolute rotational errors (radians, or degrees if asked).
    n_skipped : int
        Relations left out because a stamp had no pose (``missing="skip"``).
    """

    trans: np.ndarray
    rot: np.ndarray
    n_skipped: int = 0

    @property
    def count(self) -> int:
        """Number of relations scored."""
        return int(self.trans.size)

    trans_mean = property(lambda self: float(np.mean(self.trans)))
    trans_std = property(lambda self: float(np.std(self.trans)))
    trans_sq_mean = property(lambda self: float(np.mean(self.trans**2)))
    trans_sq_std = property(lambda self: float(np.std(self.trans**2)))
    rot_mean = property(lambda self: float(np.mean(self.rot)))
    rot_std = property(lambda self: float(np.std(self.rot)))
    rot_sq_mean = property(lambda self: float(np.mean(self.rot**2)))
    rot_sq_std = property(lambda self: float(np.std(self.rot**2)))

    def summary(self) -> dict[str, float]:
        """Mean and std of the absolute and squared errors, and the counts."""
        names = ("trans", "trans_sq", "rot", "rot_sq")
        out: dict[str, float] = {}
        for name in names:
            out[f"{name}_mean"] = getattr(self, f"{name}_mean")
            out[f"{name}_std"] = getattr(self, f"{name}_std")
        out["count"] = self.count
        out["n_skipped"] = self.n_skipped
        return out


def _relations_array(relations) -> np.ndarray:
    if isinstance(relations, pd.DataFrame):
        require_columns(relations, RELATION_COLUMNS, "relation_error: relations")
        relations = relations[list(RELATION_COLUMNS)]
    rel = _as_array(relations, "relations", poses=False)
    if rel.ndim != 2 or rel.shape[1] != len(RELATION_COLUMNS):
        raise ValueError(
            f"relations must be a DataFrame with columns {list(RELATION_COLUMNS)} "
            f"or an array of shape (n_relations, 5), got shape {rel.shape}"
        )
    return rel


def _match(
    stamps: np.ndarray, order: np.ndarray, t: np.ndarray, tolerance: float
) -> tuple[np.ndarray, np.ndarray]:
    """Index of the stamp nearest to each ``t`` and whether it is within tolerance."""
    sorted_stamps = stamps[order]
    right = np.clip(np.searchsorted(sorted_stamps, t), 1, len(stamps) - 1)
    left = right - 1
    nearer = np.where(
        np.abs(sorted_stamps[left] - t) <= np.abs(sorted_stamps[right] - t),
        left,
        right,
    )
    if len(stamps) == 1:
        nearer = np.zeros_like(nearer)
    found = np.abs(sorted_stamps[nearer] - t) <= tolerance
    return order[nearer], found


def _interpolated(stamps, poses, t, matched, found, degrees: bool):
    """``matched`` poses, with those not ``found`` interpolated at ``t``
    where ``t`` lies inside the span of ``stamps`` (sorted); and which are
    now found."""
    inside = ~found & (t >= stamps[0]) & (t <= stamps[-1])
    if not inside.any():
        return matched, found
    yaw = np.unwrap(poses[:, 2], period=360.0 if degrees else 2 * np.pi)
    at = t[inside]
    out = matched.copy()
    out[inside, 0] = np.interp(at, stamps, poses[:, 0])
    out[inside, 1] = np.interp(at, stamps, poses[:, 1])
    out[inside, 2] = wrap_angle(np.interp(at, stamps, yaw), degrees=degrees)
    return out, found | inside


def relation_error(
    stamps,
    poses=None,
    relations=None,
    *,
    tolerance: float = 1e-3,
    degrees: bool = False,
    missing: str = "raise",
    interpolate: bool = True,
) -> RelationError:
    """The Freiburg benchmark relation error (Kümmerle et al. 2009).

    For each relation ``(t1, t2, delta)``: take the estimated poses at ``t1``
    and ``t2`` (the poses whose stamps are nearest, within ``tolerance``, or
    else, with ``interpolate``, the poses interpolated linearly between the
    two around it: any pose frame on its own stamps, e.g. an odometry topic),
    express pose(t2) in the frame of pose(t1), and compare with ``delta``.
    Translational error: norm of the difference of the (x, y) parts;
    rotational error: absolute wrapped difference of yaw.

    Parameters
    ----------
    stamps : array-like of shape (n_poses,), or a DataFrame of poses
        Stamps (s) of the estimated poses, in any order. A DataFrame with
        ``stamp, x, y`` and ``yaw`` or ``qx, qy, qz, qw`` (what ``predict``
        returns, a ground-truth or an ``odom`` frame) gives stamps and poses
        at once: ``relation_error(frame, relations)``.
    poses : array-like of shape (n_poses, 3), or DataFrame with x, y and yaw
        or qx, qy, qz, qw
        Estimated poses (left out when ``stamps`` is a frame).
    relations : DataFrame with columns t1, t2, x, y, yaw, or array (m, 5)
        As :func:`seq2seq_pose.io.read_relations` returns; yaw in radians.
    tolerance : float, default=1e-3
        Largest |stamp - t| accepted as the same instant (the benchmark's
        relation stamps equal scan stamps to 5e-6 s).
    degrees : bool, default=False
        The poses' yaw, and the rotational errors returned, in degrees.
        The relations' yaw stays in radians, as in the benchmark files.
    missing : {"raise", "skip"}, default="raise"
        A relation whose ``t1`` or ``t2`` has no pose (none within
        ``tolerance`` and, with ``interpolate``, outside the poses' span)
        raises a ``ValueError``, or is left out with a
        :class:`~seq2seq_pose.DataWarning` counting them (``n_skipped``);
        when none is left, it raises in both cases.
    interpolate : bool, default=True
        A stamp with no pose within ``tolerance`` but inside the poses' span
        gets the pose interpolated between its neighbours (yaw unwrapped).
        False: such relations are missing.

    Returns
    -------
    RelationError
        Per-relation errors; ``trans_mean``, ``trans_std``, ``trans_sq_mean``,
        ... ``rot_sq_std``, ``count`` and ``summary()``.

    Examples
    --------
    >>> import pandas as pd
    >>> stamps = [0.0, 1.0]
    >>> poses = [[0.0, 0.0, np.pi / 2], [0.0, 1.0, np.pi / 2]]  # 1 m ahead
    >>> rel = pd.DataFrame({"t1": [0.0], "t2": [1.0], "x": [1.5], "y": [0.0],
    ...                     "yaw": [0.1]})
    >>> err = relation_error(stamps, poses, rel)
    >>> round(err.trans_mean, 6), round(err.rot_mean, 6), err.count
    (0.5, 0.1, 1)
    >>> odom = pd.DataFrame({"stamp": stamps, "x": 0.0, "y": [0.0, 1.0],
    ...                      "qx": 0.0, "qy": 0.0, "qz": np.sqrt(0.5),
    ...                      "qw": np.sqrt(0.5)})
    >>> round(relation_error(odom, rel).trans_mean, 6)
    0.5
    >>> half = pd.DataFrame({"t1": [0.0], "t2": [0.5], "x": [0.5], "y": [0.0],
    ...                      "yaw": [0.0]})  # t2 between two odometry stamps
    >>> round(relation_error(odom, half).trans_mean, 6)
    0.0
    """
    if isinstance(stamps, pd.DataFrame) and "stamp" in stamps.columns:
        if relations is None:
            poses, relations = stamps, poses
        stamps = stamps["stamp"]
    if poses is None or relations is None:
        raise TypeError(
            "relation_error needs (stamps, poses, relations) or (frame, relations)"
        )
    st = _as_array(stamps, "stamps", poses=False)
    if st.ndim != 1:
        raise ValueError(f"stamps must be 1D (n_poses,), got shape {st.shape}")
    pos = _columns(_as_array(poses, "poses"), "poses", 3, "x, y, yaw")
    if len(pos) != len(st):
        raise ValueError(
            f"stamps and poses must have the same length, got {len(st)} and {len(pos)}"
        )
    rel = _relations_array(relations)
    if (
        isinstance(tolerance, bool)
        or not isinstance(tolerance, Real)
        or not tolerance >= 0
    ):
        raise ValueError(
            f"tolerance must be a number >= 0 (seconds), got {tolerance!r}"
        )
    if missing not in ("raise", "skip"):
        raise ValueError(f"missing must be 'raise' or 'skip', got {missing!r}")

    order = np.argsort(st, kind="stable")
    i1, ok1 = _match(st, order, rel[:, 0], tolerance)
    i2, ok2 = _match(st, order, rel[:, 1], tolerance)
    pos1, pos2 = pos[i1], pos[i2]
    if interpolate:
        pos1, ok1 = _interpolated(st[order], pos[order], rel[:, 0], pos1, ok1, degrees)
        pos2, ok2 = _interpolated(st[order], pos[order], rel[:, 1], pos2, ok2, degrees)
    ok = ok1 & ok2
    n_skipped = int(np.sum(~ok))
    if n_skipped:
        first = int(np.flatnonzero(~ok)[0])
        what = (
            f"{n_skipped} of {len(rel)} relation(s) have a stamp with no pose "
            f"within tolerance={tolerance} s (first: relation {first}, "
            f"t1={rel[first, 0]!r}, t2={rel[first, 1]!r}; poses span "
            f"[{st.min()!r}, {st.max()!r}])"
        )
        if missing == "raise" or n_skipped == len(rel):
            advice = (
                "none is left to score"
                if missing == "skip"
                else "pass missing='skip' to leave them out"
            )
            raise ValueError(f"relation_error: {what}; {advice}")
        warnings.warn(
            f"relation_error: {what}; skipped",
            DataWarning,
            stacklevel=external_stacklevel(),
        )
    true = rel[ok][:, 2:]
    if degrees:
        true = np.column_stack([true[:, :2], np.degrees(true[:, 2])])
    est = _relative(pos1[ok], pos2[ok], degrees)
    trans, rot = _relation_errors(true, est, degrees)
    return RelationError(trans=trans, rot=rot, n_skipped=n_skipped)
