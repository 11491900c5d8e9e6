"""Trajectory metrics for planar poses ``(x, y, yaw)``, and scorers for grid search.

Pure, typed functions over arrays (evo's ``evo/core/metrics.py`` is the model,
restricted to SE(2)):

- per-axis errors: :func:`rmse`, :func:`euclidean_error`, :func:`yaw_error`,
  :func:`yaw_rmse` (angles wrapped, so 179 deg vs -179 deg is 2 deg off);
- trajectory errors: :func:`align_se2` (closed-form 2D Umeyama / Kabsch),
  :func:`ate` (absolute trajectory error) and :func:`rpe` (relative pose
  error);
- the Freiburg SLAM benchmark metric: :func:`relation_error` (Kümmerle et al.
  2009) over the ``t1, t2, x, y, yaw`` relations of
  :func:`seq2seq_pose.io.read_relations`;
- scorers for ``GridSearchCV(scoring=...)``: :data:`rmse_scorer`,
  :data:`ate_scorer`, :data:`yaw_rmse_scorer`, :data:`yaw_rmse_degrees_scorer`
  and :func:`get_scorer` by name.

Conventions: poses are arrays of shape ``(n, 3)`` (``x, y, yaw``, yaw in
radians unless ``degrees=True``) or DataFrames with ``x, y, yaw`` columns;
position-only functions take ``(n, 2)`` or use the first two columns. Every
standard deviation is the population one (``ddof=0``), as evo and the
Freiburg tools report. Errors of the inputs raise ``ValueError`` naming the
argument.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from numbers import Real
from types import MappingProxyType
from typing import NamedTuple

import numpy as np
import pandas as pd
from sklearn.metrics import get_scorer as _sklearn_get_scorer
from sklearn.metrics import make_scorer

from . import geometry
from ._warnings import external_stacklevel
from .exceptions import DataWarning
from .geometry import angle_difference, wrap_angle
from .preprocessing._sync import SyncTopics
from .recording import QUAT_FIELDS, STAMP, require_columns, yaw_of

__all__ = [
    "ErrorStats",
    "RelationError",
    "SCORERS",
    "SE2Alignment",
    "align_se2",
    "ate",
    "ate_scorer",
    "euclidean_error",
    "get_scorer",
    "get_scorer_names",
    "poses_at",
    "relation_error",
    "rmse",
    "rmse_scorer",
    "rpe",
    "yaw_error",
    "yaw_rmse",
    "yaw_rmse_degrees_scorer",
    "yaw_rmse_scorer",
]

RELATION_COLUMNS = ("t1", "t2", "x", "y", "yaw")


# --------------------------------------------------------------------------
# input checks
# --------------------------------------------------------------------------


def _as_array(values, name: str, poses: bool = True) -> np.ndarray:
    if poses and isinstance(values, pd.DataFrame) and {"x", "y"} <= set(values.columns):
        if "yaw" not in values.columns and set(QUAT_FIELDS) <= set(values.columns):
            # an odometry frame: yaw of its quaternion (eq. 3.1)
            values = values[["x", "y"]].assign(yaw=yaw_of(values))
        cols = ["x", "y", "yaw"] if "yaw" in values.columns else ["x", "y"]
        values = values[cols]
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name} must be numeric ({exc})") from None
    if arr.ndim not in (1, 2) or arr.shape[0] == 0:
        raise ValueError(
            f"{name} must be a non-empty 1D or 2D array, got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        raise ValueError(
            f"{name} has {int(np.sum(~np.isfinite(arr)))} non-finite values"
        )
    return arr


def _pair(a, b, name_a: str, name_b: str) -> tuple[np.ndarray, np.ndarray]:
    """Two arrays of one shape, or an error naming both."""
    a, b = _as_array(a, name_a), _as_array(b, name_b)
    if a.shape != b.shape:
        raise ValueError(
            f"{name_a} and {name_b} must have the same shape, got {a.shape} and "
            f"{b.shape}"
        )
    return a, b


def _columns(arr: np.ndarray, name: str, n: int, what: str) -> np.ndarray:
    """The first ``n`` columns of a 2D ``arr`` (needs at least ``n``)."""
    if arr.ndim != 2 or arr.shape[1] < n:
        raise ValueError(
            f"{name} must have shape (n_samples, {n}) or more columns ({what}), "
            f"got {arr.shape}"
        )
    return arr[:, :n]


def _yaw(arr: np.ndarray, name: str) -> np.ndarray:
    if arr.ndim == 2 and arr.shape[1] == 1:
        return arr[:, 0]
    if arr.ndim != 1:
        raise ValueError(
            f"{name} must be 1D (n_samples,) or (n_samples, 1), got {arr.shape}"
        )
    return arr


# --------------------------------------------------------------------------
# statistics
# --------------------------------------------------------------------------
def _rms(values: np.ndarray, axis=None) -> np.ndarray:
    """Root mean square along ``axis``, scaled by the largest magnitude so that
    no square overflows (or underflows) for finite values: errors of 1e200 give
    1e200, not inf."""
    scale = np.max(np.abs(values), axis=axis, keepdims=True)
    scale = np.where(scale > 0, scale, 1.0)
    scaled = values / scale
    rms = np.sqrt(np.mean(scaled * scaled, axis=axis, keepdims=True)) * scale
    return np.squeeze(rms, axis=axis) if axis is not None else rms.reshape(())


def _difference(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, float]:
    """``(a - b) / factor`` and ``factor``: halved where the difference of
    finite values would overflow (1e308 - -1e308)."""
    with np.errstate(over="ignore"):
        d = a - b
    if np.isinf(d).any():
        return a * 0.5 - b * 0.5, 2.0
    return d, 1.0


@dataclass(frozen=True)
class ErrorStats:
    """Summary of an error series (``std`` with ``ddof=0``).

    Examples
    --------
    >>> ErrorStats.from_errors([3.0, 4.0]).rmse.__round__(4)
    3.5355
    """

    rmse: float
    mean: float
    median: float
    std: float
    min: float
    max: float
    n: int

    @classmethod
    def from_errors(cls, errors) -> ErrorStats:
        """Statistics of ``errors`` (1D, at least one value)."""
        e = np.asarray(errors, dtype=np.float64).ravel()
        if e.size == 0:
            raise ValueError("no errors to summarize (empty series)")
        scale = float(np.max(np.abs(e))) or 1.0  # squares of e / scale stay finite
        return cls(
            rmse=float(_rms(e)),
            mean=float(np.mean(e)),
            median=float(np.median(e)),
            std=float(np.std(e / scale) * scale),
            min=float(np.min(e)),
            max=float(np.max(e)),
            n=int(e.size),
        )

    def as_dict(self) -> dict[str, float]:
        """The statistics as a plain dict."""
        return asdict(self)


# --------------------------------------------------------------------------
# per-axis errors
# --------------------------------------------------------------------------
def rmse(y_true, y_pred) -> float | np.ndarray:
    """Root mean squared error per axis (column).

    Parameters
    ----------
    y_true, y_pred : array-like of shape (n_samples,) or (n_samples, n_axes)

    Returns
    -------
    float for 1D inputs, else ndarray of shape (n_axes,).

    Examples
    --------
    >>> rmse([0.0, 0.0], [3.0, 4.0]).__round__(4)
    3.5355
    >>> rmse([[0.0, 0.0], [0.0, 0.0]], [[1.0, 2.0], [1.0, 2.0]]).tolist()
    [1.0, 2.0]
    """
    t, p = _pair(y_true, y_pred, "y_true", "y_pred")
    d, factor = _difference(p, t)
    out = _rms(d, axis=0) * factor
    return float(out) if out.ndim == 0 else out


def euclidean_error(xy_true, xy_pred) -> np.ndarray:
    """Distance between true and predicted positions, per sample (thesis fig. 4.14).

    Parameters
    ----------
    xy_true, xy_pred : array-like of shape (n_samples, 2) or (n_samples, 3)
        Positions (a yaw column, if any, is ignored).

    Returns
    -------
    ndarray of shape (n_samples,)

    Examples
    --------
    >>> euclidean_error([[0.0, 0.0], [1.0, 1.0]], [[3.0, 4.0], [1.0, 1.0]]).tolist()
    [5.0, 0.0]
    """
    t, p = _pair(xy_true, xy_pred, "xy_true", "xy_pred")
    t = _columns(t, "xy_true", 2, "x, y")
    p = _columns(p, "xy_pred", 2, "x, y")
    return np.hypot(*(p - t).T)


def yaw_error(yaw_true, yaw_pred, degrees: bool = False) -> np.ndarray:
    """Signed orientation error ``yaw_pred - yaw_true``, wrapped.

    Parameters
    ----------
    yaw_true, yaw_pred : array-like of shape (n_samples,) or (n_samples, 1)
    degrees : bool, default=False
        Angles in degrees (wrapped into (-180, 180]) rather than radians.

    Returns
    -------
    ndarray of shape (n_samples,)

    Examples
    --------
    >>> yaw_error([179.0, 0.0], [-179.0, 10.0], degrees=True).tolist()
    [2.0, 10.0]
    """
    t, p = _pair(yaw_true, yaw_pred, "yaw_true", "yaw_pred")
    return np.atleast_1d(
        angle_difference(_yaw(p, "yaw_pred"), _yaw(t, "yaw_true"), degrees)
    )


def yaw_rmse(yaw_true, yaw_pred, degrees: bool = False) -> float:
    """Root mean squared wrapped orientation error.

    Examples
    --------
    >>> yaw_rmse([179.0, 0.0], [-179.0, 2.0], degrees=True)
    2.0
    """
    e = yaw_error(yaw_true, yaw_pred, degrees)
    return float(np.sqrt(np.mean(e * e)))


# --------------------------------------------------------------------------
# trajectory errors
# --------------------------------------------------------------------------
class SE2Alignment(NamedTuple):
    """Result of :func:`align_se2`: ``aligned = est @ rotation.T + translation``."""

    rotation: np.ndarray
    translation: np.ndarray
    aligned: np.ndarray
    angle: float


def _rotation(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def align_se2(traj_est, traj_ref) -> SE2Alignment:
    """Rigid 2D alignment (rotation + translation) of ``traj_est`` onto ``traj_ref``.

    The least-squares solution of Umeyama (1991) without scale, in closed
    form for the plane: with both trajectories centred on their means,
    ``angle = atan2(sum(e x r), sum(e . r))``, so no reflection can come out.
    With fewer than two distinct positions the rotation is the identity.

    Parameters
    ----------
    traj_est, traj_ref : array-like of shape (n_samples, 2) or (n_samples, 3)
        Associated positions (row i of one matches row i of the other). A
        yaw column of ``traj_est`` is rotated too (radians, wrapped).

    Returns
    -------
    SE2Alignment
        ``(rotation (2, 2), translation (2,), aligned, angle)``; ``aligned``
        has the shape of ``traj_est``.

    Examples
    --------
    >>> ref = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    >>> est = ref @ np.array([[0.0, 1.0], [-1.0, 0.0]]) + [5.0, 0.0]  # +90 deg
    >>> R, t, aligned, angle = align_se2(est, ref)
    >>> round(float(np.degrees(angle)), 6), np.allclose(aligned, ref)
    (-90.0, True)
    """
    est, ref = _as_array(traj_est, "traj_est"), _as_array(traj_ref, "traj_ref")
    est_xy = _columns(est, "traj_est", 2, "x, y")
    ref_xy = _columns(ref, "traj_ref", 2, "x, y")
    if len(est_xy) != len(ref_xy):
        raise ValueError(
            f"traj_est and traj_ref must have the same number of poses, got "
            f"{len(est_xy)} and {len(ref_xy)}"
        )
    mu_e, mu_r = est_xy.mean(axis=0), ref_xy.mean(axis=0)
    e, r = est_xy - mu_e, ref_xy - mu_r
    cross = float(np.sum(e[:, 0] * r[:, 1] - e[:, 1] * r[:, 0]))
    dot = float(np.sum(e * r))
    angle = float(np.arctan2(cross, dot))
    rot = _rotation(angle)
    trans = mu_r - rot @ mu_e
    aligned = est.copy()
    aligned[:, :2] = est_xy @ rot.T + trans
    if est.shape[1] >= 3:
        aligned[:, 2] = wrap_angle(est[:, 2] + angle)
    return SE2Alignment(rot, trans, aligned, angle)


def ate(poses_true, poses_pred, align: bool = False) -> ErrorStats:
    """Absolute trajectory error: statistics of the position errors.

    Parameters
    ----------
    poses_true, poses_pred : array-like of shape (n_samples, 2) or (n_samples, 3)
        Associated poses (positions used).
    align : bool, default=False
        First align ``poses_pred`` onto ``poses_true`` with :func:`align_se2`
        (evo's ``--align``); False compares the raw frames, as the thesis.

    Returns
    -------
    ErrorStats

    Examples
    --------
    >>> ate([[0.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [1.0, 1.0]]).rmse
    1.0
    >>> ate([[0.0, 0.0], [1.0, 0.0]], [[0.0, 1.0], [1.0, 1.0]], align=True).rmse
    0.0
    """
    t, p = _pair(poses_true, poses_pred, "poses_true", "poses_pred")
    if align:
        p = align_se2(p, t).aligned
    return ErrorStats.from_errors(euclidean_error(t, p))


def _relative(p1: np.ndarray, p2: np.ndarray, degrees: bool) -> np.ndarray:
    """``p2`` expressed in the frame of ``p1`` (rows of x, y, yaw)."""
    if not degrees:
        return geometry.relative(p1, p2)
    # geometry works in radians: the frame's heading is converted, the yaw
    # difference stays in degrees (wrapped at ±180 rather than converted).
    rel = geometry.relative(np.column_stack([p1[:, :2], np.radians(p1[:, 2])]), p2)
    rel[:, 2] = angle_difference(p2[:, 2], p1[:, 2], degrees)
    return rel


def _relation_errors(
    rel_true: np.ndarray, rel_pred: np.ndarray, degrees: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Translational and rotational error of predicted vs true relative poses."""
    trans = np.hypot(*(rel_pred[:, :2] - rel_true[:, :2]).T)
    rot = np.abs(angle_difference(rel_pred[:, 2], rel_true[:, 2], degrees))
    return trans, np.atleast_1d(rot)


def rpe(
    poses_true, poses_pred, delta: int = 1, degrees: bool = False
) -> dict[str, ErrorStats]:
    """Relative pose error over every pair of poses ``delta`` samples apart.

    ``E_i = (Q_i^-1 Q_{i+delta})^-1 (P_i^-1 P_{i+delta})`` (Sturm et al. 2012)
    in SE(2); the translational error is ``|t(E_i)|`` (the norm of the
    difference of the relative motions), the rotational one ``|yaw(E_i)|``.
    All overlapping pairs are used (evo's ``--all_pairs``).

    Parameters
    ----------
    poses_true, poses_pred : array-like of shape (n_samples, 3)
        Associated poses ``x, y, yaw``.
    delta : int, default=1
        Pair distance in samples, ``1 <= delta < n_samples``.
    degrees : bool, default=False
        Yaw (and the rotational error) in degrees.

    Returns
    -------
    dict
        ``{"trans": ErrorStats, "rot": ErrorStats}``.

    Examples
    --------
    >>> true = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]
    >>> pred = [[0.0, 0.0, 0.0], [1.5, 0.0, 0.0], [2.0, 0.0, 0.0]]
    >>> rpe(true, pred)["trans"].mean
    0.5
    """
    t, p = _pair(poses_true, poses_pred, "poses_true", "poses_pred")
    t = _columns(t, "poses_true", 3, "x, y, yaw")
    p = _columns(p, "poses_pred", 3, "x, y, yaw")
    if isinstance(delta, bool) or not isinstance(delta, int | np.integer):
        raise ValueError(f"delta must be an int, got {delta!r}")
    if not 1 <= delta < len(t):
        raise ValueError(
            f"delta must be in [1, n_samples - 1] = [1, {len(t) - 1}], got {delta}"
        )
    rel_t = _relative(t[:-delta], t[delta:], degrees)
    rel_p = _relative(p[:-delta], p[delta:], degrees)
    trans, rot = _relation_errors(rel_t, rel_p, degrees)
    return {"trans": ErrorStats.from_errors(trans), "rot": ErrorStats.from_errors(rot)}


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


def relation_error(
    stamps,
    poses=None,
    relations=None,
    *,
    tolerance: float = 1e-3,
    degrees: bool = False,
    missing: str = "raise",
) -> RelationError:
    """The Freiburg benchmark relation error (Kümmerle et al. 2009).

    For each relation ``(t1, t2, delta)``: take the estimated poses at ``t1``
    and ``t2`` (the poses whose stamps are nearest, within ``tolerance``),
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
        A relation whose ``t1`` or ``t2`` has no pose within ``tolerance``
        raises a ``ValueError``, or is left out with a
        :class:`~seq2seq_pose.DataWarning` counting them (``n_skipped``);
        when none is left, it raises in both cases.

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
            raise ValueError(
                f"relation_error: {what}; pass missing='skip' to leave them out"
            )
        warnings.warn(
            f"relation_error: {what}; skipped",
            DataWarning,
            stacklevel=external_stacklevel(),
        )
    true = rel[ok][:, 2:]
    if degrees:
        true = np.column_stack([true[:, :2], np.degrees(true[:, 2])])
    est = _relative(pos[i1[ok]], pos[i2[ok]], degrees)
    trans, rot = _relation_errors(true, est, degrees)
    return RelationError(trans=trans, rot=rot, n_skipped=n_skipped)


# --------------------------------------------------------------------------
# scorers
# --------------------------------------------------------------------------
def _mean_rmse(y_true, y_pred) -> float:
    return float(np.mean(rmse(y_true, y_pred)))


def _ate_rmse(y_true, y_pred) -> float:
    return ate(y_true, y_pred).rmse


rmse_scorer = make_scorer(_mean_rmse, greater_is_better=False)
"""Scorer: minus the RMSE averaged over the output axes."""

ate_scorer = make_scorer(_ate_rmse, greater_is_better=False)
"""Scorer: minus the RMSE of the position errors (targets x, y first)."""

yaw_rmse_scorer = make_scorer(yaw_rmse, greater_is_better=False)
"""Scorer: minus the wrapped yaw RMSE, targets in radians."""

yaw_rmse_degrees_scorer = make_scorer(yaw_rmse, greater_is_better=False, degrees=True)
"""Scorer: minus the wrapped yaw RMSE, targets in degrees (``QuatToYaw`` default)."""

SCORERS: Mapping[str, Callable] = MappingProxyType(
    {
        "neg_rmse": rmse_scorer,
        "neg_ate": ate_scorer,
        "neg_yaw_rmse": yaw_rmse_scorer,
        "neg_yaw_rmse_degrees": yaw_rmse_degrees_scorer,
    }
)


def get_scorer_names() -> list[str]:
    """Names :func:`get_scorer` knows besides scikit-learn's.

    Examples
    --------
    >>> get_scorer_names()
    ['neg_ate', 'neg_rmse', 'neg_yaw_rmse', 'neg_yaw_rmse_degrees']
    """
    return sorted(SCORERS)


def get_scorer(name: str) -> Callable:
    """A scorer by name: ours (:func:`get_scorer_names`), else scikit-learn's.

    Examples
    --------
    >>> get_scorer("neg_ate") is ate_scorer
    True
    >>> get_scorer("r2")
    make_scorer(r2_score, response_method='predict')
    """
    if not isinstance(name, str) and not callable(name) and name is not None:
        raise ValueError(
            f"get_scorer: name must be a scorer name (str), a callable or None, "
            f"got {name!r}"
        )
    if name in SCORERS:
        return SCORERS[name]
    try:
        return _sklearn_get_scorer(name)
    except ValueError:
        raise ValueError(
            f"unknown scorer {name!r}: use one of {get_scorer_names()} or a "
            "scikit-learn scorer name (sklearn.metrics.get_scorer_names())"
        ) from None


def poses_at(stamps: np.ndarray, poses: pd.DataFrame) -> pd.DataFrame:
    """``poses`` (``stamp, x, y, yaw``) at ``stamps``, nearest message first.

    Examples
    --------
    >>> poses = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0],
    ...                       "y": [0.0, 0.0], "yaw": [0.0, 0.5]})
    >>> poses_at(np.array([0.9]), poses).to_numpy().tolist()
    [[1.0, 0.0, 0.5]]
    """
    frame = SyncTopics(reference="ref", method="nearest").fit_transform(
        {"ref": pd.DataFrame({STAMP: stamps}), "pose": poses}
    )
    return frame[["pose.x", "pose.y", "pose.yaw"]].set_axis(["x", "y", "yaw"], axis=1)
