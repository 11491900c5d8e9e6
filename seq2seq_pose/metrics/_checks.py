"""Input checks of the metrics: arrays of poses, pairs of them, yaw columns."""

from __future__ import annotations

import numpy as np
import pandas as pd

from ..recording import QUAT_FIELDS, yaw_of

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
