"""Dense ground truth from sparse corrected poses and raw odometry."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .. import geometry
from .._angles import quat_to_yaw, wrap_angle
from .._validation import QUAT_FIELDS, STAMP, check_topic_frame, require_columns
from ..exceptions import RecordingError
from ._frames import pose_frame


def _planar(frame, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stamps, ``(n, 2)`` positions and yaw of a pose or odometry frame."""
    frame = check_topic_frame(frame, name)
    require_columns(frame, ["x", "y"], name)
    if "yaw" in frame.columns:
        yaw = frame["yaw"].to_numpy(np.float64)
    elif all(q in frame.columns for q in QUAT_FIELDS):
        yaw = quat_to_yaw(*(frame[q].to_numpy(np.float64) for q in QUAT_FIELDS))
    else:
        raise RecordingError(f"{name}: needs a 'yaw' column or qx, qy, qz, qw")
    xy = frame[["x", "y"]].to_numpy(np.float64)
    bad = ~(np.isfinite(xy).all(axis=1) & np.isfinite(yaw))
    if bad.any():
        raise RecordingError(
            f"{name}: {int(bad.sum())} non-finite pose(s), first at row "
            f"{int(np.flatnonzero(bad)[0])}"
        )
    return frame[STAMP].to_numpy(np.float64), xy, yaw


def pose_frame_of(frame, name: str = "poses") -> pd.DataFrame:
    """A frame of planar poses ``stamp, x, y, yaw`` from any pose-like frame.

    Accepts what the toolkit produces and reads: a pose frame (``stamp, x, y,
    yaw``, e.g. a ground-truth or ``PoseStamped`` topic, ``predict`` output,
    :func:`read_tum`) or an ``Odometry`` frame (``x, y`` and the quaternion
    ``qx, qy, qz, qw``, no ``yaw``): yaw comes from the quaternion (eq. 3.1).
    Other columns are dropped.

    Parameters
    ----------
    frame : pandas.DataFrame
        With ``stamp, x, y`` and ``yaw`` or ``qx, qy, qz, qw``.
    name : str, default="poses"
        Used in error messages (the topic or file).

    Returns
    -------
    poses : pandas.DataFrame
        Float64 ``stamp, x, y, yaw`` (yaw in radians, wrapped into (-pi, pi]),
        stamps strictly increasing (the stamp policy of the data model).

    Raises
    ------
    RecordingError
        No ``stamp``, ``x`` or ``y``; neither ``yaw`` nor a full quaternion;
        non-finite poses.

    Examples
    --------
    >>> import pandas as pd
    >>> odom = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0], "y": 0.0,
    ...                      "qx": 0.0, "qy": 0.0, "qz": [0.0, 1.0],
    ...                      "qw": [1.0, 0.0]})
    >>> pose_frame_of(odom, "odom").round(4)
       stamp    x    y     yaw
    0    0.0  0.0  0.0  0.0000
    1    1.0  1.0  0.0  3.1416
    """
    stamps, xy, yaw = _planar(frame, name)
    return pose_frame(stamps, np.column_stack([xy, wrap_angle(yaw)]))


def _relative(xy_a, yaw_a, xy_b, yaw_b):
    """Pose b in the frame of pose a (yaw difference unwrapped, so that the
    residual spread between anchors keeps whole turns)."""
    rel = geometry.relative(
        np.column_stack([xy_a, yaw_a]), np.column_stack([xy_b, yaw_b])
    )
    return rel[:, :2], yaw_b - yaw_a


def _compose(xy_a, yaw_a, d_xy, d_yaw):
    """Pose a followed by the motion ``(d_xy, d_yaw)`` expressed in its frame
    (yaw unwrapped, as :func:`_relative`)."""
    moved = geometry.compose(
        np.column_stack([xy_a, yaw_a]), np.column_stack([d_xy, d_yaw])
    )
    return moved[:, :2], yaw_a + d_yaw


