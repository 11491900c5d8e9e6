"""Per-axis and trajectory errors: RMSE, yaw error, SE(2) alignment, ATE, RPE."""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import NamedTuple

import numpy as np

from .. import geometry
from ..geometry import angle_difference, wrap_angle
from ._checks import _as_array, _columns, _pair, _yaw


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
