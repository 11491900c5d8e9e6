"""The figures of an evaluation, as plain dicts (JSON-ready): a pose frame
against the ground truth, and against the benchmark relations."""

from __future__ import annotations

import warnings

import numpy as np
import pandas as pd

from ..exceptions import DataWarning
from ..recording import STAMP, poses_at
from ._errors import align_se2, ate, rmse, yaw_rmse
from ._relations import relation_error


def truth_figures(
    poses: pd.DataFrame, truth: pd.DataFrame, *, align: bool = False, label="estimate"
) -> dict:
    """ATE and per-axis RMSE of ``poses`` against ``truth`` at the poses'
    stamps inside the truth's span (the truth interpolated there); with
    ``align``, of the poses SE(2)-aligned on it first (x, y and yaw).

    Raises
    ------
    ValueError
        No pose lies within the span of the ground truth.

    Examples
    --------
    >>> truth = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0], "y": 0.0,
    ...                       "yaw": 0.0})
    >>> est = truth.assign(x=[0.0, 1.1])
    >>> fig = truth_figures(est, truth)
    >>> fig["count"], round(fig["x_rmse_m"], 4)
    (2, 0.0707)
    """
    inside = (poses[STAMP] >= truth[STAMP].iloc[0]) & (
        poses[STAMP] <= truth[STAMP].iloc[-1]
    )
    est = poses.loc[inside].reset_index(drop=True)
    if len(est) == 0:
        raise ValueError("no pose lies within the span of the ground truth")
    ref = poses_at(truth, est[STAMP].to_numpy())
    values = est[["x", "y", "yaw"]].to_numpy()
    if align:
        values = align_se2(values, ref[["x", "y"]].to_numpy()).aligned
    xy, true_xy = values[:, :2], ref[["x", "y"]].to_numpy()
    error = ate(true_xy, xy)
    return {
        "label": label,
        "count": int(len(est)),
        "ate_rmse_m": float(error.rmse),
        "ate_mean_m": float(error.mean),
        "x_rmse_m": float(rmse(true_xy[:, 0], xy[:, 0])),
        "y_rmse_m": float(rmse(true_xy[:, 1], xy[:, 1])),
        "yaw_rmse_deg": float(
            np.degrees(yaw_rmse(ref["yaw"].to_numpy(), values[:, 2]))
        ),
        "aligned": bool(align),
    }


def relation_figures(
    poses: pd.DataFrame,
    relations,
    *,
    tolerance: float = 1e-3,
    missing: str = "skip",
    interpolate: bool = True,
    label: str = "estimate",
) -> dict:
    """The relation error of ``poses`` (see :func:`relation_error`): count,
    skipped relations, and mean and std of the absolute and squared errors
    (m, deg); the warning about skipped relations is left out, as they are
    counted.

    Examples
    --------
    >>> poses = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0], "y": 0.0,
    ...                       "yaw": 0.0})
    >>> rel = pd.DataFrame({"t1": [0.0], "t2": [1.0], "x": [1.2], "y": [0.0],
    ...                     "yaw": [0.0]})
    >>> fig = relation_figures(poses, rel)
    >>> fig["count"], round(fig["translation_mean_m"], 6)
    (1, 0.2)
    """
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)  # counted in n_skipped
        err = relation_error(
            poses,
            relations,
            tolerance=tolerance,
            missing=missing,
            interpolate=interpolate,
        )
    deg = np.degrees
    return {
        "label": label,
        "count": int(err.count),
        "n_skipped": int(err.n_skipped),
        "translation_mean_m": float(err.trans_mean),
        "translation_std_m": float(err.trans_std),
        "translation_sq_mean_m2": float(err.trans_sq_mean),
        "translation_sq_std_m2": float(err.trans_sq_std),
        "rotation_mean_deg": float(deg(err.rot_mean)),
        "rotation_std_deg": float(deg(err.rot_std)),
        "rotation_sq_mean_deg2": float(deg(deg(err.rot_sq_mean))),
        "rotation_sq_std_deg2": float(deg(deg(err.rot_sq_std))),
    }


def training_figures(poses: pd.DataFrame, truth: pd.DataFrame) -> dict:
    """How well poses fit the ground truth they were trained on: x, y and yaw
    RMSE against the nearest ground-truth pose of each (the targets a model
    is fitted to), with a :class:`~seq2seq_pose.DataWarning` when the poses
    barely move (a constant is no tracking).

    Examples
    --------
    >>> truth = pd.DataFrame({"stamp": [0.0, 1.0], "x": [0.0, 1.0], "y": 0.0,
    ...                       "yaw": 0.0})
    >>> fig = training_figures(truth.assign(y=0.1), truth)
    >>> fig["count"], round(fig["y_rmse_m"], 6)
    (2, 0.1)
    """
    from .._warnings import warn_if_constant
    from ._scoring import poses_at as nearest_poses

    ref = nearest_poses(poses[STAMP].to_numpy(), truth)
    warn_if_constant(poses, ref, what="the training data")
    xy = np.atleast_1d(rmse(ref[["x", "y"]].to_numpy(), poses[["x", "y"]].to_numpy()))
    yaw = np.degrees(yaw_rmse(ref["yaw"].to_numpy(), poses["yaw"].to_numpy()))
    return {
        "count": int(len(poses)),
        "x_rmse_m": float(xy[0]),
        "y_rmse_m": float(xy[-1]),
        "yaw_rmse_deg": float(yaw),
    }