def anchor_odometry(corrected, odometry, *, stamps=None) -> pd.DataFrame:
    """Dense poses: raw odometry increments anchored on sparse corrected poses.

    Between two consecutive corrected poses ``A_k`` (at ``a_k``) and
    ``A_{k+1}``, the pose at ``t`` is the odometry motion from ``a_k`` to ``t``
    composed onto ``A_k``, ``F(t) = A_k (+) (O(a_k)^-1 (+) O(t))``, plus the
    residual that this dead reckoning leaves at the next anchor,
    ``E_k = A_{k+1} - F(a_{k+1})`` (x, y and wrapped yaw), spread linearly in
    time: ``P(t) = F(t) + (t - a_k) / (a_{k+1} - a_k) * E_k``. So the result
    passes through every corrected pose, is continuous, and between anchors
    follows the shape of the odometry rather than a straight line. Before the
    first and after the last anchor it is the odometry composed onto that
    anchor (no correction).

    Parameters
    ----------
    corrected : pandas.DataFrame
        ``stamp, x, y, yaw`` of the corrected (e.g. SLAM) poses, at least one.
    odometry : pandas.DataFrame
        ``stamp, x, y`` and ``yaw`` or ``qx, qy, qz, qw`` (an ``odom`` frame).
        It is interpolated linearly (yaw unwrapped) to the anchor stamps and
        to ``stamps``, and held at its first / last pose outside its span.
    stamps : array-like, default=None
        Stamps of the poses returned; ``None``: the odometry stamps.

    Returns
    -------
    poses : pandas.DataFrame
        ``stamp, x, y, yaw`` (yaw wrapped into (-pi, pi]), the ground-truth
        layout.

    Raises
    ------
    RecordingError
        Missing columns, non-finite poses, or ``stamps`` not increasing.

    Examples
    --------
    >>> import pandas as pd
    >>> odom = pd.DataFrame({"stamp": [0.0, 1.0, 2.0], "x": [0.0, 1.0, 2.0],
    ...                      "y": 0.0, "yaw": 0.0})
    >>> corrected = pd.DataFrame({"stamp": [0.0, 2.0], "x": [0.0, 2.2],
    ...                           "y": [0.0, 0.0], "yaw": [0.0, 0.0]})
    >>> anchor_odometry(corrected, odom)
       stamp    x    y  yaw
    0    0.0  0.0  0.0  0.0
    1    1.0  1.1  0.0  0.0
    2    2.0  2.2  0.0  0.0
    """
    t_a, xy_a, yaw_a = _planar(corrected, "corrected")
    t_o, xy_o, yaw_o = _planar(odometry, "odometry")
    yaw_o = np.unwrap(yaw_o)
    if stamps is None:
        t = t_o
    else:
        t = np.asarray(stamps, np.float64).ravel()
        if not np.isfinite(t).all() or np.any(np.diff(t) < 0):
            raise RecordingError("stamps must be finite and increasing")

    def odom_at(q):
        xy = np.column_stack([np.interp(q, t_o, xy_o[:, k]) for k in range(2)])
        return xy, np.interp(q, t_o, yaw_o)

    oxy_a, oyaw_a = odom_at(t_a)
    oxy_t, oyaw_t = odom_at(t)
    # Dead reckoning from the last anchor at or before each stamp.
    k = np.searchsorted(t_a, t, side="right") - 1
    ref = np.clip(k, 0, len(t_a) - 1)
    d_xy, d_yaw = _relative(oxy_a[ref], oyaw_a[ref], oxy_t, oyaw_t)
    xy, yaw = _compose(xy_a[ref], yaw_a[ref], d_xy, d_yaw)
    # Residual of each segment at its far anchor, spread linearly in time.
    seg_xy, seg_yaw = _relative(oxy_a[:-1], oyaw_a[:-1], oxy_a[1:], oyaw_a[1:])
    end_xy, end_yaw = _compose(xy_a[:-1], yaw_a[:-1], seg_xy, seg_yaw)
    err_xy, err_yaw = xy_a[1:] - end_xy, wrap_angle(yaw_a[1:] - end_yaw)
    inside = np.flatnonzero((k >= 0) & (k < len(t_a) - 1))
    ks = k[inside]
    w = (t[inside] - t_a[ks]) / (t_a[ks + 1] - t_a[ks])
    xy[inside] += w[:, None] * err_xy[ks]
    yaw[inside] += w * np.atleast_1d(err_yaw)[ks]
    return pose_frame(t, np.column_stack([xy, wrap_angle(yaw)]))
