"""Relation scores of a trajectory against its targets, per time horizon.

What the pose tracker's time-series CV scores its candidates with: the
error of the motion over 0.5 s is not the error over 100 s, and a model is
kept only where it is no worse than the odometry at each
(:class:`seq2seq_pose.localization.PoseTracker`).
"""

from __future__ import annotations

import numpy as np

from .. import geometry

__all__ = ["anchor_rows", "anchor_spacing", "relation_score"]

_MIN_ANCHOR_ROWS = 3  # median rows between the anchors of an anchored target


def relation_score(
    stamps, truth, poses, horizons=(1.0, 10.0, 100.0), rotation_weight=1.0, rows=None
):
    """Relation error of ``poses`` against ``truth`` over several horizons.

    For every horizon ``h`` (seconds) and every row ``i``, the motion to the
    first row at least ``h`` later is compared with that of ``truth``. With
    ``rows``, only those rows are related: the corrected poses of a target
    anchored on the odometry (:func:`anchor_rows`), between which it was
    measured, as the Freiburg benchmark's relations are. Between them such
    a target is the odometry itself, and can only favour it.

    Parameters
    ----------
    stamps : array-like of shape (n,)
        Increasing stamps (s).
    truth, poses : array-like of shape (n, 3)
        ``x, y, yaw`` (radians).
    horizons : sequence of float, default=(1.0, 10.0, 100.0)
        Time differences (s); those longer than the span are skipped.
    rotation_weight : float, default=1.0
        Metres per radian of rotational error.
    rows : array-like of int or None, default=None
        Increasing rows to relate (None: every row).

    Returns
    -------
    score : dict
        ``score`` (the mean over the horizons of translational + weighted
        rotational error), ``trans_m`` and ``rot_deg`` per horizon.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(100.0)
    >>> truth = np.column_stack([t, 0 * t, 0 * t])
    >>> from seq2seq_pose.metrics import relation_score
    >>> relation_score(t, truth, truth)["score"]
    0.0
    """
    t = np.asarray(stamps, np.float64)
    truth, poses = np.asarray(truth, np.float64), np.asarray(poses, np.float64)
    rows = np.arange(len(t)) if rows is None else np.asarray(rows, np.intp)
    trans, rot = {}, {}
    for h in horizons:
        j = np.searchsorted(t[rows], t[rows] + h)
        keep = j < len(rows)
        if not keep.any():
            continue
        i, j = rows[keep], rows[j[keep]]
        err = geometry.relative(
            geometry.relative(truth[i], truth[j]),
            geometry.relative(poses[i], poses[j]),
        )
        trans[h] = float(np.hypot(err[:, 0], err[:, 1]).mean())
        rot[h] = float(np.abs(err[:, 2]).mean())
    if not trans:
        return {"score": np.inf, "trans_m": {}, "rot_deg": {}}
    score = float(np.mean([trans[h] + rotation_weight * rot[h] for h in trans]))
    return {
        "score": score,
        "trans_m": trans,
        "rot_deg": {h: float(np.degrees(r)) for h, r in rot.items()},
    }


def anchor_rows(stamps, odometry, truth, tolerance=1e-3) -> np.ndarray:
    """Rows of the corrected poses of a target anchored on the odometry.

    A dense target made by anchoring the odometry on sparse corrected poses
    (:func:`seq2seq_pose.io.anchor_odometry`, the Freiburg logs' targets) turns
    like the odometry plus a correction spread evenly in time between two
    anchors: the rate of its heading's difference from the odometry's is
    constant between anchors and changes at each.

    Parameters
    ----------
    stamps : array-like of shape (n,)
        Stamps (s) of the rows.
    odometry : array-like of shape (n, 3)
        Odometry increments of the rows.
    truth : array-like of shape (n, 3)
        Target poses of the rows.
    tolerance : float, default=1e-3
        Rad/s within which two rows' rates count as the same.

    Returns
    -------
    rows : ndarray of int
        The rows where that rate changes, where most rows keep it (an
        anchored target); empty otherwise (a target measured on its own).

    Examples
    --------
    >>> import numpy as np
    >>> from seq2seq_pose.metrics import anchor_rows
    >>> t = np.arange(30.0)
    >>> truth = np.zeros((30, 3))  # a correction rate that changes every 10 s
    >>> truth[1:, 2] = np.cumsum(np.repeat([0.01, -0.02, 0.03], 10)[:-1])
    >>> anchor_rows(t, np.zeros((30, 3)), truth).tolist()
    [10, 20]
    """
    anchored, changes = _rate_changes(stamps, odometry, truth, tolerance)
    return changes if anchored else np.zeros(0, np.intp)


def _rate_changes(stamps, odometry, truth, tolerance):
    """Whether most rows keep the rate of the heading's difference from the
    odometry's (an anchored target), and the rows where it changes."""
    t = np.asarray(stamps, np.float64)
    odometry = np.asarray(odometry, np.float64)
    truth = np.asarray(truth, np.float64)
    if len(t) < 10:
        return False, np.zeros(0, np.intp)
    turn = geometry.wrap_angle(np.diff(truth[:, 2]) - odometry[1:, 2])
    dt = np.diff(t)
    rate = turn / np.where(dt > 0, dt, np.inf)
    same = np.abs(np.diff(rate)) <= tolerance
    changes = (np.flatnonzero(~same) + 1).astype(np.intp)
    # A target measured at every row may keep the rate where both stand
    # still; its changes are then rows apart, not anchors.
    sparse = len(changes) < 3 or np.median(np.diff(changes)) >= _MIN_ANCHOR_ROWS
    return bool(same.mean() >= 0.5 and sparse), changes


def anchor_spacing(stamps, odometry, truth, tolerance=1e-3) -> float:
    """Seconds between the corrected poses of a target anchored on the odometry.

    Over horizons shorter than this spacing an anchored target is the
    odometry itself (:func:`anchor_rows`).

    The parameters are those of :func:`anchor_rows`.

    Returns
    -------
    spacing : float
        The median time between the anchors, for an anchored target; 0
        otherwise (a target measured on its own).

    Examples
    --------
    >>> import numpy as np
    >>> from seq2seq_pose.metrics import anchor_spacing
    >>> t = np.arange(100.0)
    >>> odom = np.zeros((100, 3))
    >>> truth = np.zeros((100, 3))  # a correction rate that changes every 10 s
    >>> rates = np.repeat(np.random.default_rng(0).normal(0, 0.01, 10), 10)
    >>> truth[1:, 2] = np.cumsum(rates[1:])
    >>> anchor_spacing(t, odom, truth)
    10.0
    >>> anchor_spacing(t, odom, np.random.default_rng(0).normal(size=(100, 3)))
    0.0
    """
    t = np.asarray(stamps, np.float64)
    anchored, changes = _rate_changes(t, odometry, truth, tolerance)
    if not anchored:
        return 0.0
    if len(changes) < 3:
        return float(t[-1] - t[0])
    return float(np.median(np.diff(t[changes])))
