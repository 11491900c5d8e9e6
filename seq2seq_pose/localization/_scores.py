"""Relation scores of a trajectory against its targets, per time horizon."""

from __future__ import annotations

import numpy as np

from .. import geometry

__all__ = ["relation_score"]


def relation_score(
    stamps, truth, poses, horizons=(1.0, 10.0, 100.0), rotation_weight=1.0
):
    """Relation error of ``poses`` against ``truth`` over several horizons.

    For every horizon ``h`` (seconds) and every row ``i``, the motion to the
    first row at least ``h`` later is compared with that of ``truth``.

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
    >>> relation_score(t, truth, truth)["score"]
    0.0
    """
    t = np.asarray(stamps, np.float64)
    truth, poses = np.asarray(truth, np.float64), np.asarray(poses, np.float64)
    trans, rot = {}, {}
    for h in horizons:
        j = np.searchsorted(t, t + h)
        i = np.flatnonzero(j < len(t))
        if i.size == 0:
            continue
        j = j[i]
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
