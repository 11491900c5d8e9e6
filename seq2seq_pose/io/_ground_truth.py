"""Dense ground truth from sparse corrected poses and raw odometry, and the
corrected poses of a SLAM-corrected CARMEN log at the scans they belong to."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from .. import geometry
from .._angles import wrap_angle
from ..exceptions import DataWarning, ReaderError, RecordingError
from ..recording import STAMP, check_topic_frame, topic_poses, yaw_of
from ._carmen import read_carmen
from ._frames import pose_frame
from ._match import match_scans


def _planar(frame, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Stamps, ``(n, 2)`` positions and yaw (as read, not wrapped) of a pose
    or odometry frame."""
    frame = check_topic_frame(frame, name)  # once: it warns about what it fixes
    poses = topic_poses(frame, name)  # the column and finiteness checks
    xy = poses[["x", "y"]].to_numpy(np.float64)
    return poses[STAMP].to_numpy(np.float64), xy, yaw_of(frame)


def pose_frame_of(frame, name: str = "poses") -> pd.DataFrame:
    """A frame of planar poses ``stamp, x, y, yaw`` from any pose-like frame.

    The name the readers' users know for
    :func:`seq2seq_pose.recording.topic_poses` (same parameters, same result):
    a pose frame (``stamp, x, y, yaw``) or an ``Odometry`` frame (``x, y`` and
    ``qx, qy, qz, qw``; yaw from the quaternion, eq. 3.1), other columns
    dropped, yaw wrapped into (-pi, pi].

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
    return topic_poses(frame, name)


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


def _read_corrected(path) -> pd.DataFrame:
    """The laser frame of a corrected log with its poses (``pose_x`` ...)."""
    with warnings.catch_warnings():
        # Only the FLASER lines and their poses are used (matched by ranges):
        # the stamps and ODOM lines of corrected logs are unusable.
        warnings.simplefilter("ignore", DataWarning)
        log = read_carmen(path, laser_poses=True)
    if "scan" not in log or "scan_pose" not in log:
        raise ReaderError(f"{path}: no FLASER lines (corrected laser poses)")
    return log["scan"], log["scan_pose"]


def anchors_from_corrected(scan: pd.DataFrame, corrected, *, tolerance=0.01):
    """Corrected poses at the stamps of the scans they were made from.

    Parameters
    ----------
    scan : pandas.DataFrame
        The recording's laser frame.
    corrected : str or path-like
        A corrected CARMEN log (``FLASER`` lines with the corrected poses).
    tolerance : float, default=0.01
        Passed to :func:`~seq2seq_pose.io.match_scans` (m).

    Returns
    -------
    anchors : pandas.DataFrame
        ``stamp, x, y, yaw``, one row per matched line, sorted by stamp.
    match : ScanMatch
        What :func:`~seq2seq_pose.io.match_scans` returned.

    Raises
    ------
    ReaderError
        The log cannot be read, or none of its lines matches a scan.
    """
    lines, poses = _read_corrected(corrected)
    try:
        match = match_scans(scan, lines, tolerance=tolerance)
    except ValueError as exc:
        raise ReaderError(f"{corrected}: {exc}") from None
    if match.n_matched == 0:
        raise ReaderError(
            f"{corrected}: none of its {match.n_corrected} corrected laser lines "
            f"matches a scan of the recording (no scan has the same ranges within "
            f"{tolerance} m): a log of another run?"
        )
    ok = match.matched
    anchors = pd.DataFrame(
        {
            "stamp": scan["stamp"].to_numpy()[match.rows[ok]],
            **{c: poses[c].to_numpy()[ok] for c in ("x", "y", "yaw")},
        }
    ).sort_values("stamp", kind="stable", ignore_index=True)
    anchors = anchors.loc[~anchors["stamp"].duplicated()].reset_index(drop=True)
    return anchors, match
